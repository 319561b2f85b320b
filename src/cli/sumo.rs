//! `cavsim sumo compare|couple|mirror|bench`: co-simulation with SUMO.

use crate::scenario::Scenario;
use crate::sumo::traci::Client;
use crate::sumo::{bench, compare, compat, couple, export, locate, mirror};
use std::path::{Path, PathBuf};
use std::time::Duration;

#[derive(clap::Args, Debug)]
pub struct SumoArgs {
    #[command(subcommand)]
    pub mode: Mode,
}

/// Options every mode shares.
#[derive(clap::Args, Debug, Clone)]
pub struct Common {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Output folder; default: out/<scenario name>/sumo_<mode>/.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seed of every random draw (default: the scenario's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// The sumo binary (default: $SUMO_BINARY, then sumo/.venv, then PATH).
    #[arg(long)]
    pub sumo: Option<PathBuf>,
    /// Install SUMO with sumo/install.sh when it is not found.
    #[arg(long)]
    pub install: bool,
}

#[derive(clap::Subcommand, Debug)]
pub enum Mode {
    /// Run the scenario's IDM humans in SUMO and in cavsim; compare.
    Compare {
        #[command(flatten)]
        common: Common,
        /// Use SUMO's update step in cavsim (Euler with the new speed, and
        /// SUMO's bounds on the speed change): the runs must then agree.
        #[arg(long)]
        sumo_compat: bool,
        /// Print comparison.json on stdout (the table goes to stderr).
        #[arg(long)]
        json: bool,
    },
    /// Write the scenario's SUMO files (network, types, routes, .sumocfg)
    /// without running SUMO, for `sumo-gui -c DIR/NAME.sumocfg`.
    Export {
        #[command(flatten)]
        common: Common,
    },
    /// SUMO drives the IDM humans, cavsim each CAV (setSpeed every step).
    Couple {
        #[command(flatten)]
        common: Common,
        /// cavsim's reference runs use SUMO's update step.
        #[arg(long)]
        sumo_compat: bool,
        /// Watch it in sumo-gui.
        #[arg(long)]
        gui: bool,
        /// Longest wait for one answer from SUMO (s).
        #[arg(long, default_value_t = 30.0)]
        timeout: f64,
        /// TraCI client: raw (one message per step) or traci-rs (one round
        /// trip per command).
        #[arg(long, value_enum, default_value_t = Client::Raw)]
        client: Client,
    },
    /// cavsim computes every vehicle and pushes the states into SUMO; SUMO
    /// reports fuel and CO2 (any car-following law, FVDM/OVM included).
    Mirror {
        #[command(flatten)]
        common: Common,
        /// Watch it in sumo-gui.
        #[arg(long)]
        gui: bool,
        /// Longest wait for one answer from SUMO (s).
        #[arg(long, default_value_t = 30.0)]
        timeout: f64,
        /// TraCI client: raw (one message per step) or traci-rs (one round
        /// trip per command).
        #[arg(long, value_enum, default_value_t = Client::Raw)]
        client: Client,
    },
    /// Coupled steps per second beside SUMO alone and Python TraCI.
    Bench {
        /// Ring sizes (vehicles; one CAV per 22).
        #[arg(long, value_delimiter = ',', default_value = "22,200")]
        vehicles: Vec<usize>,
        /// Steps per timed run (of 0.1 s).
        #[arg(long, default_value_t = 3000)]
        steps: u64,
        /// Timed runs per size and client; the median is reported.
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Python with SUMO's traci (default: sumo/.venv's, else python3).
        #[arg(long)]
        python: Option<PathBuf>,
        /// Skip the Python client.
        #[arg(long)]
        no_python: bool,
        /// Folder of bench.json; default out/sumo_bench/.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The sumo binary (default: $SUMO_BINARY, then sumo/.venv, then PATH).
        #[arg(long)]
        sumo: Option<PathBuf>,
    },
}

fn find_sumo(c: &Common) -> anyhow::Result<locate::SumoInstall> {
    let s = if c.install {
        locate::find_or_install(c.sumo.as_deref())?
    } else {
        locate::find(c.sumo.as_deref())?
    };
    eprintln!("using {}", s.describe());
    Ok(s)
}

fn out_dir(c: &Common, sc: &Scenario, mode: &str) -> PathBuf {
    c.out
        .clone()
        .unwrap_or_else(|| super::default_out(&sc.name).join(format!("sumo_{mode}")))
}

/// What every mode does first: the scenario, checked for what `mode` refuses
/// before SUMO is looked for, then SUMO and the output folder.
fn start(c: &Common, mode: &str) -> anyhow::Result<(Scenario, locate::SumoInstall, PathBuf)> {
    let sc = Scenario::load(&c.scenario)?;
    compat::precheck(&sc, c.seed, mode)?;
    let sumo = find_sumo(c)?;
    let out = out_dir(c, &sc, mode);
    Ok((sc, sumo, out))
}

pub fn execute(args: &SumoArgs) -> anyhow::Result<()> {
    match &args.mode {
        Mode::Compare {
            common,
            sumo_compat,
            json,
        } => run_compare(common, *sumo_compat, *json),
        Mode::Export { common } => run_export(common),
        Mode::Couple {
            common,
            sumo_compat,
            gui,
            timeout,
            client,
        } => run_couple(common, *sumo_compat, *gui, *timeout, *client),
        Mode::Mirror {
            common,
            gui,
            timeout,
            client,
        } => run_mirror(common, *gui, *timeout, *client),
        Mode::Bench {
            vehicles,
            steps,
            repeats,
            python,
            no_python,
            out,
            sumo,
        } => run_bench(
            vehicles,
            *steps,
            *repeats,
            python.as_deref(),
            *no_python,
            out.as_deref(),
            sumo.as_deref(),
        ),
    }
}

fn run_compare(common: &Common, sumo_compat: bool, json: bool) -> anyhow::Result<()> {
    let json = super::json::JsonOut::start(json)?;
    let (sc, sumo, out) = start(common, "compare")?;
    let r = compare::compare(&sc, common.seed, sumo_compat, &sumo, &out)?;
    let c = &r.comparison;
    println!(
        "{}: {} vehicles, {} s at dt = {} s, cavsim update {:?}{}",
        c.scenario,
        c.vehicles,
        c.duration,
        c.dt,
        c.update,
        if c.sumo_compat {
            " (--sumo-compat)"
        } else {
            ""
        }
    );
    println!(
        "{:<22} {:>12} {:>12}",
        "",
        "cavsim",
        format!("SUMO {}", c.sumo_version)
    );
    let row = |name: &str, a: f64, b: f64| println!("{name:<22} {a:>12.4} {b:>12.4}");
    row("mean speed (m/s)", c.cavsim.mean_speed, c.sumo.mean_speed);
    row("speed std (m/s)", c.cavsim.speed_std, c.sumo.speed_std);
    row("min speed (m/s)", c.cavsim.min_speed, c.sumo.min_speed);
    row("min headway (m)", c.cavsim.min_headway, c.sumo.min_headway);
    row("stops", c.cavsim.stops as f64, c.sumo.stops as f64);
    row(
        "collisions",
        c.cavsim.collisions as f64,
        c.sumo.collisions as f64,
    );
    println!(
        "agreement over {} records x {} vehicles: speed RMSE {:.3e} m/s (max {:.3e}), position RMSE {:.3e} m (max {:.3e})",
        c.records, c.vehicles, c.speed_rmse, c.speed_max_abs, c.position_rmse, c.position_max_abs
    );
    println!("wrote {}", r.out.display());
    json.print(&r.comparison)
}

fn run_export(common: &Common) -> anyhow::Result<()> {
    let sc = Scenario::load(&common.scenario)?;
    let sumo = find_sumo(common)?;
    let out = out_dir(common, &sc, "export");
    let e = export::export(&sc, common.seed.unwrap_or(sc.file().seed), &sumo, &out)?;
    println!(
        "{}: {} vehicles, {} driven by SUMO's own model; wrote {} (open with sumo-gui -c {})",
        sc.name,
        e.vehicles,
        e.sumo_driven,
        out.display(),
        e.written.cfg.display()
    );
    if e.sumo_driven < e.vehicles {
        println!(
            "the other {} (CAVs, a straight road's head, humans SUMO has no law for) are driven by cavsim over TraCI in `cavsim sumo couple`/`mirror`; opened alone, SUMO moves them by its default model",
            e.vehicles - e.sumo_driven
        );
    }
    Ok(())
}

fn run_couple(
    common: &Common,
    sumo_compat: bool,
    gui: bool,
    timeout: f64,
    client: Client,
) -> anyhow::Result<()> {
    let (sc, sumo, out) = start(common, "couple")?;
    let opt = couple::CoupleOptions {
        seed: common.seed,
        sumo_compat,
        gui,
        client,
        timeout: Duration::from_secs_f64(timeout.max(0.1)),
        ..Default::default()
    };
    let r = couple::couple(&sc, &opt, &sumo, &out)?;
    let c = &r.run;
    println!(
        "{}: {} vehicles ({} CAV driven over TraCI, speed mode {}), {} s, {}: {} steps at {:.0} steps/s",
        c.scenario,
        c.vehicles,
        c.cav_indices.len(),
        c.speed_mode,
        c.duration,
        c.sumo_version,
        c.steps,
        c.steps_per_second
    );
    let cols = [
        Some(("coupled", &c.coupled)),
        c.cavsim_only.as_ref().map(|s| ("cavsim only", s)),
        c.humans_only.as_ref().map(|s| ("no CAV (cavsim)", s)),
    ];
    let cols: Vec<_> = cols.into_iter().flatten().collect();
    print!("{:<22}", "");
    for (name, _) in &cols {
        print!(" {name:>16}");
    }
    println!();
    let row = |label: &str, f: &dyn Fn(&crate::sim::metrics::Summary) -> f64| {
        print!("{label:<22}");
        for (_, s) in &cols {
            print!(" {:>16.4}", f(s));
        }
        println!();
    };
    row("speed std (m/s)", &|s| s.speed_std);
    row("mean speed (m/s)", &|s| s.mean_speed);
    row("min speed (m/s)", &|s| s.min_speed);
    row("min headway (m)", &|s| s.min_headway);
    row("stops", &|s| s.stops as f64);
    row("collisions", &|s| s.collisions as f64);
    println!(
        "SUMO: fewest vehicles in a step {} of {}, collisions {}, teleports {}",
        c.min_vehicles_seen, c.vehicles, c.sumo_collisions, c.sumo_teleports
    );
    if let (Some(v), Some(x)) = (c.speed_rmse_vs_cavsim, c.position_rmse_vs_cavsim) {
        println!("coupled vs cavsim only: speed RMSE {v:.3e} m/s, position RMSE {x:.3e} m");
    }
    println!("wrote {}", r.out.display());
    Ok(())
}

fn run_mirror(common: &Common, gui: bool, timeout: f64, client: Client) -> anyhow::Result<()> {
    let (sc, sumo, out) = start(common, "mirror")?;
    let opt = mirror::MirrorOptions {
        seed: common.seed,
        gui,
        client,
        timeout: Duration::from_secs_f64(timeout.max(0.1)),
    };
    let r = mirror::mirror(&sc, &opt, &sumo, &out)?;
    let c = &r.run;
    println!(
        "{}: {} vehicles mirrored into SUMO {} for {} s ({} position corrections); SUMO vs cavsim: speed RMSE {:.2e} m/s, position RMSE {:.2e} m",
        c.scenario, c.vehicles, c.sumo_version, c.duration, c.moves, c.speed_rmse, c.position_rmse
    );
    println!(
        "emission class {}: {:.3} vehicle-km, fuel {:.1} g/km ({:.2} l/100 km at 745 g/l), CO2 {:.1} g/km",
        c.emission_classes.join(", "),
        c.vehicle_km,
        c.fuel_g_per_vkm,
        c.fuel_l_per_100vkm,
        c.co2_g_per_vkm
    );
    println!(
        "{:>6} {:>10} {:>12} {:>12}",
        "id", "km", "fuel g/km", "CO2 g/km"
    );
    for v in &c.per_vehicle {
        println!(
            "{:>6} {:>10.3} {:>12.1} {:>12.1}",
            v.id, v.distance_km, v.fuel_g_per_km, v.co2_g_per_km
        );
    }
    println!("wrote {}", r.out.display());
    Ok(())
}

fn run_bench(
    vehicles: &[usize],
    steps: u64,
    repeats: usize,
    python: Option<&Path>,
    no_python: bool,
    out: Option<&Path>,
    sumo: Option<&Path>,
) -> anyhow::Result<()> {
    let s = locate::find(sumo)?;
    eprintln!("using {}", s.describe());
    let out = out.map_or_else(|| super::default_out("sumo_bench"), Path::to_path_buf);
    let py = (!no_python).then(|| python.map_or_else(bench::default_python, Path::to_path_buf));
    // SUMO files and trajectories of the runs go to a scratch folder
    let work = std::env::temp_dir().join(format!("cavsim_sumo_bench_{}", std::process::id()));
    let rows = bench::bench(&s, vehicles, steps, repeats.max(1), py.as_deref(), &work);
    let _ = std::fs::remove_dir_all(&work);
    let rows = rows?;
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    crate::report::write_json(
        &out.join("bench.json"),
        &serde_json::json!({
            "sumo_version": s.version, "sumo_binary": s.sumo, "steps": steps,
            "repeats": repeats,
            "load_average": load.split_whitespace().take(3).collect::<Vec<_>>().join(" "),
            "rows": rows,
        }),
    )?;
    print_bench(&rows);
    println!("(per step = coupled time per step minus SUMO's own; medians of {repeats})");
    println!("wrote {}", out.join("bench.json").display());
    Ok(())
}

/// The bench table: steps/s of each client and its cost per step beyond SUMO's.
fn print_bench(rows: &[bench::BenchRow]) {
    let head = [
        "vehicles",
        "CAVs",
        "edges",
        "SUMO alone",
        "traci-rs",
        "raw",
        "python",
        "traci-rs",
        "raw",
        "python",
    ];
    let unit = [
        "", "", "", "steps/s", "steps/s", "steps/s", "steps/s", "ms/step", "ms/step", "ms/step",
    ];
    for line in [head, unit] {
        println!(
            "{:>8} {:>5} {:>6} {:>11} {:>11} {:>11} {:>11} {:>10} {:>10} {:>10}",
            line[0],
            line[1],
            line[2],
            line[3],
            line[4],
            line[5],
            line[6],
            line[7],
            line[8],
            line[9]
        );
    }
    for r in rows {
        println!(
            "{:>8} {:>5} {:>6} {:>11.0} {:>11.0} {:>11.0} {:>11} {:>10.3} {:>10.3} {:>10}",
            r.vehicles,
            r.cavs,
            r.edges,
            r.sumo_alone_steps_per_s,
            r.cavsim_steps_per_s,
            r.cavsim_raw_steps_per_s,
            r.python_steps_per_s
                .map_or("-".into(), |v| format!("{v:.0}")),
            r.cavsim_overhead_ms,
            r.cavsim_raw_overhead_ms,
            r.python_overhead_ms
                .map_or("-".into(), |v| format!("{v:.3}")),
        );
    }
}
