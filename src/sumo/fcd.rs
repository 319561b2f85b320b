//! Reading SUMO's FCD output (`<timestep time=..><vehicle id= lane= pos=
//! speed=/>`) into ring positions per vehicle and step.

use crate::sim::RoadLayout;
use anyhow::{bail, Context};
use quick_xml::events::Event;
use quick_xml::Reader;
use std::path::Path;

/// Samples at SUMO's record times; `x` and `v` are `[step][vehicle]`,
/// NaN where a vehicle is missing from a record.
#[derive(Debug, Clone, Default)]
pub struct Fcd {
    pub t: Vec<f64>,
    pub x: Vec<Vec<f64>>,
    pub v: Vec<Vec<f64>>,
    /// Vehicles present in each record.
    pub count: Vec<usize>,
}

/// Parse an FCD file for `n` vehicles named `v0..v{n-1}` on `layout`.
pub fn read(path: &Path, n: usize, layout: &RoadLayout) -> anyhow::Result<Fcd> {
    let mut rd =
        Reader::from_file(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut buf = Vec::new();
    let mut fcd = Fcd::default();
    let bad = |what: &str| format!("{}: {what}", path.display());
    loop {
        match rd.read_event_into(&mut buf) {
            Err(e) => bail!(
                "{}: XML error at byte {}: {e}",
                path.display(),
                rd.buffer_position()
            ),
            Ok(Event::Eof) => break,
            Ok(Event::Start(e)) | Ok(Event::Empty(e)) => match e.name().as_ref() {
                "timestep" => {
                    let mut t = None;
                    for a in e.attributes().flatten() {
                        if a.key.as_ref() == "time" {
                            t = a.value.parse::<f64>().ok();
                        }
                    }
                    fcd.t
                        .push(t.ok_or_else(|| anyhow::anyhow!(bad("timestep without time")))?);
                    fcd.x.push(vec![f64::NAN; n]);
                    fcd.v.push(vec![f64::NAN; n]);
                    fcd.count.push(0);
                }
                "vehicle" => {
                    let (mut id, mut lane, mut pos, mut speed) = (None, None, None, None);
                    for a in e.attributes().flatten() {
                        let val = a.value.to_string();
                        match a.key.as_ref() {
                            "id" => {
                                id = val.strip_prefix('v').and_then(|s| s.parse::<usize>().ok())
                            }
                            "lane" => lane = layout.edge_index(&val),
                            "pos" => pos = val.parse::<f64>().ok(),
                            "speed" => speed = val.parse::<f64>().ok(),
                            _ => {}
                        }
                    }
                    let k = fcd
                        .t
                        .len()
                        .checked_sub(1)
                        .ok_or_else(|| anyhow::anyhow!(bad("vehicle outside a timestep")))?;
                    match (id, lane, pos, speed) {
                        (Some(i), Some(e), Some(p), Some(s)) if i < n => {
                            fcd.x[k][i] = layout.ring_pos(e, p);
                            fcd.v[k][i] = s;
                            fcd.count[k] += 1;
                        }
                        _ => bail!(
                            "{}: a vehicle record at t = {} that is not on the ring (lane {:?})",
                            path.display(),
                            fcd.t[k],
                            lane
                        ),
                    }
                }
                _ => {}
            },
            _ => {}
        }
        buf.clear();
    }
    Ok(fcd)
}
