//! The builder: canonical polynomials and rational functions to nodes of
//! a DAG of single operations.
//!
//! Strategy, per polynomial (memoized on the canonical polynomial, so equal
//! subpolynomials of different entries are one node):
//! 1. rational content and monomial part come out first;
//! 2. the rest is factored as far as [`factorize`] can — condition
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
//! it.

use super::factor::{factorize, split_monomial};
use super::{BuildError, NodeId, Op};
use crate::algebra::{Poly, RationalFunction, Ring};
use rug::Rational;
use std::cell::{OnceCell, RefCell};
use std::collections::{BTreeMap, HashMap};
use std::rc::Rc;
use std::sync::Arc;

/// A node whose value is `±node`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Signed {
    pub(super) node: NodeId,
    pub(super) neg: bool,
}

impl Signed {
    pub(super) fn pos(node: NodeId) -> Signed {
        Signed { node, neg: false }
    }
    pub(super) fn flip_sign(self) -> Signed {
        self.flip(true)
    }
    fn flip(self, by: bool) -> Signed {
        Signed {
            node: self.node,
            neg: self.neg ^ by,
        }
    }
}

type Atoms = Vec<(NodeId, u32)>;

/// `p = scale·x^monomial·value(node) + rest` (see [`Builder::reductions`]).
#[derive(Clone, Debug)]
struct Reduction {
    node: NodeId,
    scale: Rational,
    monomial: Vec<u32>,
    rest: Poly,
}

/// Reductions tried per polynomial, and how deeply trial builds nest: the
/// search stays a small multiple of building once.
const MAX_REDUCTIONS: usize = 3;
const MAX_REDUCTION_DEPTH: u8 = 2;

/// Choices of the builder whose benefit depends on the formulas; [`build`]
/// tries every combination and keeps the smallest program (ties: the
/// first), which is deterministic and cheap next to the derivation.
#[derive(Clone, Copy, Debug)]
pub(super) struct Strategy {
    /// Build a Horner step's power of a variable group as a power of the
    /// group's product (`(Ωh)²`) before multiplying the tail's gcd into it.
    group_powers: bool,
    /// Build every denominator, smallest first, before any numerator, so
    /// that larger denominators extend the smaller ones.
    pub(super) denominators_first: bool,
}

impl Strategy {
    /// The first strategy [`Strategy::all`] tries.
    pub(super) fn first() -> Strategy {
        Strategy {
            group_powers: true,
            denominators_first: true,
        }
    }

    pub(super) fn all() -> impl Iterator<Item = Strategy> {
        (0..4u8).map(|k| Strategy {
            group_powers: k & 1 == 0,
            denominators_first: k & 2 == 0,
        })
    }
}

pub(super) struct Builder {
    strategy: Strategy,
    nodes: Vec<Op>,
    index: BTreeMap<Op, NodeId>,
    /// Value of each variable of the emission ring.
    pub(super) vars: Vec<Signed>,
    poly_memo: HashMap<Poly, Signed>,
    products: BTreeMap<Atoms, NodeId>,
    pool: Vec<Poly>,
    /// The polynomial value of nodes, in the formulas' ring: those of
    /// [`Builder::poly`]'s results and of the ring variables, and the rest
    /// computed on demand from their operations (`None` through a
    /// division, `|·|`, max or min). What [`Builder::reductions`] divides
    /// by.
    known: BTreeMap<NodeId, Option<Rc<NodeValue>>>,
    /// The formulas' ring, from the first polynomial built.
    ring: Option<Arc<Ring>>,
    /// Nesting of trial builds of [`Builder::reductions`]; none are tried
    /// beyond [`MAX_REDUCTION_DEPTH`], which bounds the search.
    reducing: u8,
    /// Factorizations and gcds, shared by every trial builder of a pole
    /// set: the strategies and entry forms ask for the same ones, and the
    /// engine's gcd is the whole cost of building. Filled in a fixed order,
    /// so the output stays deterministic.
    cache: Rc<RefCell<Cache>>,
    /// How to undo what the open trials (see [`Builder::trial`]) changed,
    /// oldest first; empty, and not kept, while no trial is open.
    journal: Vec<Change>,
    /// Trials open, nested.
    trials: usize,
    /// The node count when the outermost open trial began: nodes below it
    /// outlive every open trial, so their known values need no undo (the
    /// value of a node never changes; a trial that computed it saves the
    /// later ones the work).
    floor: usize,
}

/// A node's polynomial value, with its terms converted once: the
/// reduction search reads the terms of the same nodes for every
/// polynomial it reduces.
pub(super) struct NodeValue {
    poly: Poly,
    lead: OnceCell<Option<Vec<u32>>>,
    terms: OnceCell<Vec<(Vec<u32>, Rational)>>,
}

impl NodeValue {
    fn new(poly: Poly) -> Rc<NodeValue> {
        Rc::new(NodeValue {
            poly,
            lead: OnceCell::new(),
            terms: OnceCell::new(),
        })
    }

    fn leading_exponents(&self) -> Option<&[u32]> {
        self.lead
            .get_or_init(|| self.poly.leading_exponents())
            .as_deref()
    }

    fn terms(&self) -> &[(Vec<u32>, Rational)] {
        self.terms.get_or_init(|| self.poly.terms())
    }
}

/// One change of a builder's state inside a trial, with what undoes it.
/// The state only grows (nodes, pool) or gains map entries, so the old
/// map entry is all an undo needs.
enum Change {
    Node,
    Memo(Poly, Option<Signed>),
    Product(Atoms, Option<NodeId>),
    Pool,
    Known(NodeId, Option<Option<Rc<NodeValue>>>),
    Ring,
}

/// A change undone by [`Builder::trial`], as it was made: replaying the
/// list in order restores the trial's result.
pub(super) enum Redo {
    Node(Op),
    Memo(Poly, Signed),
    Product(Atoms, NodeId),
    Pool(Poly),
    Known(NodeId, Option<Rc<NodeValue>>),
    Ring(Arc<Ring>),
}

type Factored = (Vec<(Poly, u32)>, bool);

#[derive(Default)]
pub(super) struct Cache {
    factors: HashMap<Poly, Factored>,
    gcds: HashMap<(Poly, Poly), Poly>,
}

impl Builder {
    /// [`factorize`], remembered. New factors still join this builder's
    /// pool, as they would have without the cache.
    fn factorize(&mut self, q: &Poly) -> Result<Factored, BuildError> {
        let hit = self.cache.borrow().factors.get(q).cloned();
        if let Some(hit) = hit {
            for (f, _) in &hit.0 {
                if !self.pool.contains(f) {
                    self.pool.push(f.clone());
                    self.record(Change::Pool);
                }
            }
            return Ok(hit);
        }
        let before = self.pool.len();
        let found = factorize(q, &mut self.pool)?;
        for _ in before..self.pool.len() {
            self.record(Change::Pool);
        }
        self.cache
            .borrow_mut()
            .factors
            .insert(q.clone(), found.clone());
        Ok(found)
    }

    fn gcd(&mut self, a: &Poly, b: &Poly) -> Result<Poly, BuildError> {
        let key = (a.clone(), b.clone());
        if let Some(g) = self.cache.borrow().gcds.get(&key) {
            return Ok(g.clone());
        }
        let g = a.gcd(b)?;
        self.cache.borrow_mut().gcds.insert(key, g.clone());
        Ok(g)
    }
    pub(super) fn new(
        nargs: usize,
        pool: Vec<Poly>,
        strategy: Strategy,
        cache: Rc<RefCell<Cache>>,
    ) -> Builder {
        let mut b = Builder {
            strategy,
            nodes: Vec::new(),
            index: BTreeMap::new(),
            vars: Vec::new(),
            poly_memo: HashMap::new(),
            products: BTreeMap::new(),
            pool,
            known: BTreeMap::new(),
            ring: None,
            reducing: 0,
            cache,
            journal: Vec::new(),
            trials: 0,
            floor: 0,
        };
        b.vars = (0..nargs)
            .map(|i| Signed::pos(b.node(Op::Arg(i))))
            .collect();
        b
    }

    pub(super) fn into_nodes(self) -> Vec<Op> {
        self.nodes
    }

    pub(super) fn node(&mut self, op: Op) -> NodeId {
        if let Some(&id) = self.index.get(&op) {
            return id;
        }
        let id = self.nodes.len();
        self.nodes.push(op.clone());
        self.index.insert(op, id);
        self.record(Change::Node);
        id
    }

    fn record(&mut self, change: Change) {
        if self.trials > 0 {
            self.journal.push(change);
        }
    }

    fn set_memo(&mut self, key: Poly, value: Signed) {
        let old = self.poly_memo.insert(key.clone(), value);
        self.record(Change::Memo(key, old));
    }

    fn set_product(&mut self, key: Atoms, id: NodeId) {
        let old = self.products.insert(key.clone(), id);
        self.record(Change::Product(key, old));
    }

    fn set_known(&mut self, id: NodeId, value: Option<Rc<NodeValue>>) {
        let old = self.known.insert(id, value);
        if id >= self.floor {
            self.record(Change::Known(id, old));
        }
    }

    /// Runs `build` on this builder as a trial: afterwards the builder is
    /// as before, and the returned changes, given to [`Builder::redo`],
    /// make it what `build` left. The searches compare candidates this way
    /// instead of building each on a copy of the builder, whose node list,
    /// node index and known values grow with the program (copying them
    /// per candidate was most of `generate` on the 3-mode flexible model).
    pub(super) fn trial<T>(
        &mut self,
        build: impl FnOnce(&mut Builder) -> Result<T, BuildError>,
    ) -> Result<(T, Vec<Redo>), BuildError> {
        let mark = self.journal.len();
        if self.trials == 0 {
            self.floor = self.nodes.len();
        }
        self.trials += 1;
        let result = build(self);
        let redo = self.undo_to(mark);
        self.trials -= 1;
        if self.trials == 0 {
            self.journal.clear();
        }
        Ok((result?, redo))
    }

    /// Undoes the journal down to `mark`; the changes undone, in the order
    /// they were made.
    fn undo_to(&mut self, mark: usize) -> Vec<Redo> {
        let undone: Vec<Change> = self.journal.drain(mark..).collect();
        let mut redo = Vec::with_capacity(undone.len());
        for change in undone.into_iter().rev() {
            redo.push(match change {
                Change::Node => {
                    let op = self.nodes.pop().expect("a journalled node");
                    self.index.remove(&op);
                    Redo::Node(op)
                }
                Change::Memo(key, old) => {
                    let new = restore(&mut self.poly_memo, key.clone(), old);
                    Redo::Memo(key, new)
                }
                Change::Product(key, old) => {
                    let new = restore(&mut self.products, key.clone(), old);
                    Redo::Product(key, new)
                }
                Change::Pool => Redo::Pool(self.pool.pop().expect("a journalled factor")),
                Change::Known(id, old) => Redo::Known(id, restore(&mut self.known, id, old)),
                Change::Ring => Redo::Ring(self.ring.take().expect("a journalled ring")),
            });
        }
        redo.reverse();
        redo
    }

    /// Makes again the changes of a [`Builder::trial`].
    pub(super) fn redo(&mut self, changes: Vec<Redo>) {
        for change in changes {
            match change {
                Redo::Node(op) => {
                    let id = self.nodes.len();
                    self.nodes.push(op.clone());
                    self.index.insert(op, id);
                    self.record(Change::Node);
                }
                Redo::Memo(key, v) => self.set_memo(key, v),
                Redo::Product(key, id) => self.set_product(key, id),
                Redo::Pool(f) => {
                    self.pool.push(f);
                    self.record(Change::Pool);
                }
                Redo::Known(id, v) => self.set_known(id, v),
                Redo::Ring(r) => {
                    self.ring = Some(r);
                    self.record(Change::Ring);
                }
            }
        }
    }

    pub(super) fn konst(&mut self, q: &Rational) -> Signed {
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
    pub(super) fn add(&mut self, a: Signed, b: Signed) -> Signed {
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

    pub(super) fn mul(&mut self, a: Signed, b: Signed) -> Signed {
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

    /// Arithmetic operations reachable from `roots`.
    pub(super) fn formula_cost(&self, roots: &[NodeId]) -> usize {
        super::reachable(&self.nodes, roots)
            .iter()
            .zip(&self.nodes)
            .filter(|(&used, op)| used && op.is_operation() && !matches!(op, Op::Abs(_)))
            .count()
    }

    /// The node of `s` itself, absorbing a pending sign into the node that
    /// produced it where that costs nothing.
    pub(super) fn materialize(&mut self, s: Signed) -> NodeId {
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
            // −(c + x) = (−c) − x.
            Op::Add(a, b) if self.const_value(a).is_some() || self.const_value(b).is_some() => {
                let (c, x) = if self.const_value(a).is_some() {
                    (a, b)
                } else {
                    (b, a)
                };
                let c = self.materialize(Signed { node: c, neg: true });
                self.node(Op::Sub(c, x))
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
        self.set_product(key, id);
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

    pub(super) fn poly(&mut self, p: &Poly) -> Result<Signed, BuildError> {
        if let Some(c) = p.constant_value() {
            return Ok(self.konst(&c));
        }
        if let Some(&s) = self.poly_memo.get(p) {
            return Ok(s);
        }
        if let Some(&s) = self.poly_memo.get(&-p) {
            return Ok(s.flip(true));
        }
        self.note_ring(p.ring());
        let value = match self.reduced(p)? {
            Some(v) => v,
            None => self.poly_direct(p)?,
        };
        self.set_memo(p.clone(), value);
        let v = if value.neg { -p } else { p.clone() };
        self.set_known(value.node, Some(NodeValue::new(v)));
        Ok(value)
    }

    /// `p` from its content, monomial part and factors, an unfactored sum
    /// in Horner form.
    fn poly_direct(&mut self, p: &Poly) -> Result<Signed, BuildError> {
        let c = p.content();
        let q = p.primitive_part();
        let (mono, rest) = split_monomial(&q)?;
        let (mut atoms, mut neg) = self.monomial_atoms(&mono);
        neg ^= c < 0;
        if !rest.is_constant() {
            let (factors, sneg) = self.factorize(&rest)?;
            neg ^= sneg;
            if factors.len() == 1 && factors[0].1 == 1 && atoms.is_empty() {
                // A bare sum: Horner places the content where it is cheapest.
                return self.sum(p);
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
        Ok(self.mul(k, body).flip(neg))
    }

    /// Records the formulas' ring and the values of the ring variables
    /// (the Vieta plan binds its extra variables to built nodes).
    fn note_ring(&mut self, ring: &Arc<Ring>) {
        if self.ring.is_some() {
            return;
        }
        self.ring = Some(ring.clone());
        self.record(Change::Ring);
        for (k, v) in self.vars.clone().into_iter().enumerate() {
            let Some(name) = ring.vars().get(k) else {
                continue;
            };
            if let Ok(x) = Poly::var(ring, name) {
                let x = if v.neg { -&x } else { x };
                self.set_known(v.node, Some(NodeValue::new(x)));
            }
        }
    }

    /// The polynomial value of node `id` (see [`Builder::known`]).
    fn value_of(&mut self, id: NodeId) -> Option<Rc<NodeValue>> {
        if let Some(v) = self.known.get(&id) {
            return v.clone();
        }
        let ring = self.ring.clone()?;
        let pair = |b: &mut Builder, x: NodeId, y: NodeId| b.value_of(x).zip(b.value_of(y));
        let v = match self.nodes[id].clone() {
            Op::Arg(i) => ring
                .vars()
                .get(i)
                .and_then(|name| Poly::var(&ring, name).ok()),
            Op::Const(q) => Some(Poly::constant(&ring, q)),
            Op::Neg(a) => self.value_of(a).map(|x| -&x.poly),
            Op::Add(a, b) => pair(self, a, b).and_then(|(x, y)| x.poly.try_add(&y.poly).ok()),
            Op::Sub(a, b) => pair(self, a, b).and_then(|(x, y)| x.poly.try_sub(&y.poly).ok()),
            Op::Mul(a, b) => pair(self, a, b).and_then(|(x, y)| x.poly.try_mul(&y.poly).ok()),
            Op::Div(..) | Op::Abs(_) | Op::Max(..) | Op::Min(..) => None,
        };
        let v = v.map(NodeValue::new);
        self.set_known(id, v.clone());
        v
    }

    /// Ways to write `p` as `c·x^m·v + r` with `v` the value of a node
    /// already built (a shared denominator, a product of condition factors,
    /// a power product such as `(Ωh)²·(Jx − Jz)(Jy − Jz)`): one reduction
    /// step of polynomial division by `v`, at `p`'s leading monomial, with
    /// every `c` that cancels a term of `p`. Offered only when `r` has at
    /// least two terms fewer than `p` (the step costs an addition and the
    /// product `c·x^m·v`), best first, at most [`MAX_REDUCTIONS`].
    fn reductions(&mut self, p: &Poly) -> Result<Vec<Reduction>, BuildError> {
        let pt = p.terms();
        let Some(lead) = pt.first().map(|(e, _)| e.clone()) else {
            return Ok(Vec::new());
        };
        let pt_len = pt.len();
        let at: BTreeMap<Vec<u32>, Rational> = pt.into_iter().collect();
        let mut out: Vec<(usize, Reduction)> = Vec::new();
        for id in 0..self.nodes.len() {
            if !self.nodes[id].is_operation() {
                continue;
            }
            let Some(v) = self.value_of(id) else {
                continue;
            };
            // The rest has |p| + |v| − 2c terms for c cancelled terms,
            // c ≤ |p|: it can be two terms shorter than p only when
            // |v| + 2 ≤ 2|p|.
            let v_len = v.poly.nterms();
            if v_len < 2 || v_len + 2 > 2 * pt_len {
                continue;
            }
            // The leading monomial first: most nodes fail the divisibility
            // test, and converting all their terms was most of `generate`
            // on large models (the 3-mode flexible spacecraft).
            let Some(top) = v.leading_exponents() else {
                continue;
            };
            if top.len() != lead.len() || top.iter().zip(&lead).any(|(a, b)| a > b) {
                continue;
            }
            let vt = v.terms();
            let m: Vec<u32> = lead.iter().zip(top).map(|(a, b)| a - b).collect();
            let shift = |e: &[u32]| -> Vec<u32> { e.iter().zip(&m).map(|(a, b)| a + b).collect() };
            // Each ratio c with the number of terms of p it cancels.
            let mut ratios: Vec<(Rational, usize)> = Vec::new();
            let mut matched = 0;
            for (e, c) in vt {
                if let Some(cp) = at.get(&shift(e)) {
                    matched += 1;
                    let q = Rational::from(cp / c);
                    match ratios.iter_mut().find(|(r, _)| *r == q) {
                        Some((_, k)) => *k += 1,
                        None => ratios.push((q, 1)),
                    }
                }
            }
            for (q, cancelled) in ratios {
                // p's unmatched terms, v's unmatched terms and the matched
                // ones that do not cancel: the rest's size, known before
                // the rest is computed (most ratios are not worth it).
                let rest_len = pt_len + v_len - matched - cancelled;
                if rest_len + 2 > pt_len {
                    continue;
                }
                let w: Vec<(Vec<u32>, Rational)> = vt
                    .iter()
                    .map(|(e, c)| (shift(e), Rational::from(c * &q)))
                    .collect();
                let r = p.try_sub(&Poly::from_terms(p.ring(), &w)?)?;
                debug_assert_eq!(r.nterms(), rest_len);
                out.push((
                    rest_len,
                    Reduction {
                        node: id,
                        scale: q,
                        monomial: m.clone(),
                        rest: r,
                    },
                ));
            }
        }
        out.sort_by_key(|(n, r)| (*n, r.node));
        Ok(out
            .into_iter()
            .take(MAX_REDUCTIONS)
            .map(|(_, r)| r)
            .collect())
    }

    /// `p` through the cheapest of its [`Builder::reductions`], when one
    /// adds fewer operations than building `p` directly (ties: directly);
    /// `None` when there is nothing to try. Linear forms of three terms
    /// are left to [`Builder::sum`], which orders them for accuracy.
    fn reduced(&mut self, p: &Poly) -> Result<Option<Signed>, BuildError> {
        let same_ring = self
            .ring
            .as_ref()
            .is_some_and(|r| r.vars() == p.ring().vars());
        if !same_ring
            || self.reducing >= MAX_REDUCTION_DEPTH
            || p.nterms() < 3
            || (p.nterms() == 3 && p.total_degree() <= Some(1))
        {
            return Ok(None);
        }
        let candidates = self.reductions(p)?;
        if candidates.is_empty() {
            return Ok(None);
        }
        let base = self.nodes.len();
        self.reducing += 1;
        let searched = self.cheapest_reduction(p, &candidates, base);
        self.reducing -= 1;
        let (s, redo) = searched?;
        self.redo(redo);
        Ok(Some(s))
    }

    /// The cheapest of building `p` directly and through each candidate
    /// (ties: the earlier), each built as a [`Builder::trial`].
    fn cheapest_reduction(
        &mut self,
        p: &Poly,
        candidates: &[Reduction],
        base: usize,
    ) -> Result<(Signed, Vec<Redo>), BuildError> {
        let ((mut cost, mut s), mut redo) = self.trial(|t| {
            let d = t.poly_direct(p)?;
            Ok((t.added_cost(d.node, base), d))
        })?;
        for red in candidates {
            let ((c, v), changes) = self.trial(|t| {
                let term = t.reduction_term(red);
                let v = if red.rest.is_zero() {
                    term
                } else {
                    let rest = t.poly(&red.rest)?;
                    t.add(term, rest)
                };
                Ok((t.added_cost(v.node, base), v))
            })?;
            if c < cost {
                (cost, s, redo) = (c, v, changes);
            }
        }
        Ok((s, redo))
    }

    /// `c·x^m·v` of a reduction.
    fn reduction_term(&mut self, red: &Reduction) -> Signed {
        let (mut atoms, neg) = self.monomial_atoms(&red.monomial);
        atoms.push((red.node, 1));
        let product = Signed {
            node: self.product(&atoms),
            neg,
        };
        let k = self.konst(&red.scale);
        self.mul(k, product)
    }

    /// Operations reachable from `root` among the nodes from `base` on:
    /// what building `root` added.
    fn added_cost(&self, root: NodeId, base: usize) -> usize {
        // Operands precede their users, so the walk stops below `base`.
        let mut seen = vec![false; self.nodes.len().saturating_sub(base)];
        let mut stack = vec![root];
        let mut count = 0;
        while let Some(id) = stack.pop() {
            if id < base || std::mem::replace(&mut seen[id - base], true) {
                continue;
            }
            let op = &self.nodes[id];
            if op.is_operation() && !matches!(op, Op::Abs(_)) {
                count += 1;
            }
            stack.extend(op.operands());
        }
        count
    }

    /// Horner form of an unfactored sum `q` (no monomial part).
    fn sum(&mut self, q: &Poly) -> Result<Signed, BuildError> {
        if let Some(v) = self.cancelling_linear_form(q) {
            return Ok(v);
        }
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
        let scaled: Vec<(u32, Poly)> = coeffs
            .iter()
            .rev()
            .map(|(x, c)| (*x, c.scale(&inv)))
            .collect();
        let acc = self.horner(&scaled, &group)?;
        let k = self.konst(&lambda);
        Ok(self.mul(k, acc))
    }

    /// `a + b − c` (three distinct variables, unit coefficients, two of one
    /// sign; `Jx + Jy − Jz`) as `(max(a, b) − c) + min(a, b)`. Where the
    /// form nearly vanishes with a, b > 0, the larger of a and b lies within
    /// a factor 2 of c, so the difference is exact (Sterbenz) and the sum
    /// is rounded once: the result is accurate relative to itself whichever
    /// of a, b is the larger. A fixed order `a + (b − c)` rounds `b − c`
    /// first, an error of `u·c` that the cancellation then exposes whenever
    /// b is the smaller one.
    fn cancelling_linear_form(&mut self, q: &Poly) -> Option<Signed> {
        let terms = q.terms();
        if terms.len() != 3 {
            return None;
        }
        let (mut pos, mut neg) = (Vec::new(), Vec::new());
        for (e, c) in &terms {
            let mut vars = e.iter().enumerate().filter(|(_, x)| **x != 0);
            let (v, x) = vars.next()?;
            if *x != 1 || vars.next().is_some() {
                return None;
            }
            if *c == 1 {
                pos.push(v);
            } else if *c == -1 {
                neg.push(v);
            } else {
                return None;
            }
        }
        let (pair, single, flip) = match (pos.len(), neg.len()) {
            (2, 1) => (pos, neg[0], false),
            (1, 2) => (neg, pos[0], true),
            _ => return None,
        };
        let var = |b: &Builder, k: usize| b.vars.get(k).copied().filter(|s| !s.neg);
        let (a, b, c) = (var(self, pair[0])?, var(self, pair[1])?, var(self, single)?);
        let hi = self.node(Op::Max(a.node, b.node));
        let lo = self.node(Op::Min(a.node, b.node));
        let d = self.node(Op::Sub(hi, c.node));
        Some(Signed {
            node: self.node(Op::Add(d, lo)),
            neg: flip,
        })
    }

    /// `Σ cⱼ·wˣʲ` for exponents `xⱼ` ascending, `w` the monomial of
    /// `group` with exponent 1: `w^x₀ · (c₀ + w^(x₁−x₀)·g·T)` where `g` is the
    /// gcd of the tail coefficients and `T` the tail divided by it, written
    /// the same way. Pulling `g` out of the tail costs its factors once
    /// instead of once per coefficient, and multiplying it into the same
    /// product as the power of `w` lets other formulas (denominators, the
    /// other entries) share that product — e.g. `P² − 6uPw + u²w²` becomes
    /// `P² + (uw)(uw − 6P)` with `uw` also in `P − uw`.
    fn horner(&mut self, coeffs: &[(u32, Poly)], group: &[usize]) -> Result<Signed, BuildError> {
        let Some(((x0, c0), tail)) = coeffs.split_first() else {
            return Ok(self.konst(&Rational::from(0)));
        };
        let nvars = c0.ring().nvars();
        let mut exps = vec![0u32; nvars];
        let value = match tail.first() {
            None => self.poly(c0)?,
            Some(&(x1, _)) => {
                let mut g = tail[0].1.clone();
                for (_, c) in &tail[1..] {
                    if g.is_constant() {
                        break;
                    }
                    g = self.gcd(&g, c)?;
                }
                let g = if g.is_constant() {
                    None
                } else {
                    Some(g.primitive_part())
                };
                let inner: Vec<(u32, Poly)> = tail
                    .iter()
                    .map(|(x, c)| {
                        let c = match &g {
                            Some(g) => c.try_div_exact(g)?,
                            None => c.clone(),
                        };
                        Ok((x - x1, c))
                    })
                    .collect::<Result<_, BuildError>>()?;
                let rest = self.horner(&inner, group)?;
                // The power of the group first, as a power of its product
                // (`(Ωh)²`, not `Ω²·h²`), so that the product with `g` and
                // later monomials reuse it.
                if self.strategy.group_powers {
                    self.group_power(group, &mut exps, x1 - x0);
                } else {
                    for &j in group {
                        exps[j] = x1 - x0;
                    }
                }
                let y = match &g {
                    // A sum times the power: a polynomial of its own, which
                    // may reduce by one already built.
                    Some(g) if g.nterms() > 1 => {
                        let w = Poly::from_terms(g.ring(), &[(exps.clone(), Rational::from(1))])?;
                        self.poly(&w.try_mul(g)?)?
                    }
                    _ => {
                        let (mut atoms, mut neg) = self.monomial_atoms(&exps);
                        if let Some(g) = &g {
                            let (ga, gneg) = self.factor_atoms(g)?;
                            atoms.extend(ga);
                            neg ^= gneg;
                        }
                        Signed {
                            node: self.product(&atoms),
                            neg,
                        }
                    }
                };
                let t = self.mul(y, rest);
                let head = self.poly(c0)?;
                self.add(t, head)
            }
        };
        if *x0 == 0 {
            return Ok(value);
        }
        let y = self.group_power(group, &mut exps, *x0);
        Ok(self.mul(value, y))
    }

    /// Atoms of a primitive polynomial: its monomial part and its factors.
    fn factor_atoms(&mut self, g: &Poly) -> Result<(Atoms, bool), BuildError> {
        let (mono, rest) = split_monomial(g)?;
        let (mut atoms, mut neg) = self.monomial_atoms(&mono);
        if !rest.is_constant() {
            let (factors, sneg) = self.factorize(&rest)?;
            neg ^= sneg;
            for (f, m) in &factors {
                let s = if factors.len() == 1 && *m == 1 {
                    self.sum(f)?
                } else {
                    self.poly(f)?
                };
                atoms.push((s.node, *m));
                neg ^= s.neg && m % 2 == 1;
            }
        }
        Ok((atoms, neg))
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

    pub(super) fn rational(&mut self, r: &RationalFunction) -> Result<Signed, BuildError> {
        if r.is_zero() {
            return Ok(self.konst(&Rational::from(0)));
        }
        if r.denom().is_one() {
            return self.poly(&r.numer_with_content());
        }
        if let Some(s) = self.split_by_reduction(r)? {
            return Ok(s);
        }
        self.fraction(r)
    }

    /// `num/den`, the content in the numerator, where a Horner form can
    /// absorb it into its coefficients.
    fn fraction(&mut self, r: &RationalFunction) -> Result<Signed, BuildError> {
        let n = self.poly(&r.numer_with_content())?;
        let d = self.poly(r.denom())?;
        Ok(self.div(n, d))
    }

    /// `r = n/d` as `c·x^m·v/d + r'/d` for a reduction `n = c·x^m·v + r'`
    /// of its numerator by a built node `v` (see [`Builder::reductions`])
    /// whose rest cancels against `d`: `(u − 6P + W²·Jy·D)/(W·Jy·D)` is
    /// `(u − 6P)/(W·Jy·D) + W` with `u − 6P` built. Taken when it adds
    /// fewer operations than `n/d` (ties: `n/d`); `None` otherwise or when
    /// there is nothing to try.
    fn split_by_reduction(&mut self, r: &RationalFunction) -> Result<Option<Signed>, BuildError> {
        let n = r.numer_with_content();
        let d = r.denom();
        let same_ring = self
            .ring
            .as_ref()
            .is_some_and(|x| x.vars() == n.ring().vars());
        if !same_ring || self.reducing >= MAX_REDUCTION_DEPTH || n.nterms() < 3 {
            return Ok(None);
        }
        let candidates: Vec<Reduction> = self
            .reductions(&n)?
            .into_iter()
            .filter(|red| !red.rest.is_zero())
            .collect();
        let mut splits = Vec::new();
        for red in candidates {
            let rest = RationalFunction::new(&red.rest, d)?;
            if rest.denom() != d {
                splits.push((red, rest));
            }
        }
        if splits.is_empty() {
            return Ok(None);
        }
        let base = self.nodes.len();
        self.reducing += 1;
        let searched = self.cheapest_split(r, &splits, base);
        self.reducing -= 1;
        // Building `n/d` directly is left to the caller.
        let Some((s, redo)) = searched? else {
            return Ok(None);
        };
        self.redo(redo);
        Ok(Some(s))
    }

    /// The cheapest split of `r` when one adds fewer operations than `n/d`
    /// (ties: the earlier, then `n/d`), each built as a [`Builder::trial`].
    fn cheapest_split(
        &mut self,
        r: &RationalFunction,
        splits: &[(Reduction, RationalFunction)],
        base: usize,
    ) -> Result<Option<(Signed, Vec<Redo>)>, BuildError> {
        let (mut cost, _) = self.trial(|t| {
            let f = t.fraction(r)?;
            Ok(t.added_cost(f.node, base))
        })?;
        let mut best = None;
        for (red, rest) in splits {
            let ((c, s), changes) = self.trial(|t| {
                let term = t.reduction_term(red);
                let den = t.poly(r.denom())?;
                let head = t.div(term, den);
                let tail = t.rational(rest)?;
                let s = t.add(head, tail);
                Ok((t.added_cost(s.node, base), s))
            })?;
            if c < cost {
                cost = c;
                best = Some((s, changes));
            }
        }
        Ok(best)
    }

    /// `|p|` and `Σ |terms of p|` for a guard.
    pub(super) fn guard(&mut self, p: &Poly) -> Result<(NodeId, Option<NodeId>), BuildError> {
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

/// Sets `map[key]` back to `old` (absent for `None`); the value it had.
fn restore<K, V, M: Entries<K, V>>(map: &mut M, key: K, old: Option<V>) -> V {
    match old {
        Some(v) => map.put(key, v),
        None => map.take(&key),
    }
    .expect("a journalled entry")
}

/// The maps [`restore`] works on.
trait Entries<K, V> {
    fn put(&mut self, key: K, value: V) -> Option<V>;
    fn take(&mut self, key: &K) -> Option<V>;
}

impl<K: Ord, V> Entries<K, V> for BTreeMap<K, V> {
    fn put(&mut self, key: K, value: V) -> Option<V> {
        self.insert(key, value)
    }
    fn take(&mut self, key: &K) -> Option<V> {
        self.remove(key)
    }
}

impl<K: std::hash::Hash + Eq, V> Entries<K, V> for HashMap<K, V> {
    fn put(&mut self, key: K, value: V) -> Option<V> {
        self.insert(key, value)
    }
    fn take(&mut self, key: &K) -> Option<V> {
        self.remove(key)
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
