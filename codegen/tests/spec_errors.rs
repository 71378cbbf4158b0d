//! The spec format through the library API: one test per class of bad input
//! (kind, key and line), and the positive cases the other modules rely on.

use polesynth::algebra::expr::Expr;
use polesynth::spec::{
    DiscretizationMethod, PoleSpec, PoleValue, Spec, SpecError, SpecErrorKind as K, Synthesis,
};
use rug::Rational;
use std::path::{Path, PathBuf};

/// A valid observer spec; the line numbers in the tests refer to it:
/// 1 name, 2 synthesis, 3 parameters, 4 [values], 5 h, 6 [system], 7 A, 8 C,
/// 9 [[poles]], 10 name, 11 values, 12 [[poles]], 13 name, 14 symbols.
/// A pole set's line is that of its `[[poles]]` header.
const BASE: &str = r#"name = "roll_yaw"
synthesis = "observer"
parameters = ["a13", "a24", "a42", "a31", "h"]
[values]
h = "0.5"
[system]
A = [["1", "h", "a13*h", "0"], ["0", "1", "0", "a24*h"], ["a31*h", "0", "1", "h"], ["0", "a42*h", "0", "1"]]
C = [["1", "0", "0", "0"]]
[[poles]]
name = "deadbeat"
values = ["0", "0", "0", "0"]
[[poles]]
name = "tunable"
symbols = ["p1", "p2", "p3", "p4"]
"#;

/// A valid controller spec: 1 name, 2 synthesis, 3 parameters, 4 [system],
/// 5 A, 6 B, 7 [[poles]], 8 name, 9 values.
const CTRL: &str = r#"name = "di"
synthesis = "controller"
parameters = ["h"]
[system]
A = [["1", "h"], ["0", "1"]]
B = [["h^2/2"], ["h"]]
[[poles]]
name = "deadbeat"
values = ["0", "0"]
"#;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/specs")
        .join(name)
}

fn parse(text: &str) -> Result<Spec, SpecError> {
    Spec::from_str(Path::new("t.toml"), text)
}

/// `base` with `from` replaced by `to` (which must occur exactly once).
fn edit(base: &str, from: &str, to: &str) -> String {
    assert_eq!(
        base.matches(from).count(),
        1,
        "fixture edit `{from}` is ambiguous or absent"
    );
    base.replacen(from, to, 1)
}

/// Expects an error of `kind` at `key` and `line`; returns it for more checks.
#[track_caller]
fn expect(text: &str, kind: K, key: &str, line: Option<usize>) -> SpecError {
    let e = match parse(text) {
        Ok(_) => panic!("expected {kind:?} at `{key}`, but the spec was accepted"),
        Err(e) => e,
    };
    assert_eq!((e.kind, e.key.as_str(), e.line), (kind, key, line), "{e}");
    let shown = e.to_string();
    assert!(!shown.contains('\n'), "multi-line message: {shown}");
    assert!(shown.starts_with("t.toml"), "{shown}");
    e
}

fn q(n: i64, d: i64) -> Rational {
    Rational::from((n, d))
}

fn eval(e: &Expr, env: &[(&str, Rational)]) -> Rational {
    e.eval_rational(&|s| env.iter().find(|(k, _)| *k == s).map(|(_, v)| v.clone()))
        .expect("evaluates")
}

// ---------------------------------------------------------------- positive

#[test]
fn design_example_parses() {
    let s = Spec::load(&data("roll_yaw.toml")).expect("the docs/contract.md example parses");
    assert_eq!(s.name, "roll_yaw");
    assert_eq!(s.synthesis, Synthesis::Observer);
    assert_eq!(s.parameters, ["a13", "a24", "a42", "a31", "h"]);
    assert_eq!(s.values, vec![("h".to_string(), q(1, 2))]);
    assert_eq!((s.n(), s.m()), (4, 1));
    assert!(s.b().is_none() && s.discretization.is_none() && s.states.is_none());
    assert_eq!(s.a[0][2], Expr::parse("a13*h").unwrap());
    assert_eq!(s.pole_sets.len(), 2);
    assert_eq!(s.pole_sets[0].name, "deadbeat");
    assert_eq!(s.pole_sets[0].line, 10); // the `[[poles]]` header
    assert!(matches!(&s.pole_sets[0].poles, PoleSpec::Values(v) if v.len() == 4));
    assert_eq!(
        s.pole_sets[1].poles,
        PoleSpec::Symbols(vec!["p1".into(), "p2".into(), "p3".into(), "p4".into()])
    );
    assert_eq!(s.line_of("system.A"), Some(8));
    assert_eq!(s.line_of("system.C"), Some(9));
    assert_eq!(s.line_of("values.h"), Some(6));
    assert_eq!(s.line_of("parameters"), Some(4));
    assert_eq!(s.line_of("poles[1].symbols"), Some(15));
    assert_eq!(s.line_of("system.A[1][3]"), Some(8));
    assert_eq!(s.line_of("nonsense"), None);
    assert!(s.source.contains("deadbeat"));
    assert_eq!(s.path, data("roll_yaw.toml"));
}

#[test]
fn controller_spec_parses() {
    let s = parse(CTRL).unwrap();
    assert_eq!(s.synthesis, Synthesis::Controller);
    assert_eq!((s.n(), s.m()), (2, 1));
    assert!(s.c().is_none());
    assert_eq!(s.b().unwrap()[0][0], Expr::parse("h^2/2").unwrap());
}

#[test]
fn euler_discretization_is_exact() {
    let s = Spec::load(&data("continuous_controller.toml")).unwrap();
    let d = s.discretization.as_ref().expect("continuous");
    assert_eq!(d.method, DiscretizationMethod::Euler);
    assert_eq!(d.step, Expr::parse("T").unwrap());
    let env = [("c", q(1, 10)), ("T", q(1, 4))];
    // A_d = I + T·A = [[1, T], [0, 1 - c T]], B_d = T·B = [[0], [T]].
    let ad: Vec<Vec<Rational>> =
        s.a.iter()
            .map(|r| r.iter().map(|e| eval(e, &env)).collect())
            .collect();
    assert_eq!(ad, vec![vec![q(1, 1), q(1, 4)], vec![q(0, 1), q(39, 40)]]);
    let bd: Vec<Rational> = s.b().unwrap().iter().map(|r| eval(&r[0], &env)).collect();
    assert_eq!(bd, vec![q(0, 1), q(1, 4)]);
    // The continuous matrices are kept as written.
    assert_eq!(d.a_continuous[1][1], Expr::parse("-c").unwrap());
    assert_eq!(
        d.b_continuous.as_ref().unwrap()[1][0],
        Expr::parse("1").unwrap()
    );
    assert_eq!(
        s.states.as_deref(),
        Some(&["position".to_string(), "velocity".to_string()][..])
    );
    // The TOML float 0.1 is the decimal written, exactly.
    assert_eq!(s.values[0], ("c".to_string(), q(1, 10)));
    assert!(
        matches!(&s.pole_sets[1].poles, PoleSpec::Coefficients { coefficients: c, arguments } if c.len() == 2 && arguments.is_empty())
    );
}

#[test]
fn euler_with_a_symbolic_step_for_an_observer() {
    let text = edit(BASE, "C = [[\"1\", \"0\", \"0\", \"0\"]]", "C = [[\"1\", \"0\", \"0\", \"0\"]]\ncontinuous = true\ndiscretization = \"euler\"\nstep = \"2*h\"");
    let s = parse(&text).unwrap();
    let env = [
        ("a13", q(3, 1)),
        ("a24", q(5, 1)),
        ("a42", q(7, 1)),
        ("a31", q(11, 1)),
        ("h", q(1, 2)),
    ];
    // I + 2h·A with h = 1/2 is I + A, A evaluated at the same values.
    let want = [[4, 1, 3, 0], [0, 4, 0, 5], [11, 0, 4, 1], [0, 7, 0, 4]]; // halves
    for (i, row) in s.a.iter().enumerate() {
        for (j, e) in row.iter().enumerate() {
            assert_eq!(eval(e, &env), q(want[i][j], 2), "A_d[{i}][{j}] = {e}");
        }
    }
    // C is not discretized.
    assert_eq!(s.c().unwrap()[0][0], Expr::num(1));
}

#[test]
fn complex_pole_syntax() {
    let v4 = r#"values = ["0", "0", "0", "0"]"#;
    let s = parse(&edit(
        BASE,
        v4,
        r#"values = [["0.5", "1/4"], "0", "1 - h/10"]"#,
    ))
    .unwrap();
    let PoleSpec::Values(v) = &s.pole_sets[0].poles else {
        panic!("values")
    };
    // Three entries, four poles: the pair counts two.
    assert_eq!(v.len(), 3);
    assert_eq!(v.iter().map(PoleValue::count).sum::<usize>(), 4);
    let PoleValue::Complex { re, im } = &v[0] else {
        panic!("complex")
    };
    assert_eq!((eval(re, &[]), eval(im, &[])), (q(1, 2), q(1, 4)));
    assert!(matches!(&v[1], PoleValue::Real(e) if *e == Expr::num(0)));
    let PoleValue::Real(r) = &v[2] else {
        panic!("real")
    };
    assert_eq!(eval(r, &[("h", q(1, 2))]), q(19, 20));
    // Parts may mention parameters; an imaginary part that is not a constant
    // cannot be checked for zero here and is accepted.
    let s = parse(&edit(
        BASE,
        v4,
        r#"values = [["1 - h/10", "h"], ["0", "-2"]]"#,
    ))
    .unwrap();
    let PoleSpec::Values(v) = &s.pole_sets[0].poles else {
        panic!("values")
    };
    assert!(matches!(&v[0], PoleValue::Complex { im, .. } if *im == Expr::parse("h").unwrap()));
}

#[test]
fn numeric_values_with_and_without_overrides() {
    let text = edit(
        BASE,
        "h = \"0.5\"",
        "h = \"0.5\"\na13 = 1\na24 = \"-3/4\"\na42 = \"1e-3\"\na31 = 2.5e-1",
    );
    let s = parse(&text).unwrap();
    assert_eq!(
        s.values.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>(),
        s.parameters
    );
    let v = s.numeric_values(&[]).unwrap();
    assert_eq!(v, vec![q(1, 1), q(-3, 4), q(1, 1000), q(1, 4), q(1, 2)]);
    let v = s
        .numeric_values(&[("h".into(), "1/3".into()), ("a13".into(), "-(2^3)".into())])
        .unwrap();
    assert_eq!(v, vec![q(-8, 1), q(-3, 4), q(1, 1000), q(1, 4), q(1, 3)]);
}

#[test]
fn numeric_values_missing_parameter() {
    let s = parse(BASE).unwrap();
    let e = s.numeric_values(&[]).unwrap_err();
    assert_eq!(
        (e.kind, e.key.as_str(), e.line),
        (K::MissingValue, "values", Some(3))
    );
    assert!(e.message.contains("`a13`"), "{e}");
    // Overrides can supply what [values] lacks.
    let set: Vec<(String, String)> = ["a13", "a24", "a42", "a31"]
        .iter()
        .map(|p| (p.to_string(), "1".to_string()))
        .collect();
    assert_eq!(s.numeric_values(&set).unwrap()[4], q(1, 2));
}

#[test]
fn numeric_values_bad_overrides() {
    let s = parse(BASE).unwrap();
    let e = s.numeric_values(&[("hh".into(), "1".into())]).unwrap_err();
    assert_eq!((e.kind, e.key.as_str()), (K::NotAParameter, "--set hh"));
    let e = s
        .numeric_values(&[("h".into(), "a13/2".into())])
        .unwrap_err();
    assert_eq!((e.kind, e.key.as_str()), (K::NonConstant, "--set h"));
    let e = s
        .numeric_values(&[("h".into(), "1/(1-1)".into())])
        .unwrap_err();
    assert_eq!(e.kind, K::NonFinite);
    let e = s
        .numeric_values(&[("h".into(), "0.5.5".into())])
        .unwrap_err();
    assert_eq!(e.kind, K::BadExpression);
}

#[test]
fn notes_are_allowed() {
    let text = format!(
        "description = \"notes\"\n{}\n[meta]\nanything = {{ nested = [1, 2.5, true] }}\nwhen = 2024-05-01T12:00:00Z\n",
        edit(BASE, "name = \"deadbeat\"", "name = \"deadbeat\"\ndescription = \"why these poles\"")
    );
    parse(&text).unwrap();
}

#[test]
fn inline_pole_tables_and_dotted_keys() {
    let text = r#"name = "s"
synthesis = "observer"
parameters = []
system.A = [["0.5"]]
system.C = [["1"]]
poles = [{ name = "p", values = ["0.25"] }]
"#;
    let s = parse(text).unwrap();
    assert_eq!((s.n(), s.m()), (1, 1));
    assert_eq!(s.line_of("system.A"), Some(4));
}

// ---------------------------------------------------------- file handling

#[test]
fn io_error() {
    let e = Spec::load(Path::new("/nonexistent/spec.toml")).unwrap_err();
    assert_eq!((e.kind, e.line), (K::Io, None));
    assert!(e.to_string().starts_with("/nonexistent/spec.toml: "), "{e}");
}

fn temp_file(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn huge_file_is_refused_quickly() {
    let path = temp_file("huge_spec.toml", &vec![b'#'; 50 << 20]);
    let t = std::time::Instant::now();
    let e = Spec::load(&path).unwrap_err();
    assert_eq!(e.kind, K::TooLarge);
    assert!(t.elapsed().as_secs_f64() < 2.0, "took {:?}", t.elapsed());
    std::fs::remove_file(&path).ok();
    let e = parse(&" ".repeat(5 << 20)).unwrap_err();
    assert_eq!(e.kind, K::TooLarge);
}

#[test]
fn non_utf8_is_an_error() {
    let mut bytes = BASE.as_bytes().to_vec();
    let at = BASE.find("deadbeat").unwrap();
    bytes[at] = 0xff;
    let path = temp_file("latin1_spec.toml", &bytes);
    let e = Spec::load(&path).unwrap_err();
    assert_eq!((e.kind, e.line), (K::NotUtf8, Some(10)));
    std::fs::remove_file(&path).ok();
}

#[test]
fn toml_syntax_error_has_a_line() {
    let e = expect(
        &edit(BASE, "h = \"0.5\"", "h = \"0.5"),
        K::Syntax,
        "",
        Some(5),
    );
    assert!(e.message.contains("TOML"), "{e}");
    // Duplicate keys are a TOML error too.
    expect(
        &edit(BASE, "h = \"0.5\"", "h = \"0.5\"\nh = \"1\""),
        K::Syntax,
        "",
        Some(6),
    );
}

#[test]
fn deeply_nested_toml_is_an_error_not_a_crash() {
    let text = format!(
        "{}\nx = {}{}\n",
        BASE,
        "[".repeat(100_000),
        "]".repeat(100_000)
    );
    assert_eq!(parse(&text).unwrap_err().kind, K::Syntax);
}

// ------------------------------------------------------------- structure

#[test]
fn unknown_keys() {
    expect(
        &format!("colour = \"red\"\n{BASE}"),
        K::UnknownKey,
        "colour",
        Some(1),
    );
    expect(
        &edit(BASE, "[system]", "[system]\nD = [[\"0\"]]"),
        K::UnknownKey,
        "system.D",
        Some(7),
    );
    let e = expect(
        &edit(
            BASE,
            "name = \"deadbeat\"",
            "name = \"deadbeat\"\nvalue = [\"0\"]",
        ),
        K::UnknownKey,
        "poles[0].value",
        Some(11),
    );
    assert!(e.message.contains("`values`"), "{e}");
}

#[test]
fn missing_keys() {
    expect(
        &edit(BASE, "name = \"roll_yaw\"\n", ""),
        K::MissingKey,
        "name",
        None,
    );
    expect(
        &edit(
            BASE,
            "parameters = [\"a13\", \"a24\", \"a42\", \"a31\", \"h\"]\n",
            "",
        ),
        K::MissingKey,
        "parameters",
        None,
    );
    let text = edit(BASE, "A = [[\"1\", \"h\", \"a13*h\", \"0\"], [\"0\", \"1\", \"0\", \"a24*h\"], [\"a31*h\", \"0\", \"1\", \"h\"], [\"0\", \"a42*h\", \"0\", \"1\"]]\n", "");
    expect(&text, K::MissingKey, "system.A", Some(6));
    expect(
        &edit(BASE, "name = \"deadbeat\"\n", ""),
        K::MissingKey,
        "poles[0].name",
        Some(9),
    );
    let no_poles = &BASE[..BASE.find("[[poles]]").unwrap()];
    expect(no_poles, K::MissingKey, "poles", None);
    // (At the top: after `[system]` the key would belong to that table.)
    expect(
        &format!("poles = []\n{no_poles}"),
        K::MissingKey,
        "poles",
        Some(1),
    );
    // ... where it is an unknown key of [system].
    expect(
        &format!("{no_poles}poles = []\n"),
        K::UnknownKey,
        "system.poles",
        Some(9),
    );
}

#[test]
fn wrong_types() {
    let e = expect(
        &edit(BASE, "name = \"roll_yaw\"", "name = 3"),
        K::WrongType,
        "name",
        Some(1),
    );
    assert!(e.message.contains("an integer"), "{e}");
    let e = expect(
        &edit(
            BASE,
            "[\"1\", \"0\", \"0\", \"0\"]]",
            "[1, \"0\", \"0\", \"0\"]]",
        ),
        K::WrongType,
        "system.C[0][0]",
        Some(8),
    );
    assert!(e.message.contains("as strings"), "{e}");
    expect(
        &edit(BASE, "[[\"1\", \"h\",", "[\"1\", [\"h\","),
        K::WrongType,
        "system.A[0]",
        Some(7),
    );
    expect(
        &format!("{CTRL}[system.x]\n"),
        K::UnknownKey,
        "system.x",
        Some(10),
    );
    expect(
        &edit(CTRL, "B = ", "continuous = \"yes\"\nB = "),
        K::WrongType,
        "system.continuous",
        Some(6),
    );
    expect(
        &edit(
            BASE,
            "values = [\"0\", \"0\", \"0\", \"0\"]",
            "values = [\"0\", \"0\", \"0\", [\"0\", \"1\", \"2\"]]",
        ),
        K::WrongType,
        "poles[0].values[3]",
        Some(11),
    );
    expect(
        &edit(BASE, "h = \"0.5\"", "h = true"),
        K::WrongType,
        "values.h",
        Some(5),
    );
}

#[test]
fn bad_synthesis() {
    let e = expect(
        &edit(BASE, "\"observer\"", "\"estimator\""),
        K::BadSynthesis,
        "synthesis",
        Some(2),
    );
    assert!(e.message.contains("estimator"), "{e}");
}

// --------------------------------------------------------------- entries

#[test]
fn unknown_symbol_names_the_entry() {
    let e = expect(
        &edit(BASE, "\"a24*h\"", "\"a42*k\""),
        K::UnknownSymbol,
        "system.A[1][3]",
        Some(7),
    );
    assert!(
        e.message.contains("`k`") && e.message.contains("row 2, column 4"),
        "{e}"
    );
    let e = e.to_string();
    assert!(e.starts_with("t.toml:7: key `system.A[1][3]`: "), "{e}");
}

#[test]
fn unknown_symbol_on_its_own_line() {
    let text = edit(
        CTRL,
        "B = [[\"h^2/2\"], [\"h\"]]",
        "B = [[\"h^2/2\"],\n     [\"g\"]]",
    );
    expect(&text, K::UnknownSymbol, "system.B[1][0]", Some(7));
}

#[test]
fn unparsable_entry_reports_the_position() {
    let e = expect(
        &edit(BASE, "\"a13*h\"", "\"a13**h\""),
        K::BadExpression,
        "system.A[0][2]",
        Some(7),
    );
    assert!(e.message.contains("at character 5"), "{e}");
}

#[test]
fn hostile_expressions_are_refused_without_crashing() {
    // Left-deep sums are not bounded by the parser's nesting limit; the
    // evaluator and Drop recurse over them.
    for terms in [300, 3000, 300_000] {
        let long = format!("\"{}h\"", "h+".repeat(terms));
        expect(
            &edit(BASE, "\"a13*h\"", &long),
            K::BadExpression,
            "system.A[0][2]",
            Some(7),
        );
    }
    // Towers of powers would need gigabytes to evaluate.
    expect(
        &edit(BASE, "\"a13*h\"", "\"((h^1000)^1000)^1000\""),
        K::BadExpression,
        "system.A[0][2]",
        Some(7),
    );
    expect(
        &edit(BASE, "h = \"0.5\"", "h = \"((3^1000)^1000)^1000\""),
        K::BadExpression,
        "values.h",
        Some(5),
    );
}

// -------------------------------------------------------------- matrices

#[test]
fn empty_a() {
    let a = BASE.lines().nth(6).unwrap();
    expect(
        &edit(BASE, a, "A = []"),
        K::EmptyMatrix,
        "system.A",
        Some(7),
    );
    expect(
        &edit(BASE, a, "A = [[]]"),
        K::EmptyMatrix,
        "system.A",
        Some(7),
    );
}

#[test]
fn ragged_a() {
    let e = expect(
        &edit(
            BASE,
            "[\"0\", \"1\", \"0\", \"a24*h\"]",
            "[\"0\", \"1\", \"0\"]",
        ),
        K::RaggedMatrix,
        "system.A[1]",
        Some(7),
    );
    assert!(e.message.contains("row 2 has 3 entries"), "{e}");
}

#[test]
fn non_square_a() {
    let text = edit(
        CTRL,
        "A = [[\"1\", \"h\"], [\"0\", \"1\"]]",
        "A = [[\"1\", \"h\", \"0\"], [\"0\", \"1\", \"0\"]]",
    );
    let e = expect(&text, K::NotSquare, "system.A", Some(5));
    assert!(e.message.contains("2×3"), "{e}");
}

#[test]
fn c_with_wrong_columns_and_b_with_wrong_rows() {
    expect(
        &edit(
            BASE,
            "C = [[\"1\", \"0\", \"0\", \"0\"]]",
            "C = [[\"1\", \"0\", \"0\"]]",
        ),
        K::DimensionMismatch,
        "system.C",
        Some(8),
    );
    expect(
        &edit(CTRL, "B = [[\"h^2/2\"], [\"h\"]]", "B = [[\"h\"]]"),
        K::DimensionMismatch,
        "system.B",
        Some(6),
    );
    expect(
        &edit(
            BASE,
            "C = [[\"1\", \"0\", \"0\", \"0\"]]",
            "C = [[\"1\", \"0\", \"0\", \"0\"], [\"1\"]]",
        ),
        K::RaggedMatrix,
        "system.C[1]",
        Some(8),
    );
}

#[test]
fn output_count_out_of_range() {
    let five = "C = [[\"1\", \"0\", \"0\", \"0\"], [\"0\", \"1\", \"0\", \"0\"], [\"0\", \"0\", \"1\", \"0\"], [\"0\", \"0\", \"0\", \"1\"], [\"1\", \"1\", \"0\", \"0\"]]";
    expect(
        &edit(BASE, "C = [[\"1\", \"0\", \"0\", \"0\"]]", five),
        K::BadOutputCount,
        "system.C",
        Some(8),
    );
    expect(
        &edit(BASE, "C = [[\"1\", \"0\", \"0\", \"0\"]]", "C = []"),
        K::BadOutputCount,
        "system.C",
        Some(8),
    );
    expect(
        &edit(CTRL, "B = [[\"h^2/2\"], [\"h\"]]", "B = [[], []]"),
        K::BadOutputCount,
        "system.B",
        Some(6),
    );
    expect(
        &edit(
            CTRL,
            "B = [[\"h^2/2\"], [\"h\"]]",
            "B = [[\"1\", \"0\", \"1\"], [\"0\", \"1\", \"1\"]]",
        ),
        K::BadOutputCount,
        "system.B",
        Some(6),
    );
}

#[test]
fn observer_inputs_or_controller_with_c() {
    let c = "C = [[\"1\", \"0\", \"0\", \"0\"]]";
    // B in place of C: nothing is measured.
    let e = expect(
        &edit(BASE, c, "B = [[\"1\"], [\"0\"], [\"0\"], [\"0\"]]"),
        K::SynthesisMismatch,
        "system",
        Some(6),
    );
    assert!(e.message.contains("needs `C`"), "{e}");
    // C and B: an observer with one known input, named u1 by default.
    let s = Spec::from_str(
        Path::new("inputs.toml"),
        &edit(
            BASE,
            c,
            &format!("{c}\nB = [[\"1\"], [\"0\"], [\"0\"], [\"h\"]]"),
        ),
    )
    .expect("an observer may give B");
    let inputs = s.inputs().expect("known inputs");
    assert_eq!(inputs.names, vec!["u1".to_string()]);
    assert_eq!(inputs.b[3][0], Expr::parse("h").unwrap());
    assert_eq!(s.m(), 1, "m counts outputs, not inputs");
    expect(
        &edit(BASE, &format!("{c}\n"), ""),
        K::SynthesisMismatch,
        "system",
        Some(6),
    );
    expect(
        &edit(CTRL, "B = [[\"h^2/2\"], [\"h\"]]", "C = [[\"1\", \"0\"]]"),
        K::SynthesisMismatch,
        "system.C",
        Some(6),
    );
}

// ----------------------------------------------------------------- poles

#[test]
fn wrong_number_of_poles() {
    let v = "values = [\"0\", \"0\", \"0\", \"0\"]";
    expect(
        &edit(BASE, v, "values = [\"0\", \"0\", \"0\"]"),
        K::WrongPoleCount,
        "poles[0].values",
        Some(11),
    );
    // A complex pair counts two: 2 + 2 + 1 = 5 ≠ 4.
    let e = expect(
        &edit(BASE, v, "values = [[\"0\", \"1\"], [\"0\", \"2\"], \"0\"]"),
        K::WrongPoleCount,
        "poles[0].values",
        Some(11),
    );
    assert!(e.message.contains("5 poles"), "{e}");
    expect(
        &edit(BASE, v, "coefficients = [\"0\", \"0\", \"0\"]"),
        K::WrongPoleCount,
        "poles[0].coefficients",
        Some(11),
    );
    expect(
        &edit(BASE, "[\"p1\", \"p2\", \"p3\", \"p4\"]", "[\"p1\", \"p2\"]"),
        K::WrongPoleCount,
        "poles[1].symbols",
        Some(14),
    );
}

#[test]
fn duplicate_pole_set_names() {
    let e = expect(
        &edit(BASE, "name = \"tunable\"", "name = \"deadbeat\""),
        K::DuplicatePoleSet,
        "poles[1].name",
        Some(13),
    );
    assert!(e.message.contains("line 9"), "{e}");
}

#[test]
fn pole_set_with_none_or_two_forms() {
    expect(
        &edit(BASE, "values = [\"0\", \"0\", \"0\", \"0\"]\n", ""),
        K::PoleSetForm,
        "poles[0]",
        Some(9),
    );
    let text = edit(
        BASE,
        "symbols = [\"p1\", \"p2\", \"p3\", \"p4\"]",
        "symbols = [\"p1\", \"p2\", \"p3\", \"p4\"]\ncoefficients = [\"0\", \"0\", \"0\", \"0\"]",
    );
    expect(&text, K::PoleSetForm, "poles[1].coefficients", Some(15));
}

#[test]
fn zero_imaginary_part() {
    let text = edit(
        BASE,
        "values = [\"0\", \"0\", \"0\", \"0\"]",
        "values = [\"0\", \"0\", [\"0.5\", \"1 - 1\"]]",
    );
    expect(
        &text,
        K::ZeroImaginaryPart,
        "poles[0].values[2][1]",
        Some(11),
    );
}

#[test]
fn pole_values_may_not_mention_pole_symbols() {
    let text = edit(
        BASE,
        "values = [\"0\", \"0\", \"0\", \"0\"]",
        "values = [\"1 - h/10\", \"p1\", \"0\", \"0\"]",
    );
    let e = expect(&text, K::UnknownSymbol, "poles[0].values[1]", Some(11));
    assert!(e.message.contains("never pole symbols"), "{e}");
    let text = edit(
        BASE,
        "values = [\"0\", \"0\", \"0\", \"0\"]",
        "coefficients = [\"0\", \"0\", \"0\", \"q\"]",
    );
    expect(
        &text,
        K::UnknownSymbol,
        "poles[0].coefficients[3]",
        Some(11),
    );
}

// ----------------------------------------------------------- identifiers

#[test]
fn duplicate_names() {
    expect(
        &edit(BASE, "\"a31\", \"h\"]", "\"a31\", \"a13\", \"h\"]"),
        K::DuplicateName,
        "parameters[4]",
        Some(3),
    );
    expect(
        &edit(BASE, "\"p3\", \"p4\"", "\"p3\", \"p1\""),
        K::DuplicateName,
        "poles[1].symbols[3]",
        Some(14),
    );
    expect(
        &format!("states = [\"x\", \"x\"]\n{BASE}"),
        K::DuplicateName,
        "states[1]",
        Some(1),
    );
}

#[test]
fn pole_symbol_colliding_with_a_parameter() {
    let e = expect(
        &edit(BASE, "\"p2\", \"p3\"", "\"h\", \"p3\""),
        K::SymbolCollision,
        "poles[1].symbols[1]",
        Some(14),
    );
    assert!(e.message.contains("`h`"), "{e}");
}

#[test]
fn invalid_identifiers() {
    expect(
        &edit(BASE, "\"roll_yaw\"", "\"roll-yaw\""),
        K::InvalidIdentifier,
        "name",
        Some(1),
    );
    expect(
        &edit(BASE, "\"a42\", \"a31\"", "\"a42\", \"3a\""),
        K::InvalidIdentifier,
        "parameters[3]",
        Some(3),
    );
    expect(
        &edit(BASE, "\"a42\", \"a31\"", "\"a42\", \"ω\""),
        K::InvalidIdentifier,
        "parameters[3]",
        Some(3),
    );
    expect(
        &edit(BASE, "\"deadbeat\"", "\"dead beat\""),
        K::InvalidIdentifier,
        "poles[0].name",
        Some(10),
    );
    expect(
        &edit(BASE, "\"p4\"", "\"_\""),
        K::InvalidIdentifier,
        "poles[1].symbols[3]",
        Some(14),
    );
    let long = "x".repeat(64);
    expect(
        &edit(BASE, "\"a42\", \"a31\"", &format!("\"a42\", \"{long}\"")),
        K::InvalidIdentifier,
        "parameters[3]",
        Some(3),
    );
    expect(
        &format!("states = [\"x\", \"y.z\"]\n{BASE}"),
        K::InvalidIdentifier,
        "states[1]",
        Some(1),
    );
    // The longest generated name, `<name>_<set>_f32`, must fit in 63 characters.
    let set = "s".repeat(51);
    expect(
        &edit(BASE, "\"deadbeat\"", &format!("\"{set}\"")),
        K::InvalidIdentifier,
        "poles[0].name",
        Some(10),
    );
}

#[test]
fn reserved_identifiers() {
    let cases = [
        ("\"roll_yaw\"", "\"double\"", "name", 1),
        ("\"roll_yaw\"", "\"_roll\"", "name", 1),
        ("\"roll_yaw\"", "\"polesynth_x\"", "name", 1),
        ("\"roll_yaw\"", "\"core\"", "name", 1),
        ("\"a31\", \"h\"]", "\"a31\", \"fn\"]", "parameters[4]", 3),
        ("\"a31\", \"h\"]", "\"a31\", \"__h\"]", "parameters[4]", 3),
        ("\"a31\", \"h\"]", "\"a31\", \"_H\"]", "parameters[4]", 3),
        ("\"a31\", \"h\"]", "\"a31\", \"gain\"]", "parameters[4]", 3),
        ("\"a31\", \"h\"]", "\"a31\", \"t12\"]", "parameters[4]", 3),
        ("\"a31\", \"h\"]", "\"a31\", \"NAN\"]", "parameters[4]", 3),
        ("\"a31\", \"h\"]", "\"a31\", \"None\"]", "parameters[4]", 3),
        ("\"p4\"", "\"yield\"", "poles[1].symbols[3]", 14),
        ("\"tunable\"", "\"static\"", "poles[1].name", 13),
        ("\"tunable\"", "\"fast_f32\"", "poles[1].name", 13),
    ];
    for (from, to, key, line) in cases {
        expect(
            &edit(BASE, from, to),
            K::ReservedIdentifier,
            key,
            Some(line),
        );
    }
    expect(
        &format!("states = [\"x\", \"int\"]\n{BASE}"),
        K::ReservedIdentifier,
        "states[1]",
        Some(1),
    );
}

#[test]
fn wrong_number_of_state_names() {
    expect(
        &format!("states = [\"x\", \"y\"]\n{BASE}"),
        K::DimensionMismatch,
        "states",
        Some(1),
    );
}

// ---------------------------------------------------------------- values

#[test]
fn bad_values() {
    let h = "h = \"0.5\"";
    let e = expect(
        &edit(BASE, h, "h = \"0,5\""),
        K::BadExpression,
        "values.h",
        Some(5),
    );
    assert!(e.message.contains("at character 2"), "{e}");
    expect(
        &edit(BASE, h, "h = \"a13/2\""),
        K::NonConstant,
        "values.h",
        Some(5),
    );
    expect(
        &edit(BASE, h, "h = \"inf\""),
        K::NonFinite,
        "values.h",
        Some(5),
    );
    expect(
        &edit(BASE, h, "h = \"-NaN\""),
        K::NonFinite,
        "values.h",
        Some(5),
    );
    expect(
        &edit(BASE, h, "h = \"1/(2 - 2)\""),
        K::NonFinite,
        "values.h",
        Some(5),
    );
    expect(&edit(BASE, h, "h = inf"), K::NonFinite, "values.h", Some(5));
    expect(&edit(BASE, h, "h = nan"), K::NonFinite, "values.h", Some(5));
    let e = expect(
        &edit(BASE, h, "hh = \"1\""),
        K::NotAParameter,
        "values.hh",
        Some(5),
    );
    assert!(e.message.contains("a13"), "{e}");
}

#[test]
fn toml_numbers_in_values_are_exact() {
    let s = parse(&edit(BASE, "h = \"0.5\"", "h = 1_000.000_1")).unwrap();
    assert_eq!(s.values[0].1, q(10_000_001, 10_000));
    let s = parse(&edit(BASE, "h = \"0.5\"", "h = 1e-3")).unwrap();
    assert_eq!(s.values[0].1, q(1, 1000));
    let s = parse(&edit(BASE, "h = \"0.5\"", "h = -7")).unwrap();
    assert_eq!(s.values[0].1, q(-7, 1));
}

// --------------------------------------------------------- discretization

#[test]
fn continuous_requires_euler_and_step() {
    let b = "B = [[\"h^2/2\"], [\"h\"]]";
    let cont = |extra: &str| edit(CTRL, b, &format!("{b}\ncontinuous = true{extra}"));
    expect(
        &cont("\nstep = \"h\""),
        K::MissingKey,
        "system.discretization",
        Some(7),
    );
    expect(
        &cont("\ndiscretization = \"euler\""),
        K::MissingKey,
        "system.step",
        Some(7),
    );
    let e = expect(
        &cont("\ndiscretization = \"matched\"\nstep = \"h\""),
        K::UnsupportedDiscretization,
        "system.discretization",
        Some(8),
    );
    assert!(e.message.contains("matched"), "{e}");
    assert!(e.message.contains("\"zoh\", \"tustin\""), "{e}");
    expect(
        &cont("\ndiscretization = \"euler\"\nstep = \"k\""),
        K::UnknownSymbol,
        "system.step",
        Some(9),
    );
    expect(
        &cont("\ndiscretization = \"euler\"\nstep = \"1/2 - 1/2\""),
        K::NonPositiveStep,
        "system.step",
        Some(9),
    );
    expect(
        &cont("\ndiscretization = \"euler\"\nstep = \"-1\""),
        K::NonPositiveStep,
        "system.step",
        Some(9),
    );
}

#[test]
fn discretization_keys_need_continuous() {
    let b = "B = [[\"h^2/2\"], [\"h\"]]";
    expect(
        &edit(CTRL, b, &format!("{b}\ndiscretization = \"euler\"")),
        K::DiscretizationWithoutContinuous,
        "system.discretization",
        Some(7),
    );
    expect(
        &edit(CTRL, b, &format!("{b}\nstep = \"h\"")),
        K::DiscretizationWithoutContinuous,
        "system.step",
        Some(7),
    );
    expect(
        &edit(CTRL, b, &format!("{b}\ncontinuous = false\nstep = \"h\"")),
        K::DiscretizationWithoutContinuous,
        "system.step",
        Some(8),
    );
}

// ------------------------------------------------------------- robustness

#[test]
fn no_panic_on_truncated_or_mutated_specs() {
    // Every prefix, and every position overwritten by characters that matter
    // to TOML or to expressions: errors, never panics.
    let full =
        format!("{BASE}[[poles]]\nname = \"c\"\nvalues = [[\"0.5\", \"0.1\"], \"0\", \"0\"]\n");
    for (i, _) in full.char_indices() {
        let _ = parse(&full[..i]);
        for c in [
            '"', '[', ']', '=', '\n', '0', 'x', '^', '/', '(', '#', '.', ',',
        ] {
            let mut t = full.clone();
            let len = t[i..].chars().next().map_or(0, char::len_utf8);
            t.replace_range(i..i + len, c.encode_utf8(&mut [0; 4]));
            if let Err(e) = parse(&t) {
                assert!(!e.to_string().contains('\n'));
            }
        }
    }
}

// ---------------------------------------------------------------- envelope

#[test]
fn envelope_is_read_exactly_in_argument_order() {
    let text = format!(
        "{BASE}[envelope]\np2 = [\"0\", \"19/20\"]\nh = [\"0.25\", 1]\na13 = [\"-0.0012\", \"-0.001\"]\np1 = [\"0.5\", \"0.5\"]\n"
    );
    let s = parse(&text).unwrap();
    let names: Vec<&str> = s.envelope.bounds.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["a13", "h", "p1", "p2"]);
    let h = s.envelope.get("h").unwrap();
    assert_eq!((h.lo.clone(), h.hi.clone()), (q(1, 4), q(1, 1)));
    let a13 = s.envelope.get("a13").unwrap();
    assert_eq!(
        (a13.lo.clone(), a13.hi.clone()),
        (q(-12, 10000), q(-1, 1000))
    );
    // A point interval is a valid (degenerate) box.
    assert_eq!(s.envelope.get("p1").unwrap().lo, q(1, 2));
    assert_eq!(s.envelope.get("p2").unwrap().hi, q(19, 20));
    // a24, a42, a31 are unbounded: no box for a function that takes them.
    assert!(s.envelope.box_of(&s.parameters).is_none());
    assert!(s
        .envelope
        .box_of(&["h".to_string(), "p1".to_string()])
        .is_some());
    assert!(parse(BASE).unwrap().envelope.is_empty());
}

#[test]
fn envelope_errors_name_the_key_and_line() {
    let with = |entry: &str| format!("{BASE}[envelope]\n{entry}\n");
    expect(
        &with("h = [\"1\", \"0.5\"]"),
        K::BadEnvelope,
        "envelope.h",
        Some(16),
    );
    expect(&with("h = []"), K::BadEnvelope, "envelope.h", Some(16));
    expect(&with("h = [\"1\"]"), K::BadEnvelope, "envelope.h", Some(16));
    expect(
        &with("h = [\"0\", \"1\", \"2\"]"),
        K::BadEnvelope,
        "envelope.h",
        Some(16),
    );
    expect(&with("h = \"0.5\""), K::BadEnvelope, "envelope.h", Some(16));
    expect(
        &with("Omega = [\"0\", \"1\"]"),
        K::BadEnvelope,
        "envelope.Omega",
        Some(16),
    );
    expect(
        &with("h = [\"0\", \"x\"]"),
        K::NonConstant,
        "envelope.h[1]",
        Some(16),
    );
    expect(
        &with("h = [\"0\", \"inf\"]"),
        K::NonFinite,
        "envelope.h[1]",
        Some(16),
    );
    expect(
        &with("h = [true, \"1\"]"),
        K::WrongType,
        "envelope.h[0]",
        Some(16),
    );
}

/// docs/spec-reference.md documents every key the loader accepts: each
/// key of each fixed key list the loader refuses unknown keys against
/// (`polesynth::spec::KNOWN_KEYS`, the lists `Spec::load` itself reads)
/// appears as `` `key` `` in the section of its table, every top-level
/// table has a section of its own or a row of the top-level table, and
/// every discretization method and language the loader takes is spelled
/// there, so that the reference cannot go stale when a key is added.
#[test]
fn the_spec_reference_documents_every_key_the_loader_accepts() {
    let doc_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/spec-reference.md");
    let doc = std::fs::read_to_string(&doc_path).unwrap();
    let section = |heading: &str| -> String {
        let start = doc
            .lines()
            .position(|l| l.starts_with(heading))
            .unwrap_or_else(|| panic!("docs/spec-reference.md has no section `{heading}`"));
        doc.lines()
            .skip(start + 1)
            .take_while(|l| !l.starts_with("## "))
            .collect::<Vec<_>>()
            .join("\n")
    };
    for (table, keys) in polesynth::spec::KNOWN_KEYS {
        let heading = match *table {
            "" => "## Top level".to_string(),
            "poles" => "## `[[poles]]`".to_string(),
            t => format!("## `[{t}]`"),
        };
        let text = section(&heading);
        for key in *keys {
            let documented = text.contains(&format!("`{key}`"))
                || table.is_empty()
                    && (text.contains(&format!("`[{key}]`"))
                        || text.contains(&format!("`[[{key}]]`")));
            assert!(
                documented,
                "docs/spec-reference.md, section {heading}: key `{key}` is accepted by the \
                 loader but not documented"
            );
        }
    }
    // The tables keyed by the spec's own names have sections too.
    for t in [
        "values", "initial", "names", "envelope", "noise", "cost", "emit", "system",
    ] {
        section(&format!("## `[{t}]`"));
    }
    let system = section("## `[system]`");
    for m in [
        polesynth::spec::DiscretizationMethod::Euler,
        polesynth::spec::DiscretizationMethod::Zoh,
        polesynth::spec::DiscretizationMethod::Tustin,
    ] {
        assert!(
            system.contains(&format!("`\"{}\"`", m.as_str())),
            "{}",
            m.as_str()
        );
    }
    let emit = section("## `[emit]`");
    for l in polesynth::spec::Language::ALL {
        assert!(
            emit.contains(&format!("`\"{}\"`", l.as_str())),
            "{}",
            l.as_str()
        );
    }
}
