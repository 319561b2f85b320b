//! `cavsim view RUN_DIR`: the run's animated viewer, one HTML file.

use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct ViewArgs {
    /// A folder `cavsim run` wrote (summary.json, trajectories.csv).
    pub run: PathBuf,
    /// The page to write; default: RUN/view.html.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn execute(a: &ViewArgs) -> anyhow::Result<()> {
    let out = a.out.clone().unwrap_or_else(|| a.run.join("view.html"));
    let frames = crate::report::view::write_view(&a.run, &out)?;
    println!(
        "wrote {} ({frames} frames; open it in a browser)",
        out.display()
    );
    Ok(())
}
