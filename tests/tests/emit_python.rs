//! The Python modules of `generate --lang python` return the C's codes
//! and, on success, the C's gains and updates bit for bit (f64, and f32
//! through the binary32 rounding of each operation), for every function
//! of `specs/` and of the models in `tests/data/`, over the sweep of
//! `crosslang` (inside and outside the envelopes, where condition factors
//! vanish, NaN, ±∞). CPython runs once per spec. Without `python3` the
//! test is skipped with a note, unless POLESYNTH_REQUIRE_PYTHON=1 (set by
//! `.ci/run`). The interpreter is `$POLESYNTH_PYTHON` if set (`.ci/run`
//! points it at the venv `bench/.venv`, which has NumPy), else `python3`;
//! where it has NumPy the same calls run a second time with NumPy
//! arguments (`float64`/`float32` scalars, column arrays), which must give
//! the same answers (a skip with a note without NumPy, unless
//! POLESYNTH_REQUIRE_NUMPY=1).

use polesynth::spec::Language;
use std::process::Command;

mod crosslang;
use crosslang::*;

/// The driver: reads `calls.txt`, answers each line with `code hex…`
/// (`NOTNONE` when a failing call returned a gain, `NOTFLOAT` for an
/// entry that is not a float).
const DRIVER: &str = r#"
import struct, sys
sys.path.insert(0, sys.argv[1])
module = __import__(sys.argv[2])
shapes = eval(sys.argv[3])
numpy = sys.argv[5] == "numpy"
if numpy:
    import numpy as np
out = []
for line in open(sys.argv[4]):
    w = line.split()
    k = int(w[0])
    name, single, lens = shapes[k]
    vals = [struct.unpack(">d", bytes.fromhex(h))[0] for h in w[1:]]
    args, i = [], 0
    for n in lens:
        if n is None:
            a = vals[i]; i += 1
            if numpy:
                a = np.float32(a) if single else np.float64(a)
        else:
            a = vals[i:i + n]; i += n
            if numpy:
                a = np.array(a, dtype=np.float32 if single else np.float64).reshape(-1, 1)
        args.append(a)
    g, c = getattr(module, name)(*args)
    s = str(c)
    if c != 0 and g is not None:
        s += " NOTNONE"
    for x in (g or []):
        if type(x) is not float:
            s += " NOTFLOAT"
        s += " " + (struct.pack(">f", x).hex() if single else struct.pack(">d", x).hex())
    out.append(s)
sys.stdout.write("\n".join(out) + "\n")
"#;

#[test]
fn python_matches_c_bit_for_bit() {
    let python = std::env::var("POLESYNTH_PYTHON").unwrap_or_else(|_| "python3".to_string());
    if !tool_present(&python, "POLESYNTH_REQUIRE_PYTHON") {
        return;
    }
    let numpy = Command::new(&python)
        .args(["-c", "import numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !numpy {
        assert!(
            std::env::var("POLESYNTH_REQUIRE_NUMPY").as_deref() != Ok("1"),
            "{python} has no NumPy and POLESYNTH_REQUIRE_NUMPY=1"
        );
        eprintln!("note: {python} has no NumPy; the calls with NumPy arguments are skipped");
    }
    let mut total = 0;
    for path in spec_files() {
        let spec0 = polesynth::spec::Spec::load(&path).unwrap();
        let dir = scratch("emit_python", &spec0);
        let (spec, fs) = generate(&path, &dir, Language::Python);
        let calls = all_calls(&spec, &fs);
        let c = run_c(&dir, &spec.name, &fs, &calls);
        let shapes: Vec<String> = fs
            .iter()
            .map(|f| {
                let lens: Vec<String> = f
                    .args
                    .iter()
                    .map(|a| a.len.map_or("None".to_string(), |n| n.to_string()))
                    .collect();
                format!(
                    "(\"{}\", {}, [{}])",
                    f.name,
                    if f.single { "True" } else { "False" },
                    lens.join(", ")
                )
            })
            .collect();
        let shapes = format!("[{}]", shapes.join(", "));
        let run = |mode: &str| {
            let out = Command::new(&python)
                .arg("-c")
                .arg(DRIVER)
                .arg(dir.join("python"))
                .arg(&spec.name)
                .arg(&shapes)
                .arg(dir.join("calls.txt"))
                .arg(mode)
                .output()
                .expect("python runs");
            assert!(
                out.status.success(),
                "{}: python ({mode}) failed:\n{}",
                path.display(),
                String::from_utf8_lossy(&out.stderr)
            );
            lines(&out.stdout)
        };
        compare("Python", &path, &fs, &calls, &c, &run("plain"));
        if numpy {
            compare(
                "Python with NumPy arguments",
                &path,
                &fs,
                &calls,
                &c,
                &run("numpy"),
            );
        }
        total += calls.len();
    }
    eprintln!("python: {total} calls equal to the C's (NumPy arguments too: {numpy})");
}
