//! The naive loop `cavsim bench --baseline` runs beside the engine: the
//! bench ring (`bench::bench_ring`) written as a first implementation
//! would be, to measure what the engine's layout and monomorphised passes
//! buy. The same physics (delayed FVDM read by linear interpolation,
//! ballistic update with exact stops, Eq. 15-16 of docs/model.md), with
//! libm's `tanh` (the optimal-velocity offset computed once), one `Vec`
//! per past step in a `VecDeque`, and no measures, bounds, safety rule or
//! collision checks. Tested against the engine
//! (`tests/bench_baseline.rs`).

use crate::model::Fvdm;
use std::collections::VecDeque;

/// The naive ring: vehicle `i` follows `i - 1`, vehicle 0 the last one.
pub struct Naive {
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    a: Vec<f64>,
    /// Past `(h, v, dv)` of every vehicle, newest step last.
    past: VecDeque<Vec<[f64; 3]>>,
    law: Fvdm,
    ring: f64,
    dt: f64,
    /// Delay in steps, and the weight of the older stored step.
    steps: usize,
    frac: f64,
}

impl Naive {
    /// The ring of `n` vehicles at positions `x` and speeds `v`.
    pub fn new(x: &[f64], v: &[f64], (law, tau): (Fvdm, f64), ring: f64, dt: f64) -> Naive {
        let r = tau / dt;
        let steps = (r + 1e-9).floor() as usize;
        let frac = r - steps as f64;
        let mut me = Naive {
            x: x.to_vec(),
            v: v.to_vec(),
            a: vec![0.0; x.len()],
            past: VecDeque::new(),
            law,
            ring,
            dt,
            steps,
            frac: if frac < 1e-9 { 0.0 } else { frac },
        };
        let now = me.inputs();
        for _ in 0..steps + 2 {
            me.past.push_back(now.clone());
        }
        me
    }

    /// Every vehicle's headway, speed and speed difference now.
    fn inputs(&self) -> Vec<[f64; 3]> {
        let n = self.x.len();
        (0..n)
            .map(|i| {
                let l = if i == 0 { n - 1 } else { i - 1 };
                let wrap = if i == 0 { self.ring } else { 0.0 };
                [
                    self.x[l] + wrap - self.x[i],
                    self.v[i],
                    self.v[l] - self.v[i],
                ]
            })
            .collect()
    }

    pub fn step(&mut self) {
        let n = self.x.len();
        let k = self.past.len();
        let (new, old) = (
            &self.past[k - 1 - self.steps],
            &self.past[k - 2 - self.steps],
        );
        let f = &self.law;
        let offset = (f.m * (f.bc - f.bf)).tanh();
        for i in 0..n {
            let w = self.frac;
            let d = |c: usize| new[i][c] + w * (old[i][c] - new[i][c]);
            let (h, v, dv) = (d(0), d(1), d(2));
            let ov = f.v0 * ((f.m * (h - f.bf)).tanh() - offset);
            self.a[i] = f.alpha * (ov - v) + f.beta * dv;
        }
        for i in 0..n {
            let (v, a, dt) = (self.v[i], self.a[i], self.dt);
            if v + a * dt < 0.0 {
                self.x[i] -= v * v / (2.0 * a);
                self.v[i] = 0.0;
            } else {
                self.x[i] += v * dt + 0.5 * a * dt * dt;
                self.v[i] = v + a * dt;
            }
        }
        let mut row = self.past.pop_front().unwrap();
        for (i, r) in row.iter_mut().enumerate() {
            let l = if i == 0 { n - 1 } else { i - 1 };
            let wrap = if i == 0 { self.ring } else { 0.0 };
            *r = [
                self.x[l] + wrap - self.x[i],
                self.v[i],
                self.v[l] - self.v[i],
            ];
        }
        self.past.push_back(row);
    }
}
