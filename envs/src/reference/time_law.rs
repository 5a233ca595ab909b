//! The cosine time law of (22)/(24): a smooth 1 -> 0 blend over a horizon, zero speed at both ends.

use std::f64::consts::PI;

/// lambda(t) = (1 + cos(pi (t - t0) / T)) / 2 on [t0, t0 + T], 1 before, 0 after, with its
/// time derivative. (22)/(24) write z^d = z^f + (z^i - z^f) lambda(t).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CosineLaw {
    pub t0: f64,
    pub horizon: f64,
}

impl CosineLaw {
    /// Returns (lambda, dlambda/dt) at time t.
    pub fn eval(&self, t: f64) -> (f64, f64) {
        if t <= self.t0 {
            return (1.0, 0.0);
        }
        if t >= self.t0 + self.horizon {
            return (0.0, 0.0);
        }
        let a = PI * (t - self.t0) / self.horizon;
        let (s, c) = a.sin_cos();
        (0.5 * (1.0 + c), -0.5 * PI / self.horizon * s) // cosine law of (22)/(24)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn law_runs_one_to_zero_with_matching_derivative() {
        let law = CosineLaw { t0: 1.0, horizon: 30.0 };
        assert_eq!(law.eval(0.0), (1.0, 0.0));
        assert_eq!(law.eval(31.0), (0.0, 0.0));
        for k in 1..300 {
            let t = 1.0 + k as f64 * 0.1;
            let h = 1e-6;
            let fd = (law.eval(t + h).0 - law.eval(t - h).0) / (2.0 * h);
            assert!((fd - law.eval(t).1).abs() < 1e-7);
        }
    }
}
