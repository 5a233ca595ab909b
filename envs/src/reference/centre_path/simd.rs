//! Four f64 lanes with element-wise IEEE arithmetic: each operation is one correctly rounded
//! operation per lane, exactly the scalar one (no fused multiply-add), so lane results equal
//! scalar results bit for bit; written as array loops the compiler turns into vector code.

use std::ops::{Add, Div, Mul, Sub};

/// Lanes per vector.
pub(super) const LANES: usize = 4;

/// Four f64 lanes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct F4(pub [f64; LANES]);

impl F4 {
    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        F4([x; LANES])
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        F4([f(self.0[0]), f(self.0[1]), f(self.0[2]), f(self.0[3])])
    }
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        F4([f(self.0[0], o.0[0]), f(self.0[1], o.0[1]), f(self.0[2], o.0[2]), f(self.0[3], o.0[3])])
    }
    /// `f64::sqrt` per lane.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    /// `f64::abs` per lane.
    #[inline(always)]
    pub fn abs(self) -> Self {
        self.map(f64::abs)
    }
    /// `f64::max` per lane.
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        self.zip(o, f64::max)
    }
}

macro_rules! op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}
op!(Add, add, +);
op!(Sub, sub, -);
op!(Mul, mul, *);
op!(Div, div, /);

impl F4 {
    /// Lane-wise `a > b` as a mask.
    #[inline(always)]
    pub fn gt(self, o: Self) -> [bool; LANES] {
        [self.0[0] > o.0[0], self.0[1] > o.0[1], self.0[2] > o.0[2], self.0[3] > o.0[3]]
    }
    /// `self` where `mask`, else `other`.
    #[inline(always)]
    pub fn select(mask: [bool; LANES], a: Self, b: Self) -> Self {
        F4(std::array::from_fn(|j| if mask[j] { a.0[j] } else { b.0[j] }))
    }
    /// `f64::min` per lane.
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        self.zip(o, f64::min)
    }
    /// The sum of the lanes (any order: callers use it only for bounds).
    #[inline(always)]
    pub fn sum(self) -> f64 {
        (self.0[0] + self.0[1]) + (self.0[2] + self.0[3])
    }
}

/// Lane-wise `a || b`.
#[inline(always)]
pub(super) fn or(a: [bool; LANES], b: [bool; LANES]) -> [bool; LANES] {
    std::array::from_fn(|j| a[j] | b[j])
}
