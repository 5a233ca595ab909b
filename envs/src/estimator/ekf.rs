//! Extended Kalman filter over s = (x, y, theta, d1, d2): the pose of the robot centre and the
//! matched disturbance of (1).
//!
//! Prediction over one control period holds the applied command u and the estimated d, as the
//! plant holds u: the pose moves along the exact arc of (1) with velocities u + d, and d stays
//! (a random walk, with the step variance of [`Tuning`]). Correction: the measured pose
//! y = (x, y, theta) + noise, with the heading innovation wrapped to (-pi, pi], one component
//! at a time (R is diagonal).
//!
//! The full state is kept because the position track tells the heading: a filter factored
//! into (theta, d2) and (x, y, d1) blocks took 0.64x the instructions per step and lost
//! accuracy under pose noise (`docs/estimator.md`).

use super::Tuning;
use crate::angle::wrap;
use crate::robot::{integrate_arc_sc, Pose};
use nalgebra::{SVector, Vector3};

type V5 = SVector<f64, 5>;

/// The filter's state estimate and covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct Ekf {
    /// (x, y, theta, d1, d2); theta is not wrapped (it follows the measured heading's turns).
    s: V5,
    /// Covariance of s, row-major.
    p: [[f64; 5]; 5],
    /// Diagonal of the process noise covariance per control period.
    q: V5,
    /// Diagonal of the measurement noise covariance.
    r: Vector3<f64>,
    dt: f64,
}

impl Ekf {
    /// A filter started at the first measured pose `y0`, with d's prior mean 0.
    pub fn new(t: &Tuning, y0: &Pose) -> Self {
        let sq = |v: f64| v * v;
        let [mx, my, mt] = t.measurement_std;
        let d0 = sq(t.initial_disturbance_std);
        let [px, py, pt] = t.pose_step_std;
        let [dd1, dd2] = t.disturbance_step_std;
        Self {
            s: V5::new(y0.x, y0.y, y0.theta, 0.0, 0.0),
            p: diagonal([sq(mx), sq(my), sq(mt), d0, d0]),
            q: V5::new(sq(px), sq(py), sq(pt), sq(dd1), sq(dd2)),
            r: Vector3::new(sq(mx), sq(my), sq(mt)),
            dt: t.dt,
        }
    }

    /// The estimated pose of the robot centre.
    #[inline]
    pub fn pose(&self) -> Pose {
        Pose::new(self.s[0], self.s[1], self.s[2])
    }

    /// The estimated disturbance (d1 on v in m/s, d2 on w in rad/s).
    #[inline]
    pub fn disturbance(&self) -> [f64; 2] {
        [self.s[3], self.s[4]]
    }

    /// One control period with the physical command (v, w) applied, then the correction by
    /// the pose measured at the new instant.
    pub fn step(&mut self, v: f64, w: f64, measured: &Pose) {
        self.predict(v, w);
        self.correct(measured);
    }

    /// Propagates the estimate through (1) with u + d held over the period, and its
    /// covariance through the Jacobian F of that step: P <- F P F^T + Q.
    #[allow(clippy::needless_range_loop)] // column j of three rows at once
    fn predict(&mut self, v: f64, w: f64) {
        let dt = self.dt;
        let (ve, we) = (v + self.s[3], w + self.s[4]); // u + d of (1)
        let (next, (sn, cn)) = integrate_arc_sc(&self.pose(), ve, we, dt); // (1), exact arc
        self.s[0] = next.x;
        self.s[1] = next.y;
        self.s[2] = next.theta;
        // F = I + the entries below (the arc's chord direction taken at the new heading:
        // it differs by half a period's turn, which the filter's noise covers)
        let dist = ve * dt;
        let (f02, f12) = (-dist * sn, dist * cn);
        let (f03, f13) = (dt * cn, dt * sn);
        let (f04, f14, f24) = (0.5 * dt * f02, 0.5 * dt * f12, dt);
        let p = &mut self.p;
        // F P: rows 0-2 take multiples of rows 2-4 (each read before it is changed)
        for j in 0..5 {
            let (a2, a3, a4) = (p[2][j], p[3][j], p[4][j]);
            p[0][j] += f02 * a2 + f03 * a3 + f04 * a4;
            p[1][j] += f12 * a2 + f13 * a3 + f14 * a4;
            p[2][j] += f24 * a4;
        }
        // (F P) F^T: the same on the columns
        for row in p.iter_mut() {
            let (a2, a3, a4) = (row[2], row[3], row[4]);
            row[0] += f02 * a2 + f03 * a3 + f04 * a4;
            row[1] += f12 * a2 + f13 * a3 + f14 * a4;
            row[2] += f24 * a4;
        }
        for (i, row) in p.iter_mut().enumerate() {
            row[i] += self.q[i];
        }
    }

    /// Corrects with a measured pose. The observation matrix is H = [I_3 0] and the
    /// measurement noise is independent per component (R diagonal), so the update is made
    /// one component at a time, each a scalar update: the same result as the joint one, with
    /// no matrix to invert.
    #[allow(clippy::needless_range_loop)] // entries (a, b) and (b, a) of P written together
    fn correct(&mut self, y: &Pose) {
        for (i, yi) in [y.x, y.y, y.theta].into_iter().enumerate() {
            let nu = if i == 2 { wrap(yi - self.s[2]) } else { yi - self.s[i] };
            let ph: [f64; 5] = std::array::from_fn(|a| self.p[a][i]); // P H_i^T
            let g = nu / (ph[i] + self.r[i]); // K nu with K = P H^T / (H P H^T + r)
            let inv = 1.0 / (ph[i] + self.r[i]);
            for (sa, pa) in self.s.iter_mut().zip(ph) {
                *sa += pa * g;
            }
            // P <- P - K H P = P - K ph^T: the upper triangle, mirrored (rounding would
            // otherwise make P drift from symmetric, and with an exact measurement diverge)
            for a in 0..5 {
                let ka = ph[a] * inv;
                for b in a..5 {
                    let v = self.p[a][b] - ka * ph[b];
                    self.p[a][b] = v;
                    self.p[b][a] = v;
                }
            }
        }
    }
}

/// The 5x5 matrix with diagonal `d`.
fn diagonal(d: [f64; 5]) -> [[f64; 5]; 5] {
    std::array::from_fn(|i| std::array::from_fn(|j| if i == j { d[i] } else { 0.0 }))
}
