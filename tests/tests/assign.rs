//! `assign` (one pole list per output) on a decoupled 3-axis model: the
//! derived gain is block-diagonal over the axes, exactly, and each axis'
//! closed loop has exactly its own list as spectrum; models or lists where
//! the decomposition cannot keep the poles on their axes are refused with
//! the reason.

use polesynth::linalg::q::{self, QMatrix};
use polesynth::spec::{PoleSpec, PoleValue, Spec};
use rug::Rational;
use std::path::Path;

fn spec_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("data/axes3_decoupled.toml"))
        .unwrap()
}

/// The states of each axis (the spec orders them by kind: phi, theta, psi,
/// then the three biases).
const AXES: [[usize; 2]; 3] = [[0, 3], [1, 4], [2, 5]];

#[test]
fn assign_keeps_a_three_axis_model_decoupled() {
    let spec = Spec::from_str(Path::new("axes3_decoupled.toml"), &spec_text()).unwrap();
    let lists: [[&str; 2]; 3] = [["1/2", "3/5"], ["7/10", "3/4"], ["9/10", "19/20"]];
    // Symbolic: every entry of L coupling two axes is identically zero.
    let g = polesynth::derive(&spec, 0).unwrap();
    for (ax, states) in AXES.iter().enumerate() {
        for s in states {
            for out in 0..3 {
                if out != ax {
                    assert!(g.gain[*s][out].is_zero(), "L[{s}][{out}] couples two axes");
                }
            }
        }
    }
    // At h = 1/20, each axis block of A + L C has exactly its list's poles:
    // charpoly of the 2×2 block = (z − p1)(z − p2), over Q.
    let h = Rational::from((1, 20));
    let point = [h.clone()];
    let l: QMatrix = g
        .gain
        .iter()
        .map(|r| r.iter().map(|e| e.eval_rational(&point).unwrap()).collect())
        .collect();
    let vals = vec![("h".to_string(), h.clone())];
    let sys = polesynth::ExactSystem::from_spec(&spec, &vals).unwrap();
    let f = sys.closed_loop(&l);
    for (ax, states) in AXES.iter().enumerate() {
        let block: QMatrix = states
            .iter()
            .map(|&i| states.iter().map(|&j| f[i][j].clone()).collect())
            .collect();
        let p: Vec<Rational> = lists[ax].iter().map(|s| s.parse().unwrap()).collect();
        let want = q::poly_from_roots(&p, &[]);
        assert_eq!(q::charpoly(&block), want, "axis {ax}");
        // And nothing of A + L C couples it to another axis.
        for &i in states {
            for (j, x) in f[i].iter().enumerate() {
                if !states.contains(&j) {
                    assert_eq!(*x, 0, "(A + L C)[{i}][{j}] couples two axes");
                }
            }
        }
    }
    // The same as the `values` layout of the decomposition (level by level,
    // one pole of each output per level).
    let PoleSpec::Values(v) = &spec.pole_sets[0].poles else {
        panic!("assign gives values")
    };
    let got: Vec<Rational> = v
        .iter()
        .map(|p| match p {
            PoleValue::Real(e) => e.eval_rational(&|_| None).unwrap(),
            PoleValue::Complex { .. } => unreachable!(),
        })
        .collect();
    let want: Vec<Rational> = ["1/2", "7/10", "9/10", "3/5", "3/4", "19/20"]
        .iter()
        .map(|s| s.parse().unwrap())
        .collect();
    assert_eq!(got, want);
}

fn refused(text: &str) -> String {
    let e = Spec::from_str(Path::new("axes3.toml"), text).unwrap_err();
    let m = e.to_string();
    assert!(m.contains("poles[0].assign"), "{m}");
    m
}

#[test]
fn assign_is_refused_where_the_decomposition_cannot_keep_the_axes() {
    let base = spec_text();
    // Roll and yaw coupled (a cross term of A): no axis for each list.
    let coupled = base.replace(
        r#"[["1", "0", "0", "-h", "0", "0"],"#,
        r#"[["1", "0", "h", "-h", "0", "0"],"#,
    );
    assert_ne!(coupled, base);
    let m = refused(&coupled);
    assert!(
        m.contains("outputs 1 and 3 act on one coupled group"),
        "{m}"
    );
    // A complex pair on one axis: the pair would span two axes' slots.
    let pair = base.replace(
        r#"assign = [["0.5", "0.6"], ["0.7", "0.75"], ["0.9", "0.95"]]"#,
        r#"assign = [[["0.5", "0.1"]], ["0.7", "0.75"], ["0.9", "0.95"]]"#,
    );
    assert_ne!(pair, base);
    let m = refused(&pair);
    assert!(m.contains("complex pair"), "{m}");
    // A list longer than its axis.
    let long = base.replace(
        r#"assign = [["0.5", "0.6"], ["0.7", "0.75"], ["0.9", "0.95"]]"#,
        r#"assign = [["0.5", "0.6", "0.4"], ["0.7"], ["0.9", "0.95"]]"#,
    );
    let m = refused(&long);
    assert!(
        m.contains("list 1 has 3 poles but its axis has 2 states"),
        "{m}"
    );
}
