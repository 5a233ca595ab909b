//! Angle helpers shared by the model: wrapping to (-pi, pi] and degree conversion.

use std::f64::consts::PI;

/// Wraps an angle to (-pi, pi], so orientation errors compare headings, not turn counts.
pub fn wrap(a: f64) -> f64 {
    let mut r = a.rem_euclid(2.0 * PI);
    if r > PI {
        r -= 2.0 * PI;
    }
    r
}

/// Wraps an angle to [0, 2pi), the range in which Algorithm 1 states theta^f.
pub fn wrap_2pi(a: f64) -> f64 {
    let r = a.rem_euclid(2.0 * PI);
    if r >= 2.0 * PI {
        0.0
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_stays_in_half_open_interval() {
        for k in -20..20 {
            let a = k as f64 * 0.7;
            let w = wrap(a);
            assert!(w > -PI - 1e-12 && w <= PI + 1e-12, "{a} -> {w}");
            assert!(((a - w) / (2.0 * PI)).fract().abs() < 1e-9 || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9);
        }
        assert_eq!(wrap(PI), PI);
        assert!((wrap(-PI) - PI).abs() < 1e-12);
        assert!((wrap_2pi(-0.5) - (2.0 * PI - 0.5)).abs() < 1e-12);
    }
}
