//! A small TraCI client written against the wire format (docs/sumo.md, "TraCI
//! wire protocol"), as a second [`TraciLink`]: it sends the queued
//! `setSpeed`/`moveTo` commands and the `simulationStep` in ONE message per
//! step (the server answers each command in order), where `traci-rs` and
//! SUMO's Python client make one round trip per command. The socket has a
//! native read timeout.

use super::link::{
    SimCounts, TraciLink, VehState, CMD_SUB_SIM, CMD_SUB_VEHICLE, FOREVER, VAR_CO2, VAR_COLLIDING,
    VAR_FUEL, VAR_LANEPOSITION, VAR_ROAD_ID, VAR_SPEED, VAR_TELEPORTING,
};
use anyhow::{anyhow, bail, Context};
use std::collections::HashMap;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

const CMD_GETVERSION: u8 = 0x00;
const CMD_SIMSTEP: u8 = 0x02;
const CMD_CLOSE: u8 = 0x7f;
const CMD_GET_VEHICLE: u8 = 0xa4;
const CMD_SET_VEHICLE: u8 = 0xc4;
const RES_SUB_VEHICLE: u8 = 0xe4;
const RES_SUB_SIM: u8 = 0xeb;

const VAR_MOVE_TO: u8 = 0x5c;
const VAR_SPEEDMODE: u8 = 0xb3;

const T_UBYTE: u8 = 0x07;
const T_BYTE: u8 = 0x08;
const T_INT: u8 = 0x09;
const T_DOUBLE: u8 = 0x0b;
const T_STRING: u8 = 0x0c;
const T_STRINGLIST: u8 = 0x0e;
const T_COMPOUND: u8 = 0x0f;
const T_DOUBLELIST: u8 = 0x10;
const T_COLOR: u8 = 0x11;

/// A decoded typed value (only what the modes read is kept).
#[derive(Debug, Clone, PartialEq)]
enum Val {
    Double(f64),
    Int(i32),
    Str(String),
    Other,
}

/// Big-endian reader over one received message.
struct Rd<'a> {
    b: &'a [u8],
    p: usize,
}

impl<'a> Rd<'a> {
    fn take(&mut self, n: usize) -> anyhow::Result<&'a [u8]> {
        let s = self.b.get(self.p..self.p + n).ok_or_else(|| {
            anyhow!(
                "TraCI message ends early (at byte {} of {})",
                self.p,
                self.b.len()
            )
        })?;
        self.p += n;
        Ok(s)
    }
    fn u8(&mut self) -> anyhow::Result<u8> {
        Ok(self.take(1)?[0])
    }
    fn i32(&mut self) -> anyhow::Result<i32> {
        Ok(i32::from_be_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn f64(&mut self) -> anyhow::Result<f64> {
        Ok(f64::from_be_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn string(&mut self) -> anyhow::Result<String> {
        let n = self.i32()?;
        if n < 0 {
            bail!("negative string length {n} in a TraCI message");
        }
        Ok(String::from_utf8_lossy(self.take(n as usize)?).into_owned())
    }
    /// Command header `len id` (or `0 i32 id`); returns the id.
    fn cmd_header(&mut self) -> anyhow::Result<u8> {
        if self.u8()? == 0 {
            self.i32()?;
        }
        self.u8()
    }
    fn typed(&mut self) -> anyhow::Result<Val> {
        let tag = self.u8()?;
        Ok(match tag {
            T_DOUBLE => Val::Double(self.f64()?),
            T_INT => Val::Int(self.i32()?),
            T_STRING => Val::Str(self.string()?),
            T_UBYTE | T_BYTE => Val::Int(self.u8()? as i32),
            T_STRINGLIST => {
                for _ in 0..self.i32()? {
                    self.string()?;
                }
                Val::Other
            }
            T_DOUBLELIST => {
                let n = self.i32()?;
                self.take(8 * n.max(0) as usize)?;
                Val::Other
            }
            T_COMPOUND => {
                for _ in 0..self.i32()? {
                    self.typed()?;
                }
                Val::Other
            }
            T_COLOR => {
                self.take(4)?;
                Val::Other
            }
            0x00 | 0x01 => {
                self.take(16)?;
                Val::Other
            }
            0x02 | 0x03 => {
                self.take(24)?;
                Val::Other
            }
            0x04 => {
                self.string()?;
                self.take(9)?;
                Val::Other
            }
            t => bail!("unknown TraCI type tag 0x{t:02x}"),
        })
    }
}

fn put_str(b: &mut Vec<u8>, s: &str) {
    b.extend((s.len() as i32).to_be_bytes());
    b.extend(s.as_bytes());
}

/// Append one command (`id` + `payload`) to a message, short or long form.
fn put_cmd(msg: &mut Vec<u8>, id: u8, payload: &[u8]) {
    if payload.len() + 2 <= 255 {
        msg.push((payload.len() + 2) as u8);
    } else {
        msg.push(0);
        msg.extend(((payload.len() + 6) as i32).to_be_bytes());
    }
    msg.push(id);
    msg.extend(payload);
}

pub struct RawTraci {
    stream: TcpStream,
    /// Commands queued for the next message (sent with the step).
    queued: Vec<u8>,
    queued_ids: Vec<u8>,
    vehicles: HashMap<String, VehState>,
    counts: SimCounts,
    inbuf: Vec<u8>,
}

impl RawTraci {
    pub fn connect(port: u16, timeout: Duration) -> std::io::Result<RawTraci> {
        let stream = TcpStream::connect(("127.0.0.1", port))?;
        stream.set_nodelay(true)?;
        stream.set_read_timeout(Some(timeout))?;
        stream.set_write_timeout(Some(timeout))?;
        Ok(RawTraci {
            stream,
            queued: Vec::new(),
            queued_ids: Vec::new(),
            vehicles: HashMap::new(),
            counts: SimCounts::default(),
            inbuf: Vec::new(),
        })
    }

    fn queue(&mut self, id: u8, payload: &[u8]) {
        put_cmd(&mut self.queued, id, payload);
        self.queued_ids.push(id);
    }

    /// Send the queued commands as one message and read the answer into
    /// `inbuf`.
    fn exchange(&mut self) -> anyhow::Result<()> {
        let mut msg = Vec::with_capacity(self.queued.len() + 4);
        msg.extend(((self.queued.len() + 4) as i32).to_be_bytes());
        msg.extend(&self.queued);
        self.queued.clear();
        self.stream.write_all(&msg).context("sending to SUMO")?;
        let mut len = [0u8; 4];
        self.stream
            .read_exact(&mut len)
            .context("reading SUMO's answer")?;
        let n = i32::from_be_bytes(len);
        if n < 4 {
            bail!("TraCI answer of length {n}");
        }
        self.inbuf.resize(n as usize - 4, 0);
        self.stream
            .read_exact(&mut self.inbuf)
            .context("reading SUMO's answer")?;
        Ok(())
    }

    /// Parse one subscription result into the caches.
    fn read_sub(
        rd: &mut Rd,
        vehicles: &mut HashMap<String, VehState>,
        counts: &mut SimCounts,
    ) -> anyhow::Result<()> {
        let id = rd.cmd_header()?;
        let obj = rd.string()?;
        let nv = rd.u8()?;
        let mut st = VehState::default();
        for _ in 0..nv {
            let var = rd.u8()?;
            let status = rd.u8()?;
            let val = rd.typed()?;
            if status != 0 {
                bail!("subscription of {obj}: variable 0x{var:02x} failed: {val:?}");
            }
            match (id, var, val) {
                (RES_SUB_VEHICLE, VAR_ROAD_ID, Val::Str(s)) => st.road = s,
                (RES_SUB_VEHICLE, VAR_LANEPOSITION, Val::Double(x)) => st.lane_pos = x,
                (RES_SUB_VEHICLE, VAR_SPEED, Val::Double(x)) => st.speed = x,
                (RES_SUB_VEHICLE, VAR_FUEL, Val::Double(x)) => st.fuel = x,
                (RES_SUB_VEHICLE, VAR_CO2, Val::Double(x)) => st.co2 = x,
                (RES_SUB_SIM, VAR_COLLIDING, Val::Int(i)) => counts.colliding = i,
                (RES_SUB_SIM, VAR_TELEPORTING, Val::Int(i)) => counts.teleporting = i,
                _ => {}
            }
        }
        if id == RES_SUB_VEHICLE {
            vehicles.insert(obj, st);
        }
        Ok(())
    }

    /// Send the queue plus `last` (if any) and check every status (only the
    /// last command of a message has a response body); returns the offset
    /// of that body.
    fn run(&mut self, last: Option<(u8, Vec<u8>)>) -> anyhow::Result<usize> {
        if let Some((id, p)) = last {
            self.queue(id, &p);
        }
        let ids = std::mem::take(&mut self.queued_ids);
        self.exchange()?;
        let mut rd = Rd {
            b: &self.inbuf,
            p: 0,
        };
        let mut first_err = None;
        for &id in &ids {
            let _len = rd.u8()?;
            let got = rd.u8()?;
            let result = rd.u8()?;
            let desc = rd.string()?;
            if got != id {
                bail!("TraCI status for command 0x{got:02x}, expected 0x{id:02x}");
            }
            if result != 0 && first_err.is_none() {
                first_err = Some(format!("command 0x{id:02x}: {desc}"));
            }
        }
        if let Some(e) = first_err {
            bail!("SUMO refused {e}");
        }
        Ok(rd.p)
    }
}

impl TraciLink for RawTraci {
    fn version(&mut self) -> anyhow::Result<(i32, String)> {
        let at = self.run(Some((CMD_GETVERSION, vec![])))?;
        let mut rd = Rd {
            b: &self.inbuf,
            p: at,
        };
        rd.cmd_header()?;
        Ok((rd.i32()?, rd.string()?))
    }

    fn subscribe_vehicle(&mut self, id: &str, emissions: bool) -> anyhow::Result<()> {
        let mut p = Vec::new();
        p.extend(0.0f64.to_be_bytes());
        p.extend(FOREVER.to_be_bytes());
        put_str(&mut p, id);
        let mut vars = vec![VAR_ROAD_ID, VAR_LANEPOSITION, VAR_SPEED];
        if emissions {
            vars.extend([VAR_FUEL, VAR_CO2]);
        }
        p.push(vars.len() as u8);
        p.extend(vars);
        let at = self.run(Some((CMD_SUB_VEHICLE, p)))?;
        let mut rd = Rd {
            b: &self.inbuf,
            p: at,
        };
        Self::read_sub(&mut rd, &mut self.vehicles, &mut self.counts)
    }

    fn subscribe_simulation(&mut self) -> anyhow::Result<()> {
        let mut p = Vec::new();
        p.extend(0.0f64.to_be_bytes());
        p.extend(FOREVER.to_be_bytes());
        put_str(&mut p, "");
        p.extend([2, VAR_COLLIDING, VAR_TELEPORTING]);
        let at = self.run(Some((CMD_SUB_SIM, p)))?;
        let mut rd = Rd {
            b: &self.inbuf,
            p: at,
        };
        Self::read_sub(&mut rd, &mut self.vehicles, &mut self.counts)
    }

    fn set_speed_mode(&mut self, id: &str, mode: i32) -> anyhow::Result<()> {
        let mut p = vec![VAR_SPEEDMODE];
        put_str(&mut p, id);
        p.push(T_INT);
        p.extend(mode.to_be_bytes());
        self.run(Some((CMD_SET_VEHICLE, p))).map(|_| ())
    }

    /// Queued: sent with the next step.
    fn set_speed(&mut self, id: &str, v: f64) -> anyhow::Result<()> {
        let mut p = vec![VAR_SPEED];
        put_str(&mut p, id);
        p.push(T_DOUBLE);
        p.extend(v.to_be_bytes());
        self.queue(CMD_SET_VEHICLE, &p);
        Ok(())
    }

    /// Queued: sent with the next step, before it.
    fn move_to(&mut self, id: &str, lane: &str, pos: f64) -> anyhow::Result<()> {
        let mut p = vec![VAR_MOVE_TO];
        put_str(&mut p, id);
        p.push(T_COMPOUND);
        p.extend(3i32.to_be_bytes());
        p.push(T_STRING);
        put_str(&mut p, lane);
        p.push(T_DOUBLE);
        p.extend(pos.to_be_bytes());
        p.push(T_INT);
        p.extend(0i32.to_be_bytes());
        self.queue(CMD_SET_VEHICLE, &p);
        Ok(())
    }

    fn step(&mut self) -> anyhow::Result<bool> {
        let at = self.run(Some((CMD_SIMSTEP, 0.0f64.to_be_bytes().to_vec())))?;
        let inbuf = std::mem::take(&mut self.inbuf);
        let mut rd = Rd { b: &inbuf, p: at };
        let n = rd.i32()?;
        let mut open = true;
        for _ in 0..n {
            // a CMD_CLOSE block marks the end of the simulation
            let save = rd.p;
            if rd.cmd_header()? == CMD_CLOSE {
                open = false;
                break;
            }
            rd.p = save;
            Self::read_sub(&mut rd, &mut self.vehicles, &mut self.counts)?;
        }
        self.inbuf = inbuf;
        Ok(open)
    }

    fn vehicle(&self, id: &str) -> Option<VehState> {
        self.vehicles.get(id).cloned()
    }

    fn query_vehicle(&mut self, id: &str) -> anyhow::Result<VehState> {
        let mut st = VehState::default();
        for var in [VAR_ROAD_ID, VAR_LANEPOSITION, VAR_SPEED] {
            let mut p = vec![var];
            put_str(&mut p, id);
            let at = self.run(Some((CMD_GET_VEHICLE, p)))?;
            let mut rd = Rd {
                b: &self.inbuf,
                p: at,
            };
            rd.cmd_header()?;
            rd.u8()?;
            rd.string()?;
            match (var, rd.typed()?) {
                (VAR_ROAD_ID, Val::Str(s)) => st.road = s,
                (VAR_LANEPOSITION, Val::Double(x)) => st.lane_pos = x,
                (VAR_SPEED, Val::Double(x)) => st.speed = x,
                (_, v) => bail!("unexpected answer {v:?} for variable 0x{var:02x} of {id}"),
            }
        }
        Ok(st)
    }

    fn counts(&self) -> SimCounts {
        self.counts
    }

    fn close(&mut self) -> anyhow::Result<()> {
        self.run(Some((CMD_CLOSE, vec![]))).map(|_| ())
    }
}
