//! Shared by `emit_matlab.rs` and `emit_python.rs`: every function of the
//! C generated for `specs/*.toml` and the models of `tests/data/` is called
//! over one sweep of inputs — the spec's values, the envelope's ends and
//! points beyond them, the arguments where a typical condition factor
//! vanishes (an argument zero, two equal, one the sum of two others), NaN,
//! ±∞, the extremes of the format, random points — and the MATLAB/Octave
//! function files or the Python module of the same spec must return the
//! same code for every call and, on code 0, the same output bits (compared
//! as the hex of the IEEE bits, f64 and f32).
//!
//! The C functions are found from the generated header's prototypes, so
//! the sweep covers every emitted function (gains, fast paths, the
//! observer update and its per-pole-set names) without a list kept by
//! hand.

use polesynth::linalg::scalar::to_f64_nearest;
use polesynth::spec::{Language, Spec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every spec the sweep covers: those of `specs/` and `tests/data/` that
/// have generated code, except the spacecraft-scale flexible models
/// (`tests/data/flex*.toml`) and the robust-placement models
/// (`tests/data/robust_*.toml`): their exact formulas take seconds to
/// minutes to lower even in a release build (robust_observer6x2,
/// robust_observer7x3 and robust_controller8x3 are then refused by
/// `generate`: a constant overflows the format), and the printers are the
/// same per AST node on every model, so the small models exercise every
/// node;
/// `tests/tests/flexible.rs` checks the flexible models' C against exact
/// evaluation and `tests/tests/robust.rs` the robust gains exactly. A model whose zero-order hold has no closed form
/// (`discretization = "zoh"` with eigenvalues that are not rational in the
/// parameters) has none — every symbolic command refuses it at
/// `system.discretization`; only the numeric commands use it. The DC motor
/// (`tests/data/dc_motor_zoh.toml`) has a hold in the exponential argument
/// `exp_lambda1` and is generated like any other.
pub fn spec_files() -> Vec<PathBuf> {
    all_spec_files()
        .into_iter()
        .filter(|p| {
            !p.file_name().is_some_and(|n| {
                let n = n.to_string_lossy();
                n.starts_with("flex") || n.starts_with("robust_")
            })
        })
        .filter(|p| {
            let spec = Spec::load(p).unwrap();
            !spec.pole_sets.is_empty()
                && match polesynth::pipeline::refuse_unstable(&spec).and_then(|()| {
                    polesynth::pipeline::derive_all(
                        &spec,
                        Some(&spec.pole_sets[0].name),
                        &polesynth::pipeline::Budget::unlimited(),
                        &polesynth::pipeline::Quiet,
                    )
                    .map(|_| ())
                }) {
                    Ok(()) => true,
                    Err(e) => {
                        assert_eq!(
                            e.key.as_deref(),
                            Some("system.discretization"),
                            "{}: {e}",
                            p.display()
                        );
                        false
                    }
                }
        })
        .collect()
}

fn all_spec_files() -> Vec<PathBuf> {
    let mut out = Vec::new();
    for dir in ["specs", "tests/data"] {
        let mut v: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        v.sort();
        out.extend(v);
    }
    out
}

/// Whether `program --version` runs; absent, a skip with a note unless
/// `require` (an environment variable) is set to 1.
pub fn tool_present(program: &str, require: &str) -> bool {
    let ok = Command::new(program)
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        assert!(
            std::env::var(require).as_deref() != Ok("1"),
            "{program} is not installed and {require}=1"
        );
        eprintln!(
            "note: {program} is not installed; the test is skipped (set {require}=1 to fail)"
        );
    }
    ok
}

/// An argument of a C function: a scalar or an array of `len` entries.
#[derive(Clone, Debug)]
pub struct Arg {
    pub name: String,
    pub len: Option<usize>,
}

/// One generated C function, as its prototype declares it.
#[derive(Clone, Debug)]
pub struct CFunction {
    pub name: String,
    pub single: bool,
    pub args: Vec<Arg>,
    pub outputs: usize,
}

/// The prototypes of a generated header (the `.c` defines each).
pub fn functions(header: &str) -> Vec<CFunction> {
    let mut defines: BTreeMap<String, usize> = BTreeMap::new();
    for l in header.lines() {
        let w: Vec<&str> = l.split_whitespace().collect();
        if w.len() >= 3 && w[0] == "#define" {
            if let Ok(v) = w[2].parse() {
                defines.insert(w[1].to_string(), v);
            }
        }
    }
    let size = |s: &str| -> usize {
        s.split('*')
            .map(|t| {
                let t = t.trim();
                t.parse()
                    .unwrap_or_else(|_| *defines.get(t).unwrap_or_else(|| panic!("size {t}")))
            })
            .product()
    };
    let mut out = Vec::new();
    for l in header.lines() {
        let Some(rest) = l.strip_prefix("int ") else {
            continue;
        };
        let Some(rest) = rest.strip_suffix(");") else {
            continue;
        };
        let (name, args) = rest.split_once('(').unwrap();
        let mut parsed: Vec<(Arg, bool)> = args
            .split(", ")
            .map(|a| {
                let a = a.strip_prefix("const ").unwrap_or(a);
                let (ty, decl) = a.split_once(' ').unwrap();
                let single = ty == "float";
                assert!(single || ty == "double", "type {ty} in {l}");
                match decl.split_once('[') {
                    Some((n, len)) => (
                        Arg {
                            name: n.to_string(),
                            len: Some(size(len.trim_end_matches(']'))),
                        },
                        single,
                    ),
                    None => (
                        Arg {
                            name: decl.to_string(),
                            len: None,
                        },
                        single,
                    ),
                }
            })
            .collect();
        let (output, single) = parsed.pop().unwrap();
        out.push(CFunction {
            name: name.to_string(),
            single,
            args: parsed.into_iter().map(|(a, _)| a).collect(),
            outputs: output.len.unwrap(),
        });
    }
    out
}

/// One call: the function's index and its inputs, flattened (each a
/// double; for an f32 function a binary32 value).
pub type Call = (usize, Vec<f64>);

fn special() -> Vec<f64> {
    vec![
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.5,
        2.0,
        -0.25,
        1e-8,
        1e-300,
        5e-324,
        1e300,
        f64::MAX,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ]
}

/// The box of the update's fast path (`<name>_step_envelope`) by C array
/// argument (`gain`, `x`, `y`, `u`): one `(lo, hi)` per entry.
pub type StepBox = BTreeMap<&'static str, Vec<(f64, f64)>>;

/// The box of `spec`'s update fast path as the pipeline builds it, `None`
/// when the spec has none.
pub fn step_box(spec: &Spec) -> Option<StepBox> {
    let unit = polesynth::pipeline::generate(
        spec,
        &polesynth::pipeline::Budget::unlimited(),
        &polesynth::pipeline::Quiet,
    )
    .ok()?;
    let (s, fast) = (unit.step.as_ref()?, unit.step_envelope.as_ref()?);
    let ends: Vec<(f64, f64)> = fast
        .bx
        .iter()
        .map(|iv| (to_f64_nearest(&iv.lo), to_f64_nearest(&iv.hi)))
        .collect();
    let (k, nm) = (s.parameters, s.n * s.m);
    let mut out = StepBox::new();
    out.insert("gain", ends[k..k + nm].to_vec());
    out.insert("x", ends[k + nm..k + nm + s.n].to_vec());
    out.insert("y", ends[k + nm + s.n..k + nm + s.n + s.m].to_vec());
    out.insert("u", ends[k + nm + s.n + s.m..].to_vec());
    Some(out)
}

/// The sweep of one function of `spec`; `inside`, for the update's fast
/// path, is its box, from which the arrays of some points are drawn (so
/// that the sweep reaches its success path: random arrays fall outside).
pub fn sweep(
    spec: &Spec,
    f: &CFunction,
    index: usize,
    rng: &mut ChaCha8Rng,
    inside: Option<&StepBox>,
) -> Vec<Call> {
    let scalars: Vec<&Arg> = f.args.iter().filter(|a| a.len.is_none()).collect();
    let value = |name: &str| -> Option<f64> {
        spec.values
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, q)| to_f64_nearest(q))
    };
    let bounds = |name: &str| -> Option<(f64, f64)> {
        spec.envelope
            .bounds
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, iv)| (to_f64_nearest(&iv.lo), to_f64_nearest(&iv.hi)))
    };
    let base: Vec<f64> = scalars
        .iter()
        .map(|a| {
            value(&a.name)
                .or_else(|| bounds(&a.name).map(|(lo, hi)| 0.5 * (lo + hi)))
                .unwrap_or(0.3)
        })
        .collect();
    let mut points: Vec<Vec<f64>> = vec![base.clone()];
    let k = scalars.len();
    for i in 0..k {
        let mut pool = special();
        if let Some((lo, hi)) = bounds(&scalars[i].name) {
            let w = hi - lo;
            pool.extend([lo, hi, lo - 0.5 * w, hi + 0.5 * w, 2.0 * hi + 1.0]);
        }
        for v in pool {
            let mut p = base.clone();
            p[i] = v;
            points.push(p);
        }
        // Where a factor of the usual forms vanishes: x_i = x_j,
        // x_i = -x_j, x_i = x_j + x_l.
        for j in 0..k {
            if j == i {
                continue;
            }
            for v in [base[j], -base[j]] {
                let mut p = base.clone();
                p[i] = v;
                points.push(p);
            }
            for l in j + 1..k {
                if l != i {
                    let mut p = base.clone();
                    p[i] = base[j] + base[l];
                    points.push(p);
                }
            }
        }
    }
    // The envelope's corners (first two bounded arguments) and random
    // points inside it and around the spec's values.
    // A function of arrays alone (the control law u = K x̂) has no
    // scalar points above: more random points, a quarter of them with
    // special values in the arrays, so that its failures are exercised.
    let random_points = if k == 0 { 200 } else { 40 };
    for _ in 0..random_points {
        let p: Vec<f64> = scalars
            .iter()
            .zip(&base)
            .map(|(a, b)| match bounds(&a.name) {
                Some((lo, hi)) if rng.gen_bool(0.7) => {
                    if rng.gen_bool(0.2) {
                        if rng.gen_bool(0.5) {
                            lo
                        } else {
                            hi
                        }
                    } else {
                        rng.gen_range(lo..=hi)
                    }
                }
                _ => {
                    let s = 10f64.powf(rng.gen_range(-3.0..3.0));
                    if rng.gen_bool(0.5) {
                        b * s
                    } else {
                        -b * s
                    }
                }
            })
            .collect();
        points.push(p);
    }
    let arrays = |rng: &mut ChaCha8Rng, wild: bool| -> Vec<Vec<f64>> {
        f.args
            .iter()
            .filter_map(|a| a.len)
            .map(|n| {
                (0..n)
                    .map(|_| {
                        if wild && rng.gen_bool(0.3) {
                            special()[rng.gen_range(0..special().len())]
                        } else {
                            rng.gen_range(-3.0..3.0)
                        }
                    })
                    .collect()
            })
            .collect()
    };
    let round = |x: f64| if f.single { x as f32 as f64 } else { x };
    let mut calls = Vec::new();
    for (n, p) in points.iter().enumerate() {
        // The update: every point with finite state data, and every
        // fourth with special values in the arrays too.
        let arr = match inside {
            // Strictly inside each entry's interval: rounding to f32 stays in.
            Some(b) if n == 0 || n % 4 == 1 => f
                .args
                .iter()
                .filter(|a| a.len.is_some())
                .map(|a| {
                    b[a.name.as_str()]
                        .iter()
                        .map(|&(lo, hi)| lo + (hi - lo) * rng.gen_range(0.1..0.9))
                        .collect()
                })
                .collect(),
            _ => arrays(rng, n % 4 == 3),
        };
        let mut s = p.iter();
        let mut a = arr.iter();
        let mut flat = Vec::new();
        for arg in &f.args {
            match arg.len {
                None => flat.push(round(*s.next().unwrap())),
                Some(_) => flat.extend(a.next().unwrap().iter().map(|x| round(*x))),
            }
        }
        calls.push((index, flat));
    }
    calls
}

/// Generates the C and `lang`'s files of `spec_path` into `dir` and
/// returns the spec and its C functions.
pub fn generate(spec_path: &Path, dir: &Path, lang: Language) -> (Spec, Vec<CFunction>) {
    let mut spec = Spec::load(spec_path).unwrap();
    spec.emit.languages = vec![Language::C, lang];
    let outputs = polesynth::cli::generate::render(&spec, dir)
        .unwrap_or_else(|e| panic!("{}: {e}", spec_path.display()));
    for o in &outputs {
        std::fs::create_dir_all(o.path.parent().unwrap()).unwrap();
        std::fs::write(&o.path, &o.text).unwrap();
    }
    let header = std::fs::read_to_string(dir.join("c").join(format!("{}.h", spec.name))).unwrap();
    let fs = functions(&header);
    assert!(!fs.is_empty(), "{}: no prototypes", spec_path.display());
    (spec, fs)
}

/// The input file all three runs read: `index hex…` per call.
pub fn input_text(calls: &[Call]) -> String {
    let mut s = String::new();
    for (k, args) in calls {
        let _ = write!(s, "{k}");
        for a in args {
            let _ = write!(s, " {:016x}", a.to_bits());
        }
        s.push('\n');
    }
    s
}

/// Compiles the spec's C with a harness that answers each input line with
/// `code` and, on code 0, the output bits; runs it over `calls`.
pub fn run_c(dir: &Path, name: &str, fs: &[CFunction], calls: &[Call]) -> Vec<String> {
    let mut h = format!(
        "#include <stdio.h>\n#include <string.h>\n#include <stdint.h>\n#include \"{name}.h\"\n\
         static double rd(void) {{ unsigned long long b; double d; uint64_t u; if (scanf(\"%llx\", &b) != 1) return 0.0; u = (uint64_t)b; memcpy(&d, &u, 8); return d; }}\n\
         static void pd(double x) {{ uint64_t u; memcpy(&u, &x, 8); printf(\" %016llx\", (unsigned long long)u); }}\n\
         static void pf(float x) {{ uint32_t u; memcpy(&u, &x, 4); printf(\" %08x\", (unsigned)u); }}\n\
         int main(void)\n{{\n    int k;\n    (void)pd; (void)pf; /* a selection may write one precision only */\n    while (scanf(\"%d\", &k) == 1) {{\n        int rc = 0, i;\n        switch (k) {{\n"
    );
    for (j, f) in fs.iter().enumerate() {
        let t = if f.single { "float" } else { "double" };
        let p = if f.single { "pf" } else { "pd" };
        let _ = writeln!(h, "        case {j}: {{");
        let mut names = Vec::new();
        for (i, a) in f.args.iter().enumerate() {
            match a.len {
                None => {
                    let _ = writeln!(h, "            {t} a{i} = ({t})rd();");
                }
                Some(n) => {
                    let _ = writeln!(
                        h,
                        "            {t} a{i}[{n}]; for (i = 0; i < {n}; i++) a{i}[i] = ({t})rd();"
                    );
                }
            }
            names.push(format!("a{i}"));
        }
        let _ = writeln!(
            h,
            "            {t} out[{n}];\n            rc = {f}({args}{sep}out);\n            printf(\"%d\", rc);\n            if (rc == 0) for (i = 0; i < {n}; i++) {p}(out[i]);\n            break;\n        }}",
            n = f.outputs,
            f = f.name,
            args = names.join(", "),
            sep = if names.is_empty() { "" } else { ", " },
        );
    }
    h.push_str("        default: return 1;\n        }\n        printf(\"\\n\");\n    }\n    return 0;\n}\n");
    let c = dir.join("c");
    std::fs::write(c.join("harness.c"), h).unwrap();
    let exe = dir.join("harness");
    let out = Command::new("gcc")
        .args([
            "-std=c99",
            "-O2",
            "-ffp-contract=off",
            "-Wall",
            "-Werror",
            "-I",
        ])
        .arg(&c)
        .arg(c.join("harness.c"))
        .arg(c.join(format!("{name}.c")))
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("gcc runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let input = dir.join("calls.txt");
    std::fs::write(&input, input_text(calls)).unwrap();
    let out = Command::new(&exe)
        .stdin(std::fs::File::open(&input).unwrap())
        .output()
        .unwrap();
    assert!(out.status.success(), "the C harness failed");
    lines(&out.stdout)
}

pub fn lines(bytes: &[u8]) -> Vec<String> {
    String::from_utf8_lossy(bytes)
        .lines()
        .map(|l| l.trim().to_string())
        .filter(|l| !l.is_empty())
        .collect()
}

/// Compares another language's answers with the C's, call by call, and
/// checks that the sweep reached success, the non-finite code and (where
/// the spec has conditions) a condition code.
pub fn compare(
    what: &str,
    spec: &Path,
    fs: &[CFunction],
    calls: &[Call],
    c: &[String],
    other: &[String],
) {
    assert_eq!(
        c.len(),
        calls.len(),
        "{}: the C harness answered {} of {} calls",
        spec.display(),
        c.len(),
        calls.len()
    );
    let mut wrong = Vec::new();
    for (i, ((k, args), want)) in calls.iter().zip(c).enumerate() {
        let got = other.get(i).map(String::as_str).unwrap_or("<no answer>");
        if got != want {
            wrong.push(format!(
                "  {}({}): C `{want}`, {what} `{got}`",
                fs[*k].name,
                args.iter()
                    .map(|a| format!("{a:e}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    assert!(
        wrong.is_empty() && other.len() == c.len(),
        "{}: {} of {} calls differ between C and {what} ({} answers):\n{}",
        spec.display(),
        wrong.len(),
        calls.len(),
        other.len(),
        wrong[..wrong.len().min(12)].join("\n")
    );
    // The sweep is not vacuous: every function succeeded somewhere and
    // rejected a NaN.
    for (j, f) in fs.iter().enumerate() {
        let codes: Vec<&str> = calls
            .iter()
            .zip(c)
            .filter(|((k, _), _)| *k == j)
            .map(|(_, l)| l.split(' ').next().unwrap())
            .collect();
        assert!(
            codes.contains(&"0"),
            "{}: {} never returned 0",
            spec.display(),
            f.name
        );
        assert!(
            codes.iter().any(|c| *c != "0"),
            "{}: {} never failed",
            spec.display(),
            f.name
        );
    }
}

/// Seeded per spec, so that a failure repeats.
pub fn rng_for(spec: &Spec) -> ChaCha8Rng {
    let seed = spec.name.bytes().fold(0x3131u64, |h, b| {
        h.wrapping_mul(31).wrapping_add(u64::from(b))
    });
    ChaCha8Rng::seed_from_u64(seed)
}

/// The sweep of every function of a spec.
pub fn all_calls(spec: &Spec, fs: &[CFunction]) -> Vec<Call> {
    let mut rng = rng_for(spec);
    let mut calls = Vec::new();
    let fast = |f: &CFunction| {
        f.name.ends_with("_step_envelope") || f.name.ends_with("_step_envelope_f32")
    };
    let bx = if fs.iter().any(fast) {
        step_box(spec)
    } else {
        None
    };
    for (j, f) in fs.iter().enumerate() {
        let inside = bx.as_ref().filter(|_| fast(f));
        calls.extend(sweep(spec, f, j, &mut rng, inside));
    }
    calls
}

/// A fresh directory for one spec's files.
pub fn scratch(test: &str, spec: &Spec) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(test)
        .join(&spec.name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
