//! A straight reference segment under the cosine law: the "move away from the axis" leg that
//! the paper prescribes (Sec. IV) before Algorithm 1 can be applied to a start on an axis.

use super::time_law::CosineLaw;
use nalgebra::Vector2;

/// z^d(t) = b + (a - b) lambda(t): the cosine law of (22)/(24) along a straight line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    pub from: Vector2<f64>,
    pub to: Vector2<f64>,
    pub law: CosineLaw,
}

impl Line {
    /// z^d(t) and its time derivative.
    pub fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>) {
        let (lam, dlam) = self.law.eval(t);
        let w = self.from - self.to;
        (self.to + w * lam, w * dlam) // cosine law of (22)/(24) on a line
    }
}
