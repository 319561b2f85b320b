//! Each human law's parameters and the values they may take, declared once:
//! scenario validation, the inventory reader and the calibration's search
//! box read them here (docs/model.md, "Parameter ranges").

/// One parameter of a law: its name as files spell it and its range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    pub name: &'static str,
    /// The smallest value allowed, or the bound it must exceed when `open`.
    pub min: f64,
    pub open: bool,
    /// The largest value allowed (`f64::MAX`: any finite value).
    pub max: f64,
}

impl Param {
    const fn positive(name: &'static str) -> Param {
        Param {
            name,
            min: 0.0,
            open: true,
            max: f64::MAX,
        }
    }

    const fn non_negative(name: &'static str) -> Param {
        Param {
            name,
            min: 0.0,
            open: false,
            max: f64::MAX,
        }
    }

    /// Whether `x` is an allowed value (never NaN or infinite).
    pub fn admits(&self, x: f64) -> bool {
        x.is_finite() && x <= self.max && (x > self.min || (!self.open && x == self.min))
    }

    /// The range in words, for error messages: `> 0`, `>= 0`.
    pub fn allowed(&self) -> String {
        let low = if self.open { ">" } else { ">=" };
        if self.max == f64::MAX {
            format!("finite and {low} {}", self.min)
        } else {
            format!("{low} {} and <= {}", self.min, self.max)
        }
    }

    /// Whether every value of `[lo, hi]` is allowed.
    pub fn admits_range(&self, lo: f64, hi: f64) -> bool {
        self.admits(lo) && self.admits(hi) && lo <= hi
    }
}

/// FVDM: `alpha`, `v0`, `m` positive (a driver that responds, a positive
/// speed scale, a rising optimal velocity); `beta`, `bf`, `bc` not negative.
const FVDM: &[Param] = &[
    Param::positive("alpha"),
    Param::non_negative("beta"),
    Param::positive("v0"),
    Param::positive("m"),
    Param::non_negative("bf"),
    Param::non_negative("bc"),
];

/// OVM: the FVDM without `beta`.
const OVM: &[Param] = &[
    Param::positive("alpha"),
    Param::positive("v0"),
    Param::positive("m"),
    Param::non_negative("bf"),
    Param::non_negative("bc"),
];

/// IDM: every parameter positive but the time gap and the minimum gap,
/// which may be 0 (`b = 0` divides by zero in `s*`).
const IDM: &[Param] = &[
    Param::positive("v0"),
    Param::non_negative("T"),
    Param::positive("a"),
    Param::positive("b"),
    Param::non_negative("s0"),
    Param::positive("delta"),
];

/// Krauss (SUMO's vType attributes): `sigma` only 0 (no dawdling).
const KRAUSS: &[Param] = &[
    Param::positive("accel"),
    Param::positive("decel"),
    Param::non_negative("tau"),
    Param::non_negative("minGap"),
    Param::positive("maxSpeed"),
    Param {
        name: "sigma",
        min: 0.0,
        open: false,
        max: 0.0,
    },
];

/// The largest reaction delay a human may have (s): a delay beyond it is
/// not a driver's, and its delay line would hold `tau / dt` rows of state.
pub const MAX_REACTION_DELAY: f64 = 10.0;

/// The largest CAV gain accepted (1/s or 1/s^2): a CAV answering a speed
/// error at 100 1/s would change its speed by ten times the error in a
/// step of 0.1 s, beyond any actuator.
pub const MAX_CAV_GAIN: f64 = 100.0;

/// A CAV's gains `(k1, k2, k3)`: finite and at most `MAX_CAV_GAIN` in size,
/// as `(key, what is wrong)`.
pub fn check_cav_gains(k: [f64; 3]) -> Result<(), (String, String)> {
    for (name, x) in ["k1", "k2", "k3"].iter().zip(k) {
        if !(x.is_finite() && x.abs() <= MAX_CAV_GAIN) {
            let m =
                format!("must be a finite number in [-{MAX_CAV_GAIN}, {MAX_CAV_GAIN}], found {x}");
            return Err((name.to_string(), m));
        }
    }
    Ok(())
}

/// The parameters of the human law `model` (`fvdm`, `ovm`, `idm`, `krauss`).
pub fn params_of(model: &str) -> Option<&'static [Param]> {
    match model {
        "fvdm" => Some(FVDM),
        "ovm" => Some(OVM),
        "idm" => Some(IDM),
        "krauss" => Some(KRAUSS),
        _ => None,
    }
}

/// The first parameter of a law read from a file (`{"model": "fvdm", ..}`)
/// that is outside its range, as `(name, what is wrong)`; also refuses
/// laws that are not a human's.
pub fn check_law(law: &super::Model) -> Result<(), (String, String)> {
    let value = serde_json::to_value(law).expect("a law serialises");
    let name = value["model"].as_str().unwrap_or("").to_string();
    let params = params_of(&name).ok_or_else(|| {
        (
            "model".to_string(),
            format!("`{name}` is not a human's law (expected fvdm, idm or krauss)"),
        )
    })?;
    for p in params {
        // a field the law does not hold (Krauss's `sigma`) is its default;
        // serde writes a NaN or infinite field as null
        let Some(field) = value.get(p.name) else {
            continue;
        };
        let x = field.as_f64().unwrap_or(f64::NAN);
        if !p.admits(x) {
            return Err((
                p.name.to_string(),
                format!("must be {}, found {x}", p.allowed()),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Fvdm, Idm, Model};

    #[test]
    fn ranges_admit_their_edges_as_declared() {
        let pos = Param::positive("x");
        let nonneg = Param::non_negative("y");
        assert!(!pos.admits(0.0) && pos.admits(1e-300) && !pos.admits(f64::INFINITY));
        assert!(nonneg.admits(0.0) && !nonneg.admits(-1e-300) && !nonneg.admits(f64::NAN));
        assert!(KRAUSS[5].admits(0.0) && !KRAUSS[5].admits(0.1));
        assert!(nonneg.admits_range(0.0, 5.0) && !pos.admits_range(0.0, 5.0));
    }

    #[test]
    fn check_law_names_the_first_bad_parameter() {
        let good = Fvdm {
            alpha: 1.5,
            beta: 0.2,
            v0: 10.0,
            m: 0.15,
            bf: 10.0,
            bc: 7.0,
        };
        assert_eq!(check_law(&Model::Fvdm(good)), Ok(()));
        let bad = Fvdm { v0: -10.0, ..good };
        let (k, m) = check_law(&Model::Fvdm(bad)).unwrap_err();
        assert_eq!(k, "v0");
        assert!(m.contains("> 0") && m.contains("-10"), "{m}");
        let idm = Idm {
            v0: 30.0,
            t: 1.5,
            a: 1.0,
            b: 0.0,
            s0: 2.0,
            delta: 4.0,
        };
        assert_eq!(check_law(&Model::Idm(idm)).unwrap_err().0, "b");
        let nan = Fvdm {
            alpha: f64::NAN,
            ..good
        };
        assert_eq!(check_law(&Model::Fvdm(nan)).unwrap_err().0, "alpha");
    }
}
