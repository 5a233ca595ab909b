//! The paper's two robust tracking controllers, (6) PI with integral action and (13)
//! super-twisting, forward and backward (Remark 3.5), stateful with reset.

pub mod pi;
pub mod stc;

pub use pi::{PiController, PiGains};
pub use stc::{StcController, StcGains};

use crate::robot::{virtual_point, Direction, Pose};
use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

/// Actuator limits applied to the physical command (v, w); infinite by default (the paper has none).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorLimits {
    pub v_max: f64,
    pub w_max: f64,
}

impl Default for ActuatorLimits {
    fn default() -> Self {
        Self { v_max: f64::INFINITY, w_max: f64::INFINITY }
    }
}

impl ActuatorLimits {
    /// Saturates a command componentwise.
    #[inline]
    pub fn clamp(&self, v: f64, w: f64) -> (f64, f64) {
        (v.clamp(-self.v_max, self.v_max), w.clamp(-self.w_max, self.w_max))
    }
}

/// Which baseline controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    Pi,
    Stc,
}

impl ControllerKind {
    /// Name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Pi => "pi",
            ControllerKind::Stc => "stc",
        }
    }
}

/// What a controller needs each control period.
#[derive(Debug, Clone, Copy)]
pub struct ControlInput {
    /// Measured pose of the robot centre.
    pub pose: Pose,
    pub direction: Direction,
    pub l: f64,
    /// z^d(t) and dz^d(t)/dt.
    pub zd: Vector2<f64>,
    pub zd_dot: Vector2<f64>,
    /// Control period, for the forward-Euler update of the internal state (Sec. V).
    pub dt: f64,
    /// An estimate of the disturbance d of (1), physical units, subtracted from the command
    /// before saturation so that it cancels d ahead of the robust term (zero: none).
    pub feedforward: Vector2<f64>,
}

impl ControlInput {
    /// Tracking error (5).
    #[inline]
    pub fn error(&self) -> Vector2<f64> {
        virtual_point(&self.pose, self.direction, self.l) - self.zd // (5)
    }
}

/// Maps the controller output u (beta-frame of (1)) to the physical (v, w): v = +-u1 (Remark 3.5).
#[inline]
pub fn to_physical(u: Vector2<f64>, dir: Direction) -> (f64, f64) {
    (dir.sign() * u.x, u.y) // Remark 3.5
}

/// The physical command (v, w) of output `u` with the input's feed-forward subtracted, as
/// (1) adds d to the command (subtracting a zero feed-forward leaves every bit as it was).
#[inline]
pub(crate) fn command(u: Vector2<f64>, input: &ControlInput) -> (f64, f64) {
    let (v, w) = to_physical(u, input.direction);
    (v - input.feedforward.x, w - input.feedforward.y) // u - d^ cancels d in u + d of (1)
}

/// A baseline controller: PI (6) or STC (13), with the same interface.
#[derive(Debug, Clone, PartialEq)]
pub enum Controller {
    Pi(PiController),
    Stc(StcController),
}

impl Controller {
    /// The paper's gains (Sec. V) for the given kind, no actuator limits.
    pub fn paper(kind: ControllerKind) -> Self {
        match kind {
            ControllerKind::Pi => Controller::Pi(PiController::new(PiGains::default(), ActuatorLimits::default())),
            ControllerKind::Stc => Controller::Stc(StcController::new(StcGains::default(), ActuatorLimits::default())),
        }
    }
    /// Which kind this is.
    pub fn kind(&self) -> ControllerKind {
        match self {
            Controller::Pi(_) => ControllerKind::Pi,
            Controller::Stc(_) => ControllerKind::Stc,
        }
    }
    /// Clears the internal state (integral or super-twisting term).
    pub fn reset(&mut self) {
        match self {
            Controller::Pi(c) => c.reset(),
            Controller::Stc(c) => c.reset(),
        }
    }
    /// One control period: returns the saturated physical command (v, w) and advances the state.
    #[inline]
    pub fn control(&mut self, input: &ControlInput) -> (f64, f64) {
        match self {
            Controller::Pi(c) => c.control(input),
            Controller::Stc(c) => c.control(input),
        }
    }
}

pub(crate) fn a_pair(input: &ControlInput) -> (Matrix2<f64>, Matrix2<f64>) {
    let th = input.pose.theta;
    (crate::robot::a_matrix(th, input.direction, input.l), crate::robot::a_inverse(th, input.direction, input.l))
}
