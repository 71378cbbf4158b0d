//! Determinism: `generate` writes byte-identical files
//! across 8 runs (each process has its own hash seed, so any iteration
//! over a randomly seeded map would show), with any `RAYON_NUM_THREADS`
//! (nothing in polesynth is parallel — no threads, no rayon — the variable
//! is varied to prove it does not matter), and whatever the order of the
//! specs on the command line. Permuting the pole sets inside a spec edits
//! the spec (its SHA-256 is in the provenance, and functions follow the
//! file's order), so there the test checks that every function's code is
//! unchanged.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

mod support;
use support::bin;

fn root() -> PathBuf {
    support::repo().canonicalize().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    support::scratch_dir("determinism", name)
}

fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

/// The specs of the run: the paper's channels and the textbook systems.
fn specs() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = ["specs/pitch.toml", "specs/roll_yaw.toml"]
        .iter()
        .map(|s| root().join(s))
        .collect();
    for s in ["attitude6", "chain3", "coupled4", "double_integrator"] {
        v.push(root().join("tests/data").join(format!("{s}.toml")));
    }
    v
}

fn generate(specs: &[PathBuf], out: &Path, threads: &str) -> BTreeMap<PathBuf, Vec<u8>> {
    let o = Command::new(bin())
        .arg("generate")
        .args(specs)
        .arg("--out")
        .arg(out)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    tree(out)
}

#[test]
fn repeated_runs_and_every_spec_order_give_identical_bytes() {
    let specs = specs();
    let d = tmp("runs");
    let reference = generate(&specs, &d.join("ref"), "1");
    // Header, source and module per spec, the crate root, which names
    // every module of the run, and the crate's Cargo.toml (`--out`).
    assert_eq!(reference.len(), 3 * specs.len() + 2);
    let root_rs = String::from_utf8(reference[Path::new("src/lib.rs")].clone()).unwrap();
    for s in [
        "pitch",
        "roll_yaw",
        "attitude6",
        "chain3",
        "coupled4",
        "double_integrator",
    ] {
        assert!(
            root_rs.contains(&format!("pub mod {s};")),
            "{s} not in lib.rs"
        );
    }
    for run in 0..8 {
        let threads = ["1", "2", "4", "16"][run % 4];
        let out = d.join(format!("run{run}"));
        let got = generate(&specs, &out, threads);
        assert!(
            got == reference,
            "run {run} (RAYON_NUM_THREADS={threads}) differs"
        );
        std::fs::remove_dir_all(&out).unwrap();
    }
    // Reversed and rotated orders of the specs on the command line.
    let mut orders = vec![specs.iter().rev().cloned().collect::<Vec<_>>()];
    for k in 1..specs.len() {
        let mut o = specs.clone();
        o.rotate_left(k);
        orders.push(o);
    }
    for (i, order) in orders.iter().enumerate() {
        let got = generate(order, &d.join(format!("order{i}")), "1");
        assert!(got == reference, "spec order {i} differs");
    }
    // The checked-in specs, given as `generate` is run in the repository
    // (the provenance names the path as given), reproduce `generated/`.
    let paper = d.join("paper");
    let o = Command::new(bin())
        .current_dir(root())
        .args([
            "generate",
            "specs/roll_yaw.toml",
            "specs/pitch.toml",
            "--out",
        ])
        .arg(&paper)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let checked_in = tree(&root().join("generated"));
    for (rel, bytes) in tree(&paper) {
        assert!(
            checked_in.get(&rel) == Some(&bytes),
            "{} differs from generated/",
            rel.display()
        );
    }
}

/// The functions of a generated C source, keyed by name (each from its
/// `int name(` line to the closing brace at column 0).
fn c_functions(src: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let mut current: Option<(String, String)> = None;
    for line in src.lines() {
        if let Some(rest) = line.strip_prefix("int ") {
            let name = rest.split('(').next().unwrap_or("").to_string();
            current = Some((name, String::new()));
        }
        if let Some((_, body)) = current.as_mut() {
            body.push_str(line);
            body.push('\n');
            if line == "}" {
                let (name, body) = current.take().unwrap();
                out.insert(name, body);
            }
        }
    }
    out
}

#[test]
fn permuting_pole_sets_keeps_every_function_identical() {
    let d = tmp("pole-sets");
    let text = std::fs::read_to_string(root().join("specs/roll_yaw.toml")).unwrap();
    let (head, sets) = text.split_once("[[poles]]").unwrap();
    let mut blocks: Vec<String> = format!("[[poles]]{sets}")
        .split("[[poles]]")
        .filter(|b| !b.trim().is_empty())
        .map(|b| format!("[[poles]]{b}"))
        .collect();
    assert!(blocks.len() >= 3, "roll_yaw has {} pole sets", blocks.len());
    for b in &mut blocks {
        if !b.ends_with('\n') {
            b.push('\n');
        }
    }
    blocks.reverse();
    let dir_a = d.join("a");
    let dir_b = d.join("b");
    std::fs::create_dir_all(&dir_a).unwrap();
    std::fs::create_dir_all(&dir_b).unwrap();
    std::fs::write(dir_a.join("roll_yaw.toml"), &text).unwrap();
    std::fs::write(
        dir_b.join("roll_yaw.toml"),
        format!("{head}{}", blocks.concat()),
    )
    .unwrap();
    let a = generate(&[dir_a.join("roll_yaw.toml")], &d.join("out-a"), "1");
    let b = generate(&[dir_b.join("roll_yaw.toml")], &d.join("out-b"), "1");
    let c = |t: &BTreeMap<PathBuf, Vec<u8>>| {
        c_functions(&String::from_utf8_lossy(&t[Path::new("c/roll_yaw.c")]))
    };
    let (fa, fb) = (c(&a), c(&b));
    assert!(fa.len() >= 6, "{:?}", fa.keys());
    assert_eq!(
        fa, fb,
        "a function changed when the pole sets were reordered"
    );
}
