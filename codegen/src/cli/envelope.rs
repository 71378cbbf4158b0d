//! The JSON of a spec's `[envelope]` results: the margins of the
//! conditions the pipeline decided ([`crate::pipeline::decide_envelope`])
//! and the round-off certificates of the generated functions.

use crate::certify::{self, Certificate, Decision};
use serde_json::{json, Value};

/// The margin of a decided condition as JSON floats.
pub fn margin_json(d: &Option<Decision>) -> Option<Value> {
    match d {
        Some(Decision::Margin { lower, sampled }) => Some(json!({
            "lower_bound": lower.to_f64(),
            "smallest_sampled": sampled.to_f64(),
        })),
        _ => None,
    }
}

/// `{"f64": {"normwise": B, "entries": [b or null, …]}, "f32": {…}}`.
pub fn accuracy_json(c: &Certificate) -> Value {
    let one = |b: &certify::Bound| {
        json!({
            "normwise": b.normwise,
            "entries": b.entries,
        })
    };
    json!({"f64": one(&c.f64), "f32": one(&c.f32)})
}
