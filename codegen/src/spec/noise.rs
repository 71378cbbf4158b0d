//! The optional `[noise]` table: the white-noise model of an observer spec.
//!
//! ```toml
//! [noise]
//! measurement = ["1e-3"]               # std of each output's white noise (m entries)
//! process = ["4.2e-7"]                 # std of each white process-noise input (q entries)
//! process_input = [["h^2/2"], ["h"]]   # n×q, expressions in the parameters (default I, q = n)
//! ```
//!
//! The model is x(k+1) = A x(k) + G w(k), y(k) = C x(k) + v(k) with w and v
//! white, independent, zero-mean, Cov w = diag(process²), Cov v =
//! diag(measurement²), G = `process_input`. Standard deviations are exact
//! constants (strings in the expression syntax, `"1e-3"` is 1/1000):
//! measurement stds must be positive (a noiseless output makes the Kalman
//! filter's innovation covariance singular), process stds non-negative.
//!
//! This file is a child of `build.rs` so that it uses the same validating
//! [`Builder`] (spans, key lines, messages) as every other table.

use super::*;

pub(super) const NOISE_KEYS: &[&str] = &["measurement", "process", "process_input", "description"];

impl Builder<'_> {
    /// The `[noise]` table of a spec with `n` states and `m` outputs.
    pub(super) fn noise(
        &mut self,
        node: Node,
        synthesis: Synthesis,
        params: &[String],
        n: usize,
        m: usize,
    ) -> Res<NoiseModel> {
        let mut f = self.table(node, "noise", Some(NOISE_KEYS))?;
        let line = f.line.unwrap_or(0);
        if synthesis != Synthesis::Observer {
            return Err(self.err(
                K::SynthesisMismatch,
                "noise",
                f.line,
                "[noise] describes the noise an observer filters; this spec is a controller".into(),
            ));
        }
        if let Some(d) = f.take("description") {
            self.string(&d, "noise.description")?;
        }
        let meas_node = self.required(
            &mut f,
            "measurement",
            "the std of each output's white noise, m strings",
        )?;
        let measurement = self.stds(meas_node, "noise.measurement", true)?;
        let mline = self.key_lines.get("noise.measurement").copied();
        if measurement.len() != m {
            return Err(self.err(
                K::DimensionMismatch,
                "noise.measurement",
                mline,
                format!(
                    "{} measurement stds given but C has m = {m} outputs: give one per output",
                    measurement.len()
                ),
            ));
        }
        let proc_node = self.required(
            &mut f,
            "process",
            "the std of each white process-noise input, q strings",
        )?;
        let process = self.stds(proc_node, "noise.process", false)?;
        let pline = self.key_lines.get("noise.process").copied();
        let q = process.len();
        let process_input = match f.take("process_input") {
            Some(g) => {
                let gline = self
                    .line(&g.span)
                    .or_else(|| self.key_lines.get("noise.process_input").copied());
                let g = self.matrix(g, "noise.process_input", params)?;
                let cols = g.first().map_or(0, Vec::len);
                if g.len() != n || cols != q {
                    return Err(self.err(
                        K::DimensionMismatch,
                        "noise.process_input",
                        gline,
                        format!(
                            "process_input is {}×{cols} but must be n×q = {n}×{q} \
                             (n states, q = {q} process stds)",
                            g.len()
                        ),
                    ));
                }
                Some(g)
            }
            None => {
                if q != n {
                    return Err(self.err(
                        K::DimensionMismatch,
                        "noise.process",
                        pline,
                        format!(
                            "{q} process stds given without `process_input`: the default \
                             input is the {n}×{n} identity, so give n = {n} stds or a \
                             process_input matrix"
                        ),
                    ));
                }
                None
            }
        };
        if q == 0 {
            return Err(self.err(
                K::DimensionMismatch,
                "noise.process",
                pline,
                "no process stds: give at least one (\"0\" for none)".into(),
            ));
        }
        Ok(NoiseModel {
            measurement,
            process,
            process_input,
            line,
        })
    }

    /// A list of exact standard deviations; `positive` forbids zero.
    fn stds(&mut self, node: Node, key: &str, positive: bool) -> Res<Vec<Rational>> {
        let items = self.array(node, key, "an array of strings (standard deviations)")?;
        let mut out = Vec::with_capacity(items.len());
        for (i, item) in items.iter().enumerate() {
            let k = format!("{key}[{i}]");
            self.record(&k, self.line(&item.span));
            let text = self.string(item, &k)?;
            let v = constant(&text).map_err(|(kind, msg)| self.at(kind, &k, item, msg))?;
            let bad = if positive { v <= 0 } else { v < 0 };
            if bad {
                let need = if positive {
                    "positive (a noiseless output makes the innovation covariance singular)"
                } else {
                    "non-negative"
                };
                return Err(self.at(
                    K::BadNoise,
                    &k,
                    item,
                    format!("standard deviation `{}` must be {need}", shorten(&text)),
                ));
            }
            out.push(v);
        }
        Ok(out)
    }
}
