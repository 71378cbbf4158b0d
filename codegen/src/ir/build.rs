//! From canonical rational functions to a [`Program`].
//!
//! Strategy, per polynomial (memoized on the canonical polynomial, so equal
//! subpolynomials of different entries are one node):
//! 1. rational content and monomial part come out first;
//! 2. the rest is factored as far as [`factor::factorize`] can — condition
//!    polynomials are tried first, because the denominators are products of
//!    them and numerators often share them;
//! 3. products over the factors reuse the largest product already built
//!    (shared denominators, shared powers) and raise common exponents once;
//! 4. an unfactorable sum is written in Horner form in the variable (or
//!    group of variables that always occur with equal exponents, such as
//!    `Ω·h`) that occurs in the most terms, with the coefficients processed
//!    recursively.
//!
//! Signs are carried beside nodes and folded into subtractions and
//! constants, so a negation costs an operation only when nothing can absorb
//! it. For a symbolic pole set the gain is built both directly and through
//! the coefficient form `base + Σ cᵢ vᵢ` with `cᵢ` from Vieta's formulas;
//! the smaller program wins.

use super::factor::{factorize, split_monomial};
use super::{Guard, NodeId, Op, Program};
use crate::algebra::{AlgebraError, Poly, RationalFunction, Ring};
use crate::derive::coefficients::{rehome, rehome_rf};
use crate::derive::DerivedGain;
use crate::spec::{PoleSpec, Spec};
use rug::Rational;
use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

/// Why a program could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum BuildError {
    /// The engine failed on a formula (a bug or an exotic spec).
    Algebra(AlgebraError),
    /// The derived gain is inconsistent (e.g. ragged rows).
    Shape(String),
}

impl fmt::Display for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BuildError::Algebra(e) => write!(f, "code generation: engine: {e}"),
            BuildError::Shape(m) => write!(f, "code generation: {m}"),
        }
    }
}

impl std::error::Error for BuildError {}

impl From<AlgebraError> for BuildError {
    fn from(e: AlgebraError) -> Self {
        BuildError::Algebra(e)
    }
}

/// A node whose value is `±node`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Signed {
    node: NodeId,
    neg: bool,
}

impl Signed {
    fn pos(node: NodeId) -> Signed {
        Signed { node, neg: false }
    }
    fn flip(self, by: bool) -> Signed {
        Signed {
            node: self.node,
            neg: self.neg ^ by,
        }
    }
}

type Atoms = Vec<(NodeId, u32)>;

struct Builder {
    nodes: Vec<Op>,
    index: BTreeMap<Op, NodeId>,
    /// Value of each variable of the emission ring.
    vars: Vec<Signed>,
    poly_memo: BTreeMap<String, Signed>,
    products: BTreeMap<Atoms, NodeId>,
    pool: Vec<Poly>,
}

impl Builder {
    fn new(nargs: usize, pool: Vec<Poly>) -> Builder {
        let mut b = Builder {
            nodes: Vec::new(),
            index: BTreeMap::new(),
            vars: Vec::new(),
            poly_memo: BTreeMap::new(),
            products: BTreeMap::new(),
            pool,
        };
        b.vars = (0..nargs)
            .map(|i| Signed::pos(b.node(Op::Arg(i))))
            .collect();
        b
    }

    fn node(&mut self, op: Op) -> NodeId {
        if let Some(&id) = self.index.get(&op) {
            return id;
        }
        let id = self.nodes.len();
        self.nodes.push(op.clone());
        self.index.insert(op, id);
        id
    }

    fn konst(&mut self, q: &Rational) -> Signed {
        let neg = *q < 0;
        let id = self.node(Op::Const(q.clone().abs()));
        Signed { node: id, neg }
    }

    fn const_value(&self, id: NodeId) -> Option<&Rational> {
        match &self.nodes[id] {
            Op::Const(q) => Some(q),
            _ => None,
        }
    }

    /// `a + b` with signs folded into the operation.
    fn add(&mut self, a: Signed, b: Signed) -> Signed {
        if self.const_value(a.node).is_some_and(|q| *q == 0) {
            return b;
        }
        if self.const_value(b.node).is_some_and(|q| *q == 0) {
            return a;
        }
        match (a.neg, b.neg) {
            (false, false) | (true, true) => {
                let (x, y) = (a.node.min(b.node), a.node.max(b.node));
                Signed {
                    node: self.node(Op::Add(x, y)),
                    neg: a.neg,
                }
            }
            (false, true) => Signed::pos(self.node(Op::Sub(a.node, b.node))),
            (true, false) => Signed::pos(self.node(Op::Sub(b.node, a.node))),
        }
    }

    fn mul(&mut self, a: Signed, b: Signed) -> Signed {
        let neg = a.neg ^ b.neg;
        if self.const_value(a.node).is_some_and(|q| *q == 1) {
            return Signed { node: b.node, neg };
        }
        if self.const_value(b.node).is_some_and(|q| *q == 1) {
            return Signed { node: a.node, neg };
        }
        let (x, y) = (a.node.min(b.node), a.node.max(b.node));
        Signed {
            node: self.node(Op::Mul(x, y)),
            neg,
        }
    }

    fn div(&mut self, a: Signed, b: Signed) -> Signed {
        if self.const_value(b.node).is_some_and(|q| *q == 1) {
            return a.flip(b.neg);
        }
        Signed {
            node: self.node(Op::Div(a.node, b.node)),
            neg: a.neg ^ b.neg,
        }
    }

    /// The node of `s` itself, absorbing a pending sign into the node that
    /// produced it where that costs nothing.
    fn materialize(&mut self, s: Signed) -> NodeId {
        if !s.neg {
            return s.node;
        }
        match self.nodes[s.node].clone() {
            Op::Const(q) => self.node(Op::Const(-q)),
            Op::Sub(a, b) => self.node(Op::Sub(b, a)),
            Op::Mul(a, b) if self.const_value(a).is_some() => {
                let c = self.konst(&-self.const_value(a).cloned().unwrap_or_default());
                let c = self.materialize(c);
                self.node(Op::Mul(c, b))
            }
            Op::Div(a, b) => {
                let a = self.materialize(Signed { node: a, neg: true });
                self.node(Op::Div(a, b))
            }
            _ => self.node(Op::Neg(s.node)),
        }
    }

    /// Product of atoms (nodes with exponents), reusing built products.
    fn product(&mut self, atoms: &[(NodeId, u32)]) -> NodeId {
        let mut merged: BTreeMap<NodeId, u32> = BTreeMap::new();
        for &(n, e) in atoms {
            if e > 0 {
                *merged.entry(n).or_insert(0) += e;
            }
        }
        let key: Atoms = merged.into_iter().collect();
        self.product_key(key)
    }

    fn product_key(&mut self, key: Atoms) -> NodeId {
        if key.is_empty() {
            return self.konst(&Rational::from(1)).node;
        }
        if key.len() == 1 && key[0].1 == 1 {
            return key[0].0;
        }
        if let Some(&id) = self.products.get(&key) {
            return id;
        }
        let id = if key.len() == 1 {
            let (b, e) = key[0];
            // Square-and-multiply: x⁴ = (x²)², x³ = x²·x.
            if e % 2 == 0 {
                let h = self.product_key(vec![(b, e / 2)]);
                self.node(Op::Mul(h, h))
            } else {
                let h = self.product_key(vec![(b, e - 1)]);
                self.node(Op::Mul(h.min(b), h.max(b)))
            }
        } else {
            let g = key.iter().fold(0u32, |g, &(_, e)| gcd_u32(g, e));
            if g > 1 {
                // (x y)² costs two multiplications, x² y² three.
                let base: Atoms = key.iter().map(|&(n, e)| (n, e / g)).collect();
                let b = self.product_key(base);
                self.product_key(vec![(b, g)])
            } else {
                let total: u32 = key.iter().map(|&(_, e)| e).sum();
                // The largest product already built that divides this one.
                let best = self
                    .products
                    .iter()
                    .filter(|(k, _)| {
                        let t: u32 = k.iter().map(|&(_, e)| e).sum();
                        t < total && divides(k, &key)
                    })
                    .max_by_key(|(k, _)| k.iter().map(|&(_, e)| e).sum::<u32>())
                    .map(|(k, &id)| (k.clone(), id));
                let (left, right) = match best {
                    Some((k, id)) => (id, self.product_key(quotient(&key, &k))),
                    None => {
                        let first = vec![key[0]];
                        let rest = key[1..].to_vec();
                        (self.product_key(first), self.product_key(rest))
                    }
                };
                self.node(Op::Mul(left.min(right), left.max(right)))
            }
        };
        self.products.insert(key, id);
        id
    }

    /// Atoms of a monomial in the ring variables, with the sign of the
    /// variables bound to negated values.
    fn monomial_atoms(&self, exps: &[u32]) -> (Atoms, bool) {
        let mut neg = false;
        let mut atoms = Vec::new();
        for (k, &e) in exps.iter().enumerate() {
            if e > 0 {
                let v = self.vars[k];
                atoms.push((v.node, e));
                neg ^= v.neg && e % 2 == 1;
            }
        }
        (atoms, neg)
    }

    fn poly(&mut self, p: &Poly) -> Result<Signed, BuildError> {
        if let Some(c) = p.constant_value() {
            return Ok(self.konst(&c));
        }
        let key = p.to_string();
        if let Some(&s) = self.poly_memo.get(&key) {
            return Ok(s);
        }
        let neg_key = (-p).to_string();
        if let Some(&s) = self.poly_memo.get(&neg_key) {
            return Ok(s.flip(true));
        }
        let c = p.content();
        let q = p.primitive_part();
        let (mono, rest) = split_monomial(&q)?;
        let (mut atoms, mut neg) = self.monomial_atoms(&mono);
        neg ^= c < 0;
        if !rest.is_constant() {
            let (factors, sneg) = factorize(&rest, &mut self.pool)?;
            neg ^= sneg;
            if factors.len() == 1 && factors[0].1 == 1 && atoms.is_empty() {
                // A bare sum: Horner places the content where it is cheapest.
                let value = self.sum(p)?;
                self.poly_memo.insert(key, value);
                return Ok(value);
            }
            if factors.len() == 1 && factors[0].1 == 1 {
                let s = self.sum(&factors[0].0)?;
                atoms.push((s.node, 1));
                neg ^= s.neg;
            } else {
                for (f, m) in &factors {
                    let s = self.poly(f)?;
                    atoms.push((s.node, *m));
                    neg ^= s.neg && m % 2 == 1;
                }
            }
        }
        let body = Signed::pos(self.product(&atoms));
        let cabs = c.abs();
        let k = self.konst(&cabs);
        let value = self.mul(k, body).flip(neg);
        self.poly_memo.insert(key, value);
        Ok(value)
    }

    /// Horner form of an unfactored sum `q` (no monomial part).
    fn sum(&mut self, q: &Poly) -> Result<Signed, BuildError> {
        let terms = q.terms();
        let nvars = q.ring().nvars();
        // Exponent columns; variables with equal columns form one group.
        let column = |k: usize| -> Vec<u32> { terms.iter().map(|(e, _)| e[k]).collect() };
        let mut best: Option<(usize, u32, Vec<usize>)> = None;
        for k in 0..nvars {
            let col = column(k);
            let count = col.iter().filter(|&&e| e > 0).count();
            if count == 0 {
                continue;
            }
            let deg = col.iter().copied().max().unwrap_or(0);
            let better = match &best {
                None => true,
                Some((c, d, _)) => (count, deg) > (*c, *d),
            };
            if better {
                let group: Vec<usize> = (0..nvars).filter(|&j| column(j) == col).collect();
                best = Some((count, deg, group));
            }
        }
        let Some((_, _, group)) = best else {
            return Ok(self.konst(&Rational::from(0)));
        };
        let lead = group[0];
        let g = terms
            .iter()
            .fold(0u32, |g, (e, _)| gcd_u32(g, e[lead]))
            .max(1);
        // Coefficient polynomial per exponent of the group.
        let mut by_exp: BTreeMap<u32, Vec<(Vec<u32>, Rational)>> = BTreeMap::new();
        for (mut e, c) in terms {
            let x = e[lead];
            for &j in &group {
                e[j] = 0;
            }
            by_exp.entry(x).or_default().push((e, c));
        }
        let mut coeffs: Vec<(u32, Poly)> = Vec::new();
        for (&x, t) in by_exp.iter().rev() {
            coeffs.push((x, Poly::from_terms(q.ring(), t)?));
        }
        // Scale by the most frequent coefficient content (the highest
        // power's on ties): each coefficient whose content becomes ±1 saves
        // a multiplication, the scale costs one.
        let contents: Vec<Rational> = coeffs.iter().map(|(_, c)| c.content().abs()).collect();
        let lambda = contents
            .iter()
            .rev()
            .max_by_key(|c| contents.iter().filter(|d| d == c).count())
            .cloned()
            .unwrap_or_else(|| Rational::from(1));
        let inv = Rational::from(1) / &lambda;
        let mut base_exps = vec![0u32; nvars];
        let mut acc: Option<Signed> = None;
        let mut prev = 0u32;
        for (x, coeff) in &coeffs {
            let x = *x;
            let cs = self.poly(&coeff.scale(&inv))?;
            acc = Some(match acc {
                None => cs,
                Some(a) => {
                    let y = self.group_power(&group, &mut base_exps, (prev - x) / g * g);
                    let ay = self.mul(a, y);
                    self.add(ay, cs)
                }
            });
            prev = x;
        }
        let mut acc = acc.unwrap_or_else(|| self.konst(&Rational::from(0)));
        if prev > 0 {
            let y = self.group_power(&group, &mut base_exps, prev);
            acc = self.mul(acc, y);
        }
        let k = self.konst(&lambda);
        Ok(self.mul(k, acc))
    }

    fn group_power(&mut self, group: &[usize], exps: &mut [u32], e: u32) -> Signed {
        exps.iter_mut().for_each(|x| *x = 0);
        for &j in group {
            exps[j] = e;
        }
        let (atoms, neg) = self.monomial_atoms(exps);
        Signed {
            node: self.product(&atoms),
            neg,
        }
    }

    fn rational(&mut self, r: &RationalFunction) -> Result<Signed, BuildError> {
        if r.is_zero() {
            return Ok(self.konst(&Rational::from(0)));
        }
        // The content goes into the numerator, where a Horner form can
        // absorb it into its coefficients.
        let n = self.poly(&r.numer_with_content())?;
        Ok(if r.denom().is_one() {
            n
        } else {
            let d = self.poly(r.denom())?;
            self.div(n, d)
        })
    }

    /// `|p|` and `Σ |terms of p|` for a guard.
    fn guard(&mut self, p: &Poly) -> Result<(NodeId, Option<NodeId>), BuildError> {
        let v = self.poly(p)?;
        let magnitude = self.node(Op::Abs(v.node));
        let terms = p.terms();
        if terms.len() == 1 {
            return Ok((magnitude, None));
        }
        let mut acc: Option<Signed> = None;
        for (e, c) in terms {
            let (atoms, _) = self.monomial_atoms(&e);
            let m = self.product(&atoms);
            let m = if e.iter().all(|x| x % 2 == 0) {
                m
            } else {
                self.node(Op::Abs(m))
            };
            let k = self.konst(&c.abs());
            let t = self.mul(k, Signed::pos(m));
            acc = Some(match acc {
                None => t,
                Some(a) => self.add(a, t),
            });
        }
        Ok((magnitude, acc.map(|s| s.node)))
    }
}

fn gcd_u32(a: u32, b: u32) -> u32 {
    if b == 0 {
        a
    } else {
        gcd_u32(b, a % b)
    }
}

fn divides(small: &Atoms, big: &Atoms) -> bool {
    small.iter().all(|&(n, e)| {
        big.iter()
            .find(|&&(m, _)| m == n)
            .is_some_and(|&(_, f)| f >= e)
    })
}

fn quotient(big: &Atoms, small: &Atoms) -> Atoms {
    big.iter()
        .filter_map(|&(n, e)| {
            let s = small.iter().find(|&&(m, _)| m == n).map_or(0, |&(_, f)| f);
            (e > s).then_some((n, e - s))
        })
        .collect()
}

/// The gain entries to emit, in the emission ring, with the bindings of
/// its extra variables.
struct Plan {
    ring: Arc<Ring>,
    entries: Vec<RationalFunction>,
    /// Extra ring variables (after the arguments) bound to elementary
    /// symmetric functions of these argument indices: `(k, poles)` binds
    /// `e_k(poles)`.
    vieta: Option<(Vec<usize>, usize)>,
}

fn direct_plan(g: &DerivedGain) -> Plan {
    Plan {
        ring: g.ring.clone(),
        entries: g.gain.iter().flatten().cloned().collect(),
        vieta: None,
    }
}

/// `base + Σ cᵢ vᵢ` with `c_{n−k} = (−1)ᵏ e_k(poles)` and `e_k` bound to
/// extra ring variables `__e1 … __en`.
fn vieta_plan(g: &DerivedGain, symbols: &[String]) -> Result<Option<Plan>, BuildError> {
    let Some(form) = &g.coefficient_form else {
        return Ok(None);
    };
    let n = symbols.len();
    if form.per_coefficient.len() != n {
        return Ok(None);
    }
    let mut vars = g.arguments.clone();
    vars.extend((1..=n).map(|k| format!("__e{k}")));
    let ring = Ring::new(&vars)?;
    let poles: Vec<usize> = symbols
        .iter()
        .filter_map(|s| g.arguments.iter().position(|a| a == s))
        .collect();
    if poles.len() != n {
        return Ok(None);
    }
    let mut entries: Vec<RationalFunction> = Vec::new();
    for (j, base) in form.base.iter().flatten().enumerate() {
        let mut acc = rehome_rf(base, &ring)?;
        for (i, v) in form.per_coefficient.iter().enumerate() {
            let Some(vij) = v.iter().flatten().nth(j) else {
                return Err(BuildError::Shape("coefficient form has ragged rows".into()));
            };
            let k = n - i;
            let e = RationalFunction::var(&ring, &format!("__e{k}"))?;
            let c = if k % 2 == 1 { -&e } else { e };
            acc = acc.try_add(&c.try_mul(&rehome_rf(vij, &ring)?)?)?;
        }
        entries.push(acc);
    }
    Ok(Some(Plan {
        ring,
        entries,
        vieta: Some((poles, n)),
    }))
}

fn build_plan(
    g: &DerivedGain,
    plan: &Plan,
    rows: usize,
    cols: usize,
) -> Result<Program, BuildError> {
    let conditions: Vec<Poly> = g
        .conditions
        .iter()
        .map(|c| rehome(&c.factor, &plan.ring))
        .collect::<Result<_, _>>()?;
    let nargs = g.arguments.len();
    let mut b = Builder::new(nargs, conditions.clone());
    if let Some((poles, n)) = &plan.vieta {
        // e_k by the recurrence e_k ← e_k + p·e_{k−1}, one pole at a time.
        let mut e: Vec<Signed> = Vec::new();
        for &p in poles {
            let pv = b.vars[p];
            let mut next = e.clone();
            for k in 0..=e.len() {
                let lower = if k == 0 { None } else { Some(e[k - 1]) };
                let term = match lower {
                    None => pv,
                    Some(l) => b.mul(pv, l),
                };
                next_set(&mut next, k, term, &mut b);
            }
            e = next;
        }
        debug_assert_eq!(e.len(), *n);
        b.vars.extend(e);
    }
    // Guards first, so that their factors (shared with the denominators)
    // are the products the formulas then reuse.
    let mut guards = Vec::new();
    for (i, (c, f)) in g.conditions.iter().zip(&conditions).enumerate() {
        let (magnitude, scale) = b.guard(f)?;
        guards.push(Guard {
            index: i,
            text: c.factor.to_string(),
            in_formula: c.in_formula,
            magnitude,
            scale,
        });
    }
    let mut outputs = Vec::new();
    for r in &plan.entries {
        let s = b.rational(r)?;
        outputs.push(b.materialize(s));
    }
    let program = schedule(b.nodes, guards, outputs, &g.arguments, rows, cols);
    self_check(&program, g)?;
    Ok(program)
}

/// Evaluates the program exactly at deterministic rational points and
/// compares with the derived formulas: a wrong rewrite is a bug, and it
/// must never reach generated code.
fn self_check(program: &Program, g: &DerivedGain) -> Result<(), BuildError> {
    let entries: Vec<&RationalFunction> = g.gain.iter().flatten().collect();
    let mut checked = 0;
    for attempt in 0..8u32 {
        let point: Vec<Rational> = (0..g.arguments.len() as u32)
            .map(|k| Rational::from((1009 + 37 * k + 101 * attempt, 211 + 13 * k + 7 * attempt)))
            .collect();
        let Some(got) = program.eval_outputs_exact(&point) else {
            continue;
        };
        for (r, v) in entries.iter().zip(&got) {
            match r.eval_rational(&point) {
                Ok(want) if want == *v => {}
                Ok(_) => {
                    return Err(BuildError::Shape(format!(
                        "internal: the program for `{}` disagrees with its formula",
                        g.pole_set
                    )))
                }
                Err(_) => break,
            }
        }
        checked += 1;
        if checked == 2 {
            return Ok(());
        }
    }
    Err(BuildError::Shape(format!(
        "internal: no check point evaluates the program for `{}`",
        g.pole_set
    )))
}

/// `next[k] = e[k] + term` (or `term` for a new top coefficient).
fn next_set(next: &mut Vec<Signed>, k: usize, term: Signed, b: &mut Builder) {
    if k < next.len() {
        next[k] = b.add(next[k], term);
    } else {
        next.push(term);
    }
}

/// Orders the reachable nodes (guards' first), renumbers them and names the
/// temporaries in order of first use.
fn schedule(
    nodes: Vec<Op>,
    guards: Vec<Guard>,
    outputs: Vec<NodeId>,
    arguments: &[String],
    rows: usize,
    cols: usize,
) -> Program {
    let mark = |roots: &[NodeId]| {
        let mut seen = vec![false; nodes.len()];
        let mut stack = roots.to_vec();
        while let Some(id) = stack.pop() {
            if !seen[id] {
                seen[id] = true;
                stack.extend(nodes[id].operands());
            }
        }
        seen
    };
    let guard_roots: Vec<NodeId> = guards
        .iter()
        .flat_map(|g| std::iter::once(g.magnitude).chain(g.scale))
        .collect();
    let in_guard = mark(&guard_roots);
    let in_formula = mark(&outputs);
    let mut order: Vec<NodeId> = (0..nodes.len()).filter(|&i| in_guard[i]).collect();
    let guard_prefix = order.len();
    order.extend((0..nodes.len()).filter(|&i| in_formula[i] && !in_guard[i]));
    let mut new_id = vec![usize::MAX; nodes.len()];
    for (k, &old) in order.iter().enumerate() {
        new_id[old] = k;
    }
    let remap = |op: &Op| -> Op {
        match op.clone() {
            Op::Neg(a) => Op::Neg(new_id[a]),
            Op::Abs(a) => Op::Abs(new_id[a]),
            Op::Add(a, b) => Op::Add(new_id[a], new_id[b]),
            Op::Sub(a, b) => Op::Sub(new_id[a], new_id[b]),
            Op::Mul(a, b) => Op::Mul(new_id[a], new_id[b]),
            Op::Div(a, b) => Op::Div(new_id[a], new_id[b]),
            leaf => leaf,
        }
    };
    let new_nodes: Vec<Op> = order.iter().map(|&old| remap(&nodes[old])).collect();
    let mut temps = Vec::with_capacity(new_nodes.len());
    let mut next = 0usize;
    for op in &new_nodes {
        if op.is_operation() {
            temps.push(Some(format!("t{next}")));
            next += 1;
        } else {
            temps.push(None);
        }
    }
    Program {
        arguments: arguments.to_vec(),
        nodes: new_nodes,
        guard_prefix,
        guards: guards
            .into_iter()
            .map(|g| Guard {
                magnitude: new_id[g.magnitude],
                scale: g.scale.map(|s| new_id[s]),
                ..g
            })
            .collect(),
        outputs: outputs.into_iter().map(|o| new_id[o]).collect(),
        rows,
        cols,
        temps,
    }
}

/// Builds the program of one derived pole set of `spec`.
pub fn build(spec: &Spec, g: &DerivedGain) -> Result<Program, BuildError> {
    let rows = g.gain.len();
    let cols = g.gain.first().map_or(0, Vec::len);
    if g.gain.iter().any(|r| r.len() != cols) {
        return Err(BuildError::Shape("the gain has ragged rows".into()));
    }
    let direct = build_plan(g, &direct_plan(g), rows, cols)?;
    let set = spec.pole_sets.iter().find(|s| s.name == g.pole_set);
    if let Some(PoleSpec::Symbols(symbols)) = set.map(|s| &s.poles) {
        if let Some(plan) = vieta_plan(g, symbols)? {
            let via = build_plan(g, &plan, rows, cols)?;
            if via.formula_counts().total() < direct.formula_counts().total() {
                return Ok(via);
            }
        }
    }
    Ok(direct)
}
