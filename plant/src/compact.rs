//! Compact printing of floats in messages.
//!
//! Rust's `{}` prints an `f64` as its shortest round-trip decimal without an
//! exponent, so `1e300` becomes a 301-digit string. Every error and warning
//! message prints its numbers through [`Compact`] instead: plain decimal for
//! magnitudes in [1e-4, 1e16), scientific notation otherwise, always the
//! shortest digits that read back to the same `f64`.

use std::fmt;

/// An `f64` that displays compactly: `0.01`, `1.5707963267948966`, `1e300`,
/// `1.5e-7`, `NaN`, `inf`. Parsing the text gives back the same value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compact(pub f64);

impl fmt::Display for Compact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        let a = x.abs();
        if !x.is_finite() || a == 0.0 || (1e-4..1e16).contains(&a) {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Compact;

    #[test]
    fn large_and_small_numbers_are_short_and_round_trip() {
        // Guards a regression: 1e300 was printed as a 301-digit string.
        for (x, s) in [
            (1e300, "1e300"),
            (-1e100, "-1e100"),
            (1e17, "1e17"),
            (1.5e-7, "1.5e-7"),
            (0.01, "0.01"),
            (0.0, "0"),
            (12345.5, "12345.5"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
            (f64::MAX, "1.7976931348623157e308"),
            (f64::MIN_POSITIVE, "2.2250738585072014e-308"),
        ] {
            assert_eq!(Compact(x).to_string(), s);
        }
        for x in [1e300, 1.0 / 3.0, 1e-300, 123456789.123, 9.999999999999998e15, 1e16, 1e-4, 9.9e-5, -2.5e22] {
            let t = Compact(x).to_string();
            assert!(t.len() <= 24, "{t}");
            assert_eq!(t.parse::<f64>().unwrap(), x, "{t}");
        }
    }
}
