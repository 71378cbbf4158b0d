//! The Python modules of `generate --lang python` return the C's codes
//! and, on success, the C's gains and updates bit for bit (f64, and f32
//! through the binary32 rounding of each operation), for every function
//! of `specs/` and of the models in `tests/data/`, over the sweep of
//! `crosslang` (inside and outside the envelopes, where condition factors
//! vanish, NaN, ±∞). CPython runs once per spec. Without `python3` the
//! test is skipped with a note, unless POLESYNTH_REQUIRE_PYTHON=1 (set by
//! `.ci/run`).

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
out = []
for line in open(sys.argv[4]):
    w = line.split()
    k = int(w[0])
    name, single, lens = shapes[k]
    vals = [struct.unpack(">d", bytes.fromhex(h))[0] for h in w[1:]]
    args, i = [], 0
    for n in lens:
        if n is None:
            args.append(vals[i]); i += 1
        else:
            args.append(vals[i:i + n]); i += n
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
    if !tool_present("python3", "POLESYNTH_REQUIRE_PYTHON") {
        return;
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
        let out = Command::new("python3")
            .arg("-c")
            .arg(DRIVER)
            .arg(dir.join("python"))
            .arg(&spec.name)
            .arg(format!("[{}]", shapes.join(", ")))
            .arg(dir.join("calls.txt"))
            .output()
            .expect("python3 runs");
        assert!(
            out.status.success(),
            "{}: python failed:\n{}",
            path.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        compare("Python", &path, &fs, &calls, &c, &lines(&out.stdout));
        total += calls.len();
    }
    eprintln!("python: {total} calls equal to the C's");
}
