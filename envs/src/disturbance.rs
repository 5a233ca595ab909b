//! Disturbance models for the matched input disturbance d of (1), and sensor noise on the pose.

use crate::limits;
use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// One sinusoidal component a * sin(2 pi f t + phase) of a time-varying disturbance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sinusoid {
    pub amplitude: [f64; 2],
    pub frequency_hz: f64,
    pub phase: f64,
}

/// How the disturbance d = (d1 on v, d2 on w) of (1) evolves. Resolved per episode into a
/// [`Disturbance`] with [`DisturbanceModel::realise`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DisturbanceModel {
    /// Constant d, as in the paper (Sec. V: d = (0.1, -0.1)).
    Constant { d: [f64; 2] },
    /// Constant offset plus a sum of sinusoids (a time-varying d, future work 2 of the paper).
    Sinusoids { offset: [f64; 2], terms: Vec<Sinusoid> },
    /// A constant d drawn uniformly per episode from [low, high] (componentwise), from the seed.
    RandomConstant { low: [f64; 2], high: [f64; 2] },
    /// A time-varying d drawn per episode: an offset uniform in [low, high], plus `terms`
    /// sinusoids, each with amplitudes uniform in [-amplitude, amplitude] (componentwise), a
    /// frequency uniform in [frequency_hz[0], frequency_hz[1]] and a phase uniform in [0, 2 pi).
    RandomSinusoids { low: [f64; 2], high: [f64; 2], terms: usize, amplitude: [f64; 2], frequency_hz: [f64; 2] },
}

/// [`DisturbanceModel`] in binary formats: externally tagged, as they need.
#[derive(Serialize, Deserialize)]
#[serde(remote = "DisturbanceModel")]
enum PlainModel {
    Constant { d: [f64; 2] },
    Sinusoids { offset: [f64; 2], terms: Vec<Sinusoid> },
    RandomConstant { low: [f64; 2], high: [f64; 2] },
    RandomSinusoids { low: [f64; 2], high: [f64; 2], terms: usize, amplitude: [f64; 2], frequency_hz: [f64; 2] },
}

crate::serde_forms::human_or_plain!(DisturbanceModel, PlainModel);

/// Most sinusoid terms a disturbance model may have (the per-step cost grows with them).
pub use crate::limits::MAX_SINUSOID_TERMS;

impl Default for DisturbanceModel {
    fn default() -> Self {
        DisturbanceModel::Constant { d: PAPER_DISTURBANCE }
    }
}

/// The paper's disturbance, Sec. V: d1 = 0.1 m/s on v, d2 = -0.1 rad/s on w.
pub const PAPER_DISTURBANCE: [f64; 2] = [0.1, -0.1];

/// A disturbance realisation for one episode: d(t) in physical units (m/s, rad/s).
#[derive(Debug, Clone, PartialEq)]
pub enum Disturbance {
    Constant([f64; 2]),
    Sinusoids { offset: [f64; 2], terms: Vec<Sinusoid> },
}

impl DisturbanceModel {
    /// Draws this episode's realisation (only `RandomConstant` consumes randomness).
    pub fn realise<R: Rng>(&self, rng: &mut R) -> Disturbance {
        match self {
            DisturbanceModel::Constant { d } => Disturbance::Constant(*d),
            DisturbanceModel::Sinusoids { offset, terms } => {
                Disturbance::Sinusoids { offset: *offset, terms: terms.clone() }
            }
            DisturbanceModel::RandomConstant { low, high } => Disturbance::Constant(uniform2(rng, low, high)),
            DisturbanceModel::RandomSinusoids { low, high, terms, amplitude, frequency_hz } => {
                let offset = uniform2(rng, low, high);
                let neg = [-amplitude[0], -amplitude[1]];
                let terms = (0..*terms)
                    .map(|_| Sinusoid {
                        amplitude: uniform2(rng, &neg, amplitude),
                        frequency_hz: uniform(rng, frequency_hz[0], frequency_hz[1]),
                        phase: uniform(rng, 0.0, 2.0 * std::f64::consts::PI),
                    })
                    .collect();
                Disturbance::Sinusoids { offset, terms }
            }
        }
    }

    /// Checks that every number is within its physical range ([`crate::limits`]), that random
    /// ranges are ordered and that there are at most [`limits::MAX_SINUSOID_TERMS`] terms;
    /// names the offending field.
    pub fn validate(&self) -> Result<(), String> {
        let pair = |what: &dyn std::fmt::Display, v: &[f64; 2]| -> Result<(), String> {
            for (i, x) in v.iter().enumerate() {
                limits::check_abs(format_args!("disturbance {what}[{i}]"), *x, limits::MAX_DISTURBANCE)?;
            }
            Ok(())
        };
        match self {
            DisturbanceModel::Constant { d } => pair(&"d", d),
            DisturbanceModel::Sinusoids { offset, terms } => {
                pair(&"offset", offset)?;
                if terms.len() > limits::MAX_SINUSOID_TERMS {
                    return Err(format!(
                        "disturbance has {} sinusoid terms, at most {} are allowed",
                        terms.len(),
                        limits::MAX_SINUSOID_TERMS
                    ));
                }
                for (i, t) in terms.iter().enumerate() {
                    pair(&format_args!("term {i} amplitude"), &t.amplitude)?;
                    limits::check_range(
                        format_args!("disturbance term {i} frequency_hz"),
                        t.frequency_hz,
                        0.0,
                        limits::MAX_FREQUENCY_HZ,
                    )?;
                    limits::check_abs(format_args!("disturbance term {i} phase"), t.phase, limits::MAX_PHASE)?;
                }
                Ok(())
            }
            DisturbanceModel::RandomConstant { low, high } => ordered(low, high),
            DisturbanceModel::RandomSinusoids { low, high, terms, amplitude, frequency_hz } => {
                ordered(low, high)?;
                if *terms > MAX_SINUSOID_TERMS {
                    return Err(format!("disturbance terms must be at most {MAX_SINUSOID_TERMS} (got {terms})"));
                }
                for i in 0..2 {
                    limits::check_range(
                        format_args!("disturbance amplitude[{i}]"),
                        amplitude[i],
                        0.0,
                        limits::MAX_DISTURBANCE,
                    )?;
                    limits::check_range(
                        format_args!("disturbance frequency_hz[{i}]"),
                        frequency_hz[i],
                        0.0,
                        limits::MAX_FREQUENCY_HZ,
                    )?;
                }
                if frequency_hz[0] > frequency_hz[1] {
                    return Err("disturbance frequency_hz needs low <= high".into());
                }
                Ok(())
            }
        }
    }
}

fn uniform<R: Rng>(rng: &mut R, low: f64, high: f64) -> f64 {
    if high > low {
        rng.gen_range(low..=high)
    } else {
        low
    }
}

fn uniform2<R: Rng>(rng: &mut R, low: &[f64; 2], high: &[f64; 2]) -> [f64; 2] {
    [uniform(rng, low[0], high[0]), uniform(rng, low[1], high[1])]
}

fn ordered(low: &[f64; 2], high: &[f64; 2]) -> Result<(), String> {
    for (what, v) in [("low", low), ("high", high)] {
        for (i, x) in v.iter().enumerate() {
            limits::check_abs(format_args!("disturbance {what}[{i}]"), *x, limits::MAX_DISTURBANCE)?;
        }
    }
    if low[0] > high[0] || low[1] > high[1] {
        return Err("disturbance range needs low <= high".into());
    }
    Ok(())
}

impl Disturbance {
    /// d(t) of (1).
    pub fn at(&self, t: f64) -> [f64; 2] {
        match self {
            Disturbance::Constant(d) => *d,
            Disturbance::Sinusoids { offset, terms } => {
                let mut d = *offset;
                for s in terms {
                    let ph = (2.0 * std::f64::consts::PI * s.frequency_hz * t + s.phase).sin();
                    d[0] += s.amplitude[0] * ph;
                    d[1] += s.amplitude[1] * ph;
                }
                d
            }
        }
    }
    /// True when d does not change within a control period (the plant can then be integrated exactly).
    pub fn is_constant(&self) -> bool {
        match self {
            Disturbance::Constant(_) => true,
            Disturbance::Sinusoids { terms, .. } => terms.iter().all(|s| s.amplitude == [0.0, 0.0]),
        }
    }
}

/// Gaussian noise on the measured pose (standard deviations in m and rad); zero means exact.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseNoise {
    pub position_std: f64,
    pub heading_std: f64,
}

impl PoseNoise {
    /// True when the measurement is exact.
    pub fn is_zero(&self) -> bool {
        self.position_std == 0.0 && self.heading_std == 0.0
    }
    /// Adds noise to a true pose.
    pub fn measure<R: Rng>(&self, pose: &crate::robot::Pose, rng: &mut R) -> crate::robot::Pose {
        if self.is_zero() {
            return *pose;
        }
        let n = |s: f64, rng: &mut R| {
            if s > 0.0 {
                Normal::new(0.0, s).map(|d| d.sample(rng)).unwrap_or(0.0)
            } else {
                0.0
            }
        };
        crate::robot::Pose::new(
            pose.x + n(self.position_std, rng),
            pose.y + n(self.position_std, rng),
            pose.theta + n(self.heading_std, rng),
        )
    }
    /// Standard deviations must be within [0, [`limits::MAX_POSITION_STD`]] m and
    /// [0, [`limits::MAX_HEADING_STD`]] rad.
    pub fn validate(&self) -> Result<(), String> {
        limits::check_range("pose noise position_std", self.position_std, 0.0, limits::MAX_POSITION_STD)?;
        limits::check_range("pose noise heading_std", self.heading_std, 0.0, limits::MAX_HEADING_STD)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn random_constant_is_seeded_and_in_range() {
        let m = DisturbanceModel::RandomConstant { low: [-0.2, -0.3], high: [0.2, 0.1] };
        let a = m.realise(&mut ChaCha8Rng::seed_from_u64(7));
        let b = m.realise(&mut ChaCha8Rng::seed_from_u64(7));
        let c = m.realise(&mut ChaCha8Rng::seed_from_u64(8));
        assert_eq!(a, b);
        assert_ne!(a, c);
        let Disturbance::Constant(d) = a else { panic!() };
        assert!((-0.2..=0.2).contains(&d[0]) && (-0.3..=0.1).contains(&d[1]));
    }

    #[test]
    fn sinusoids_vary_and_constant_does_not() {
        let s = DisturbanceModel::Sinusoids {
            offset: [0.1, 0.0],
            terms: vec![Sinusoid { amplitude: [0.05, 0.02], frequency_hz: 0.5, phase: 0.0 }],
        }
        .realise(&mut ChaCha8Rng::seed_from_u64(0));
        assert!(!s.is_constant());
        assert!((s.at(0.5)[0] - 0.15).abs() < 1e-12);
        assert!(Disturbance::Constant([1.0, 2.0]).is_constant());
        assert!(DisturbanceModel::RandomConstant { low: [1.0, 0.0], high: [0.0, 0.0] }.validate().is_err());
    }

    #[test]
    fn random_sinusoids_are_seeded_in_range_and_validated() {
        let m = DisturbanceModel::RandomSinusoids {
            low: [-0.15, -0.15],
            high: [0.15, 0.15],
            terms: 2,
            amplitude: [0.1, 0.05],
            frequency_hz: [0.1, 1.0],
        };
        m.validate().unwrap();
        let a = m.realise(&mut ChaCha8Rng::seed_from_u64(3));
        assert_eq!(a, m.realise(&mut ChaCha8Rng::seed_from_u64(3)));
        assert_ne!(a, m.realise(&mut ChaCha8Rng::seed_from_u64(4)));
        let Disturbance::Sinusoids { offset, terms } = &a else { panic!("{a:?}") };
        assert!(offset.iter().all(|o| o.abs() <= 0.15) && terms.len() == 2);
        for t in terms {
            assert!(t.amplitude[0].abs() <= 0.1 && t.amplitude[1].abs() <= 0.05);
            assert!((0.1..=1.0).contains(&t.frequency_hz) && (0.0..2.0 * std::f64::consts::PI).contains(&t.phase));
        }
        assert!(!a.is_constant());
        let bad = |f: fn(&mut DisturbanceModel)| {
            let mut b = m.clone();
            f(&mut b);
            b.validate().unwrap_err()
        };
        let e = bad(|b| {
            if let DisturbanceModel::RandomSinusoids { terms, .. } = b {
                *terms = MAX_SINUSOID_TERMS + 1
            }
        });
        assert!(e.contains("terms"), "{e}");
        let e = bad(|b| {
            if let DisturbanceModel::RandomSinusoids { frequency_hz, .. } = b {
                *frequency_hz = [1.0, 0.5]
            }
        });
        assert!(e.contains("frequency"), "{e}");
        let e = bad(|b| {
            if let DisturbanceModel::RandomSinusoids { amplitude, .. } = b {
                amplitude[1] = -1.0
            }
        });
        assert!(e.contains("amplitude"), "{e}");
    }

    #[test]
    fn extreme_values_and_too_many_terms_are_refused_by_name() {
        let huge = DisturbanceModel::RandomConstant { low: [-1e308, 0.0], high: [1e308, 0.0] };
        assert!(huge.validate().unwrap_err().contains("low[0]"));
        let term = |a: f64, f: f64| Sinusoid { amplitude: [a, 0.0], frequency_hz: f, phase: 0.0 };
        let s = |terms: Vec<Sinusoid>| DisturbanceModel::Sinusoids { offset: [0.0, 0.0], terms };
        assert!(s(vec![term(1e308, 1.0)]).validate().unwrap_err().contains("term 0 amplitude"));
        assert!(s(vec![term(0.1, 1e308)]).validate().unwrap_err().contains("frequency_hz"));
        assert!(s(vec![term(0.1, -1.0)]).validate().is_err());
        let many = s(vec![term(0.1, 1.0); 100_000]);
        assert!(many.validate().unwrap_err().contains("100000 sinusoid terms"));
        s(vec![term(0.1, 1.0); limits::MAX_SINUSOID_TERMS]).validate().unwrap();
        assert!(DisturbanceModel::Constant { d: [f64::NAN, 0.0] }.validate().is_err());
        assert!(PoseNoise { position_std: 1e308, heading_std: 0.0 }.validate().is_err());
        let rs = DisturbanceModel::RandomSinusoids {
            low: [0.0, 0.0],
            high: [0.0, 0.0],
            terms: 1,
            amplitude: [1e308, 0.0],
            frequency_hz: [0.0, 1e308],
        };
        assert!(rs.validate().unwrap_err().contains("amplitude[0]"));
    }
}
