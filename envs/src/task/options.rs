//! Per-episode reset options: fix any part of the episode, or pick a paper scenario by name.

use crate::disturbance::{DisturbanceModel, PoseNoise};
use crate::reference::ReferenceMode;
use serde::{Deserialize, Serialize};

/// A disturbance given as a constant `[d1, d2]` or as a full model object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", untagged)]
pub enum DisturbanceOption {
    Constant([f64; 2]),
    Model(DisturbanceModel),
}

/// [`DisturbanceOption`] in binary formats: externally tagged, as they need.
#[derive(Serialize, Deserialize)]
#[serde(remote = "DisturbanceOption")]
enum PlainOption {
    Constant([f64; 2]),
    Model(DisturbanceModel),
}

crate::serde_forms::human_or_plain!(DisturbanceOption, PlainOption);

impl DisturbanceOption {
    /// The model this option stands for.
    pub fn model(&self) -> DisturbanceModel {
        match self {
            DisturbanceOption::Constant(d) => DisturbanceModel::Constant { d: *d },
            DisturbanceOption::Model(m) => m.clone(),
        }
    }
}

/// Reset options (JSON object; unknown keys are rejected by name). Fields left out are drawn or
/// taken from the session's `TaskConfig`; `scenario` first loads a paper case (start, goal,
/// tau, 5 ms period, l, d) and the other fields then override it. Every number of the
/// resulting episode is checked against its physical range (`crate::limits`): a value out of
/// range refuses the reset, naming the field.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ResetOptions {
    /// A paper case by name: fig4-theta0, fig4-theta150, fig4-theta220, fig4-theta315, fig7-p1..p4.
    pub scenario: Option<String>,
    /// Start pose of the robot centre, [x m, y m, theta deg].
    pub start: Option<[f64; 3]>,
    /// Goal pose of the robot centre, [x m, y m, theta deg].
    pub goal: Option<[f64; 3]>,
    pub disturbance: Option<DisturbanceOption>,
    pub noise: Option<PoseNoise>,
    pub tau: Option<f64>,
    pub control_period: Option<f64>,
    pub reference: Option<ReferenceMode>,
}

impl ResetOptions {
    /// Parses JSON options; `null` or an empty string mean no options.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let t = text.trim();
        if t.is_empty() || t == "null" {
            return Ok(Self::default());
        }
        serde_json::from_str(t).map_err(|e| format!("invalid reset options: {e}"))
    }
}
