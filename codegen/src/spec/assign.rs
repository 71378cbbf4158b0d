//! `assign` in a pole set: one list of poles per output (observer) or per
//! input (controller), for a model whose outputs (inputs) are decoupled.
//!
//! How poles reach outputs today: the decomposition places one pole per
//! output on each of its levels, so the k-th pole of a `values` list goes to
//! level ⌊k/m⌋, slot k mod m, and on a model whose axes are independent the
//! slot of output i acts on output i's axis alone. `assign` writes that
//! layout from per-output lists: `assign = [l₁, …, l_m]` is the `values`
//! list l₁[0], …, l_m[0], l₁[1], …, l_m[1], …; it is accepted only when that
//! layout does keep each list on its own axis:
//!
//! * the model decouples: the states split into m groups with no entry of A
//!   between two groups, and output i's row of C (input i's column of B)
//!   touches only group i (structurally: entries that are the literal 0);
//! * every list has as many poles as its group has states, and all lists
//!   have the same length (each level then holds one pole of every axis);
//! * the lists hold real poles only (a conjugate pair sits inside one level,
//!   which spans all axes, so it would couple two of them).
//!
//! Anything else is refused at `poles[i].assign` with the reason.

use super::*;

/// The state groups of each output (input), when the model decouples.
fn decoupled_groups(
    a: &[Vec<Expr>],
    io: &[Vec<Expr>],
    synthesis: Synthesis,
) -> Result<Vec<Vec<usize>>, String> {
    let n = a.len();
    let nonzero = |e: &Expr| !matches!(e, Expr::Num(q) if *q == 0);
    // Union-find over the states, joined by A's nonzero entries.
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], x: usize) -> usize {
        let mut r = x;
        while p[r] != r {
            r = p[r];
        }
        let mut y = x;
        while p[y] != r {
            let next = p[y];
            p[y] = r;
            y = next;
        }
        r
    }
    for (i, row) in a.iter().enumerate() {
        for (j, e) in row.iter().enumerate() {
            if i != j && nonzero(e) {
                let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                parent[ri] = rj;
            }
        }
    }
    let m = match synthesis {
        Synthesis::Observer => io.len(),
        Synthesis::Controller => io.first().map_or(0, Vec::len),
    };
    let touches = |out: usize| -> Vec<usize> {
        (0..n)
            .filter(|&j| match synthesis {
                Synthesis::Observer => nonzero(&io[out][j]),
                Synthesis::Controller => nonzero(&io[j][out]),
            })
            .collect()
    };
    let what = match synthesis {
        Synthesis::Observer => "output",
        Synthesis::Controller => "input",
    };
    let mut roots: Vec<usize> = Vec::with_capacity(m);
    for out in 0..m {
        let t = touches(out);
        let Some(&first) = t.first() else {
            return Err(format!("{what} {} touches no state", out + 1));
        };
        let r = find(&mut parent, first);
        if let Some(&j) = t.iter().find(|&&j| find(&mut parent, j) != r) {
            return Err(format!(
                "{what} {} touches states {} and {}, which A does not couple to one axis",
                out + 1,
                first + 1,
                j + 1
            ));
        }
        if let Some(prev) = roots.iter().position(|&q| q == r) {
            return Err(format!(
                "{what}s {} and {} act on one coupled group of states (A couples them), so \
                 their poles cannot be told apart",
                prev + 1,
                out + 1
            ));
        }
        roots.push(r);
    }
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); m];
    for s in 0..n {
        let r = find(&mut parent, s);
        match roots.iter().position(|&q| q == r) {
            Some(g) => groups[g].push(s),
            None => {
                return Err(format!(
                    "state {} is in no {what}'s group (no {what} reaches it)",
                    s + 1
                ))
            }
        }
    }
    Ok(groups)
}

impl Builder<'_> {
    /// `assign` of a pole set: the interleaved `values` list.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn assign(
        &mut self,
        node: Node,
        key: &str,
        params: &[String],
        n: usize,
        a: &[Vec<Expr>],
        io: &[Vec<Expr>],
        synthesis: Synthesis,
    ) -> Res<Vec<PoleValue>> {
        let line = self
            .line(&node.span)
            .or_else(|| self.key_lines.get(key).copied());
        let items = self.array(node, key, "an array of pole lists, one per output (input)")?;
        let refuse = |this: &Self, why: String| {
            this.err(
                K::PoleSetForm,
                key,
                line,
                format!("`assign` cannot keep the poles on their axes: {why}"),
            )
        };
        let m = match synthesis {
            Synthesis::Observer => io.len(),
            Synthesis::Controller => io.first().map_or(0, Vec::len),
        };
        if items.len() != m {
            return Err(refuse(
                self,
                format!(
                    "{} lists given for m = {m} (one per {})",
                    items.len(),
                    match synthesis {
                        Synthesis::Observer => "output",
                        Synthesis::Controller => "input",
                    }
                ),
            ));
        }
        let mut lists: Vec<Vec<PoleValue>> = Vec::with_capacity(m);
        for (i, item) in items.into_iter().enumerate() {
            let k = format!("{key}[{i}]");
            let list_items = self.array(item, &k, "an array of poles")?;
            let mut out = Vec::with_capacity(list_items.len());
            for (j, p) in list_items.into_iter().enumerate() {
                let kk = format!("{k}[{j}]");
                self.record(&kk, self.line(&p.span));
                match &p.value {
                    Value::Str(_) => out.push(PoleValue::Real(self.expr(
                        &p,
                        &kk,
                        Scope::PoleValues(params),
                        "pole",
                    )?)),
                    Value::Array(_) => {
                        return Err(refuse(
                            self,
                            format!(
                                "list {} holds a complex pair; a pair sits inside one level of \
                                 the decomposition, and a level holds one pole of every axis, so \
                                 the pair would couple two axes (give that axis its own spec, \
                                 with `coefficients`)",
                                i + 1
                            ),
                        ))
                    }
                    _ => return Err(self.wrong_type(&kk, &p, "a string (a real pole)")),
                }
            }
            lists.push(out);
        }
        let groups = decoupled_groups(a, io, synthesis).map_err(|why| refuse(self, why))?;
        for (i, (l, g)) in lists.iter().zip(&groups).enumerate() {
            if l.len() != g.len() {
                return Err(refuse(
                    self,
                    format!(
                        "list {} has {} poles but its axis has {} states",
                        i + 1,
                        l.len(),
                        g.len()
                    ),
                ));
            }
        }
        let len = lists[0].len();
        if lists.iter().any(|l| l.len() != len) {
            return Err(refuse(
                self,
                "the axes have different numbers of states; the decomposition's top level then \
                 holds fewer poles than there are axes, and which axis takes them is not fixed"
                    .into(),
            ));
        }
        let mut values = Vec::with_capacity(n);
        for k in 0..len {
            for l in &lists {
                values.push(l[k].clone());
            }
        }
        Ok(values)
    }
}
