//! The trajectory file of `cavsim run --format`: CSV (`trajectories.csv`),
//! SUMO's FCD XML (`trajectories.fcd.xml`, on the road of the network
//! `cavsim sumo` writes for the scenario) or Parquet (`trajectories.parquet`,
//! with the `parquet` feature). Each goes through a temporary file and a
//! rename, held back with the run's other files (`data::write::staged`).

use crate::data::write::AtomicWriter;
use crate::sim::run::Trajectory;
use crate::sim::{Kind, RoadLayout, Sim};
use std::fmt::Write as _;
use std::path::Path;

/// How `cavsim run` writes its trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum TrajectoryFormat {
    /// `trajectories.csv`: `t,id,kind,x,v,a,headway`.
    #[default]
    Csv,
    /// `trajectories.fcd.xml`: SUMO's floating car data.
    Fcd,
    /// `trajectories.parquet`: the CSV's columns, typed (feature `parquet`).
    Parquet,
}

/// How to get a cavsim that writes Parquet.
pub const PARQUET_HINT: &str =
    "this cavsim was built without Parquet support; build it with `cargo build --release --features parquet`";

impl TrajectoryFormat {
    pub fn file_name(self) -> &'static str {
        match self {
            TrajectoryFormat::Csv => "trajectories.csv",
            TrajectoryFormat::Fcd => "trajectories.fcd.xml",
            TrajectoryFormat::Parquet => "trajectories.parquet",
        }
    }

    /// Whether this build writes the format (Parquet needs its feature).
    pub fn available(self) -> bool {
        self != TrajectoryFormat::Parquet || cfg!(feature = "parquet")
    }

    /// `--format`'s parser: the format names, and for one this build does
    /// not write an error that says how to build one that does (given
    /// before the run, not after it).
    pub fn parser() -> impl clap::builder::TypedValueParser<Value = TrajectoryFormat> {
        use clap::builder::TypedValueParser;
        clap::builder::EnumValueParser::<TrajectoryFormat>::new().try_map(|f| {
            if f.available() {
                Ok(f)
            } else {
                Err(format!("{}: {PARQUET_HINT}", f.file_name()))
            }
        })
    }
}

/// Write `traj` into `dir` in `format`; `end` is the run's duration (the
/// straight road's layout covers the head's travel to it, as SUMO's does).
pub fn write_trajectories(
    dir: &Path,
    format: TrajectoryFormat,
    traj: &Trajectory,
    sim: &Sim,
    end: f64,
) -> anyhow::Result<()> {
    let path = dir.join(format.file_name());
    match format {
        TrajectoryFormat::Csv => {
            super::write_atomic(&path, trajectories_csv(traj, &sim.kind).as_bytes())
        }
        TrajectoryFormat::Fcd => write_fcd(&path, traj, sim, end),
        TrajectoryFormat::Parquet => parquet_out::write(&path, traj, &sim.kind),
    }
}

/// `t,id,kind,x,v,a,headway` in SI units; the head of a straight platoon
/// has no headway (empty field).
pub fn trajectories_csv(traj: &Trajectory, kinds: &[Kind]) -> String {
    let mut s = String::with_capacity(traj.len() * 48 + 32);
    s.push_str("t,id,kind,x,v,a,headway\n");
    for k in 0..traj.len() {
        let id = traj.id[k] as usize;
        let _ = write!(
            s,
            "{:.3},{},{},{:.6},{:.6},{:.6},",
            traj.t[k],
            id,
            kinds[id].as_str(),
            traj.x[k],
            traj.v[k],
            traj.a[k]
        );
        if traj.h[k].is_finite() {
            let _ = write!(s, "{:.6}", traj.h[k]);
        }
        s.push('\n');
    }
    s
}

/// SUMO's FCD: one `<timestep>` per sample, one `<vehicle>` per vehicle
/// with id `v<i>` (SUMO's name of vehicle `i`), its kind as type, the front's
/// coordinates, heading, speed, lane `e<k>_0` and position on it, placed by
/// the layout `cavsim sumo` gives the scenario's network (the same offset
/// from the initial positions, and end `duration + dt`).
fn write_fcd(path: &Path, traj: &Trajectory, sim: &Sim, end: f64) -> anyhow::Result<()> {
    let n = sim.n;
    let x0 = &traj.x[..n.min(traj.len())];
    let layout = RoadLayout::for_run(&sim.topology, x0, &sim.length, sim.dt, end + sim.dt);
    let lanes = layout.lane_shapes();
    let mut w = AtomicWriter::create(path)?;
    w.write_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fcd-export>\n")?;
    let mut s = String::new();
    for rows in traj
        .t
        .chunks(n)
        .enumerate()
        .map(|(k, c)| k * n..k * n + c.len())
    {
        s.clear();
        let _ = writeln!(s, "    <timestep time=\"{:.3}\">", traj.t[rows.start]);
        for r in rows {
            let i = traj.id[r] as usize;
            let (x, y, angle) = lanes.pose(traj.x[r], sim.length[i]);
            let (edge, pos) = layout.place(traj.x[r]);
            let _ = writeln!(
                s,
                "        <vehicle id=\"v{i}\" x=\"{x:.6}\" y=\"{y:.6}\" angle=\"{angle:.6}\" type=\"{}\" speed=\"{:.6}\" pos=\"{pos:.6}\" lane=\"e{edge}_0\" slope=\"0\"/>",
                sim.kind[i].as_str(),
                traj.v[r],
            );
        }
        s.push_str("    </timestep>\n");
        w.write_str(&s)?;
    }
    w.write_str("</fcd-export>\n")?;
    w.finish()
}

#[cfg(feature = "parquet")]
mod parquet_out {
    use crate::data::write::AtomicWriter;
    use crate::sim::run::Trajectory;
    use crate::sim::Kind;
    use anyhow::Context;
    use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt32Array};
    use arrow_schema::{DataType, Field, Schema};
    use parquet::arrow::ArrowWriter;
    use parquet::basic::Compression;
    use parquet::file::properties::WriterProperties;
    use std::path::Path;
    use std::sync::Arc;

    /// Rows per record batch (and row group): bounds the memory beside the
    /// trajectory itself.
    const BATCH: usize = 1 << 20;

    pub fn write(path: &Path, traj: &Trajectory, kinds: &[Kind]) -> anyhow::Result<()> {
        let f64_col = |name: &str, nullable| Field::new(name, DataType::Float64, nullable);
        let schema = Arc::new(Schema::new(vec![
            f64_col("t", false),
            Field::new("id", DataType::UInt32, false),
            Field::new("kind", DataType::Utf8, false),
            f64_col("x", false),
            f64_col("v", false),
            f64_col("a", false),
            // the head of a straight platoon has none (the CSV's empty field)
            f64_col("headway", true),
        ]));
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .build();
        let cannot = || format!("cannot write {}", path.display());
        let out = AtomicWriter::create(path)?;
        let mut w = ArrowWriter::try_new(out, schema.clone(), Some(props)).with_context(cannot)?;
        for start in (0..traj.len()).step_by(BATCH) {
            let r = start..(start + BATCH).min(traj.len());
            let f = |v: &[f64]| Arc::new(Float64Array::from(v[r.clone()].to_vec())) as ArrayRef;
            let kind = traj.id[r.clone()]
                .iter()
                .map(|&i| kinds[i as usize].as_str());
            let headway = traj.h[r.clone()]
                .iter()
                .map(|h| h.is_finite().then_some(*h));
            let cols = vec![
                f(&traj.t),
                Arc::new(UInt32Array::from(traj.id[r.clone()].to_vec())) as ArrayRef,
                Arc::new(StringArray::from_iter_values(kind)) as ArrayRef,
                f(&traj.x),
                f(&traj.v),
                f(&traj.a),
                Arc::new(Float64Array::from_iter(headway)) as ArrayRef,
            ];
            let batch = RecordBatch::try_new(schema.clone(), cols).with_context(cannot)?;
            w.write(&batch).with_context(cannot)?;
        }
        w.into_inner().with_context(cannot)?.finish()
    }
}

#[cfg(not(feature = "parquet"))]
mod parquet_out {
    use crate::sim::run::Trajectory;
    use crate::sim::Kind;
    use std::path::Path;

    pub fn write(path: &Path, _: &Trajectory, _: &[Kind]) -> anyhow::Result<()> {
        anyhow::bail!("{}: {}", path.display(), super::PARQUET_HINT)
    }
}
