//! `cavsim smooth`: sEMA-smooth a raw NGSIM file, report the share of
//! |a| > 3 m/s^2 three ways and draw raw-vs-smoothed histograms.

/// `println!` that does not panic when stdout is a closed pipe (`| head`).
macro_rules! emit {
    ($($t:tt)*) => {
        crate::cli::smooth::emit_line(&format!($($t)*))?
    };
}

use crate::data::ngsim::{read_trajectories, Trajectory};
use crate::data::read::NGSIM_DT;
use crate::data::smooth::{smooth_all, write_trajectories};
use crate::data::{Format, Sema};
use crate::report::plot::{self, Series};
use std::path::{Path, PathBuf};

/// Reading and smoothing options shared by `smooth` and `pairs`.
#[derive(clap::Args, Debug, Clone)]
pub struct ReadArgs {
    /// Input format (default: detected from the first line).
    #[arg(long, value_enum, default_value_t = Format::Auto)]
    pub format: Format,
    /// Skip malformed rows (and report how many, by kind) instead of failing.
    #[arg(long)]
    pub skip_bad: bool,
    /// sEMA time scale of positions (s).
    #[arg(long, default_value_t = 0.5)]
    pub t_x: f64,
    /// sEMA time scale of speeds (s).
    #[arg(long, default_value_t = 1.0)]
    pub t_v: f64,
    /// sEMA time scale of accelerations (s).
    #[arg(long, default_value_t = 4.0)]
    pub t_a: f64,
}

impl ReadArgs {
    pub fn sema(&self) -> anyhow::Result<Sema> {
        let s = Sema {
            t_x: self.t_x,
            t_v: self.t_v,
            t_a: self.t_a,
        };
        s.validate()?;
        Ok(s)
    }
}

#[derive(clap::Args, Debug)]
pub struct SmoothArgs {
    /// Raw NGSIM trajectories (18-column CSV with header, or the official .txt).
    pub input: PathBuf,
    /// Smoothed output, in the input's format and units
    /// (default: out/<input name>_smoothed.<ext>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Draw speed and acceleration histograms (raw against smoothed) here.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// With --plots: the vehicle whose speed and acceleration are drawn
    /// raw against smoothed (default: the one with the most frames).
    #[arg(long, requires = "plots")]
    pub vehicle: Option<i64>,
    #[command(flatten)]
    pub read: ReadArgs,
}

/// Threshold of the paper's noise statistic (m/s^2).
pub const ACCEL_LIMIT: f64 = 3.0;

pub fn execute(args: &SmoothArgs) -> anyhow::Result<()> {
    let sema = args.read.sema()?;
    let format = crate::data::read::resolve_format(&args.input, args.read.format)?;
    if !format.is_ngsim() {
        anyhow::bail!(
            "{}: smoothing needs raw NGSIM trajectories; this is a {format} file (pair files are already smooth)",
            args.input.display()
        );
    }
    let rr = read_trajectories(&args.input, format, args.read.skip_bad, &|_| true)?;
    let mut trajs = rr.trajectories;
    if trajs.is_empty() {
        anyhow::bail!("{}: no trajectory rows", args.input.display());
    }
    let example = args
        .plots
        .as_ref()
        .map(|_| pick_vehicle(&trajs, args.vehicle, &args.input))
        .transpose()?
        .map(|i| trajs[i].clone());
    let samples = smooth_all(&mut trajs, &sema, NGSIM_DT);
    let out = args.out.clone().unwrap_or_else(|| default_out(&args.input));
    write_trajectories(&out, &trajs, format)?;

    let sh = samples.shares(ACCEL_LIMIT);
    emit!(
        "{}: {} rows, {} vehicles ({format}); {}",
        args.input.display(),
        rr.rows,
        trajs.len(),
        rr.bad
    );
    emit!(
        "share of |a| > {ACCEL_LIMIT} m/s^2: v_Acc column {:.2} %, from raw positions {:.2} %, after sEMA (T_x={}, T_v={}, T_a={} s) {:.2} %",
        100.0 * sh.column,
        100.0 * sh.from_positions,
        sema.t_x,
        sema.t_v,
        sema.t_a,
        100.0 * sh.smoothed
    );
    emit!("wrote {}", out.display());
    if let Some(dir) = &args.plots {
        plot::histogram(
            &dir.join("speed_hist.svg"),
            "Speed: raw against sEMA-smoothed",
            "speed v (m/s)",
            &[
                ("raw (v_Vel column)", &samples.v_column),
                ("raw (from positions)", &samples.v_positions),
                ("smoothed", &samples.v_smoothed),
            ],
            (0.0, 35.0),
            70,
            false,
        )?;
        plot::histogram(
            &dir.join("accel_hist.svg"),
            "Acceleration: raw against sEMA-smoothed",
            "acceleration a (m/s^2)",
            &[
                ("raw (v_Acc column)", &samples.a_column),
                ("raw (from positions)", &samples.a_positions),
                ("smoothed", &samples.a_smoothed),
            ],
            (-10.0, 10.0),
            80,
            true,
        )?;
        if let Some(raw) = &example {
            let sm = trajs
                .iter()
                .find(|t| t.vehicle == raw.vehicle)
                .expect("smoothed keeps every vehicle");
            plot_vehicle(dir, raw, sm, None)?;
        }
        emit!("plots in {}", dir.display());
    }
    Ok(())
}

fn default_out(input: &Path) -> PathBuf {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "trajectories".into());
    let ext = input
        .extension()
        .map(|s| format!(".{}", s.to_string_lossy()))
        .unwrap_or_default();
    super::default_out(format!("{stem}_smoothed{ext}"))
}

/// Index of `vehicle`, or of the trajectory with the most rows.
pub fn pick_vehicle(
    trajs: &[Trajectory],
    vehicle: Option<i64>,
    input: &Path,
) -> anyhow::Result<usize> {
    match vehicle {
        Some(id) => trajs
            .iter()
            .position(|t| t.vehicle == id)
            .ok_or_else(|| anyhow::anyhow!("{}: no vehicle {id}", input.display())),
        None => Ok(trajs
            .iter()
            .enumerate()
            .max_by_key(|(_, t)| t.rows.len())
            .map(|(i, _)| i)
            .unwrap_or(0)),
    }
}

/// Speed and acceleration of one vehicle, raw against smoothed (the
/// paper's Figure 4), optionally limited to a frame range.
pub fn plot_vehicle(
    dir: &Path,
    raw: &Trajectory,
    smoothed: &Trajectory,
    frames: Option<(i64, i64)>,
) -> anyhow::Result<()> {
    let (lo, hi) = frames.unwrap_or((i64::MIN, i64::MAX));
    let inside = |f: i64| f >= lo && f <= hi;
    let v_pos = crate::data::pairs::raw_speeds(raw, NGSIM_DT);
    let a_pos = crate::data::pairs::raw_accelerations(raw, NGSIM_DT);
    let t = |f: i64| f as f64 * NGSIM_DT;
    let pick = |vals: &mut dyn Iterator<Item = (i64, f64)>| -> Vec<(f64, f64)> {
        vals.filter(|(f, _)| inside(*f))
            .map(|(f, v)| (t(f), v))
            .collect()
    };
    let frames_of = |tr: &Trajectory| tr.rows.iter().map(|r| r.frame).collect::<Vec<_>>();
    let fr = frames_of(raw);
    let speed = vec![
        Series::new(
            "raw (v_Vel column)",
            pick(&mut raw.rows.iter().map(|r| (r.frame, r.v))),
        ),
        Series::new(
            "raw (from positions)",
            pick(&mut fr.iter().copied().zip(v_pos.iter().copied())),
        ),
        Series::new(
            "smoothed",
            pick(&mut smoothed.rows.iter().map(|r| (r.frame, r.v))),
        ),
    ];
    let accel = vec![
        Series::new(
            "raw (v_Acc column)",
            pick(&mut raw.rows.iter().map(|r| (r.frame, r.a))),
        ),
        Series::new(
            "raw (from positions)",
            pick(&mut fr.iter().copied().zip(a_pos.iter().copied())),
        ),
        Series::new(
            "smoothed",
            pick(&mut smoothed.rows.iter().map(|r| (r.frame, r.a))),
        ),
    ];
    let id = raw.vehicle;
    plot::lines(
        &dir.join(format!("vehicle_{id}_speed.svg")),
        &format!("Vehicle {id}: speed, raw against smoothed"),
        "time t (s)",
        "speed v (m/s)",
        &speed,
    )?;
    plot::lines(
        &dir.join(format!("vehicle_{id}_accel.svg")),
        &format!("Vehicle {id}: acceleration, raw against smoothed"),
        "time t (s)",
        "acceleration a (m/s^2)",
        &accel,
    )?;
    Ok(())
}

/// Write one line to stdout; a closed pipe ends the output quietly.
pub fn emit_line(s: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{s}") {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}
