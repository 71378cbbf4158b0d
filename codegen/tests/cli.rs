//! The `polesynth` binary as users and outside tools drive it: exit codes,
//! the JSON contract of docs/contract.md, and one-line errors that name the file,
//! the line and the key — never a panic.

use std::path::PathBuf;

mod support;
use support::{repo, run};

/// Writes `text` to a fresh file under cargo's per-target temporary folder.
fn spec_file(name: &str, text: &[u8]) -> PathBuf {
    let path = support::scratch_file("cli-specs", &format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

const GOOD: &str = r#"name = "di"
synthesis = "observer"
parameters = ["h"]
[values]
h = "0.5"
[system]
A = [["1", "h"], ["0", "1"]]
C = [["1", "0"]]
[[poles]]
name = "deadbeat"
values = ["0", "0"]
"#;

#[test]
fn place_prints_the_verified_gain() {
    let r = run(&["place", "specs/roll_yaw.toml"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("eig(A + L C)"));
    assert!(r.stdout.contains("pole set `deadbeat`"));
    assert!(r.stdout.contains("characteristic polynomial"));
    assert!(r.stdout.contains("-4.0000000000000000e0"), "{}", r.stdout);
    assert!(r.stderr.is_empty(), "{}", r.stderr);
}

#[test]
fn place_json_follows_the_contract() {
    let r = run(&[
        "place",
        "specs/pitch.toml",
        "--json",
        "--set",
        "p1=0.1",
        "--set",
        "p2=0.2",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON");
    assert_eq!(v["name"], "pitch");
    assert_eq!(v["synthesis"], "observer");
    assert_eq!(v["convention"], "eig(A + L C)");
    let gains = v["gains"].as_object().unwrap();
    assert_eq!(
        gains.keys().collect::<Vec<_>>(),
        vec!["deadbeat", "smooth", "tunable"]
    );
    // Deadbeat pitch gain (−2, −1/h) at h = 1/2, exactly representable.
    let l = &gains["deadbeat"]["matrix"];
    assert_eq!(l[0][0].as_f64(), Some(-2.0));
    assert_eq!(l[1][0].as_f64(), Some(-2.0));
    for (_, g) in gains {
        let m = g["matrix"].as_array().unwrap();
        assert_eq!(m.len(), 2);
        assert_eq!(m[0].as_array().unwrap().len(), 1);
        let spectrum = g["spectrum"].as_array().unwrap();
        assert_eq!(spectrum.len(), 2);
        assert_eq!(spectrum[0].as_array().unwrap().len(), 2);
    }
}

#[test]
fn place_output_is_deterministic() {
    let a = run(&["place", "specs/roll_yaw.toml", "--json"]);
    let b = run(&["place", "specs/roll_yaw.toml", "--json"]);
    assert_eq!(a.code, 0);
    assert_eq!(a.stdout, b.stdout);
}

#[test]
fn set_overrides_and_selects() {
    let r = run(&[
        "place",
        "specs/pitch.toml",
        "--json",
        "--set",
        "h=0.25",
        "--poles",
        "deadbeat",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(v["gains"]["deadbeat"]["matrix"][1][0].as_f64(), Some(-4.0));
    assert!(v["gains"].get("smooth").is_none());
}

#[test]
fn symbolic_pole_sets_are_skipped_with_a_reason() {
    let r = run(&["place", "specs/pitch.toml", "--json"]);
    assert_eq!(r.code, 0);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert!(v["skipped"]["tunable"]
        .as_str()
        .unwrap()
        .contains("--set p1="));
}

#[test]
fn unobservable_pair_fails_with_exit_1_and_names_the_level() {
    let text = GOOD.replace(
        r#"A = [["1", "h"], ["0", "1"]]"#,
        r#"A = [["1", "0"], ["0", "1 + h"]]"#,
    );
    let path = spec_file("unobservable", text.as_bytes());
    let r = run(&["place", path.to_str().unwrap()]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("not observable"), "{}", r.stderr);
    assert!(r.stderr.contains("level 1"), "{}", r.stderr);
    assert_eq!(r.stderr.trim().lines().count(), 1, "{}", r.stderr);
}

#[test]
fn uncontrollable_pair_fails_with_exit_1() {
    let text = r#"name = "c"
synthesis = "controller"
parameters = []
[system]
A = [["1", "0"], ["0", "2"]]
B = [["1"], ["0"]]
[[poles]]
name = "deadbeat"
values = ["0", "0"]
"#;
    let path = spec_file("uncontrollable", text.as_bytes());
    let r = run(&["place", path.to_str().unwrap()]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("not controllable"), "{}", r.stderr);
}

#[test]
fn complex_pair_with_one_output_is_placed_through_the_characteristic_polynomial() {
    // With one output every level takes one real pole; the pair 0.5 ± 0.1i
    // is placed through (z − 0.5)² + 0.1² instead: eig(A + L C) holds it.
    let text = GOOD.replace(r#"values = ["0", "0"]"#, r#"values = [["0.5", "0.1"]]"#);
    let path = spec_file("complex_m1", text.as_bytes());
    let r = run(&["place", path.to_str().unwrap(), "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let spectrum = v["gains"]["deadbeat"]["spectrum"].as_array().unwrap();
    assert_eq!(spectrum.len(), 2);
    for z in spectrum {
        let (re, im) = (z[0].as_f64().unwrap(), z[1].as_f64().unwrap());
        // 1e-12: the measured distance is ~1e-16; a misplacement is ≥ 1e-3.
        assert!(
            (re - 0.5).abs() < 1e-12 && (im.abs() - 0.1).abs() < 1e-12,
            "{z}"
        );
    }
}

/// One bad spec per class of error: `(name, edit of GOOD, key expected in the
/// message, line expected)`. Every one must exit 2 with a single line naming
/// file, line and key, and must not panic.
#[test]
fn every_class_of_bad_input_exits_2_with_a_located_message() {
    let cases: &[(&str, &str, &str, &str, Option<usize>)] = &[
        (
            "unknown_symbol",
            r#"["1", "h"]"#,
            r#"["1", "k"]"#,
            "system.A[0][1]",
            Some(7),
        ),
        (
            "unparsable",
            r#"["1", "h"]"#,
            r#"["1", "h*"]"#,
            "system.A[0][1]",
            Some(7),
        ),
        (
            "non_square",
            r#"A = [["1", "h"], ["0", "1"]]"#,
            r#"A = [["1", "h"]]"#,
            "system.A",
            Some(7),
        ),
        (
            "c_columns",
            r#"C = [["1", "0"]]"#,
            r#"C = [["1", "0", "0"]]"#,
            "system.C",
            Some(8),
        ),
        (
            "pole_count",
            r#"values = ["0", "0"]"#,
            r#"values = ["0"]"#,
            "poles[0].values",
            Some(11),
        ),
        (
            "bad_ident",
            r#"name = "di""#,
            r#"name = "2di""#,
            "name",
            Some(1),
        ),
        (
            "keyword",
            r#"parameters = ["h"]"#,
            r#"parameters = ["h", "int"]"#,
            "parameters[1]",
            Some(3),
        ),
        (
            "bad_value",
            r#"h = "0.5""#,
            r#"h = "nan""#,
            "values.h",
            Some(5),
        ),
        (
            "unknown_key",
            r#"[values]"#,
            "colour = \"red\"\n[values]",
            "colour",
            Some(4),
        ),
        (
            "bad_synthesis",
            r#"synthesis = "observer""#,
            r#"synthesis = "estimator""#,
            "synthesis",
            Some(2),
        ),
        ("toml_syntax", r#"[values]"#, r#"[values"#, "", Some(4)),
    ];
    for (name, from, to, key, line) in cases {
        assert_eq!(GOOD.matches(from).count(), 1, "{name}: ambiguous edit");
        let text = GOOD.replacen(from, to, 1);
        let path = spec_file(name, text.as_bytes());
        let r = run(&["place", path.to_str().unwrap()]);
        assert_eq!(r.code, 2, "{name}: exit {} — {}", r.code, r.stderr);
        assert!(!r.stderr.contains("panicked"), "{name}: {}", r.stderr);
        assert_eq!(r.stderr.trim().lines().count(), 1, "{name}: {}", r.stderr);
        assert!(
            r.stderr.contains(path.to_str().unwrap()),
            "{name}: names the file: {}",
            r.stderr
        );
        if !key.is_empty() {
            assert!(
                r.stderr.contains(&format!("`{key}`")),
                "{name}: names key {key}: {}",
                r.stderr
            );
        }
        if let Some(l) = line {
            assert!(
                r.stderr.contains(&format!(":{l}:")),
                "{name}: names line {l}: {}",
                r.stderr
            );
        }
        assert!(r.stdout.is_empty(), "{name}: no partial output");
    }
}

#[test]
fn duplicate_pole_sets_and_non_utf8_and_missing_values() {
    let dup = format!("{GOOD}[[poles]]\nname = \"deadbeat\"\nvalues = [\"0.1\", \"0.2\"]\n");
    let missing = GOOD.replace("[values]\nh = \"0.5\"\n", "");
    let mut bytes = GOOD.as_bytes().to_vec();
    bytes.extend_from_slice(b"# \xff\xfe\n");
    for (name, text, needle) in [
        ("dup", dup.into_bytes(), "deadbeat"),
        ("missing_value", missing.into_bytes(), "h"),
        ("non_utf8", bytes, "UTF-8"),
    ] {
        let path = spec_file(name, &text);
        let r = run(&["place", path.to_str().unwrap()]);
        assert_eq!(r.code, 2, "{name}: {}", r.stderr);
        assert!(r.stderr.contains(needle), "{name}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{name}: {}", r.stderr);
    }
}

#[test]
fn bad_command_line_is_exit_2() {
    for args in [
        vec!["place", "specs/pitch.toml", "--set", "h"],
        vec!["place", "specs/pitch.toml", "--set", "nosuch=1"],
        vec!["place", "specs/pitch.toml", "--set", "h=1/0"],
        vec!["place", "specs/pitch.toml", "--set", "p1=h"],
        vec!["place", "specs/pitch.toml", "--poles", "nosuch"],
        vec!["place", "specs/does_not_exist.toml"],
        vec!["place"],
        vec!["frobnicate"],
    ] {
        let r = run(&args);
        assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{args:?}: {}", r.stderr);
    }
}

#[test]
fn division_by_zero_at_the_values_is_located() {
    let text = GOOD.replace(r#"["1", "h"]"#, r#"["1", "1/(h - 1/2)"]"#);
    let path = spec_file("div0", text.as_bytes());
    let r = run(&["place", path.to_str().unwrap()]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("system.A[0][1]"), "{}", r.stderr);
}

#[test]
fn derive_json_follows_the_contract_and_its_expressions_parse_back() {
    use polesynth::algebra::{RationalFunction, Ring};
    let r = run(&["derive", "specs/roll_yaw.toml", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON");
    assert_eq!(v["name"], "roll_yaw");
    assert_eq!(v["synthesis"], "observer");
    assert_eq!(v["convention"], "eig(A + L C)");
    let spec = polesynth::spec::Spec::load(&repo().join("specs/roll_yaw.toml")).unwrap();
    for (i, set) in spec.pole_sets.iter().enumerate() {
        let g = &v["gains"][&set.name];
        let args: Vec<String> = g["arguments"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_str().unwrap().to_string())
            .collect();
        let ring = Ring::new(&args).unwrap();
        let derived = polesynth::derive::derive(&spec, i).unwrap();
        let m = g["matrix"].as_array().unwrap();
        assert_eq!(m.len(), 4, "L is n×m = 4×1");
        for (row, want) in m.iter().zip(&derived.gain) {
            let row = row.as_array().unwrap();
            assert_eq!(row.len(), 1);
            let got = RationalFunction::parse(&ring, row[0].as_str().unwrap()).unwrap();
            assert_eq!(
                got, want[0],
                "{}: printed form parses back to the gain",
                set.name
            );
        }
        let conds: Vec<&str> = g["conditions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_str().unwrap())
            .collect();
        assert!(conds.contains(&"Jx + Jy - Jz"), "{conds:?}");
    }
}

#[test]
fn derive_reports_and_fails_like_place() {
    let md = run(&["derive", "specs/pitch.toml", "--markdown"]);
    assert_eq!(md.code, 0, "{}", md.stderr);
    assert!(md.stdout.contains("$$") && md.stdout.contains("\\neq 0"));
    let tex = run(&[
        "derive",
        "specs/pitch.toml",
        "--latex",
        "--poles",
        "deadbeat",
    ]);
    assert_eq!(tex.code, 0);
    assert!(tex.stdout.contains("\\begin{pmatrix}"));
    let text = run(&["derive", "specs/pitch.toml"]);
    assert!(text.stdout.contains("L[2] = -1/h"), "{}", text.stdout);
    assert!(text.stdout.contains("h ≠ 0"));

    let unobservable = GOOD.replace(
        r#"A = [["1", "h"], ["0", "1"]]"#,
        r#"A = [["1", "0"], ["0", "1 + h"]]"#,
    );
    let path = spec_file("derive_unobservable", unobservable.as_bytes());
    let r = run(&["derive", path.to_str().unwrap()]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("not observable"), "{}", r.stderr);

    let bad = GOOD.replace(r#"["1", "h"]"#, r#"["1", "k"]"#);
    let path = spec_file("derive_bad", bad.as_bytes());
    let r = run(&["derive", path.to_str().unwrap()]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("system.A[0][1]"), "{}", r.stderr);
    assert!(r.stdout.is_empty());
}

/// `generate` and `gains!` refuse the same specs with the same one-line
/// message, because both run `polesynth::pipeline::generate`: the macro's
/// message is locked by its trybuild case (`macros/tests/ui/<case>.stderr`,
/// which names the spec relative to trybuild's crate, `../../../../`), and
/// the command line's must be that line with the path as given here.
#[test]
fn generate_and_the_macro_refuse_with_the_same_message() {
    let out = support::scratch_dir("cli-refusals", "out");
    for (case, code) in [
        ("unstable", 2),
        ("envelope_vanishes", 1),
        ("unobservable", 1),
    ] {
        let spec = format!("macros/tests/ui/specs/{case}.toml");
        let r = run(&["generate", &spec, "--out", out.to_str().unwrap()]);
        assert_eq!(r.code, code, "{case}: {}", r.stderr);
        let cli = r
            .stderr
            .trim_end()
            .strip_prefix("polesynth: error: ")
            .unwrap_or_else(|| panic!("{case}: {}", r.stderr))
            .to_string();
        let stderr =
            std::fs::read_to_string(repo().join(format!("macros/tests/ui/{case}.stderr"))).unwrap();
        let first = stderr.lines().next().unwrap();
        let macro_message = first
            .strip_prefix("error: ../../../../")
            .unwrap_or_else(|| panic!("{case}: {first}"));
        assert_eq!(cli, macro_message, "{case}");
        // Nothing was written for the refused spec.
        assert!(std::fs::read_dir(&out).unwrap().next().is_none(), "{case}");
    }
}

/// A `[values]` point where a listed condition vanishes: `derive` warns
/// (its formulas hold wherever the condition does) and exits 0, `generate`
/// refuses (exit 2) at the `[values]` key, writing nothing.
#[test]
fn values_on_a_vanishing_condition_are_flagged_by_derive_and_generate() {
    let text = GOOD.replace(r#"h = "0.5""#, r#"h = "0""#);
    let path = spec_file("values_vanish", text.as_bytes());
    let p = path.to_str().unwrap();
    let at = format!(
        "{p}:5: key `values.h`: pole set `deadbeat`: the condition `h ≠ 0` vanishes at the \
         spec's values (h = 0): the gain's formula is undefined there"
    );
    let d = run(&["derive", p]);
    assert_eq!(d.code, 0, "{}", d.stderr);
    assert_eq!(
        d.stderr,
        format!(
            "polesynth: warning: {at}; the formulas below hold wherever the condition does \
             (generate refuses these values)\n"
        )
    );
    assert!(d.stdout.contains("L[2] = -1/h"), "{}", d.stdout);
    let out = support::scratch_dir("cli-values-vanish", "out");
    let g = run(&["generate", p, "--out", out.to_str().unwrap()]);
    assert_eq!(g.code, 2, "{}", g.stderr);
    assert_eq!(
        g.stderr,
        format!(
            "polesynth: error: {at}; generate refuses to write code that fails at the spec's \
             own values (fix [values] or the model)\n"
        )
    );
    assert!(std::fs::read_dir(&out).unwrap().next().is_none());
    // Away from the vanishing point nothing is said.
    let ok = run(&[
        "derive",
        spec_file("values_fine", GOOD.as_bytes()).to_str().unwrap(),
    ]);
    assert_eq!((ok.code, ok.stderr.as_str()), (0, ""));
}

/// The unobservable message says where the rank was decided: `generate`
/// (and `derive`) at generic parameter points, whatever the `[values]`;
/// `place` at the given values.
#[test]
fn the_unobservable_message_says_which_values_it_holds_for() {
    let text = GOOD.replace(
        r#"A = [["1", "h"], ["0", "1"]]"#,
        r#"A = [["1", "0"], ["0", "1 + h"]]"#,
    );
    let path = spec_file("unobservable_where", text.as_bytes());
    let p = path.to_str().unwrap();
    let out = support::scratch_dir("cli-unobservable", "out");
    let g = run(&["generate", p, "--out", out.to_str().unwrap()]);
    assert_eq!(g.code, 1, "{}", g.stderr);
    assert_eq!(
        g.stderr,
        format!(
            "polesynth: error: {p}:8: key `system.C`: pole set `deadbeat`: for generic \
             parameter values, the pair is not observable: the outputs cannot tell the states \
             apart along the direction x2 (a change of the state in that direction changes no \
             measurement, ever); the observability matrix has rank 1 < n = 2 (exact, at each \
             of three generic rational parameter points, whatever the spec's [values]; in the \
             decomposition: level 1, where B_1 has rank 0, needs at least 1)\n"
        )
    );
    let pl = run(&["place", p]);
    assert_eq!(pl.code, 1, "{}", pl.stderr);
    assert!(
        pl.stderr
            .contains("rank 1 < n = 2 (exact, at the given parameter values; in the"),
        "{}",
        pl.stderr
    );
    assert!(!pl.stderr.contains("generic"), "{}", pl.stderr);
}

/// A complex pole written in one string gets the pair to write instead
/// (also with spaces, a `j` and a negative imaginary part: the pair is
/// re ± i·im).
#[test]
fn a_complex_pole_in_one_string_gets_the_pair_as_a_hint() {
    for (pole, at) in [("0.5+0.2i", 8), ("0.5 - 0.2j", 10)] {
        let text = GOOD.replace(r#"values = ["0", "0"]"#, &format!("values = [\"{pole}\"]"));
        let path = spec_file(&format!("complex_string_{at}"), text.as_bytes());
        let p = path.to_str().unwrap();
        let r = run(&["derive", p]);
        assert_eq!(r.code, 2, "{}", r.stderr);
        assert_eq!(
            r.stderr,
            format!(
                "polesynth: error: {p}:11: key `poles[0].values[0]`: pole: cannot parse \
                 `{pole}`: a number may not run into a name (write `2*x`, not `2x`) (at \
                 character {at}); a complex pole is written as the pair [\"re\", \"im\"] \
                 (re ± i·im): [\"0.5\", \"0.2\"]\n"
            )
        );
    }
}

/// Every file `generate --out DIR` writes (every language, and the Gappa,
/// ACSL and FPCore files inside DIR) is complete for review: each file
/// name or document it mentions is a file of DIR (relative to DIR or to
/// the file's own directory), and none cites a URL. The one name of a file
/// outside DIR allowed is the spec's, in the provenance line that says
/// where the file came from (with the spec's SHA-256).
#[test]
fn generate_writes_a_self_contained_directory() {
    let out = support::scratch_dir("cli-vendored", "out");
    let o = out.to_str().unwrap().to_string();
    let r = run(&[
        "generate",
        "specs/pitch.toml",
        "--out",
        &o,
        "--lang",
        "c,rust,matlab,python",
        "--gappa",
        &format!("{o}/gappa"),
        "--acsl",
        &format!("{o}/acsl"),
        "--fpcore",
        &format!("{o}/fpcore"),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let mut files = Vec::new();
    let mut stack = vec![out.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.push(p);
            }
        }
    }
    files.sort();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.strip_prefix(&out).unwrap().to_string_lossy().into_owned())
        .collect();
    for want in [
        "c/pitch.h",
        "c/pitch.c",
        "c/pitch_values.h",
        "src/pitch.rs",
        "src/lib.rs",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} not written: {names:?}"
        );
    }
    let extensions = [
        "md", "h", "c", "rs", "toml", "g", "m", "py", "fpcore", "txt", "json", "csv", "pdf",
    ];
    let mut checked = 0;
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let shown = f.strip_prefix(&out).unwrap().display().to_string();
        assert!(
            !text.contains("http://") && !text.contains("https://"),
            "{shown} cites a URL"
        );
        for (n, line) in text.lines().enumerate() {
            for word in line.split(|c: char| !(c.is_ascii_alphanumeric() || "_./-".contains(c))) {
                let word = word.trim_end_matches('.');
                let Some((stem, ext)) = word.rsplit_once('.') else {
                    continue;
                };
                // `e.g.` is no Gappa script.
                if stem.len() < 2
                    || !stem.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
                    || !extensions.contains(&ext)
                {
                    continue;
                }
                checked += 1;
                let provenance = word == "specs/pitch.toml"
                    && line.contains(&format!("from {word} -- do not edit"));
                // Frama-C's own header, which the EVA driver includes.
                let tool_header = word == "__fc_builtin.h";
                let here = f.parent().unwrap().join(word);
                // A bare name of a written file: the EVA driver's `pitch.h`
                // and its command line's `pitch.c` (in DIR/c, beside it in a
                // run with `--acsl DIR/c`).
                let written = !word.contains('/')
                    && files
                        .iter()
                        .any(|g| g.file_name().is_some_and(|b| b == word));
                assert!(
                    provenance
                        || tool_header
                        || out.join(word).is_file()
                        || here.is_file()
                        || written,
                    "{shown}:{}: `{word}` is not a file of the vendored directory: {line}",
                    n + 1
                );
            }
        }
    }
    assert!(
        checked > 0,
        "no file reference found at all: the scan is broken"
    );
}
