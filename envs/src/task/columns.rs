//! An episode's metrics as a fixed row of `f64`s: how a step reply carries the metrics of the
//! episodes that ended in it, and the metrics reply its rows, with no encoding.

use super::EpisodeMetrics;
use crate::metrics::HorizonMetrics;

/// Number of [`METRIC_COLUMNS`].
pub const N_METRIC_COLUMNS: usize = HorizonMetrics::NAMES.len() + 5;

/// The columns of a metrics row: the horizon metrics ([`HorizonMetrics::NAMES`], in order),
/// then the episode's `steps`, `left_arena` (0 or 1), and its `reference`, `direction` and
/// `trajectory` as indices into their [`METRIC_LABELS`]. NaN stands for an absent value (None).
pub const METRIC_COLUMNS: [&str; N_METRIC_COLUMNS] = {
    let mut out = [""; N_METRIC_COLUMNS];
    let mut i = 0;
    while i < HorizonMetrics::NAMES.len() {
        out[i] = HorizonMetrics::NAMES[i];
        i += 1;
    }
    let tail = ["steps", "left_arena", "reference", "direction", "trajectory"];
    let mut j = 0;
    while j < tail.len() {
        out[i + j] = tail[j];
        j += 1;
    }
    out
};

/// The text columns of [`METRIC_COLUMNS`] and their labels, by code.
pub const METRIC_LABELS: [(&str, &[&str]); 3] = [
    ("reference", &["paper", "centre"]),
    ("direction", &["forward", "backward"]),
    ("trajectory", &["22", "24", "quintic", "rotate"]),
];

/// The code of `label` in text column `column` of [`METRIC_LABELS`]; NaN for None.
fn code(column: usize, label: Option<&str>) -> f64 {
    let Some(label) = label else { return f64::NAN };
    let labels = METRIC_LABELS[column].1;
    let i = labels.iter().position(|l| *l == label);
    debug_assert!(i.is_some(), "{label} is not a label of {}", METRIC_LABELS[column].0);
    i.map_or(f64::NAN, |i| i as f64)
}

impl EpisodeMetrics {
    /// The metrics as a row of [`METRIC_COLUMNS`], written into `out` (that many long).
    pub fn write_columns(&self, out: &mut [f64]) {
        let h = HorizonMetrics::NAMES.len();
        for (o, v) in out[..h].iter_mut().zip(self.run.values()) {
            *o = v.unwrap_or(f64::NAN);
        }
        out[h] = self.steps as f64;
        out[h + 1] = if self.left_arena { 1.0 } else { 0.0 };
        out[h + 2] = code(0, Some(&self.reference));
        out[h + 3] = code(1, self.direction.as_deref());
        out[h + 4] = code(2, self.trajectory.as_deref());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{ParabolaKind, ReferenceMode, Trajectory};
    use crate::robot::Direction;

    #[test]
    fn every_label_the_model_reports_has_a_code() {
        let names = |c: usize| METRIC_LABELS[c].1.to_vec();
        let modes: Vec<&str> = [ReferenceMode::Paper, ReferenceMode::Centre].iter().map(|m| m.name()).collect();
        assert_eq!(names(0), modes);
        assert_eq!(names(1), Direction::ALL.iter().map(|d| d.name()).collect::<Vec<_>>());
        let trajectories = [
            Trajectory::Parabola(ParabolaKind::Eq22),
            Trajectory::Parabola(ParabolaKind::Eq24),
            Trajectory::Quintic,
            Trajectory::Rotate,
        ];
        assert_eq!(names(2), trajectories.iter().map(|t| t.label()).collect::<Vec<_>>());
        for (c, (name, _)) in METRIC_LABELS.iter().enumerate() {
            assert_eq!(METRIC_COLUMNS[N_METRIC_COLUMNS - 3 + c], *name);
        }
    }
}
