//! `CAVSIM_SKIP_SUMO=1 cargo test` marks the tests that need SUMO as
//! ignored (cfg `cavsim_skip_sumo`), so that the summary counts them as
//! skipped rather than passed.
fn main() {
    println!("cargo::rustc-check-cfg=cfg(cavsim_skip_sumo)");
    println!("cargo::rerun-if-env-changed=CAVSIM_SKIP_SUMO");
    println!("cargo::rerun-if-changed=build.rs");
    if std::env::var("CAVSIM_SKIP_SUMO").as_deref() == Ok("1") {
        println!("cargo::rustc-cfg=cavsim_skip_sumo");
    }
}
