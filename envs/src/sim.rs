//! Closed-loop runs: a scenario, a reference mode and a baseline controller stepped over
//! [0, tau] at the control period, with metrics and an optional trace.

use crate::controller::{ControlInput, Controller, ControllerKind};
use crate::metrics::{MetricsAccumulator, RunMetrics};
use crate::plant::Plant;
use crate::reference::{plan, Plan, PlanError, PlanLimits, ReferenceMode};
use crate::robot::virtual_point;
use crate::scenario::Scenario;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// One row of a run's time series.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TraceRow {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub z1: f64,
    pub z2: f64,
    pub zd1: f64,
    pub zd2: f64,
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
        Self {
            mode: ReferenceMode::Paper,
            limits: PlanLimits::default(),
            seed: 0,
            record_trace: false,
        }
    }
}

/// Number of control periods in [0, tau].
pub fn step_count(tau: f64, dt: f64) -> usize {
    (tau / dt).round().max(1.0) as usize
}

/// Length of the settling window after tau over which the applied command is averaged, s.
pub const SETTLE_WINDOW: f64 = 1.0;

/// Runs `controller` on `scenario`: each period measures the pose, computes (v, w) from z^d(t_k),
/// dz^d(t_k) and holds it over the period while the plant integrates (1).
///
/// Final errors are taken at t = tau and the tracking MSE over the control instants of [0, tau];
/// the run then goes on for [`SETTLE_WINDOW`] with the reference held at the goal, and the
/// command averaged over that last second is the settled (v, w), which rejects d when it is -d.
pub fn run(
    scenario: &Scenario,
    mut controller: Controller,
    opts: &RunOptions,
) -> Result<RunOutcome, PlanError> {
    let plan = plan(
        &scenario.start,
        &scenario.goal,
        scenario.tau,
        scenario.l,
        opts.mode,
        &opts.limits,
    )?;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let disturbance = scenario.disturbance.realise(&mut rng);
    let mut plant = Plant::new(scenario.start, disturbance);
    controller.reset();
    let dt = scenario.dt;
    let n = step_count(scenario.tau, dt);
    let n_total = n + step_count(SETTLE_WINDOW, dt);
    let mut acc = MetricsAccumulator::default();
    let mut trace = opts.record_trace.then(|| Vec::with_capacity(n_total + 1));
    let mut final_pose = plant.pose;
    for k in 0..=n_total {
        let t = k as f64 * dt;
        let (zd, zd_dot) = plan.eval(t);
        let z = virtual_point(&plant.pose, plan.direction, plan.l);
        if k <= n {
            acc.track(&z, &zd);
        }
        if k == n {
            final_pose = plant.pose;
        }
        let (v, w) = if k < n_total {
            let measured = scenario.noise.measure(&plant.pose, &mut rng);
            let input = ControlInput {
                pose: measured,
                direction: plan.direction,
                l: plan.l,
                zd,
                zd_dot,
                dt,
            };
            controller.control(&input)
        } else {
            (f64::NAN, f64::NAN)
        };
        if let Some(tr) = trace.as_mut() {
            let p = plant.pose;
            tr.push(TraceRow {
                t,
                x: p.x,
                y: p.y,
                theta: p.theta,
                z1: z.x,
                z2: z.y,
                zd1: zd.x,
                zd2: zd.y,
                v,
                w,
            });
        }
        if k < n_total {
            acc.command(v, w, dt, k < n, k >= n);
            plant.step(v, w, dt);
        }
    }
    let metrics = acc.finish(&final_pose, &plan);
    Ok(RunOutcome {
        plan,
        controller: controller.kind(),
        metrics,
        trace,
    })
}
