//! The physical range of every number a user can configure: task config fields, reset options,
//! scenario files and disturbance models are all checked against these, so nothing validation
//! accepts can overflow a random draw, make a result non-finite or cost a step without bound.
//!
//! The ranges are generous (a robot of the paper moves at 1 m/s, for 30 s, against d = 0.1);
//! they exist to keep every derived quantity finite, not to police experiments.
//!
//! | quantity | range | unit |
//! |---|---|---|
//! | tau (horizon) | (0, [`MAX_TAU`]] | s |
//! | control period | [[`MIN_CONTROL_PERIOD`], [`MAX_CONTROL_PERIOD`]], and <= tau | s |
//! | l (virtual point offset) | (0, [`MAX_L`]] | m |
//! | v_max, w_max | (0, [`MAX_SPEED`]] | m/s, rad/s |
//! | start and goal coordinates | abs <= [`MAX_POSITION`] | m |
//! | start and goal headings | abs <= [`MAX_HEADING_DEG`] | deg |
//! | start_half_width, goal_half_width | [0, [`MAX_HALF_WIDTH`]] | m |
//! | arena_radius | (0, [`MAX_ARENA_RADIUS`]] | m |
//! | disturbance d, offsets, random bounds, sinusoid amplitudes | abs <= [`MAX_DISTURBANCE`] | m/s, rad/s |
//! | sinusoid frequency | [0, [`MAX_FREQUENCY_HZ`]] | Hz |
//! | sinusoid phase | abs <= [`MAX_PHASE`] | rad |
//! | sinusoid terms | at most [`MAX_SINUSOID_TERMS`] | 1 |
//! | pose noise std | [0, [`MAX_POSITION_STD`]] m, [0, [`MAX_HEADING_STD`]] rad | |
//! | reward weights | abs <= [`MAX_REWARD_WEIGHT`] | 1 |
//! | success.position_m | [0, [`MAX_POSITION`]] | m |
//!
//! The server adds a size limit per request (`wmr_server::wire::codec::MAX_MESSAGE_BYTES`).

/// Longest horizon tau, s.
pub const MAX_TAU: f64 = 3600.0;
/// Shortest control period, s.
pub const MIN_CONTROL_PERIOD: f64 = 1e-4;
/// Longest control period, s.
pub const MAX_CONTROL_PERIOD: f64 = 1.0;
/// Largest virtual point offset l, m.
pub const MAX_L: f64 = 10.0;
/// Largest velocity limit v_max (m/s) or w_max (rad/s).
pub const MAX_SPEED: f64 = 100.0;
/// Largest |coordinate| of a start or goal position, m.
pub const MAX_POSITION: f64 = 10_000.0;
/// Largest |heading| of a start or goal pose, degrees.
pub const MAX_HEADING_DEG: f64 = 3600.0;
/// Largest start or goal half width, m (so start = goal + offset stays within [`MAX_POSITION`]).
pub const MAX_HALF_WIDTH: f64 = 1000.0;
/// Largest arena radius, m.
pub const MAX_ARENA_RADIUS: f64 = 10_000.0;
/// Largest |disturbance| component, offset, random bound or sinusoid amplitude (m/s, rad/s).
pub const MAX_DISTURBANCE: f64 = 100.0;
/// Largest sinusoid frequency, Hz.
pub const MAX_FREQUENCY_HZ: f64 = 1000.0;
/// Largest |sinusoid phase|, rad.
pub const MAX_PHASE: f64 = 1000.0;
/// Most sinusoid terms in one disturbance: each costs 16 `sin` per env step (4 RK4 substeps of
/// 4 stages), so this caps a step at ~256 of them, over ten times the cost of a step under a constant d
/// (`docs/reliability.md` has the figure); without a cap, 100k terms would make one env-step cost
/// milliseconds.
pub const MAX_SINUSOID_TERMS: usize = 16;
/// Largest position noise standard deviation, m.
pub const MAX_POSITION_STD: f64 = 100.0;
/// Largest heading noise standard deviation, rad.
pub const MAX_HEADING_STD: f64 = 10.0;
/// Largest |reward weight|.
pub const MAX_REWARD_WEIGHT: f64 = 1e6;

/// `v` for a message: plain decimals for everyday magnitudes, scientific notation otherwise
/// (Rust's `{}` writes 1e308 with 309 digits).
pub fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e7).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `Ok` when `v` is finite and in `[lo, hi]`; else a message naming `what`, the range and `v`.
/// `what` is formatted only for the message (callers pass `format_args!`: every reset checks
/// its scenario, and building each name up front was a sixth of a reset's time).
pub fn check_range(what: impl std::fmt::Display, v: f64, lo: f64, hi: f64) -> Result<(), String> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(format!("{what} must be in [{}, {}] (got {})", num(lo), num(hi), num(v)))
    }
}

/// `Ok` when `v` is finite and in `(0, hi]`.
pub fn check_positive(what: impl std::fmt::Display, v: f64, hi: f64) -> Result<(), String> {
    if v.is_finite() && v > 0.0 && v <= hi {
        Ok(())
    } else {
        Err(format!("{what} must be in (0, {}] (got {})", num(hi), num(v)))
    }
}

/// `Ok` when `|v| <= hi` (and `v` is finite).
pub fn check_abs(what: impl std::fmt::Display, v: f64, hi: f64) -> Result<(), String> {
    check_range(what, v, -hi, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_refuse_non_finite_and_out_of_range_values() {
        assert!(check_range("x", 1.0, 0.0, 2.0).is_ok());
        assert!(check_range("x", f64::NAN, 0.0, 2.0).is_err());
        assert!(check_abs("x", 1e308, 1.0).unwrap_err().contains("1e308"));
        assert!(check_positive("x", 0.0, 1.0).is_err());
        assert!(check_positive("x", f64::INFINITY, f64::INFINITY).is_err());
    }

    /// Values that validation once accepted and that then panicked the server or
    /// gave non-finite results: each is refused now, naming its field.
    #[test]
    fn extreme_configs_and_options_are_refused_by_name() {
        use crate::task::{PoseEnv, ResetOptions, TaskConfig};
        for (json, field) in [
            (r#"{"start_half_width": 1e308}"#, "start_half_width"),
            (r#"{"goal_half_width": 1e308}"#, "goal_half_width"),
            (r#"{"arena_radius": 1e308}"#, "arena_radius"),
            (
                r#"{"disturbance": {"kind": "random_constant", "low": [-1e308, -1e308], "high": [1e308, 1e308]}}"#,
                "low[0]",
            ),
            (
                r#"{"disturbance": {"kind": "sinusoids", "offset": [0, 0], "terms": [{"amplitude": [1e308, 0], "frequency_hz": 1, "phase": 0}]}}"#,
                "amplitude",
            ),
            (
                r#"{"disturbance": {"kind": "sinusoids", "offset": [0, 0], "terms": [{"amplitude": [0.1, 0], "frequency_hz": 1e308, "phase": 0}]}}"#,
                "frequency_hz",
            ),
            (r#"{"tau": 1e308}"#, "tau"),
            (r#"{"control_period": 1e-300}"#, "control_period"),
            (r#"{"v_max": 1e308}"#, "v_max"),
            (r#"{"reward": {"shaping": 1e308}}"#, "reward.shaping"),
            (r#"{"noise": {"position_std": 1e308, "heading_std": 0}}"#, "position_std"),
        ] {
            let e = TaskConfig::from_json(json).unwrap_err();
            assert!(e.contains(field) && e.contains("must be in"), "{json}: {e}");
        }
        let mut env = PoseEnv::new(TaskConfig::default()).unwrap();
        let mut obs = vec![0.0; env.obs_dim()];
        for (json, field) in [
            (r#"{"start": [1e308, 0, 0]}"#, "start x"),
            (r#"{"goal": [0, -1e308, 0]}"#, "goal y"),
            (r#"{"start": [0, 0, 1e308]}"#, "start heading"),
            (r#"{"disturbance": {"kind": "random_constant", "low": [-1e308, 0], "high": [1e308, 0]}}"#, "low[0]"),
            (r#"{"disturbance": [1e308, 0]}"#, "d[0]"),
            (r#"{"tau": 1e308}"#, "tau"),
        ] {
            let o = ResetOptions::from_json(json).unwrap();
            let e = env.reset(0, &o, &mut obs).unwrap_err().to_string();
            assert!(e.contains(field) && e.contains("must be in"), "{json}: {e}");
        }
        // the paper's and the default settings are inside every range
        TaskConfig::default().validate().unwrap();
        for name in crate::scenario::PAPER_NAMES {
            crate::scenario::by_name(name).unwrap().validate().unwrap();
        }
        // at the edges of the ranges an episode runs with finite results
        let edge = TaskConfig {
            start_half_width: MAX_HALF_WIDTH,
            goal_half_width: MAX_HALF_WIDTH,
            arena_radius: MAX_ARENA_RADIUS,
            ..TaskConfig::default()
        };
        let mut env = PoseEnv::new(edge).unwrap();
        for seed in 0..4 {
            env.reset(seed, &ResetOptions::default(), &mut obs).unwrap();
            for _ in 0..20 {
                let o =
                    env.step(crate::task::Action::Baseline(crate::controller::ControllerKind::Stc), &mut obs).unwrap();
                assert!(o.reward.is_finite() && obs.iter().all(|v| v.is_finite()), "{obs:?}");
            }
            let info = env.episode_info().unwrap();
            assert!(info.start.iter().chain(&info.goal).all(|v| v.is_finite()), "{info:?}");
        }
    }
}
