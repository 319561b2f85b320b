//! The readers' fast number parsing gives exactly what `str::parse` gives.

use cavsim::data::read::{parse_f64_bytes, parse_i64_bytes};
use proptest::prelude::*;

proptest! {
    #[test]
    fn decimals_parse_like_std(m in -9_999_999_999_999i64..9_999_999_999_999, frac in 0usize..8) {
        let digits = format!("{}", m.abs());
        let s = if frac == 0 {
            digits.clone()
        } else {
            let padded = format!("{digits:0>width$}", width = frac + 1);
            let (a, b) = padded.split_at(padded.len() - frac);
            format!("{a}.{b}")
        };
        let s = if m < 0 { format!("-{s}") } else { s };
        let want: f64 = s.parse().unwrap();
        prop_assert_eq!(parse_f64_bytes(s.as_bytes()).map(f64::to_bits), Some(want.to_bits()), "{}", s);
    }

    #[test]
    fn floats_round_trip(x in -1e7f64..1e7) {
        for s in [format!("{x}"), format!("{x:.3}"), format!("{x:e}")] {
            let want: f64 = s.parse().unwrap();
            prop_assert_eq!(parse_f64_bytes(s.as_bytes()), Some(want), "{}", s);
        }
    }

    #[test]
    fn integers_parse_like_std(v in any::<i64>()) {
        let s = v.to_string();
        prop_assert_eq!(parse_i64_bytes(s.as_bytes()), Some(v));
    }
}

#[test]
fn edge_cases() {
    assert_eq!(parse_f64_bytes(b" 16.467 "), Some(16.467));
    assert_eq!(parse_f64_bytes(b"-0.000"), Some(-0.0));
    assert_eq!(parse_f64_bytes(b".5"), Some(0.5));
    assert_eq!(parse_f64_bytes(b"1118846980200"), Some(1118846980200.0));
    assert_eq!(
        parse_f64_bytes(b"12345678901234567890.5"),
        Some(12345678901234567890.5)
    );
    assert_eq!(parse_f64_bytes(b"1e3"), Some(1000.0));
    for bad in [
        &b""[..],
        b".",
        b"-",
        b"1.2.3",
        b"abc",
        b"nan",
        b"inf",
        b"1,5",
        b"\xff",
    ] {
        assert_eq!(
            parse_f64_bytes(bad),
            None,
            "{:?}",
            String::from_utf8_lossy(bad)
        );
    }
    assert_eq!(parse_i64_bytes(b"12.0"), Some(12));
    assert_eq!(parse_i64_bytes(b"12.5"), None);
    assert_eq!(parse_i64_bytes(b"-7"), Some(-7));
    assert_eq!(parse_i64_bytes(b"x"), None);
}
