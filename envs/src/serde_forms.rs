//! Two serde forms for the enums whose human form needs a self-describing format (a `kind` tag
//! inside the object, or no tag at all): JSON files and Python dicts read and write that form,
//! binary formats (bincode, the server's wire) a plain externally tagged twin they can decode.

/// Implements `Serialize` and `Deserialize` for `$ty`: its own `#[serde(remote = "Self")]`
/// derive in human-readable formats, `$plain` (a `#[serde(remote = "...")]` twin without tag
/// attributes) in the others.
macro_rules! human_or_plain {
    ($ty:ty, $plain:ty) => {
        impl serde::Serialize for $ty {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                if s.is_human_readable() {
                    <$ty>::serialize(self, s)
                } else {
                    <$plain>::serialize(self, s)
                }
            }
        }

        impl<'de> serde::Deserialize<'de> for $ty {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                if d.is_human_readable() {
                    <$ty>::deserialize(d)
                } else {
                    <$plain>::deserialize(d)
                }
            }
        }
    };
}

pub(crate) use human_or_plain;

#[cfg(test)]
mod tests {
    use crate::disturbance::{DisturbanceModel, Sinusoid};
    use crate::task::{space_spec, DisturbanceOption, ResetOptions, TaskConfig};
    use serde::de::DeserializeOwned;
    use serde::Serialize;

    fn binary_round_trip<T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug>(v: &T) {
        let cfg = bincode::config::standard();
        let bytes = bincode::serde::encode_to_vec(v, cfg).expect("encodes");
        let (back, used): (T, usize) = bincode::serde::decode_from_slice(&bytes, cfg).expect("decodes");
        assert_eq!((&back, used), (v, bytes.len()));
    }

    fn sinusoids() -> DisturbanceModel {
        let term = Sinusoid { amplitude: [0.01, -0.02], frequency_hz: 0.5, phase: 0.25 };
        DisturbanceModel::Sinusoids { offset: [0.1, -0.1], terms: vec![term; 3] }
    }

    #[test]
    fn configs_and_options_cross_a_binary_format_whole() {
        let mut cfg = TaskConfig { disturbance: sinusoids(), ..TaskConfig::default() };
        binary_round_trip(&cfg);
        cfg.disturbance = DisturbanceModel::RandomConstant { low: [-0.1, -0.2], high: [0.1, 0.2] };
        binary_round_trip(&cfg);
        binary_round_trip(&space_spec(&cfg));
        for d in [DisturbanceOption::Constant([0.3, -0.4]), DisturbanceOption::Model(sinusoids())] {
            let o = ResetOptions { scenario: Some("fig4-theta0".into()), disturbance: Some(d), ..Default::default() };
            binary_round_trip(&o);
        }
    }

    #[test]
    fn the_human_form_keeps_its_tags() {
        let j = serde_json::to_value(DisturbanceOption::Model(sinusoids())).unwrap();
        assert_eq!(j["kind"], "sinusoids", "{j}");
        let c: DisturbanceOption = serde_json::from_str("[0.5, 0.25]").unwrap();
        assert_eq!(c, DisturbanceOption::Constant([0.5, 0.25]));
        let m: DisturbanceModel = serde_json::from_str(r#"{"kind": "constant", "d": [1, 2]}"#).unwrap();
        assert_eq!(m, DisturbanceModel::Constant { d: [1.0, 2.0] });
        let e = serde_json::from_str::<DisturbanceModel>(r#"{"kind": "constant", "d": [1, 2], "x": 0}"#);
        assert!(e.unwrap_err().to_string().contains("unknown field `x`"));
    }
}
