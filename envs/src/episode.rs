//! One closed-loop episode, stepped one control period at a time: the shared core of offline
//! runs (`sim`) and of the served task (`task`), so both compute identical metrics.

use crate::controller::{ControlInput, Controller};
use crate::disturbance::PoseNoise;
use crate::estimator::Ekf;
use crate::metrics::{MetricsAccumulator, RunMetrics};
use crate::plant::Plant;
use crate::reference::{plan, Plan, PlanError, PlanLimits, ReferenceMode};
use crate::robot::{virtual_point, virtual_point_sc, Pose};
use crate::scenario::Scenario;
use nalgebra::Vector2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Number of control periods in a horizon.
pub fn step_count(horizon: f64, dt: f64) -> usize {
    (horizon / dt).round().max(1.0) as usize
}

/// State of one episode: the true robot, the measured pose the controller and the
/// observation see, the metrics so far, and the reference plan once it is made.
///
/// The plan is lazy: [`Episode::unplanned`] starts an episode without one and
/// [`Episode::ensure_plan`] makes it from the episode's own start, goal, tau and l whenever
/// something first needs it (an observation with reference entries, a baseline or residual
/// step, a tracking reward, a state row). The plan is a pure function of those four, so it is
/// the plan a reset would have made, and from then on the episode is bit for bit the one
/// planned at reset. What an episode that planned late cannot have is the part of the
/// tracking error before its plan: its tracking MSE is absent (see [`Episode::ensure_plan`]).
#[derive(Debug, Clone)]
pub struct Episode {
    /// The reference, once planned (None until [`Episode::ensure_plan`]).
    plan: Option<Plan>,
    /// Reference construction the plan uses.
    pub mode: ReferenceMode,
    /// Start pose (what the plan starts from, whenever it is made).
    pub start: Pose,
    /// Goal pose of the task.
    pub goal: Pose,
    /// Horizon tau, s.
    pub tau: f64,
    /// Virtual point offset l, m.
    pub l: f64,
    pub plant: Plant,
    /// Pose measured at the current control instant (true pose plus sensor noise).
    pub measured: Pose,
    noise: PoseNoise,
    rng: ChaCha8Rng,
    acc: MetricsAccumulator,
    /// True when the tracking error has been accumulated from t = 0 (planned before the first
    /// step): only then is the tracking MSE defined.
    tracked_from_start: bool,
    /// Index of the current control instant t_k = k dt.
    pub k: usize,
    /// Control instants in [0, tau): the episode ends at k = n.
    pub n: usize,
    pub dt: f64,
    final_pose: Option<Pose>,
    /// z^d(t_k) and dz^d(t_k)/dt, evaluated once per instant (the step hot path reads it
    /// twice); meaningful only with a plan.
    zd: (Vector2<f64>, Vector2<f64>),
    /// Virtual point (2) of the true pose at t_k; meaningful only with a plan (its side of
    /// the robot is the plan's direction).
    z: Vector2<f64>,
    /// The estimator of pose and d, if one runs (see [`Episode::attach_estimator`]); boxed, so
    /// that an episode without one stays as small as before in a batch of thousands.
    estimator: Option<Box<Ekf>>,
    /// The baselines subtract the estimated d from their command (needs an estimator).
    feedforward: bool,
}

impl Episode {
    /// Plans the reference and starts the robot at the scenario's start. `seed` drives the
    /// disturbance draw, then the sensor noise, in that order.
    pub fn new(scenario: &Scenario, mode: ReferenceMode, limits: &PlanLimits, seed: u64) -> Result<Self, PlanError> {
        let mut ep = Self::unplanned(scenario, mode, seed);
        ep.ensure_plan(limits)?;
        Ok(ep)
    }

    /// Starts the robot at the scenario's start without planning: the same episode as
    /// [`Episode::new`] (same disturbance and noise draws: the plan draws nothing), with the
    /// plan left to [`Episode::ensure_plan`].
    pub fn unplanned(scenario: &Scenario, mode: ReferenceMode, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let disturbance = scenario.disturbance.realise(&mut rng);
        let plant = Plant::new(scenario.start, disturbance);
        let measured = scenario.noise.measure(&plant.pose, &mut rng);
        Self {
            plan: None,
            mode,
            start: scenario.start,
            goal: scenario.goal,
            tau: scenario.tau,
            l: scenario.l,
            plant,
            measured,
            noise: scenario.noise,
            rng,
            acc: MetricsAccumulator::default(),
            tracked_from_start: false,
            k: 0,
            n: step_count(scenario.tau, scenario.dt),
            dt: scenario.dt,
            final_pose: None,
            zd: (Vector2::zeros(), Vector2::zeros()),
            z: Vector2::zeros(),
            estimator: None,
            feedforward: false,
        }
    }

    /// Runs `ekf` (started at this instant's measurement) beside the plant from now on: the
    /// baselines then act on its pose, and with `feedforward` cancel its d; its errors enter
    /// the metrics.
    pub fn attach_estimator(&mut self, ekf: Ekf, feedforward: bool) {
        self.estimator = Some(Box::new(ekf));
        self.feedforward = feedforward;
        self.record_estimate();
    }

    /// The estimator, if one runs.
    #[inline]
    pub fn estimator(&self) -> Option<&Ekf> {
        self.estimator.as_deref()
    }

    /// The pose the baselines act on: the estimate if an estimator runs, else the measured pose.
    #[inline]
    pub fn feedback_pose(&self) -> Pose {
        self.estimator.as_deref().map_or(self.measured, Ekf::pose)
    }

    /// Accumulates the estimate's errors at this instant against the true state (within [0, tau]).
    fn record_estimate(&mut self) {
        if let Some(e) = &self.estimator {
            if self.k <= self.n {
                self.acc.estimate(
                    &e.pose(),
                    &self.plant.pose,
                    e.disturbance(),
                    self.plant.disturbance.at(self.plant.t),
                );
            }
        }
    }

    /// Makes the plan if there is none yet (a no-op otherwise), from the start pose whatever
    /// the current instant, and evaluates it now. Planned at t = 0 (before the first step),
    /// the tracking error is accumulated from t = 0 as [`Episode::new`] does, so the episode
    /// and all its metrics are those of one planned at reset. Planned later, the episode goes
    /// on bit for bit as one planned at reset would (the controllers only ever see the plan
    /// from their first call on, and the cached z^d(t_k), z are what that episode holds at
    /// t_k), but the tracking error of the instants before the plan was never measured: its
    /// tracking MSE is absent, not a partial mean.
    pub fn ensure_plan(&mut self, limits: &PlanLimits) -> Result<&Plan, PlanError> {
        if self.plan.is_none() {
            let plan = plan(&self.start, &self.goal, self.tau, self.l, self.mode, limits)?;
            // z^d(t_k) (5), and z (2) from the plant's sine and cosine, as the planned episode
            // holds it (at t = 0 they are the start heading's own `sin_cos`)
            self.zd = plan.eval(self.t());
            self.z = virtual_point_sc(&self.plant.pose, self.plant.heading_sc(), plan.direction, plan.l);
            if self.k == 0 {
                self.acc.track(&self.z, &self.zd.0);
                self.tracked_from_start = true;
            }
            self.plan = Some(plan);
        }
        Ok(self.plan.as_ref().expect("just planned"))
    }

    /// The plan, once made (see [`Episode::ensure_plan`]).
    #[inline]
    pub fn plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// The plan, consumed (None if never planned).
    pub fn into_plan(self) -> Option<Plan> {
        self.plan
    }

    /// Current time t_k.
    pub fn t(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// True once t = tau has been reached.
    pub fn done(&self) -> bool {
        self.k >= self.n
    }

    /// z^d(t_k) and dz^d(t_k)/dt (5), None without a plan.
    #[inline]
    pub fn reference(&self) -> Option<(Vector2<f64>, Vector2<f64>)> {
        self.plan.as_ref().map(|_| self.zd)
    }

    /// Virtual point (2) of the true pose at t_k, None without a plan (the point's side of
    /// the robot is the plan's direction).
    #[inline]
    pub fn point(&self) -> Option<Vector2<f64>> {
        self.plan.as_ref().map(|_| self.z)
    }

    /// Virtual point (2) of the measured pose at t_k (the true one when there is no noise),
    /// None without a plan.
    #[inline]
    pub fn measured_point(&self) -> Option<Vector2<f64>> {
        let plan = self.plan.as_ref()?;
        Some(if self.noise.is_zero() { self.z } else { virtual_point(&self.measured, plan.direction, plan.l) })
    }

    /// Virtual point (2) of the pose the baselines act on ([`Episode::feedback_pose`]), None
    /// without a plan.
    #[inline]
    pub fn feedback_point(&self) -> Option<Vector2<f64>> {
        let plan = self.plan.as_ref()?;
        Some(match &self.estimator {
            Some(e) => virtual_point(&e.pose(), plan.direction, plan.l),
            None => self.measured_point().expect("planned"),
        })
    }

    /// True when the measurement is exact (no sensor noise).
    #[inline]
    pub fn exact_measurement(&self) -> bool {
        self.noise.is_zero()
    }

    /// The command a baseline controller gives at this instant from the measured pose (the
    /// estimated one, and minus the estimated d with feed-forward, if an estimator runs); None
    /// without a plan (plan first: [`Episode::ensure_plan`]).
    pub fn baseline_command(&self, controller: &mut Controller) -> Option<(f64, f64)> {
        let plan = self.plan.as_ref()?;
        let (zd, zd_dot) = self.zd;
        let feedforward = match (&self.estimator, self.feedforward) {
            (Some(e), true) => Vector2::from(e.disturbance()),
            _ => Vector2::zeros(),
        };
        let pose = self.feedback_pose();
        let input = ControlInput { pose, direction: plan.direction, l: plan.l, zd, zd_dot, dt: self.dt, feedforward };
        Some(controller.control(&input))
    }

    /// Holds the physical command (v, w) over one control period and moves to the next instant.
    /// Past tau (a settling window) the reference stays at the goal and metrics stay frozen,
    /// except the settled command. Without a plan the reference is not evaluated and the
    /// tracking error not measured (nothing reads them).
    pub fn advance(&mut self, v: f64, w: f64) {
        self.acc.command(v, w, self.dt, self.k < self.n, self.k >= self.n);
        self.plant.step(v, w, self.dt);
        self.k += 1;
        if let Some(plan) = &self.plan {
            self.zd = plan.eval(self.t()); // (5)
            self.z = virtual_point_sc(&self.plant.pose, self.plant.heading_sc(), plan.direction, plan.l); // (2)
            if self.tracked_from_start && self.k <= self.n {
                self.acc.track(&self.z, &self.zd.0);
            }
        }
        if self.k == self.n {
            self.final_pose = Some(self.plant.pose);
        }
        self.measured = self.noise.measure(&self.plant.pose, &mut self.rng);
        if let Some(e) = self.estimator.as_mut() {
            e.step(v, w, &self.measured);
            self.record_estimate();
        }
    }

    /// Metrics as if the run ended now (used when an episode ends early, leaving the arena).
    pub fn metrics_now(&self) -> RunMetrics {
        self.finish(&self.plant.pose)
    }

    /// Metrics of the run, once tau has been reached.
    pub fn metrics(&self) -> Option<RunMetrics> {
        self.final_pose.map(|p| self.finish(&p))
    }

    /// The metrics from the true pose at the end: those of the plan only with a plan, the
    /// tracking MSE only when tracked from t = 0.
    fn finish(&self, final_pose: &Pose) -> RunMetrics {
        self.acc.finish(final_pose, &self.goal, self.plan.as_ref(), self.tracked_from_start)
    }
}
