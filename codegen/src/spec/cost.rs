//! The optional `[cost]` table: the quadratic cost of a controller spec, for
//! the LQR reference of `tune`.
//!
//! ```toml
//! [cost]
//! Q = [["1", "0"], ["0", "1/10"]]   # n×n state weight, symmetric ≥ 0
//! R = [["1/100"]]                   # p×p input weight, symmetric > 0
//! ```
//!
//! J = Σ_k x(k)ᵀ Q x(k) + u(k)ᵀ R u(k) for x⁺ = A x + B u, u = K x. Entries
//! are expressions in the parameters (strings, exact); symmetry and
//! definiteness are checked at the values by `tune`, where they are numbers.
//!
//! A child of `build.rs`, as `noise.rs`, for the same validating [`Builder`].

use super::*;

pub(super) const COST_KEYS: &[&str] = &["Q", "R", "description"];

impl Builder<'_> {
    /// The `[cost]` table of a controller spec with `n` states and `p` inputs.
    pub(super) fn cost(
        &mut self,
        node: Node,
        synthesis: Synthesis,
        params: &[String],
        n: usize,
        p: usize,
    ) -> Res<CostModel> {
        let mut f = self.table(node, "cost", Some(COST_KEYS))?;
        let line = f.line.unwrap_or(0);
        if synthesis != Synthesis::Controller {
            return Err(self.err(
                K::SynthesisMismatch,
                "cost",
                f.line,
                "[cost] weighs a state feedback's states and inputs (LQR); this spec is an \
                 observer (its optimal reference is the Kalman filter of [noise])"
                    .into(),
            ));
        }
        if let Some(d) = f.take("description") {
            self.string(&d, "cost.description")?;
        }
        let q_node = self.required(&mut f, "Q", "the n×n state weight, a matrix of strings")?;
        let qline = self.line(&q_node.span);
        let q = self.matrix(q_node, "cost.Q", params)?;
        if q.len() != n || q.iter().any(|r| r.len() != n) {
            return Err(self.err(
                K::DimensionMismatch,
                "cost.Q",
                qline.or_else(|| self.key_lines.get("cost.Q").copied()),
                format!(
                    "Q is {}×{} but must be n×n = {n}×{n}",
                    q.len(),
                    q.first().map_or(0, Vec::len)
                ),
            ));
        }
        let r_node = self.required(&mut f, "R", "the p×p input weight, a matrix of strings")?;
        let rline = self.line(&r_node.span);
        let r = self.matrix(r_node, "cost.R", params)?;
        if r.len() != p || r.iter().any(|row| row.len() != p) {
            return Err(self.err(
                K::DimensionMismatch,
                "cost.R",
                rline.or_else(|| self.key_lines.get("cost.R").copied()),
                format!(
                    "R is {}×{} but must be p×p = {p}×{p} (p = {p} inputs, the columns of B)",
                    r.len(),
                    r.first().map_or(0, Vec::len)
                ),
            ));
        }
        Ok(CostModel { q, r, line })
    }
}
