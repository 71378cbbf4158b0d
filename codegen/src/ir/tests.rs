//! The lowering stage on its own: hand-made [`GainFormulas`] in, programs
//! out — their operation counts, their order, and the round trip back to
//! the rational functions they compute.

use super::*;
use crate::algebra::{Poly, RationalFunction, Ring};
use std::sync::Arc;

fn rf(ring: &Arc<Ring>, s: &str) -> RationalFunction {
    RationalFunction::parse(ring, s).unwrap()
}

fn poly(ring: &Arc<Ring>, s: &str) -> Poly {
    rf(ring, s).to_poly().unwrap()
}

/// A gain `rows × cols` of `entries` in `vars`, written as derived.
fn formulas(vars: &[&str], rows: usize, entries: &[&str], conditions: &[&str]) -> GainFormulas {
    let ring = Ring::new(vars).unwrap();
    let entries: Vec<RationalFunction> = entries.iter().map(|e| rf(&ring, e)).collect();
    GainFormulas {
        name: "test".to_string(),
        arguments: vars.iter().map(|v| v.to_string()).collect(),
        rows,
        cols: entries.len() / rows,
        conditions: conditions
            .iter()
            .map(|c| Condition {
                factor: poly(&ring, c),
                in_formula: true,
            })
            .collect(),
        plans: vec![Plan {
            ring: ring.clone(),
            entries: entries.clone(),
            symmetric: None,
            names: Vec::new(),
        }],
        entries,
    }
}

/// The outputs of `p` as rational functions in `ring` (the arguments'):
/// the program read back as expressions. `None` through a max or min,
/// which have no rational-function value.
fn read_back(p: &Program, ring: &Arc<Ring>) -> Option<Vec<RationalFunction>> {
    let mut v: Vec<RationalFunction> = Vec::with_capacity(p.nodes.len());
    for op in &p.nodes {
        let x = match op {
            Op::Arg(i) => RationalFunction::var(ring, &p.arguments[*i]).ok()?,
            Op::Const(q) => RationalFunction::constant(ring, q.clone()),
            Op::Neg(a) => -&v[*a],
            Op::Add(a, b) => v[*a].try_add(&v[*b]).ok()?,
            Op::Sub(a, b) => v[*a].try_sub(&v[*b]).ok()?,
            Op::Mul(a, b) => v[*a].try_mul(&v[*b]).ok()?,
            Op::Div(a, b) => v[*a].try_div(&v[*b]).ok()?,
            // |x| only feeds the guards' magnitudes: any placeholder keeps
            // the formulas' values exact.
            Op::Abs(_) => RationalFunction::zero(ring),
            Op::Max(..) | Op::Min(..) => return None,
        };
        v.push(x);
    }
    Some(p.outputs.iter().map(|&o| v[o].clone()).collect())
}

#[test]
fn an_irreducible_cubic_is_written_in_horner_form() {
    let f = formulas(&["x"], 1, &["x^3 + 2*x^2 + 3*x + 4"], &[]);
    let p = build(&f).unwrap();
    let c = p.formula_counts();
    // ((x + 2)·x + 3)·x + 4: one multiplication and one addition per degree.
    assert_eq!((c.add, c.sub, c.mul, c.div), (3, 0, 2, 0), "{p}");
    assert_eq!(read_back(&p, &f.plans[0].ring).unwrap(), f.entries);
}

#[test]
fn a_shared_denominator_is_built_once_and_guarded_first() {
    let f = formulas(&["a", "b"], 2, &["1/(a + b)", "a^2/(a + b)"], &["a + b"]);
    let p = build(&f).unwrap();
    let sums = p
        .nodes
        .iter()
        .filter(|op| matches!(op, Op::Add(..)))
        .count();
    // a + b once, shared by the guard and both divisions.
    assert!(sums <= 2, "{p}");
    let c = p.formula_counts();
    assert_eq!(c.div, 2, "{p}");
    assert!(c.arithmetic() <= 4, "{p}");
    // Every node the guard needs precedes every node only the formulas need.
    assert!(p.guard_prefix > 0);
    let guard = &p.guards[0];
    assert!(guard.magnitude < p.guard_prefix);
    for &o in &p.outputs {
        assert!(o >= p.guard_prefix || p.nodes[o].is_operation());
    }
    assert_eq!(read_back(&p, &f.plans[0].ring).unwrap(), f.entries);
}

#[test]
fn temporaries_are_named_in_order_of_definition() {
    let f = formulas(
        &["a", "h"],
        3,
        &["-2", "-1/h", "(a - h)^2/(a*h^3)"],
        &["a", "h"],
    );
    let p = build(&f).unwrap();
    let names: Vec<&str> = p.temps.iter().flatten().map(String::as_str).collect();
    let expected: Vec<String> = (0..names.len()).map(|k| format!("t{k}")).collect();
    assert_eq!(names, expected);
    for (op, t) in p.nodes.iter().zip(&p.temps) {
        assert_eq!(op.is_operation(), t.is_some());
    }
    assert_eq!(read_back(&p, &f.plans[0].ring).unwrap(), f.entries);
}

#[test]
fn a_plan_through_a_name_is_kept_only_when_smaller() {
    // q = a·b. Through q, `q + 1/q` costs what `a·b + 1/(a·b)` costs (the
    // builder shares a·b anyway): the tie keeps the program without names.
    let mut f = formulas(&["a", "b"], 1, &["a*b + 1/(a*b)"], &["a", "b"]);
    let named_ring = Ring::new(&["a", "b", "q"]).unwrap();
    f.plans.push(Plan {
        ring: named_ring.clone(),
        entries: vec![rf(&named_ring, "q + 1/q")],
        symmetric: None,
        names: vec![PlanName {
            name: "q".to_string(),
            written: "a*b".to_string(),
            value: rf(&named_ring, "a*b"),
        }],
    });
    let p = build(&f).unwrap();
    assert!(p.named.is_empty(), "{:?}", p.named);
    assert_eq!(
        p,
        build(&formulas(&["a", "b"], 1, &["a*b + 1/(a*b)"], &["a", "b"])).unwrap()
    );
    // Written only through q (the derived form first, so the tie rule
    // still applies): the plan is smaller and names q once.
    f.plans.swap(0, 1);
    f.plans.truncate(1);
    let p = build(&f).unwrap();
    assert_eq!(p.named.len(), 1);
    assert_eq!(p.named[0].name, "q");
    assert!(p.temps[p.named[0].node].is_some(), "q is an operation");
    assert_eq!(read_back(&p, f.entries[0].ring()).unwrap(), f.entries);
}

#[test]
fn symmetric_functions_of_run_time_poles_are_computed_first() {
    // (z − p1)(z − p2) = z² − (p1 + p2) z + p1 p2: the entry −e1 + e2, written
    // through e1 = p1 + p2, e2 = p1·p2.
    let args = Ring::new(&["p1", "p2"]).unwrap();
    let ring = Ring::new(&["p1", "p2", "__e1", "__e2"]).unwrap();
    let f = GainFormulas {
        name: "test".to_string(),
        arguments: vec!["p1".into(), "p2".into()],
        rows: 1,
        cols: 1,
        conditions: Vec::new(),
        entries: vec![rf(&args, "p1*p2 - p1 - p2")],
        plans: vec![Plan {
            ring: ring.clone(),
            entries: vec![rf(&ring, "__e2 - __e1")],
            symmetric: Some(SymmetricFunctions {
                poles: vec![0, 1],
                shifted: false,
            }),
            names: Vec::new(),
        }],
    };
    let p = build(&f).unwrap();
    // e1 = p1 + p2, e2 = p1·p2, then e2 − e1.
    assert_eq!(p.formula_counts().arithmetic(), 3, "{p}");
    assert_eq!(read_back(&p, &args).unwrap(), f.entries);
}

#[test]
fn a_plan_that_computes_something_else_is_refused() {
    // The plan's entry is not the gain: the exact self-check must catch it.
    let mut f = formulas(&["a"], 1, &["a + 1"], &[]);
    f.plans[0].entries = vec![rf(&f.plans[0].ring, "a + 2")];
    let err = build(&f).unwrap_err();
    assert!(err.to_string().contains("disagrees"), "{err}");
}

#[test]
fn entries_that_do_not_fill_the_gain_are_an_error() {
    let mut f = formulas(&["a"], 1, &["a", "1"], &[]);
    f.rows = 3;
    assert!(matches!(build(&f), Err(BuildError::Shape(_))));
}

/// A trial leaves the builder as it found it, and replaying its changes
/// gives the builder that building directly gives — also when the trial
/// nests the reduction search's own trials (`x²y + xz + 3` reduces by the
/// built `xy + z`; `q`, built after, must find the same nodes).
#[test]
fn a_trial_undoes_and_replays_exactly() {
    use super::builder::{Builder, Cache, Strategy};
    use std::cell::RefCell;
    use std::rc::Rc;
    let ring = Ring::new(&["x", "y", "z"]).unwrap();
    let (d, p, q) = (
        poly(&ring, "x*y + z"),
        poly(&ring, "x^2*y + x*z + 3"),
        poly(&ring, "x^2*y^2 + 2*x*y*z + z^2 + x"),
    );
    let fresh = || {
        let mut b = Builder::new(
            3,
            Vec::new(),
            Strategy::first(),
            Rc::new(RefCell::new(Cache::default())),
        );
        b.poly(&d).unwrap();
        b
    };
    let mut direct = fresh();
    let direct_p = direct.poly(&p).unwrap();
    let direct_q = direct.poly(&q).unwrap();
    let direct = direct.into_nodes();

    let mut replayed = fresh();
    let (trial_p, changes) = replayed.trial(|b| b.poly(&p)).unwrap();
    assert_eq!(trial_p, direct_p);
    replayed.redo(changes);
    assert_eq!(replayed.poly(&q).unwrap(), direct_q);
    assert_eq!(replayed.into_nodes(), direct);

    let mut undone = fresh();
    let (_, changes) = undone.trial(|b| b.poly(&p)).unwrap();
    assert!(!changes.is_empty());
    assert_eq!(undone.poly(&p).unwrap(), direct_p);
    assert_eq!(undone.poly(&q).unwrap(), direct_q);
    assert_eq!(undone.into_nodes(), direct);
}
