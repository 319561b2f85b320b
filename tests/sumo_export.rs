//! `cavsim sumo export`: the files of a scenario load in SUMO and put every
//! vehicle on the road (`sumo -c ... --end 1`), for a ring SUMO drives
//! alone and for a straight platoon with a CAV that cavsim would drive.

mod sumo_support;

use std::process::Command;
use sumo_support::*;

#[test]
#[cfg_attr(cavsim_skip_sumo, ignore = "needs SUMO; CAVSIM_SKIP_SUMO=1")]
fn exported_files_load_in_sumo_with_every_vehicle() {
    let Some(sumo) = sumo() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    for (name, vehicles, by_sumo) in [("idm_ring", 22, 22), ("platoon_brake", 11, 0)] {
        let out = dir.path().join(name);
        let o = Command::new(env!("CARGO_BIN_EXE_cavsim"))
            .args(["sumo", "export"])
            .arg(scenario(&format!("{name}.toml")))
            .arg("--out")
            .arg(&out)
            .arg("--sumo")
            .arg(&sumo.sumo)
            .output()
            .unwrap();
        let said = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(
            said.contains(&format!(
                "{vehicles} vehicles, {by_sumo} driven by SUMO's own model"
            )),
            "{said}"
        );
        let cfg = out.join(format!("{name}.sumocfg"));
        let run = sumo
            .command(&sumo.sumo)
            .arg("-c")
            .arg(&cfg)
            .args(["--end", "1", "--no-step-log", "--duration-log.statistics"])
            .output()
            .unwrap();
        let log = String::from_utf8_lossy(&run.stdout);
        assert!(
            run.status.success(),
            "{log}{}",
            String::from_utf8_lossy(&run.stderr)
        );
        assert!(log.contains(&format!("Inserted: {vehicles}")), "{log}");
    }
}
