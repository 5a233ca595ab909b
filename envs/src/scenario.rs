//! Scenarios: the paper's eight experiments of Sec. V by name, and user scenarios from JSON.

use crate::disturbance::{DisturbanceModel, PoseNoise, PAPER_DISTURBANCE};
use crate::robot::Pose;
use serde::{Deserialize, Serialize};

/// The paper's virtual point offset l (Sec. V), m.
pub const PAPER_L: f64 = 0.1;
/// The paper's horizon tau (Sec. V), s.
pub const PAPER_TAU: f64 = 30.0;
/// The paper's control period (Sec. V), s.
pub const PAPER_DT: f64 = 0.005;

/// One closed-loop experiment: start and goal poses of the robot, horizon and disturbance.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: String,
    pub start: Pose,
    pub goal: Pose,
    pub tau: f64,
    pub dt: f64,
    pub l: f64,
    pub disturbance: DisturbanceModel,
    pub noise: PoseNoise,
}

impl Scenario {
    /// A scenario with the paper's tau, dt, l and d.
    pub fn with_paper_defaults(name: &str, start: Pose, goal: Pose) -> Self {
        Self {
            name: name.to_string(),
            start,
            goal,
            tau: PAPER_TAU,
            dt: PAPER_DT,
            l: PAPER_L,
            disturbance: DisturbanceModel::Constant { d: PAPER_DISTURBANCE },
            noise: PoseNoise::default(),
        }
    }

    /// Checks every field against its physical range ([`crate::limits`]); the message names
    /// the scenario and the field.
    pub fn validate(&self) -> Result<(), String> {
        self.check().map_err(|e| format!("scenario '{}': {e}", self.name))
    }

    fn check(&self) -> Result<(), String> {
        use crate::limits::{self as lim, check_abs, check_positive, check_range};
        for (what, p) in [("start", &self.start), ("goal", &self.goal)] {
            check_abs(format_args!("{what} x"), p.x, lim::MAX_POSITION)?;
            check_abs(format_args!("{what} y"), p.y, lim::MAX_POSITION)?;
            check_abs(format_args!("{what} heading (rad)"), p.theta, lim::MAX_HEADING_DEG.to_radians())?;
        }
        check_positive("tau", self.tau, lim::MAX_TAU)?;
        check_range("dt (control period)", self.dt, lim::MIN_CONTROL_PERIOD, lim::MAX_CONTROL_PERIOD)?;
        if self.dt > self.tau {
            return Err(format!("dt (control period) {} must be <= tau {}", self.dt, self.tau));
        }
        check_positive("l", self.l, lim::MAX_L)?;
        self.disturbance.validate()?;
        self.noise.validate()
    }
}

fn deg(x: f64, y: f64, th: f64) -> Pose {
    Pose::new(x, y, th.to_radians())
}

/// Names of the paper's eight cases, in the order of Figs. 4 and 7.
pub const PAPER_NAMES: [&str; 8] =
    ["fig4-theta0", "fig4-theta150", "fig4-theta220", "fig4-theta315", "fig7-p1", "fig7-p2", "fig7-p3", "fig7-p4"];

/// Final orientation errors the paper reports for its eight cases (Sec. V), degrees, by name.
pub fn paper_reported_error_deg(name: &str) -> Option<f64> {
    let i = PAPER_NAMES.iter().position(|n| *n == name)?;
    Some([2.0, 5.0, 0.4, 6.7, 2.6, 1.0, 7.4, 8.7][i])
}

/// Direction of motion the paper states for each case (Sec. V).
pub fn paper_stated_direction(name: &str) -> Option<crate::robot::Direction> {
    use crate::robot::Direction::*;
    let i = PAPER_NAMES.iter().position(|n| *n == name)?;
    Some([Backward, Forward, Forward, Forward, Backward, Backward, Forward, Forward][i])
}

/// One of the paper's cases by name: Fig. 4 (start (3 m, 2 m, 180 deg), four goal headings) and
/// Fig. 7 (four starts, goal heading 90 deg), all to the origin with d = (0.1, -0.1).
pub fn paper(name: &str) -> Option<Scenario> {
    let fig4 = deg(3.0, 2.0, 180.0);
    let (start, goal) = match name {
        "fig4-theta0" => (fig4, deg(0.0, 0.0, 0.0)),
        "fig4-theta150" => (fig4, deg(0.0, 0.0, 150.0)),
        "fig4-theta220" => (fig4, deg(0.0, 0.0, 220.0)),
        "fig4-theta315" => (fig4, deg(0.0, 0.0, 315.0)),
        "fig7-p1" => (deg(2.0, 3.0, 180.0), deg(0.0, 0.0, 90.0)),
        "fig7-p2" => (deg(-1.0, 4.0, 270.0), deg(0.0, 0.0, 90.0)),
        "fig7-p3" => (deg(-4.5, -3.0, 90.0), deg(0.0, 0.0, 90.0)),
        "fig7-p4" => (deg(2.5, -2.0, 90.0), deg(0.0, 0.0, 90.0)),
        _ => return None,
    };
    Some(Scenario::with_paper_defaults(name, start, goal))
}

/// The paper suite: all eight cases.
pub fn paper_suite() -> Vec<Scenario> {
    PAPER_NAMES.iter().map(|n| paper(n).expect("known name")).collect()
}

/// Looks a scenario up by name, with an error that lists the known names.
pub fn by_name(name: &str) -> Result<Scenario, String> {
    paper(name).ok_or_else(|| format!("unknown scenario '{name}' (known: {})", PAPER_NAMES.join(", ")))
}

/// Seeded random scenarios for the goal at the origin: start position uniform in
/// [-half_width, half_width]^2, start heading uniform in [-pi, pi), goal heading uniform in
/// [0, 2pi); the paper's tau, dt, l and d. The same (n, seed) always gives the same suite.
pub fn random_suite(n: usize, seed: u64, half_width: f64) -> Vec<Scenario> {
    use rand::{Rng, SeedableRng};
    use std::f64::consts::PI;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let start = Pose::new(
                rng.gen_range(-half_width..half_width),
                rng.gen_range(-half_width..half_width),
                rng.gen_range(-PI..PI),
            );
            let goal = Pose::new(0.0, 0.0, rng.gen_range(0.0..2.0 * PI));
            Scenario::with_paper_defaults(&format!("random-{seed}-{i}"), start, goal)
        })
        .collect()
}

/// One entry of a scenario file; missing fields take the paper's defaults.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    pub name: String,
    /// [x m, y m, theta deg] of the robot centre.
    pub start: [f64; 3],
    /// [x m, y m, theta deg]; default the origin with heading 0.
    #[serde(default)]
    pub goal: Option<[f64; 3]>,
    #[serde(default)]
    pub tau: Option<f64>,
    /// Constant [d1, d2]; default the paper's (0.1, -0.1).
    #[serde(default)]
    pub disturbance: Option<[f64; 2]>,
    #[serde(default)]
    pub disturbance_model: Option<DisturbanceModel>,
    #[serde(default)]
    pub dt: Option<f64>,
    #[serde(default)]
    pub l: Option<f64>,
    #[serde(default)]
    pub noise: Option<PoseNoise>,
}

/// A scenario file: `{"scenarios": [ScenarioSpec, ...]}`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    pub scenarios: Vec<ScenarioSpec>,
}

impl ScenarioSpec {
    /// The scenario this entry describes, validated.
    pub fn to_scenario(&self) -> Result<Scenario, String> {
        let g = self.goal.unwrap_or([0.0, 0.0, 0.0]);
        let mut s = Scenario::with_paper_defaults(
            &self.name,
            deg(self.start[0], self.start[1], self.start[2]),
            deg(g[0], g[1], g[2]),
        );
        if let Some(t) = self.tau {
            s.tau = t;
        }
        if let Some(dt) = self.dt {
            s.dt = dt;
        }
        if let Some(l) = self.l {
            s.l = l;
        }
        if self.disturbance.is_some() && self.disturbance_model.is_some() {
            return Err(format!(
                "scenario '{}': give either 'disturbance' or 'disturbance_model', not both",
                self.name
            ));
        }
        if let Some(d) = self.disturbance {
            s.disturbance = DisturbanceModel::Constant { d };
        }
        if let Some(m) = &self.disturbance_model {
            s.disturbance = m.clone();
        }
        if let Some(n) = self.noise {
            s.noise = n;
        }
        s.validate()?;
        Ok(s)
    }
}

/// Parses a scenario file's text; errors carry serde's line and column or the bad field.
pub fn parse_file(text: &str) -> Result<Vec<Scenario>, String> {
    let f: ScenarioFile = serde_json::from_str(text).map_err(|e| format!("invalid scenario file: {e}"))?;
    if f.scenarios.is_empty() {
        return Err("invalid scenario file: 'scenarios' is empty".into());
    }
    f.scenarios.iter().map(|s| s.to_scenario()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_cases_by_name() {
        assert_eq!(paper_suite().len(), 8);
        let s = by_name("fig7-p3").unwrap();
        assert_eq!((s.start.x, s.start.y), (-4.5, -3.0));
        assert!((s.goal.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(by_name("fig9").unwrap_err().contains("fig4-theta0"));
    }

    #[test]
    fn file_defaults_and_errors() {
        let s = parse_file(r#"{"scenarios": [{"name": "a", "start": [1, 2, 90]}, {"name": "b", "start": [1, 2, 0], "goal": [1, 1, 45], "tau": 10, "disturbance": [0, 0]}]}"#).unwrap();
        assert_eq!(s[0].tau, 30.0);
        assert_eq!(s[0].disturbance, DisturbanceModel::Constant { d: [0.1, -0.1] });
        assert_eq!(s[1].goal.y, 1.0);
        assert_eq!(s[1].tau, 10.0);
        let e = parse_file(r#"{"scenarios": [{"name": "a", "start": [1, 2, 90], "tua": 3}]}"#).unwrap_err();
        assert!(e.contains("tua"), "{e}");
        let e = parse_file(r#"{"scenarios": [{"name": "a", "start": [1, 2]}]}"#).unwrap_err();
        assert!(e.contains("invalid scenario file"), "{e}");
        let e = parse_file(r#"{"scenarios": [{"name": "neg", "start": [1, 2, 0], "tau": -1}]}"#).unwrap_err();
        assert!(e.contains("neg") && e.contains("tau"), "{e}");
        assert!(parse_file("not json").is_err());
    }
}
