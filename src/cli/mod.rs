//! The command line (`app`) and the command implementations behind it,
//! one file per command.

pub mod app;
pub mod baseline;
pub mod bench;
pub mod bench_cost;
pub mod calibrate;
pub mod calibrate_plots;
pub mod design;
pub mod json;
pub mod pairs;
pub mod progress;
pub mod run;
pub mod smooth;
pub mod spectra;
pub mod stability;
pub mod sumo;
pub mod sweep;
pub mod verify;
pub mod view;

use crate::model::VStarSource;
use crate::stability::Hearing;
use anyhow::Context;

/// Where a command writes when not told (`--out`): under `out/` in the
/// current folder, which git ignores, so that no default lands in the
/// committed reference results of `results/`.
pub fn default_out(rel: impl AsRef<std::path::Path>) -> std::path::PathBuf {
    std::path::Path::new(DEFAULT_OUT_ROOT).join(rel)
}

/// The root of every default output (README, "Where outputs go").
pub const DEFAULT_OUT_ROOT: &str = "out";

/// `f` on a pool of `threads` workers, or as called (rayon's global pool,
/// all cores) without a thread count.
pub fn on_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> anyhow::Result<T> {
    Ok(match threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .context("cannot start worker threads")?
            .install(f),
        None => f(),
    })
}

/// A `v*` source from the keys of an inline table, as in a scenario's
/// `cav.v_star` (`source = "ahead", count = 10, range = 200`; docs/vstar.md);
/// errors name `option`.
pub fn parse_v_star(option: &str, keys: &str) -> anyhow::Result<VStarSource> {
    #[derive(serde::Deserialize)]
    struct Keys {
        v_star: VStarSource,
    }
    let inline = format!("v_star = {{ {keys} }}");
    let src = toml::from_str::<Keys>(&inline)
        .map_err(|e| anyhow::anyhow!("{option} '{keys}': {}", e.message().trim()))?
        .v_star;
    src.check()
        .map_err(|(key, msg)| anyhow::anyhow!("{option} '{keys}': `{key}` {msg}"))?;
    Ok(src)
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq)]
pub enum Objective {
    /// n*_stable and n*_s/e with a constant v* (the paper).
    Paper,
    /// The same counts with v* heard from ahead (--v-star).
    Heard,
    /// Humans kept below the head's band variance, noise included, v* heard.
    Variance,
}

/// The linear theory's `v*` for `objective` and the `--v-star` keys.
pub fn hearing(objective: Objective, keys: Option<&str>) -> anyhow::Result<Hearing> {
    match (objective, keys) {
        (Objective::Paper, None) => Ok(Hearing::Constant),
        (Objective::Paper, Some(_)) => {
            anyhow::bail!("--v-star: needs --objective heard or variance (the paper's v* is a constant)")
        }
        (_, None) => Ok(Hearing::Leader {
            delay: 0.0,
            filter: 0.0,
        }),
        (_, Some(k)) => match Hearing::of(&parse_v_star("--v-star", k)?) {
            Hearing::Constant => anyhow::bail!(
                "--v-star '{k}': a fixed or ring-wide v* is constant in the linear theory: use --objective paper"
            ),
            h => Ok(h),
        },
    }
}
