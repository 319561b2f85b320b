//! `CAVSIM_SKIP_SUMO=1 cargo test` marks the tests that need SUMO as
//! ignored (cfg `cavsim_skip_sumo`), so that the summary counts them as
//! skipped rather than passed. cfg `lanes4`: the target is x86-64 with AVX2
//! and FMA, where the engine computes four vehicles at a time
//! (docs/architecture.md, "Four laws at once"). On Linux the binary is
//! linked as a position-dependent executable (below).
fn main() {
    println!("cargo::rustc-check-cfg=cfg(cavsim_skip_sumo)");
    println!("cargo::rustc-check-cfg=cfg(lanes4)");
    let features = std::env::var("CARGO_CFG_TARGET_FEATURE").unwrap_or_default();
    let has = |f: &str| features.split(',').any(|x| x == f);
    if std::env::var("CARGO_CFG_TARGET_ARCH").as_deref() == Ok("x86_64")
        && has("avx2")
        && has("fma")
    {
        println!("cargo::rustc-cfg=lanes4");
    }
    // the `cavsim` binary at a fixed address: the loader then applies no
    // relocations to it, 0.15-0.35 ms of every short run (README, "Speed",
    // "Against SUMO"), for the main program's address randomisation
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo::rustc-link-arg-bins=-no-pie");
    }
    println!("cargo::rerun-if-env-changed=CAVSIM_SKIP_SUMO");
    println!("cargo::rerun-if-changed=build.rs");
    if std::env::var("CAVSIM_SKIP_SUMO").as_deref() == Ok("1") {
        println!("cargo::rustc-cfg=cavsim_skip_sumo");
    }
}
