//! One closed-loop episode, stepped one control period at a time: the shared core of offline
//! runs (`sim`) and of the served task (`task`), so both compute identical metrics.

use crate::controller::{ControlInput, Controller};
use crate::disturbance::PoseNoise;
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

/// State of one episode: the plan made at reset, the true robot, the measured pose the
/// controller and the observation see, and the metrics so far.
#[derive(Debug, Clone)]
pub struct Episode {
    pub plan: Plan,
    pub plant: Plant,
    /// Pose measured at the current control instant (true pose plus sensor noise).
    pub measured: Pose,
    noise: PoseNoise,
    rng: ChaCha8Rng,
    acc: MetricsAccumulator,
    /// Index of the current control instant t_k = k dt.
    pub k: usize,
    /// Control instants in [0, tau): the episode ends at k = n.
    pub n: usize,
    pub dt: f64,
    final_pose: Option<Pose>,
    /// z^d(t_k) and dz^d(t_k)/dt, evaluated once per instant (the step hot path reads it twice).
    zd: (Vector2<f64>, Vector2<f64>),
    /// Virtual point (2) of the true pose at t_k.
    z: Vector2<f64>,
}

impl Episode {
    /// Plans the reference and starts the robot at the scenario's start. `seed` drives the
    /// disturbance draw, then the sensor noise, in that order.
    pub fn new(scenario: &Scenario, mode: ReferenceMode, limits: &PlanLimits, seed: u64) -> Result<Self, PlanError> {
        let plan = plan(&scenario.start, &scenario.goal, scenario.tau, scenario.l, mode, limits)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let disturbance = scenario.disturbance.realise(&mut rng);
        let plant = Plant::new(scenario.start, disturbance);
        let mut acc = MetricsAccumulator::default();
        let zd = plan.eval(0.0);
        let z = virtual_point(&plant.pose, plan.direction, plan.l);
        acc.track(&z, &zd.0);
        let measured = scenario.noise.measure(&plant.pose, &mut rng);
        Ok(Self {
            plan,
            plant,
            measured,
            noise: scenario.noise,
            rng,
            acc,
            k: 0,
            n: step_count(scenario.tau, scenario.dt),
            dt: scenario.dt,
            final_pose: None,
            zd,
            z,
        })
    }

    /// Current time t_k.
    pub fn t(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// True once t = tau has been reached.
    pub fn done(&self) -> bool {
        self.k >= self.n
    }

    /// z^d(t_k) and dz^d(t_k)/dt.
    #[inline]
    pub fn reference(&self) -> (Vector2<f64>, Vector2<f64>) {
        self.zd
    }

    /// Virtual point (2) of the true pose at t_k.
    #[inline]
    pub fn point(&self) -> Vector2<f64> {
        self.z
    }

    /// Virtual point (2) of the measured pose at t_k (the true one when there is no noise).
    #[inline]
    pub fn measured_point(&self) -> Vector2<f64> {
        if self.noise.is_zero() {
            self.z
        } else {
            virtual_point(&self.measured, self.plan.direction, self.plan.l)
        }
    }

    /// True when the measurement is exact (no sensor noise).
    #[inline]
    pub fn exact_measurement(&self) -> bool {
        self.noise.is_zero()
    }

    /// The command a baseline controller gives at this instant from the measured pose.
    pub fn baseline_command(&self, controller: &mut Controller) -> (f64, f64) {
        let (zd, zd_dot) = self.reference();
        let input = ControlInput {
            pose: self.measured,
            direction: self.plan.direction,
            l: self.plan.l,
            zd,
            zd_dot,
            dt: self.dt,
        };
        controller.control(&input)
    }

    /// Holds the physical command (v, w) over one control period and moves to the next instant.
    /// Past tau (a settling window) the reference stays at the goal and metrics stay frozen,
    /// except the settled command.
    pub fn advance(&mut self, v: f64, w: f64) {
        self.acc.command(v, w, self.dt, self.k < self.n, self.k >= self.n);
        self.plant.step(v, w, self.dt);
        self.k += 1;
        self.zd = self.plan.eval(self.t());
        self.z = virtual_point_sc(&self.plant.pose, self.plant.heading_sc(), self.plan.direction, self.plan.l);
        if self.k <= self.n {
            self.acc.track(&self.z, &self.zd.0);
        }
        if self.k == self.n {
            self.final_pose = Some(self.plant.pose);
        }
        self.measured = self.noise.measure(&self.plant.pose, &mut self.rng);
    }

    /// Metrics as if the run ended now (used when an episode ends early, leaving the arena).
    pub fn metrics_now(&self) -> RunMetrics {
        self.acc.finish(&self.plant.pose, &self.plan)
    }

    /// Metrics of the run, once tau has been reached.
    pub fn metrics(&self) -> Option<RunMetrics> {
        self.final_pose.map(|p| self.acc.finish(&p, &self.plan))
    }
}
