//! A step of a large road on several threads, equal to the one-thread step
//! to the last bit: every vehicle's law and update depend only on its own
//! state and delay line, and its new headway only on its leader's new
//! position, so the vehicles are cut into chunks that run the laws and
//! updates side by side, then, once every position is new, the headways
//! (docs/architecture.md, "Threads").

use super::extremes::Totals;
use super::history::Lines;
use super::pass::{dispatch, Hits, Pass, Variant};
use super::road::{check_collision, sense};
use super::{update4, Collision, History, UpdateRule};

/// Fewest vehicles a threaded step splits: below, one thread is faster
/// than the handing over (about 10 microseconds a step).
pub const MIN_VEHICLES: usize = 20_000;

/// Step `pass` in `threads` chunks: laws and updates, then headways,
/// collisions, the delay lines' new entries and the measures if watched
/// (vehicle 0 excepted, which the ring's seam gives after; as
/// [`Pass::run`]).
pub(super) fn run<'a>(
    mut pass: Pass<'a>,
    first: usize,
    (hist, hits): (Option<&mut History>, Hits<'_>),
    (rule, threads): (UpdateRule, usize),
    flags: (bool, bool),
) -> Pass<'a> {
    let delayed = hist.is_some();
    let lines = hist.as_deref().map(|hs| hs.lines(0));
    let drive = Drive {
        pass: &mut pass,
        first,
        lines,
        parts: threads,
    };
    dispatch(delayed, rule, flags, drive);
    let stream = hist.as_deref().is_some_and(History::streams);
    let row = hist.map(|hs| {
        let slot = hs.next_slot();
        hs.row_mut(slot)
    });
    let Hits {
        in_collision,
        collisions,
        t_new,
        mut watch,
    } = hits;
    let sense = Sense {
        x: &*pass.x,
        v: &*pass.v,
        leader_len: pass.leader_len,
        t: t_new,
    };
    let chunk = Chunk {
        h: &mut *pass.h,
        dv: &mut *pass.dv,
        was: in_collision,
        row,
        stream,
        stopped: watch.as_mut().map(|w| &mut *w.stopped),
        base: 0,
    };
    let (hits, seen) = sense.headways(chunk, threads);
    collisions.extend(hits);
    if let Some(w) = watch {
        *w.seen = w.seen.join(seen);
    }
    pass
}

/// Every vehicle's law then update, in `parts` chunks.
struct Drive<'p, 'a, 'h> {
    pass: &'p mut Pass<'a>,
    first: usize,
    lines: Option<Lines<'h>>,
    parts: usize,
}

impl Variant for Drive<'_, '_, '_> {
    fn go<const DELAYED: bool, const BALLISTIC: bool, const CAP: bool, const NOISE: bool>(self) {
        let Drive {
            pass,
            first,
            lines,
            parts,
        } = self;
        drive::<DELAYED, BALLISTIC, CAP, NOISE>(pass.reborrow(), first, lines, parts)
    }
}

/// Halve the chunk until one part is left, the halves on rayon's pool.
fn drive<const DELAYED: bool, const BALLISTIC: bool, const CAP: bool, const NOISE: bool>(
    mut pass: Pass<'_>,
    first: usize,
    lines: Option<Lines<'_>>,
    parts: usize,
) {
    if parts <= 1 {
        let n = pass.x.len();
        pass.accels::<DELAYED, CAP, NOISE>(first, lines);
        let (x, v) = (&mut *pass.x, &mut *pass.v);
        let from = update4::positions::<BALLISTIC>([x, v], pass.a, pass.dt, first);
        for i in from..n {
            pass.update::<BALLISTIC>(i);
        }
        return;
    }
    let mid = pass.x.len() * (parts / 2) / parts;
    let (left, right) = pass.split_at(mid);
    let rest = lines.map(|l| l.from(mid));
    rayon::join(
        || drive::<DELAYED, BALLISTIC, CAP, NOISE>(left, first, lines, parts / 2),
        || drive::<DELAYED, BALLISTIC, CAP, NOISE>(right, 0, rest, parts - parts / 2),
    );
}

/// What the headways read: every vehicle's new position and speed.
#[derive(Clone, Copy)]
struct Sense<'s> {
    x: &'s [f64],
    v: &'s [f64],
    leader_len: &'s [f64],
    t: f64,
}

/// The vehicles `base..` whose headways a part writes.
struct Chunk<'c> {
    h: &'c mut [f64],
    dv: &'c mut [f64],
    was: &'c mut [bool],
    row: Option<&'c mut [[f64; 3]]>,
    stream: bool,
    stopped: Option<&'c mut [bool]>,
    base: usize,
}

impl Chunk<'_> {
    fn split(self, mid: usize) -> (Self, Self) {
        let (h0, h1) = self.h.split_at_mut(mid);
        let (dv0, dv1) = self.dv.split_at_mut(mid);
        let (w0, w1) = self.was.split_at_mut(mid);
        let (r0, r1) = halves(self.row, mid);
        let (s0, s1) = halves(self.stopped, mid);
        let left = Chunk {
            h: h0,
            dv: dv0,
            was: w0,
            row: r0,
            stream: self.stream,
            stopped: s0,
            base: self.base,
        };
        let right = Chunk {
            h: h1,
            dv: dv1,
            was: w1,
            row: r1,
            stream: self.stream,
            stopped: s1,
            base: self.base + mid,
        };
        (left, right)
    }
}

/// An optional slice's two halves at `mid`.
fn halves<T>(s: Option<&mut [T]>, mid: usize) -> (Option<&mut [T]>, Option<&mut [T]>) {
    match s {
        Some(s) => {
            let (a, b) = s.split_at_mut(mid);
            (Some(a), Some(b))
        }
        None => (None, None),
    }
}

impl Sense<'_> {
    /// Headways, speed differences, collisions (in vehicle order), delay
    /// entries and, if watched, measures of the chunk's vehicles with a
    /// leader before them.
    fn headways(self, chunk: Chunk<'_>, parts: usize) -> (Vec<Collision>, Totals) {
        if parts > 1 {
            let mid = chunk.h.len() * (parts / 2) / parts;
            let (left, right) = chunk.split(mid);
            let ((mut a, ta), (b, tb)) = rayon::join(
                || self.headways(left, parts / 2),
                || self.headways(right, parts - parts / 2),
            );
            a.extend(b);
            return (a, ta.join(tb));
        }
        let Chunk {
            h,
            dv,
            was,
            mut row,
            stream,
            mut stopped,
            base,
        } = chunk;
        let (x, v, n) = (self.x, self.v, self.x.len());
        let mut hits = Vec::new();
        let out = update4::Sensed {
            h: &mut *h,
            dv: &mut *dv,
            leader_len: &self.leader_len[base..],
            in_collision: &mut *was,
            collisions: &mut hits,
            rows: row.as_deref_mut(),
            stream,
            stopped: stopped.as_deref_mut(),
            base,
            n,
            t_new: self.t,
        };
        let (from, mut seen) = update4::headways([x, v], out, usize::from(base == 0));
        for j in from..h.len() {
            let i = base + j;
            let (hi, dvi) = sense(x, v, i);
            h[j] = hi;
            dv[j] = dvi;
            check_collision(self.leader_len[i], &mut was[j], &mut hits, n, i, hi, self.t);
            if let Some(row) = row.as_deref_mut() {
                row[j] = [hi, v[i], dvi];
            }
            if let Some(stopped) = stopped.as_deref_mut() {
                seen.add([v[i], hi, dvi, self.leader_len[i]], &mut stopped[j]);
            }
        }
        (hits, seen)
    }
}
