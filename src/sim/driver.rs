//! What a human adds to its law: driver noise (docs/safety.md, "Driver
//! noise") and the safety cap (docs/safety.md, Eq. S1). Both are off unless
//! set ([`super::Sim::set_safety`], [`super::Sim::set_noise`]); with both
//! off the engine runs a loop without this code.

use super::normals::Normals;
use super::Sim;
use crate::model::SafeSpeed;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// `acc` capped by `rule` from a vehicle's present `[h, v, dv]` and its
/// leader's length (the gap `h - length`, the leader's speed `v + dv`).
#[inline(always)]
pub(super) fn capped(rule: &SafeSpeed, acc: f64, [h, v, dv, ll]: [f64; 4], dt: f64) -> f64 {
    rule.cap(acc, h - ll, v, v + dv, dt)
}

/// One driver's Ornstein-Uhlenbeck acceleration noise: stationary standard
/// deviation `sigma` (m/s^2) and correlation time `tau` (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Noise {
    pub sigma: f64,
    pub tau: f64,
}

impl Noise {
    /// The parameters' bits: equal bits, the same process.
    fn bits(self) -> [u64; 2] {
        [self.sigma.to_bits(), self.tau.to_bits()]
    }
}

/// The exact discretisation of the process at step `dt`:
/// `xi' = rho xi + q z`, `rho = exp(-dt / tau)`, `q = sigma sqrt(1 - rho^2)`.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Ou {
    rho: f64,
    q: f64,
}

impl Ou {
    fn new(n: Noise, dt: f64) -> Ou {
        if n.sigma.is_nan() || n.sigma <= 0.0 {
            return Ou::default();
        }
        let rho = (-dt / n.tau).exp();
        Ou {
            rho,
            q: n.sigma * (1.0 - rho * rho).sqrt(),
        }
    }
}

/// Per-vehicle safety rules and noise processes, and the run's noise
/// stream (one ChaCha8 stream drawn in vehicle order: a run is stepped on
/// one thread, so the same seed gives the same run whatever the thread
/// count of a sweep). The law loop reads only `safety` and `xi`; the
/// processes advance in a loop of their own.
#[derive(Debug, Clone)]
pub(super) struct Extras {
    pub safety: Vec<SafeSpeed>,
    /// The current noise term of each vehicle (m/s^2).
    pub xi: Vec<f64>,
    ou: Vec<Ou>,
    normals: Normals,
    /// One step's draws, one per process with noise, in vehicle order.
    z: Vec<f64>,
    noisy: bool,
    pub on: bool,
}

impl Extras {
    pub fn off(n: usize) -> Extras {
        Extras {
            safety: vec![SafeSpeed::none(); n],
            xi: vec![0.0; n],
            // none until set: only the noise's own loop reads them
            ou: Vec::new(),
            normals: Normals::new(ChaCha8Rng::seed_from_u64(0)),
            z: Vec::new(),
            noisy: false,
            on: false,
        }
    }

    pub fn set_safety(&mut self, rules: Vec<SafeSpeed>) {
        assert_eq!(
            rules.len(),
            self.safety.len(),
            "one safety rule per vehicle"
        );
        self.safety = rules;
        self.update_on();
    }

    pub fn set_safety_of(
        &mut self,
        idx: impl IntoIterator<Item = usize>,
        mut rule: impl FnMut(usize) -> SafeSpeed,
    ) {
        for i in idx {
            self.safety[i] = rule(i);
        }
        self.update_on();
    }

    /// Vehicle `i`'s process from `noise` for each `(i, noise)`, in
    /// vehicle order; the others without noise.
    pub fn set_noise(&mut self, noise: impl Iterator<Item = (usize, Noise)>, dt: f64, seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(2);
        self.normals = Normals::new(rng);
        self.ou = vec![Ou::default(); self.xi.len()];
        self.xi.fill(0.0);
        let mut last = None;
        // the process of the vehicle before, which drivers of one noise
        // share (an `exp` and a root a vehicle were a twentieth of a million
        // drivers' set-up)
        let mut before: Option<(Noise, Ou)> = None;
        for (i, n) in noise {
            assert!(last < Some(i), "vehicles in order, once each");
            self.ou[i] = match before {
                Some((b, ou)) if b.bits() == n.bits() => ou,
                _ => Ou::new(n, dt),
            };
            before = Some((n, self.ou[i]));
            // each process starts from its stationary distribution, the
            // draws in vehicle order
            if self.ou[i].q > 0.0 {
                self.xi[i] = n.sigma * self.normals.draw();
            }
            last = Some(i);
        }
        self.z = vec![0.0; self.ou.iter().filter(|o| o.q > 0.0).count()];
        self.update_on();
    }

    fn update_on(&mut self) {
        self.noisy = self.ou.iter().any(|o| o.q > 0.0);
        self.on = self.noisy || self.safety.iter().any(|s| !s.is_none());
    }

    /// Whether any driver has noise.
    pub fn noisy(&self) -> bool {
        self.noisy
    }

    /// Advance every noise process one step (after every law has read it).
    pub fn advance_noise(&mut self) {
        if !self.noisy {
            return;
        }
        self.normals.fill(&mut self.z);
        if self.z.len() == self.xi.len() {
            // every driver has noise: no test
            for ((xi, ou), &z) in self.xi.iter_mut().zip(&self.ou).zip(&self.z) {
                *xi = ou.rho * *xi + ou.q * z;
            }
            return;
        }
        let mut z = self.z.iter();
        for (xi, ou) in self.xi.iter_mut().zip(&self.ou) {
            if ou.q > 0.0 {
                *xi = ou.rho * *xi + ou.q * z.next().expect("a draw per process");
            }
        }
    }
}

impl Sim {
    /// Cap every vehicle's law by its safety rule (docs/safety.md);
    /// [`SafeSpeed::none`] leaves a vehicle's law raw. Default: none.
    pub fn set_safety(&mut self, rules: Vec<SafeSpeed>) {
        self.extras.set_safety(rules);
        // found again before the next step
        self.runs = Vec::new();
    }

    /// [`Sim::set_safety`] of the vehicles `idx` only, in their order,
    /// vehicle `i`'s rule `rule(i, its delay in s)`, in place (a million
    /// rules are 48 MB); the others keep theirs.
    pub fn set_safety_of(
        &mut self,
        idx: impl IntoIterator<Item = usize>,
        mut rule: impl FnMut(usize, f64) -> SafeSpeed,
    ) {
        let (delay, dt) = (&self.delay, self.dt);
        self.extras
            .set_safety_of(idx, |i| rule(i, delay[i].seconds(dt)));
        self.runs = Vec::new();
    }

    /// Add each vehicle's Ornstein-Uhlenbeck acceleration noise, drawn from
    /// stream 2 of ChaCha8 seeded by `seed` (docs/safety.md). Default: none.
    pub fn set_noise(&mut self, noise: &[Noise], seed: u64) {
        assert_eq!(noise.len(), self.n, "one noise process per vehicle");
        let dt = self.dt;
        self.extras
            .set_noise(noise.iter().copied().enumerate(), dt, seed);
    }

    /// [`Sim::set_noise`] with vehicle `i`'s process `noise(i)` for each
    /// vehicle of `idx` (in vehicle order), the others without noise.
    pub fn set_noise_of(
        &mut self,
        idx: impl IntoIterator<Item = usize>,
        mut noise: impl FnMut(usize) -> Noise,
        seed: u64,
    ) {
        let dt = self.dt;
        self.extras
            .set_noise(idx.into_iter().map(|i| (i, noise(i))), dt, seed);
    }

    /// Vehicle `i`'s current noise term (m/s^2; 0 without noise).
    pub fn noise_of(&self, i: usize) -> f64 {
        self.extras.xi[i]
    }

    /// Vehicle `i`'s safety rule.
    pub fn safety_of(&self, i: usize) -> &SafeSpeed {
        &self.extras.safety[i]
    }
}
