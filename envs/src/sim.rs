//! Closed-loop runs: a scenario, a reference mode and a baseline controller stepped over
//! [0, tau] at the control period, with metrics and an optional trace.

use crate::controller::{Controller, ControllerKind};
use crate::episode::Episode;
use crate::metrics::RunMetrics;
use crate::reference::{Plan, PlanError, PlanLimits, ReferenceMode};
use crate::scenario::Scenario;
use serde::Serialize;

/// One row of a run's time series: the columns of [`crate::task::STATE_COLUMNS`] (same names)
/// and the applied command.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TraceRow {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// The virtual point z (2), world frame.
    pub z_x: f64,
    pub z_y: f64,
    /// The reference z^d.
    pub zd_x: f64,
    pub zd_y: f64,
    pub v: f64,
    pub w: f64,
}

/// Result of one run.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    pub plan: Plan,
    pub controller: ControllerKind,
    pub metrics: RunMetrics,
    pub trace: Option<Vec<TraceRow>>,
}

/// Options of a run beyond the scenario.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub mode: ReferenceMode,
    pub limits: PlanLimits,
    /// Seed for the disturbance draw and the sensor noise.
    pub seed: u64,
    pub record_trace: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self { mode: ReferenceMode::Paper, limits: PlanLimits::default(), seed: 0, record_trace: false }
    }
}

pub use crate::episode::step_count;

/// Length of the settling window after tau over which the applied command is averaged, s.
pub const SETTLE_WINDOW: f64 = 1.0;

/// Runs `controller` on `scenario`: each period measures the pose, computes (v, w) from z^d(t_k),
/// dz^d(t_k) and holds it over the period while the plant integrates (1).
///
/// Final errors are taken at t = tau and the tracking MSE over the control instants of [0, tau];
/// the run then goes on for [`SETTLE_WINDOW`] with the reference held at the goal, and the
/// command averaged over that last second is the settled (v, w), which rejects d when it is -d.
pub fn run(scenario: &Scenario, mut controller: Controller, opts: &RunOptions) -> Result<RunOutcome, PlanError> {
    let mut ep = Episode::new(scenario, opts.mode, &opts.limits, opts.seed)?;
    controller.reset();
    let n_total = ep.n + step_count(SETTLE_WINDOW, ep.dt);
    let mut trace = opts.record_trace.then(|| Vec::with_capacity(n_total + 1));
    while ep.k < n_total {
        let (v, w) = ep.baseline_command(&mut controller).expect("Episode::new plans");
        if let Some(tr) = trace.as_mut() {
            tr.push(row(&ep, v, w));
        }
        ep.advance(v, w);
    }
    if let Some(tr) = trace.as_mut() {
        tr.push(row(&ep, f64::NAN, f64::NAN));
    }
    let metrics = ep.metrics().expect("the run reached tau");
    Ok(RunOutcome { plan: ep.into_plan().expect("Episode::new plans"), controller: controller.kind(), metrics, trace })
}

fn row(ep: &Episode, v: f64, w: f64) -> TraceRow {
    let p = ep.plant.pose;
    let (z, (zd, _)) = (ep.point().expect("planned"), ep.reference().expect("planned"));
    TraceRow { t: ep.t(), x: p.x, y: p.y, theta: p.theta, z_x: z.x, z_y: z.y, zd_x: zd.x, zd_y: zd.y, v, w }
}
