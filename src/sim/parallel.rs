//! A step of a large road on several threads, equal to the one-thread step
//! to the last bit: every vehicle's law and update depend only on its own
//! state and delay line, and its new headway only on its leader's new
//! position, so the vehicles are cut into chunks that run the laws side by
//! side, then the updates with their headways, each chunk's first vehicle's
//! headway taken once its leader, the chunk before's last, is updated
//! (docs/architecture.md, "Threads").

use super::extremes::Totals;
use super::history::Lines;
use super::pass::{dispatch, sense_at, update_at, updates_from, Hits, Pass, Variant};
use super::{update4, Collision, History, UpdateRule};

/// Fewest vehicles a threaded step splits: below, one thread is faster
/// than the handing over (about 10 microseconds a step).
pub const MIN_VEHICLES: usize = 20_000;

/// Step `pass` in `threads` chunks: the laws, then the updates with their
/// headways, collisions, delay lines' new entries and measures if watched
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
    let laws = Laws {
        pass: &mut pass,
        first,
        lines,
        parts: threads,
    };
    dispatch(delayed, rule, flags, laws);
    // a watched step keeps plain stores (sim/stream.rs)
    let stream = hits.watch.is_none() && hist.as_deref().is_some_and(History::streams);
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
    let road = Road {
        a: &*pass.a,
        leader_len: pass.leader_len,
        n: pass.x.len(),
        dt: pass.dt,
        t: t_new,
        first,
    };
    let chunk = Chunk {
        x: &mut *pass.x,
        v: &mut *pass.v,
        h: &mut *pass.h,
        dv: &mut *pass.dv,
        was: in_collision,
        row,
        stream,
        stopped: watch.as_mut().map(|w| &mut *w.stopped),
        base: 0,
    };
    let (hits, seen) = match rule {
        UpdateRule::Ballistic => road.updates::<true>(chunk, threads),
        UpdateRule::Euler => road.updates::<false>(chunk, threads),
    };
    collisions.extend(hits);
    if let Some(w) = watch {
        *w.seen = w.seen.join(seen);
    }
    pass
}

/// Every vehicle's law, in `parts` chunks.
struct Laws<'p, 'a, 'h> {
    pass: &'p mut Pass<'a>,
    first: usize,
    lines: Option<Lines<'h>>,
    parts: usize,
}

impl Variant for Laws<'_, '_, '_> {
    fn go<const DELAYED: bool, const BALLISTIC: bool, const CAP: bool, const NOISE: bool>(self) {
        let Laws {
            pass,
            first,
            lines,
            parts,
        } = self;
        laws::<DELAYED, CAP, NOISE>(pass.reborrow(), first, lines, parts)
    }
}

/// Halve the chunk until one part is left, the halves on rayon's pool.
fn laws<const DELAYED: bool, const CAP: bool, const NOISE: bool>(
    mut pass: Pass<'_>,
    first: usize,
    lines: Option<Lines<'_>>,
    parts: usize,
) {
    if parts <= 1 {
        pass.accels::<DELAYED, CAP, NOISE>(first, lines);
        return;
    }
    let mid = pass.x.len() * (parts / 2) / parts;
    let (left, right) = pass.split_at(mid);
    let rest = lines.map(|l| l.from(mid));
    rayon::join(
        || laws::<DELAYED, CAP, NOISE>(left, first, lines, parts / 2),
        || laws::<DELAYED, CAP, NOISE>(right, 0, rest, parts - parts / 2),
    );
}

/// What every chunk's updates read: the accelerations, the leaders'
/// lengths, the road's size, step and new time, and the first vehicle the
/// step drives (1 on a straight road, whose head has moved).
#[derive(Clone, Copy)]
struct Road<'s> {
    a: &'s [f64],
    leader_len: &'s [f64],
    n: usize,
    dt: f64,
    t: f64,
    first: usize,
}

/// The vehicles `base..` a part updates.
struct Chunk<'c> {
    x: &'c mut [f64],
    v: &'c mut [f64],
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
        let (x0, x1) = self.x.split_at_mut(mid);
        let (v0, v1) = self.v.split_at_mut(mid);
        let (h0, h1) = self.h.split_at_mut(mid);
        let (dv0, dv1) = self.dv.split_at_mut(mid);
        let (w0, w1) = self.was.split_at_mut(mid);
        let (r0, r1) = halves(self.row, mid);
        let (s0, s1) = halves(self.stopped, mid);
        let left = Chunk {
            x: x0,
            v: v0,
            h: h0,
            dv: dv0,
            was: w0,
            row: r0,
            stream: self.stream,
            stopped: s0,
            base: self.base,
        };
        let right = Chunk {
            x: x1,
            v: v1,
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

impl Road<'_> {
    /// The chunk's updates with their headways, collisions (in vehicle
    /// order), delay entries and, if watched, measures: in halves on
    /// rayon's pool, the second half's first vehicle sensed once both are
    /// done; one part by [`updates_from`], its first vehicle's headway left
    /// to the caller (vehicle 0's to the ring's seam).
    fn updates<const BALLISTIC: bool>(
        self,
        mut chunk: Chunk<'_>,
        parts: usize,
    ) -> (Vec<Collision>, Totals) {
        if parts > 1 {
            let mid = chunk.x.len() * (parts / 2) / parts;
            let (left, right) = chunk.reborrow().split(mid);
            let ((mut hits, ta), (more, tb)) = rayon::join(
                || self.updates::<BALLISTIC>(left, parts / 2),
                || self.updates::<BALLISTIC>(right, parts - parts / 2),
            );
            let seen = self.sense_at(&mut chunk, mid, &mut hits);
            hits.extend(more);
            return (hits, ta.join(tb).join(seen));
        }
        let a = &self.a[chunk.base..chunk.base + chunk.x.len()];
        if chunk.base > 0 || self.first == 0 {
            update_at::<BALLISTIC>([&mut *chunk.x, &mut *chunk.v], a, self.dt, 0);
        }
        let mut hits = Vec::new();
        let ([x, v], out) = self.sensed(chunk, &mut hits);
        let seen = updates_from::<BALLISTIC, true>([x, v], a, self.dt, out);
        (hits, seen)
    }

    /// The chunk's vehicle `j`, whose leader `j - 1` is updated:
    /// [`sense_at`], its collision into `hits`.
    fn sense_at(self, c: &mut Chunk<'_>, j: usize, hits: &mut Vec<Collision>) -> Totals {
        let ([x, v], mut out) = self.sensed(c.reborrow(), hits);
        let mut seen = Totals::NONE;
        sense_at::<true>([x, v], &mut out, j, &mut seen);
        seen
    }

    /// The chunk's positions and speeds, and where its vehicles' headways,
    /// collisions (into `hits`), delay entries and measures go.
    fn sensed<'c>(
        self,
        c: Chunk<'c>,
        hits: &'c mut Vec<Collision>,
    ) -> ([&'c mut [f64]; 2], update4::Sensed<'c>)
    where
        Self: 'c,
    {
        let out = update4::Sensed {
            leader_len: &self.leader_len[c.base..c.base + c.x.len()],
            h: c.h,
            dv: c.dv,
            in_collision: c.was,
            collisions: hits,
            rows: c.row,
            stream: c.stream,
            stopped: c.stopped,
            base: c.base,
            n: self.n,
            t_new: self.t,
        };
        ([c.x, c.v], out)
    }
}

impl Chunk<'_> {
    /// The same slices, borrowed for a shorter while.
    fn reborrow(&mut self) -> Chunk<'_> {
        Chunk {
            x: &mut *self.x,
            v: &mut *self.v,
            h: &mut *self.h,
            dv: &mut *self.dv,
            was: &mut *self.was,
            row: self.row.as_deref_mut(),
            stream: self.stream,
            stopped: self.stopped.as_deref_mut(),
            base: self.base,
        }
    }
}
