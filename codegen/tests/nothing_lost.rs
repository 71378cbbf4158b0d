//! Nothing lost: `generate` killed with SIGKILL at random
//! moments — many inside its write phase — leaves every previous file
//! either byte-identical to before or completely new, never partial and
//! never deleted; leftover temporary files do not break (and are removed
//! by) the next run; `--check` never writes.
//!
//! The write phase takes milliseconds, so the test widens it with the
//! hook `POLESYNTH_WRITE_PAUSE_MS` (a sleep after each temporary file is
//! complete and after each rename); half of the kills fall at uniformly
//! random times over the whole run, half at random times in the write
//! phase (after the first temporary file appears).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

mod support;
use support::{bin, repo as root};

fn tmp(name: &str) -> PathBuf {
    support::scratch_dir("nothing-lost", name)
}

/// Every file under `dir`, relative path → bytes.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_path_buf();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn is_temporary(rel: &Path) -> bool {
    rel.file_name().is_some_and(|n| {
        n.to_string_lossy().starts_with('.') && n.to_string_lossy().contains(".tmp")
    })
}

/// Puts `files` back into `dir` and removes the temporaries a killed trial
/// left, so that every trial starts from the same tree (a leftover would
/// make the next trial's wait for "the first temporary" end at once).
fn restore(dir: &Path, files: &BTreeMap<PathBuf, Vec<u8>>) {
    for rel in tree(dir).into_keys().filter(|k| is_temporary(k)) {
        std::fs::remove_file(dir.join(rel)).unwrap();
    }
    for (rel, bytes) in files {
        let p = dir.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
}

/// Two versions of the paper's specs: "old" with other smooth poles, and
/// the current ones. Returns (old spec paths, new spec paths).
fn spec_versions(d: &Path) -> (Vec<PathBuf>, Vec<PathBuf>) {
    let (mut old, mut new) = (Vec::new(), Vec::new());
    for name in ["pitch", "roll_yaw"] {
        let text =
            std::fs::read_to_string(root().join("specs").join(format!("{name}.toml"))).unwrap();
        for (dir, t, list) in [
            ("old", text.replace("\"0.6\"", "\"0.7\""), &mut old),
            ("new", text.clone(), &mut new),
        ] {
            let p = d.join(dir).join(format!("{name}.toml"));
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            // Same file name in both versions: the provenance names the
            // path, which differs by directory anyway.
            std::fs::write(&p, t).unwrap();
            list.push(p);
        }
    }
    (old, new)
}

fn generate(specs: &[PathBuf], out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(bin())
        .arg("generate")
        .args(specs)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn killing_generate_mid_write_never_loses_or_truncates_a_file() {
    let d = tmp("kill");
    let (old_specs, new_specs) = spec_versions(&d);
    let (old_dir, new_dir, out) = (d.join("ref-old"), d.join("ref-new"), d.join("out"));
    assert!(generate(&old_specs, &old_dir, &[]).status.success());
    assert!(generate(&new_specs, &new_dir, &[]).status.success());
    let (old, new) = (tree(&old_dir), tree(&new_dir));
    // Eight files per version (header, source, values header and module
    // of each spec), the crate root src/lib.rs, which names the same
    // modules in both versions, and the crate's Cargo.toml (`--out`),
    // named for the run's several specs: neither is rewritten; every other
    // file changes (the values headers through the spec's SHA-256).
    assert_eq!(old.len(), 10);
    assert_eq!(
        old.keys().collect::<Vec<_>>(),
        new.keys().collect::<Vec<_>>()
    );
    let crate_root = PathBuf::from("src").join("lib.rs");
    let manifest = PathBuf::from("Cargo.toml");
    assert_eq!(old[&crate_root], new[&crate_root]);
    assert_eq!(old[&manifest], new[&manifest]);
    assert!(
        old.iter()
            .all(|(k, v)| *k == crate_root || *k == manifest || new[k] != *v),
        "every spec's file changes"
    );

    // Length of an unkilled run with the pause, and of its write phase
    // (from the first temporary file to the exit), to spread the kills
    // over. The write phase is measured, not assumed from the pauses: the
    // fsyncs of larger files on a busy disk can take longer than the pauses.
    let pause_ms: u64 = 25;
    restore(&out, &old);
    let start = Instant::now();
    let mut child = Command::new(bin())
        .arg("generate")
        .args(&new_specs)
        .arg("--out")
        .arg(&out)
        .env("POLESYNTH_WRITE_PAUSE_MS", pause_ms.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut first_temporary = None;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if first_temporary.is_none() && tree(&out).keys().any(|k| is_temporary(k)) {
            first_temporary = Some(Instant::now());
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    let full = start.elapsed();
    assert!(status.success());
    assert_eq!(tree(&out), new);
    // At least the pauses themselves (a temporary missed by the polling
    // leaves only them to go by).
    let write_phase = first_temporary
        .map(|t| t.elapsed())
        .unwrap_or_default()
        .max(Duration::from_millis(2 * 6 * pause_ms));

    let trials = 40;
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let (mut all_old, mut mixed, mut all_new, mut with_temporaries) = (0, 0, 0, 0);
    for trial in 0..trials {
        restore(&out, &old);
        let delay = full.mul_f64(rng.gen_range(0.0..1.1));
        let mut child = Command::new(bin())
            .arg("generate")
            .args(&new_specs)
            .arg("--out")
            .arg(&out)
            .env("POLESYNTH_WRITE_PAUSE_MS", pause_ms.to_string())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        if trial % 2 == 0 {
            // Anywhere in the run, derivation included.
            std::thread::sleep(delay);
        } else {
            // Inside the write phase: from the first temporary file on.
            let seen = Instant::now();
            while !tree(&out).keys().any(|k| is_temporary(k)) && seen.elapsed() < full * 3 {
                std::thread::sleep(Duration::from_millis(1));
            }
            std::thread::sleep(write_phase.mul_f64(rng.gen_range(0.0..1.0)));
        }
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        let now = tree(&out);
        // The crate root and the manifest are the same files before and
        // after; they must stay.
        for kept in [&crate_root, &manifest] {
            assert_eq!(
                now.get(kept),
                Some(&old[kept]),
                "trial {trial}: {}",
                kept.display()
            );
        }
        let mut olds = 0;
        for (rel, want_old) in old
            .iter()
            .filter(|(k, _)| **k != crate_root && **k != manifest)
        {
            let got = now
                .get(rel)
                .unwrap_or_else(|| panic!("trial {trial}: {} was deleted", rel.display()));
            if got == want_old {
                olds += 1;
            } else {
                assert_eq!(
                    got,
                    &new[rel],
                    "trial {trial} (killed after {delay:?}): {} is neither the old nor the new file",
                    rel.display()
                );
            }
        }
        let temporaries: Vec<&PathBuf> = now.keys().filter(|k| is_temporary(k)).collect();
        assert_eq!(
            now.len(),
            old.len() + temporaries.len(),
            "trial {trial}: unexpected files {:?}",
            now.keys().collect::<Vec<_>>()
        );
        if !temporaries.is_empty() {
            with_temporaries += 1;
        }
        match olds {
            6 => all_old += 1,
            0 => all_new += 1,
            _ => mixed += 1,
        }
    }
    println!(
        "{trials} kills over {full:?} (write phase {write_phase:?}): {all_old} all old, {mixed} mixed, {all_new} all new, \
         {with_temporaries} left temporary files"
    );
    // The kills must really have landed inside the write phase: half of
    // them are aimed at it (six files, each renamed in the middle of a
    // 50 ms window), so about 15 of 20 are expected mixed.
    assert!(mixed >= 5, "only {mixed} kills landed mid-write");
    // Leftovers from the kills do not break the next run, which removes
    // them and completes the output.
    let o = generate(&new_specs, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(tree(&out), new, "the run after the kills");
}

fn stamps(dir: &Path) -> BTreeMap<PathBuf, (SystemTime, Vec<u8>)> {
    tree(dir)
        .into_iter()
        .map(|(rel, bytes)| {
            let m = std::fs::metadata(dir.join(&rel))
                .unwrap()
                .modified()
                .unwrap();
            (rel, (m, bytes))
        })
        .collect()
}

#[test]
fn check_never_writes() {
    let d = tmp("check");
    let (old_specs, new_specs) = spec_versions(&d);
    let out = d.join("out");
    assert!(generate(&old_specs, &out, &[]).status.success());
    // A leftover temporary file too: --check must not clean it up either.
    std::fs::write(out.join("c").join(".pitch.c.tmp999999"), b"partial").unwrap();
    let before = stamps(&out);
    // Old mtimes are in the past: a rewrite would show even with coarse
    // file-system timestamps.
    std::thread::sleep(Duration::from_millis(20));
    let o = generate(&new_specs, &out, &["--check"]);
    assert_eq!(o.status.code(), Some(1), "stale output must fail --check");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("stale") && err.contains("pitch.c"), "{err}");
    assert_eq!(
        stamps(&out),
        before,
        "--check on stale output changed files"
    );

    let o = generate(&old_specs, &out, &["--check"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        stamps(&out),
        before,
        "--check on fresh output changed files"
    );

    // A missing output directory stays missing.
    let none = d.join("absent");
    let o = generate(&new_specs, &none, &["--check"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(!none.exists(), "--check created the output directory");

    // A failing spec (unobservable pair) writes nothing either, with or
    // without --check.
    let bad = root().join("tests/bad_specs/unobservable.toml");
    let mut specs = new_specs.clone();
    specs.push(bad);
    for extra in [&[][..], &["--check"][..]] {
        let o = generate(&specs, &out, extra);
        assert_eq!(o.status.code(), Some(1), "{extra:?}");
        assert_eq!(
            stamps(&out),
            before,
            "a failing run changed files ({extra:?})"
        );
    }
}
