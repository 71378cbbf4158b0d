//! The MATLAB/Octave function files of `generate --lang matlab` return the
//! C's codes and, on success, the C's gains and updates bit for bit (f64
//! and f32), for every function of `specs/` and of the models in
//! `tests/data/`, over the sweep of `crosslang` (inside and outside the
//! envelopes, where condition factors vanish, NaN, ±∞). Octave runs once
//! per spec, over a driver script of every call. Without `octave-cli` the
//! test is skipped with a note, unless POLESYNTH_REQUIRE_OCTAVE=1 (set by
//! `.ci/run`).

use polesynth::spec::Language;
use std::fmt::Write as _;
use std::process::Command;

mod crosslang;
use crosslang::*;

/// The driver: one line per call, the answer written as `code hex…`
/// (and `NONEMPTY` when a failing call returned a gain).
fn driver(dir: &std::path::Path, fs: &[CFunction], calls: &[Call]) -> String {
    let mut s = String::from(
        "1;\nfunction pr(fid, g, c)\n  fprintf(fid, '%d', c);\n  if c ~= 0 && ~isempty(g)\n    fprintf(fid, ' NONEMPTY');\n  end\n  for k = 1:numel(g)\n    fprintf(fid, ' %s', num2hex(g(k)));\n  end\n  fprintf(fid, '\\n');\nend\n",
    );
    let _ = writeln!(
        s,
        "addpath('{}');\nfid = fopen('{}', 'w');",
        dir.join("matlab").display(),
        dir.join("octave.txt").display()
    );
    for (k, vals) in calls {
        let f = &fs[*k];
        let mut it = vals.iter();
        let args: Vec<String> = f
            .args
            .iter()
            .map(|a| {
                let n = a.len.unwrap_or(1);
                let hex: Vec<String> = (0..n)
                    .map(|_| format!("'{:016x}'", it.next().unwrap().to_bits()))
                    .collect();
                format!("hex2num([{}])", hex.join(";"))
            })
            .collect();
        let _ = writeln!(
            s,
            "[g, c] = {}({}); pr(fid, g, c);",
            f.name,
            args.join(", ")
        );
    }
    s.push_str("fclose(fid);\n");
    s
}

#[test]
fn octave_matches_c_bit_for_bit() {
    if !tool_present("octave-cli", "POLESYNTH_REQUIRE_OCTAVE") {
        return;
    }
    let mut total = 0;
    for path in spec_files() {
        let spec0 = polesynth::spec::Spec::load(&path).unwrap();
        let dir = scratch("emit_matlab", &spec0);
        let (spec, fs) = generate(&path, &dir, Language::Matlab);
        for f in &fs {
            assert!(
                dir.join("matlab").join(format!("{}.m", f.name)).exists(),
                "{}: no {}.m",
                path.display(),
                f.name
            );
        }
        let calls = all_calls(&spec, &fs);
        let c = run_c(&dir, &spec.name, &fs, &calls);
        let script = dir.join("drive.m");
        std::fs::write(&script, driver(&dir, &fs, &calls)).unwrap();
        let out = Command::new("octave-cli")
            .args([
                "--no-gui",
                "--quiet",
                "--norc",
                "--no-history",
                "--no-window-system",
            ])
            .arg(&script)
            .output()
            .expect("octave-cli runs");
        assert!(
            out.status.success(),
            "{}: octave failed:\n{}",
            path.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let answers = lines(&std::fs::read(dir.join("octave.txt")).unwrap());
        compare("Octave", &path, &fs, &calls, &c, &answers);
        total += calls.len();
    }
    eprintln!("octave: {total} calls equal to the C's");
}
