//! What is calibrated: the model family, its parameters' bounds, and the
//! reaction delay (free within bounds, or fixed). Optimisers search the unit
//! cube; `ParamSpace::decode` maps a point of it to a law and a delay.

use crate::model::{Fvdm, Idm, Model, Param, MAX_REACTION_DELAY};
use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// Full velocity difference model, 6 parameters (+ tau).
    Fvdm,
    /// Optimal velocity model: the FVDM with beta = 0.
    Ovm,
    /// Intelligent driver model, delta = 4 fixed.
    Idm,
}

impl ModelKind {
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Fvdm => "fvdm",
            ModelKind::Ovm => "ovm",
            ModelKind::Idm => "idm",
        }
    }

    /// Parameter names in gene order, without tau.
    pub fn params(self) -> &'static [&'static str] {
        match self {
            ModelKind::Fvdm => &["alpha", "beta", "bc", "bf", "v0", "m"],
            ModelKind::Ovm => &["alpha", "bc", "bf", "v0", "m"],
            ModelKind::Idm => &["v0", "T", "a", "b", "s0"],
        }
    }

    /// The values `name` may take (model/params.rs).
    pub fn range(self, name: &str) -> Option<Param> {
        let ps = crate::model::params_of(self.name())?;
        ps.iter().find(|p| p.name == name).copied()
    }

    /// Default bounds. FVDM/OVM: the paper's (docs/model.md, "GA bounds"), with
    /// `m` searched on a log scale because its range spans six decades.
    /// IDM: the ranges of Kesting and Treiber (2008).
    pub fn default_bound(self, name: &str) -> Option<Bound> {
        let b = |lo, hi| Some(Bound { lo, hi, log: false });
        match (self, name) {
            (_, "tau") => b(0.0, 2.0),
            (ModelKind::Fvdm | ModelKind::Ovm, p) => match p {
                "alpha" => b(1.0, 10.0),
                "beta" if self == ModelKind::Fvdm => b(1.0, 10.0),
                "bc" => b(0.1, 8.0),
                "bf" => b(0.1, 100.0),
                "v0" => b(1.0, 70.0),
                "m" => Some(Bound {
                    lo: 1e-5,
                    hi: 10.0,
                    log: true,
                }),
                _ => None,
            },
            (ModelKind::Idm, p) => match p {
                "v0" => b(1.0, 70.0),
                "T" => b(0.1, 5.0),
                "a" => b(0.1, 5.0),
                "b" => b(0.1, 5.0),
                "s0" => b(0.1, 8.0),
                _ => None,
            },
        }
    }
}

/// A parameter's search interval; `log` searches `ln(value)` uniformly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bound {
    pub lo: f64,
    pub hi: f64,
    #[serde(default)]
    pub log: bool,
}

impl Bound {
    #[inline(always)]
    fn map(&self, u: f64) -> f64 {
        if self.log {
            self.lo * (self.hi / self.lo).powf(u)
        } else {
            self.lo + u * (self.hi - self.lo)
        }
    }

    fn unmap(&self, x: f64) -> f64 {
        let u = if self.log {
            (x / self.lo).ln() / (self.hi / self.lo).ln()
        } else {
            (x - self.lo) / (self.hi - self.lo)
        };
        if u.is_finite() {
            u.clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    fn check(&self, what: &str) -> anyhow::Result<()> {
        if !(self.lo.is_finite() && self.hi.is_finite() && self.lo <= self.hi) {
            bail!(
                "{what}: need finite lo <= hi, found [{}, {}]",
                self.lo,
                self.hi
            );
        }
        if self.log && self.lo <= 0.0 {
            bail!("{what}: a log-scale bound needs lo > 0, found {}", self.lo);
        }
        Ok(())
    }
}

/// The reaction delay: searched or fixed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "lowercase")]
pub enum Tau {
    Free { lo: f64, hi: f64 },
    Fixed { value: f64 },
}

/// The searched space of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamSpace {
    pub model: ModelKind,
    /// Bounds in gene order (`ModelKind::params`).
    pub bounds: Vec<(String, Bound)>,
    pub tau: Tau,
}

/// A bounds file: `[fvdm]`, `[ovm]`, `[idm]` tables of
/// `name = [lo, hi]` or `name = { lo = .., hi = .., log = true }`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct BoundsFile {
    #[serde(default)]
    fvdm: BTreeMap<String, BoundSpec>,
    #[serde(default)]
    ovm: BTreeMap<String, BoundSpec>,
    #[serde(default)]
    idm: BTreeMap<String, BoundSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum BoundSpec {
    Pair([f64; 2]),
    Full(Bound),
}

impl ParamSpace {
    /// The default space of `model`; `tau_fixed` fixes the delay.
    pub fn new(model: ModelKind, tau_fixed: Option<f64>) -> ParamSpace {
        let bounds = model
            .params()
            .iter()
            .map(|p| (p.to_string(), model.default_bound(p).unwrap()))
            .collect();
        let t = model.default_bound("tau").unwrap();
        ParamSpace {
            model,
            bounds,
            tau: match tau_fixed {
                Some(value) => Tau::Fixed { value },
                None => Tau::Free { lo: t.lo, hi: t.hi },
            },
        }
    }

    /// Replace one bound (`tau` included). `what` names the source in errors.
    pub fn set_bound(&mut self, name: &str, b: Bound, what: &str) -> anyhow::Result<()> {
        b.check(&format!("{what}: key `{name}`"))?;
        if name == "tau" {
            if b.log {
                bail!("{what}: key `tau`: tau cannot be searched on a log scale");
            }
            if b.lo < 0.0 || b.hi > MAX_REACTION_DELAY {
                bail!(
                    "{what}: key `tau`: must lie in [0, {MAX_REACTION_DELAY}] s, found [{}, {}]",
                    b.lo,
                    b.hi
                );
            }
            if let Tau::Free { .. } = self.tau {
                self.tau = Tau::Free { lo: b.lo, hi: b.hi };
            }
            return Ok(());
        }
        let range = self.model.range(name);
        match self.bounds.iter_mut().find(|(n, _)| n == name) {
            Some((_, slot)) => {
                if let Some(p) = range.filter(|p| !p.admits_range(b.lo, b.hi)) {
                    bail!(
                        "{what}: key `{name}`: every value searched must be {}, found [{}, {}]",
                        p.allowed(),
                        b.lo,
                        b.hi
                    );
                }
                *slot = b;
                Ok(())
            }
            None => bail!(
                "{what}: key `{name}`: not a parameter of {} (expected one of {}, tau)",
                self.model.name(),
                self.model.params().join(", ")
            ),
        }
    }

    /// Apply a TOML (`.toml`) or JSON bounds file; only the table of this
    /// space's model is used, but every table is checked.
    pub fn apply_file(&mut self, path: &Path) -> anyhow::Result<()> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read bounds file", path.display()))?;
        let f: BoundsFile = if path.extension().is_some_and(|e| e == "json") {
            serde_json::from_str(&text).map_err(|e| {
                anyhow::anyhow!("{}:{}: invalid bounds file: {e}", path.display(), e.line())
            })?
        } else {
            toml::from_str(&text)
                .map_err(|e| anyhow::anyhow!("{}: invalid bounds file: {e}", path.display()))?
        };
        for (kind, table) in [
            (ModelKind::Fvdm, &f.fvdm),
            (ModelKind::Ovm, &f.ovm),
            (ModelKind::Idm, &f.idm),
        ] {
            let mut probe = ParamSpace::new(kind, None);
            for (name, spec) in table {
                let b = match spec {
                    BoundSpec::Pair([lo, hi]) => Bound {
                        lo: *lo,
                        hi: *hi,
                        log: kind.default_bound(name).is_some_and(|d| d.log),
                    },
                    BoundSpec::Full(b) => *b,
                };
                let what = format!("{} [{}]", path.display(), kind.name());
                probe.set_bound(name, b, &what)?;
                if kind == self.model {
                    self.set_bound(name, b, &what)?;
                }
            }
        }
        Ok(())
    }

    /// Number of searched genes.
    pub fn dim(&self) -> usize {
        self.bounds.len() + matches!(self.tau, Tau::Free { .. }) as usize
    }

    /// The law and delay of a point `u` of the unit cube.
    #[inline]
    pub fn decode(&self, u: &[f64]) -> (Model, f64) {
        let p = |i: usize| self.bounds[i].1.map(u[i]);
        let model = match self.model {
            ModelKind::Fvdm => Model::Fvdm(Fvdm {
                alpha: p(0),
                beta: p(1),
                bc: p(2),
                bf: p(3),
                v0: p(4),
                m: p(5),
            }),
            ModelKind::Ovm => Model::Fvdm(Fvdm {
                alpha: p(0),
                beta: 0.0,
                bc: p(1),
                bf: p(2),
                v0: p(3),
                m: p(4),
            }),
            ModelKind::Idm => Model::Idm(Idm {
                v0: p(0),
                t: p(1),
                a: p(2),
                b: p(3),
                s0: p(4),
                delta: 4.0,
            }),
        };
        let tau = match self.tau {
            Tau::Fixed { value } => value,
            Tau::Free { lo, hi } => lo + u[self.bounds.len()] * (hi - lo),
        };
        (model, tau)
    }

    /// The unit-cube point of a law and delay (values outside the bounds are
    /// clamped onto them). Inverse of `decode` inside the bounds.
    pub fn encode(&self, model: &Model, tau: f64) -> Vec<f64> {
        let vals: Vec<f64> = match (self.model, model) {
            (ModelKind::Fvdm, Model::Fvdm(f)) => vec![f.alpha, f.beta, f.bc, f.bf, f.v0, f.m],
            (ModelKind::Ovm, Model::Fvdm(f)) => vec![f.alpha, f.bc, f.bf, f.v0, f.m],
            (ModelKind::Idm, Model::Idm(m)) => vec![m.v0, m.t, m.a, m.b, m.s0],
            _ => panic!("encode: {} is not a {}", model.name(), self.model.name()),
        };
        let mut u: Vec<f64> = vals
            .iter()
            .zip(&self.bounds)
            .map(|(x, (_, b))| b.unmap(*x))
            .collect();
        if let Tau::Free { lo, hi } = self.tau {
            u.push(if hi > lo {
                ((tau - lo) / (hi - lo)).clamp(0.0, 1.0)
            } else {
                0.0
            });
        }
        u
    }

    /// The largest delay this space can produce (s).
    pub fn max_tau(&self) -> f64 {
        match self.tau {
            Tau::Fixed { value } => value,
            Tau::Free { hi, .. } => hi,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_boxes_lie_in_the_laws_ranges() {
        for kind in [ModelKind::Fvdm, ModelKind::Ovm, ModelKind::Idm] {
            for name in kind.params() {
                let b = kind.default_bound(name).unwrap();
                let p = kind
                    .range(name)
                    .unwrap_or_else(|| panic!("{kind:?} {name}"));
                assert!(p.admits_range(b.lo, b.hi), "{kind:?} {name}: {b:?}");
            }
            let t = kind.default_bound("tau").unwrap();
            assert!(t.lo >= 0.0 && t.hi <= MAX_REACTION_DELAY);
        }
        let mut sp = ParamSpace::new(ModelKind::Idm, None);
        let b = |lo, hi| Bound { lo, hi, log: false };
        let e = sp.set_bound("b", b(0.0, 3.0), "--bound").unwrap_err();
        assert!(
            e.to_string()
                .contains("key `b`: every value searched must be finite and > 0"),
            "{e}"
        );
        assert!(sp.set_bound("b", b(0.5, 3.0), "--bound").is_ok());
        assert!(sp.set_bound("tau", b(0.0, 30.0), "--bound").is_err());
    }

    #[test]
    fn decode_encode_roundtrip_and_bounds() {
        for kind in [ModelKind::Fvdm, ModelKind::Ovm, ModelKind::Idm] {
            let sp = ParamSpace::new(kind, None);
            assert_eq!(sp.dim(), kind.params().len() + 1);
            let u: Vec<f64> = (0..sp.dim()).map(|i| (i as f64 + 0.5) / 8.0).collect();
            let (m, tau) = sp.decode(&u);
            let back = sp.encode(&m, tau);
            for (a, b) in u.iter().zip(&back) {
                assert!((a - b).abs() < 1e-12, "{kind:?}: {a} vs {b}");
            }
            let (lo, _) = sp.decode(&vec![0.0; sp.dim()]);
            let (hi, tau_hi) = sp.decode(&vec![1.0; sp.dim()]);
            assert_eq!(tau_hi, 2.0);
            if let (Model::Fvdm(lo), Model::Fvdm(hi)) = (lo, hi) {
                assert_eq!((lo.alpha, lo.bc, lo.bf, lo.v0), (1.0, 0.1, 0.1, 1.0));
                assert!((lo.m - 1e-5).abs() < 1e-18 && (hi.m - 10.0).abs() < 1e-12);
                assert_eq!((hi.alpha, hi.bc, hi.bf, hi.v0), (10.0, 8.0, 100.0, 70.0));
                assert_eq!(lo.beta, if kind == ModelKind::Ovm { 0.0 } else { 1.0 });
            }
        }
        let fixed = ParamSpace::new(ModelKind::Fvdm, Some(0.0));
        assert_eq!(fixed.dim(), 6);
        assert_eq!(fixed.decode(&[0.5; 6]).1, 0.0);
    }

    #[test]
    fn bad_bounds_are_rejected_with_the_key() {
        let mut sp = ParamSpace::new(ModelKind::Ovm, None);
        let e = sp
            .set_bound(
                "beta",
                Bound {
                    lo: 0.0,
                    hi: 1.0,
                    log: false,
                },
                "f.toml [ovm]",
            )
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.toml [ovm]: key `beta`"), "{e}");
        let e = sp
            .set_bound(
                "alpha",
                Bound {
                    lo: 2.0,
                    hi: 1.0,
                    log: false,
                },
                "flag",
            )
            .unwrap_err()
            .to_string();
        assert!(e.contains("key `alpha`") && e.contains("lo <= hi"), "{e}");
    }
}
