//! Reference trajectories z^d(t) for the virtual point: the paper's parabolas (22)/(24) chosen by
//! the generalised Algorithm 1, and the `centre` mode that plans the robot centre instead.

pub mod algorithm1;
pub mod centre_path;
pub mod line;
pub mod parabola;
pub mod rotation;
pub mod time_law;

pub use centre_path::PlanLimits;
pub use parabola::ParabolaKind;

use crate::robot::{virtual_point, Direction, Pose};
use line::Line;
use nalgebra::Vector2;
use parabola::Parabola;
use rotation::Rotation;
use serde::{Deserialize, Serialize};
use time_law::CosineLaw;

/// How the reference is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceMode {
    /// The paper: the virtual point follows (22) or (24) to the goal position (Algorithm 1).
    #[default]
    Paper,
    /// Beyond the paper: the robot centre follows a planned path to the goal pose, its heading
    /// fed forward into the virtual point's reference.
    Centre,
}

impl ReferenceMode {
    /// Name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            ReferenceMode::Paper => "paper",
            ReferenceMode::Centre => "centre",
        }
    }
}

/// Which curve a plan follows, as reported in metrics: "22", "24", "quintic" or "rotate".
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trajectory {
    Parabola(ParabolaKind),
    Quintic,
    Rotate,
}

impl Trajectory {
    /// Label used in tables and JSON.
    pub fn label(self) -> &'static str {
        match self {
            Trajectory::Parabola(k) => k.label(),
            Trajectory::Quintic => "quintic",
            Trajectory::Rotate => "rotate",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Segment {
    Line(Line),
    Parabola(Parabola),
    Quintic(centre_path::QuinticPath),
    Rotation(Rotation),
}

impl Segment {
    fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>) {
        match self {
            Segment::Line(s) => s.eval(t),
            Segment::Parabola(s) => s.eval(t),
            Segment::Quintic(s) => s.eval(t),
            Segment::Rotation(s) => s.eval(t),
        }
    }
    fn end(&self) -> f64 {
        let law = match self {
            Segment::Line(s) => s.law,
            Segment::Parabola(s) => s.law,
            Segment::Quintic(s) => s.law,
            Segment::Rotation(s) => s.law,
        };
        law.t0 + law.horizon
    }
}

/// Why no plan could be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("{0} must be finite")]
    NotFinite(&'static str),
    #[error("tau must be > 0 (got {0})")]
    BadHorizon(f64),
    #[error("l must be > 0 (got {0})")]
    BadOffset(f64),
    #[error("no reference reaches the goal from this start")]
    NoPlan,
}

/// A planned reference: z^d(t), dz^d(t)/dt for t >= 0, held at the final point for t >= tau.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub mode: ReferenceMode,
    pub direction: Direction,
    pub trajectory: Trajectory,
    /// True when the paper mode first moved the point off an axis (see `algorithm1`).
    pub escaped_axis: bool,
    /// Goal pose of the task (centre position for `centre`, virtual point position for `paper`).
    pub goal: Pose,
    /// Final virtual point z^f the reference ends at.
    pub goal_point: Vector2<f64>,
    pub tau: f64,
    pub l: f64,
    segments: [Option<Segment>; 2],
}

impl Plan {
    /// z^d(t) and dz^d/dt (5), from the segment active at t.
    #[inline]
    pub fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>) {
        let first = self.segments[0].as_ref().expect("a plan has a segment");
        match &self.segments[1] {
            Some(second) if t >= first.end() => second.eval(t),
            _ => first.eval(t),
        }
    }
    /// Where the centre should be at the end: the goal for `centre`, the centre behind z^f for `paper`.
    pub fn expected_final_centre(&self) -> Vector2<f64> {
        crate::robot::centre_from_point(&self.goal_point, self.goal.theta, self.direction, self.l)
    }
}

/// The checks [`plan`] makes of its inputs; past them, a centre-mode plan always succeeds.
pub fn check_inputs(start: &Pose, goal: &Pose, tau: f64, l: f64) -> Result<(), PlanError> {
    if !start.is_finite() {
        return Err(PlanError::NotFinite("start pose"));
    }
    if !goal.is_finite() {
        return Err(PlanError::NotFinite("goal pose"));
    }
    if !(tau.is_finite() && tau > 0.0) {
        return Err(PlanError::BadHorizon(tau));
    }
    if !(l.is_finite() && l > 0.0) {
        return Err(PlanError::BadOffset(l));
    }
    Ok(())
}

/// Plans a reference from `start` to `goal` over `tau` with virtual point offset `l`.
///
/// In `paper` mode the virtual point is driven to the goal *position* (z^f = goal, as in the
/// paper's Definition 2.1); in `centre` mode the robot centre is driven to it and z^f lies l
/// ahead (or behind) along the goal heading.
pub fn plan(
    start: &Pose,
    goal: &Pose,
    tau: f64,
    l: f64,
    mode: ReferenceMode,
    limits: &PlanLimits,
) -> Result<Plan, PlanError> {
    check_inputs(start, goal, tau, l)?;
    let theta_f = crate::angle::wrap_2pi(goal.theta);
    match mode {
        ReferenceMode::Paper => {
            let p = algorithm1::plan(start, goal.position(), theta_f, tau, l).ok_or(PlanError::NoPlan)?;
            let segs = match p.escape {
                Some(line) => [Some(Segment::Line(line)), Some(Segment::Parabola(p.choice.parabola))],
                None => [Some(Segment::Parabola(p.choice.parabola)), None],
            };
            Ok(Plan {
                mode,
                direction: p.choice.direction,
                trajectory: Trajectory::Parabola(p.choice.parabola.kind),
                escaped_axis: p.escape.is_some(),
                goal: *goal,
                goal_point: goal.position(),
                tau,
                l,
                segments: segs,
            })
        }
        ReferenceMode::Centre => {
            let law = CosineLaw { t0: 0.0, horizon: tau };
            let (segments, direction, trajectory) = match centre_path::plan(start, goal, tau, l, limits) {
                centre_path::CentrePlan::Path { turn, path, direction } => {
                    let q = Segment::Quintic(path);
                    let segs = match turn {
                        Some(tn) => {
                            let law = CosineLaw { t0: 0.0, horizon: tn.duration };
                            let r = Rotation { centre: start.position(), phi0: tn.from, phi1: tn.to, l, law };
                            [Some(Segment::Rotation(r)), Some(q)]
                        }
                        None => [Some(q), None],
                    };
                    (segs, direction, Trajectory::Quintic)
                }
                centre_path::CentrePlan::Rotate { from, to } => (
                    [
                        Some(Segment::Rotation(Rotation { centre: start.position(), phi0: from, phi1: to, l, law })),
                        None,
                    ],
                    Direction::Forward,
                    Trajectory::Rotate,
                ),
            };
            Ok(Plan {
                mode,
                direction,
                trajectory,
                escaped_axis: false,
                goal: *goal,
                goal_point: virtual_point(goal, direction, l),
                tau,
                l,
                segments,
            })
        }
    }
}
