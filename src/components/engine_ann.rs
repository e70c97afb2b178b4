//! Static 2-H-1 back-propagation network for engine torque, as in the full-time ANN engine dynamic
//! model (AEDM) of the power-split bus paper: inputs engine speed and fuel rate, output brake torque.
//!
//! Layout follows MATLAB's `feedforwardnet` with `mapminmax` pre/post-processing: every input and the
//! output are mapped linearly to [-1, 1] using the training data's min/max, the hidden layer is
//! `tansig` (= tanh) and the output layer is `purelin`. Inputs outside the training range are *not*
//! clamped: the network extrapolates, which is exactly how a normal-operation-only network fails in
//! the start/stop regime, and clamping would hide that.
//!
//! File format (JSON, schema `hevfmu.engine_ann/1`):
//! ```json
//! {"schema": "hevfmu.engine_ann/1",
//!  "inputs": ["engine_speed_rad_s", "fuel_rate_kg_s"], "output": "engine_torque_n_m",
//!  "input_min": [0.0, 0.0], "input_max": [220.0, 0.012], "output_min": -150.0, "output_max": 1200.0,
//!  "w1": [[0.1, -0.2], ...], "b1": [...], "w2": [...], "b2": 0.0, "training": {...}}
//! ```
//! `w1` is H x 2 (row h holds the weights from speed and fuel into hidden neuron h), all weights act
//! on normalised values.

use crate::components::tansig::{tansig, tansig_lanes};
use serde::{Deserialize, Serialize};

/// Schema identifier written to and required in every network file.
pub const ENGINE_ANN_SCHEMA: &str = "hevfmu.engine_ann/1";
/// Input names in file order.
pub const ENGINE_ANN_INPUTS: [&str; 2] = ["engine_speed_rad_s", "fuel_rate_kg_s"];
/// Output name.
pub const ENGINE_ANN_OUTPUT: &str = "engine_torque_n_m";

/// Free-form provenance of a trained network. Every field is optional so hand-made or foreign files
/// still load; unknown keys are ignored.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct TrainingMetadata {
    /// Training algorithm, e.g. "levenberg-marquardt".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub algorithm: Option<String>,
    /// Epochs run until the stop criterion.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epochs: Option<usize>,
    /// Why training stopped ("validation stop", "max epochs", "mu max", "min grad", "goal").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_reason: Option<String>,
    /// Seed of the initialisation and of the train/validation/test split.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// MSE on normalised outputs ([-1, 1]), training subset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mse_train: Option<f64>,
    /// Correlation coefficient on the training subset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r_train: Option<f64>,
    /// Samples in the training subset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples_train: Option<usize>,
    /// Which data the network saw, e.g. "cycle 1 part 1, segments start+normal+stop+off".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub data: Option<String>,
}

/// On-disk representation; kept separate from [`EngineAnn`] so validation happens in one place.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct EngineAnnFile {
    schema: String,
    inputs: Vec<String>,
    output: String,
    input_min: Vec<f64>,
    input_max: Vec<f64>,
    output_min: f64,
    output_max: f64,
    w1: Vec<Vec<f64>>,
    b1: Vec<f64>,
    w2: Vec<f64>,
    b2: f64,
    #[serde(default)]
    training: TrainingMetadata,
}

/// A validated 2-H-1 network. Construct with [`EngineAnn::new`] or [`EngineAnn::from_json_str`].
#[derive(Clone, Debug, PartialEq)]
pub struct EngineAnn {
    input_min: [f64; 2],
    input_max: [f64; 2],
    output_min: f64,
    output_max: f64,
    /// Row-major H x 2.
    w1: Vec<[f64; 2]>,
    b1: Vec<f64>,
    w2: Vec<f64>,
    b2: f64,
    /// Provenance, carried through save/load.
    pub training: TrainingMetadata,
}

fn check_finite(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!(
            "engine ANN: field `{name}` must be a finite number, got {v}"
        ))
    }
}

impl EngineAnn {
    /// Builds a network from raw parts and validates shapes, finiteness and min < max.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        input_min: [f64; 2],
        input_max: [f64; 2],
        output_min: f64,
        output_max: f64,
        w1: Vec<[f64; 2]>,
        b1: Vec<f64>,
        w2: Vec<f64>,
        b2: f64,
    ) -> Result<Self, String> {
        let h = w1.len();
        if h == 0 {
            return Err("engine ANN: field `w1` must have at least one row (hidden neuron)".into());
        }
        if b1.len() != h {
            return Err(format!(
                "engine ANN: field `b1` has {} entries but `w1` has {h} rows",
                b1.len()
            ));
        }
        if w2.len() != h {
            return Err(format!(
                "engine ANN: field `w2` has {} entries but `w1` has {h} rows",
                w2.len()
            ));
        }
        for i in 0..2 {
            check_finite(&format!("input_min[{i}]"), input_min[i])?;
            check_finite(&format!("input_max[{i}]"), input_max[i])?;
            if input_min[i] >= input_max[i] {
                return Err(format!(
                    "engine ANN: `input_min[{i}]` ({}) must be < `input_max[{i}]` ({}) for input `{}`",
                    input_min[i], input_max[i], ENGINE_ANN_INPUTS[i]
                ));
            }
        }
        check_finite("output_min", output_min)?;
        check_finite("output_max", output_max)?;
        if output_min >= output_max {
            return Err(format!(
                "engine ANN: `output_min` ({output_min}) must be < `output_max` ({output_max})"
            ));
        }
        for (r, row) in w1.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                check_finite(&format!("w1[{r}][{c}]"), *v)?;
            }
        }
        for (k, v) in b1.iter().enumerate() {
            check_finite(&format!("b1[{k}]"), *v)?;
        }
        for (k, v) in w2.iter().enumerate() {
            check_finite(&format!("w2[{k}]"), *v)?;
        }
        check_finite("b2", b2)?;
        Ok(Self {
            input_min,
            input_max,
            output_min,
            output_max,
            w1,
            b1,
            w2,
            b2,
            training: TrainingMetadata::default(),
        })
    }

    /// Parses and validates a `hevfmu.engine_ann/1` JSON document.
    pub fn from_json_str(text: &str) -> Result<Self, String> {
        let f: EngineAnnFile =
            serde_json::from_str(text).map_err(|e| format!("engine ANN JSON: {e}"))?;
        if f.schema != ENGINE_ANN_SCHEMA {
            return Err(format!(
                "engine ANN: field `schema` is \"{}\", expected \"{ENGINE_ANN_SCHEMA}\"",
                f.schema
            ));
        }
        if f.inputs.len() != 2
            || f.inputs[0] != ENGINE_ANN_INPUTS[0]
            || f.inputs[1] != ENGINE_ANN_INPUTS[1]
        {
            return Err(format!(
                "engine ANN: field `inputs` is {:?}, expected {:?}",
                f.inputs, ENGINE_ANN_INPUTS
            ));
        }
        if f.output != ENGINE_ANN_OUTPUT {
            return Err(format!(
                "engine ANN: field `output` is \"{}\", expected \"{ENGINE_ANN_OUTPUT}\"",
                f.output
            ));
        }
        let two = |name: &str, v: &[f64]| -> Result<[f64; 2], String> {
            if v.len() != 2 {
                return Err(format!(
                    "engine ANN: field `{name}` must have 2 entries (one per input), got {}",
                    v.len()
                ));
            }
            Ok([v[0], v[1]])
        };
        let input_min = two("input_min", &f.input_min)?;
        let input_max = two("input_max", &f.input_max)?;
        let mut w1 = Vec::with_capacity(f.w1.len());
        for (r, row) in f.w1.iter().enumerate() {
            if row.len() != 2 {
                return Err(format!(
                    "engine ANN: field `w1[{r}]` must have 2 entries (speed, fuel), got {}",
                    row.len()
                ));
            }
            w1.push([row[0], row[1]]);
        }
        let mut ann = Self::new(
            input_min,
            input_max,
            f.output_min,
            f.output_max,
            w1,
            f.b1,
            f.w2,
            f.b2,
        )?;
        ann.training = f.training;
        Ok(ann)
    }

    /// Serialises to the versioned JSON format (pretty-printed).
    pub fn to_json_string(&self) -> String {
        let f = EngineAnnFile {
            schema: ENGINE_ANN_SCHEMA.into(),
            inputs: ENGINE_ANN_INPUTS.iter().map(|s| s.to_string()).collect(),
            output: ENGINE_ANN_OUTPUT.into(),
            input_min: self.input_min.to_vec(),
            input_max: self.input_max.to_vec(),
            output_min: self.output_min,
            output_max: self.output_max,
            w1: self.w1.iter().map(|r| r.to_vec()).collect(),
            b1: self.b1.clone(),
            w2: self.w2.clone(),
            b2: self.b2,
            training: self.training.clone(),
        };
        // Serialising plain numbers/strings cannot fail.
        serde_json::to_string_pretty(&f).unwrap_or_default()
    }

    /// Number of hidden neurons.
    pub fn hidden(&self) -> usize {
        self.w1.len()
    }

    /// Input normalisation range, `[speed, fuel]`.
    pub fn input_range(&self) -> ([f64; 2], [f64; 2]) {
        (self.input_min, self.input_max)
    }

    /// Output normalisation range.
    pub fn output_range(&self) -> (f64, f64) {
        (self.output_min, self.output_max)
    }

    /// Weights as (w1, b1, w2, b2), normalised domain.
    pub fn weights(&self) -> (&[[f64; 2]], &[f64], &[f64], f64) {
        (&self.w1, &self.b1, &self.w2, self.b2)
    }

    /// mapminmax of one input to [-1, 1].
    #[inline]
    pub fn normalise_input(&self, i: usize, x: f64) -> f64 {
        2.0 * (x - self.input_min[i]) / (self.input_max[i] - self.input_min[i]) - 1.0
    }

    /// mapminmax of a torque to [-1, 1].
    #[inline]
    pub fn normalise_output(&self, y: f64) -> f64 {
        2.0 * (y - self.output_min) / (self.output_max - self.output_min) - 1.0
    }

    /// Inverse mapminmax of the output.
    #[inline]
    pub fn denormalise_output(&self, yn: f64) -> f64 {
        (yn + 1.0) * 0.5 * (self.output_max - self.output_min) + self.output_min
    }

    /// Network output in the normalised domain for normalised inputs.
    #[inline]
    pub fn predict_normalised(&self, xs: f64, xf: f64) -> f64 {
        // Four neurons' activations at a time (vector instructions), summed in neuron order.
        const LANES: usize = 4;
        let mut y = self.b2;
        let (w1, b1, w2) = (&self.w1, &self.b1, &self.w2);
        let full = w1.len() / LANES * LANES;
        for ((w, b), v) in w1[..full]
            .chunks_exact(LANES)
            .zip(b1[..full].chunks_exact(LANES))
            .zip(w2[..full].chunks_exact(LANES))
        {
            let a: [f64; LANES] =
                tansig_lanes(std::array::from_fn(|i| b[i] + w[i][0] * xs + w[i][1] * xf));
            for (v, a) in v.iter().zip(a) {
                y += v * a;
            }
        }
        for ((w, b), v) in w1[full..].iter().zip(&b1[full..]).zip(&w2[full..]) {
            y += v * tansig(b + w[0] * xs + w[1] * xf);
        }
        y
    }

    /// Engine brake torque (N m) for a speed (rad/s) and fuel rate (kg/s). Allocation-free.
    #[inline]
    pub fn predict(&self, engine_speed_rad_s: f64, fuel_rate_kg_s: f64) -> f64 {
        let xs = self.normalise_input(0, engine_speed_rad_s);
        let xf = self.normalise_input(1, fuel_rate_kg_s);
        self.denormalise_output(self.predict_normalised(xs, xf))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> EngineAnn {
        EngineAnn::new(
            [0.0, 0.0],
            [200.0, 0.01],
            -100.0,
            1100.0,
            vec![[1.0, 0.5], [-0.3, 2.0]],
            vec![0.1, -0.2],
            vec![0.7, -0.4],
            0.05,
        )
        .unwrap()
    }

    #[test]
    fn predict_matches_hand_calculation() {
        let ann = tiny();
        // speed 150 -> 0.5, fuel 0.0025 -> -0.5 in [-1, 1].
        let a1 = (0.1_f64 + 1.0 * 0.5 + 0.5 * -0.5).tanh();
        let a2 = (-0.2_f64 - 0.3 * 0.5 + 2.0 * -0.5).tanh();
        let yn = 0.05 + 0.7 * a1 - 0.4 * a2;
        let expect = (yn + 1.0) * 600.0 - 100.0;
        assert!((ann.predict(150.0, 0.0025) - expect).abs() < 1e-9);
    }

    #[test]
    fn the_four_lane_loop_sums_the_same_activations_in_the_same_order() {
        // 7 neurons: one chunk of four and a remainder of three.
        let h = 7;
        let f = |k: usize, s: f64| ((k as f64 + 1.0) * s).sin() * 3.0;
        let ann = EngineAnn::new(
            [0.0, 0.0],
            [200.0, 0.01],
            -100.0,
            1100.0,
            (0..h).map(|k| [f(k, 0.7), f(k, 1.3)]).collect(),
            (0..h).map(|k| f(k, 2.1)).collect(),
            (0..h).map(|k| f(k, 0.4)).collect(),
            -0.1,
        )
        .unwrap();
        let (w1, b1, w2, b2) = ann.weights();
        for (xs, xf) in [(0.3, -0.8), (-1.2, 0.9), (0.0, 0.0), (2.5, 1.5)] {
            let mut y = b2;
            for k in 0..h {
                y += w2[k]
                    * crate::components::tansig::tansig(b1[k] + w1[k][0] * xs + w1[k][1] * xf);
            }
            assert_eq!(ann.predict_normalised(xs, xf).to_bits(), y.to_bits());
            let libm: f64 = b2
                + (0..h)
                    .map(|k| w2[k] * (b1[k] + w1[k][0] * xs + w1[k][1] * xf).tanh())
                    .sum::<f64>();
            assert!((ann.predict_normalised(xs, xf) - libm).abs() < 1e-14);
        }
    }

    #[test]
    fn json_round_trip_preserves_predictions() {
        let mut ann = tiny();
        ann.training.seed = Some(7);
        let text = ann.to_json_string();
        assert!(text.contains(ENGINE_ANN_SCHEMA));
        let back = EngineAnn::from_json_str(&text).unwrap();
        assert_eq!(back, ann);
        assert_eq!(back.predict(80.0, 0.004), ann.predict(80.0, 0.004));
    }

    fn doc_with(key: &str, value: &str) -> String {
        let mut v: serde_json::Value = serde_json::from_str(&tiny().to_json_string()).unwrap();
        v[key] = serde_json::from_str(value).unwrap();
        v.to_string()
    }

    #[test]
    fn rejects_bad_documents_naming_the_field() {
        let cases = [
            (doc_with("schema", "\"hevfmu.engine_ann/2\""), "schema"),
            (doc_with("b1", "[0.1]"), "b1"),
            (doc_with("w2", "[0.1, 0.2, 0.3]"), "w2"),
            (doc_with("w1", "[[1.0, 2.0, 3.0], [1.0, 2.0]]"), "w1[0]"),
            (doc_with("input_min", "[0.0]"), "input_min"),
            (doc_with("input_max", "[0.0, 0.01]"), "input_min[0]"),
            (doc_with("output_max", "-200.0"), "output_min"),
            (
                doc_with("inputs", "[\"fuel_rate_kg_s\", \"engine_speed_rad_s\"]"),
                "inputs",
            ),
            (doc_with("output", "\"torque\""), "output"),
        ];
        for (doc, field) in cases {
            let err = EngineAnn::from_json_str(&doc).unwrap_err();
            assert!(err.contains(field), "error `{err}` should name `{field}`");
        }
        let mut v: serde_json::Value = serde_json::from_str(&tiny().to_json_string()).unwrap();
        v.as_object_mut().unwrap().remove("w1");
        let err = EngineAnn::from_json_str(&v.to_string()).unwrap_err();
        assert!(err.contains("w1"), "{err}");
        assert!(EngineAnn::from_json_str("{not json").is_err());
        let nan = EngineAnn::new(
            [0.0, 0.0],
            [1.0, 1.0],
            0.0,
            1.0,
            vec![[f64::NAN, 0.0]],
            vec![0.0],
            vec![0.0],
            0.0,
        );
        assert!(nan.unwrap_err().contains("w1[0][0]"));
    }
}
