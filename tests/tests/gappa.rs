//! Gappa confirms the round-off certificates (docs/certificates.md): for
//! every generated function of `specs/` and both formats, the script that
//! `polesynth generate --gappa DIR` writes (the envelope's box, the emitted
//! operation order, the claimed per-entry relative bounds; for the
//! updates' fast paths the per-state absolute bounds) is run through
//! `gappa`, which must prove every claim; and a script whose claims are a
//! hundred times too small must not be proved, so that a Gappa that proves
//! anything (or scripts that claim nothing) cannot pass. `.ci/run` installs
//! gappa and sets `POLESYNTH_REQUIRE_GAPPA=1`; elsewhere a missing gappa
//! skips the tests.

use polesynth::cli::generate::{gappa_scripts, Output};
use polesynth::spec::Spec;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Claims Gappa does not prove, per function: the entries (row-major,
/// from 0) whose claims are left unchecked, with the reason (each script
/// stays written whole, and these certificates stand on polesynth's own
/// proof alone; Gappa's own bounds are in docs/certificates.md, §4). The
/// other claims of these functions are checked one script per claim, or
/// one script per (claim, sub-box) where generate writes those, so that
/// the ones Gappa proves stay confirmed in CI.
/// `roll_yaw_tunable` — entries 1 and 2 are sums of two quotients, one with
/// the factor `Jy - Jz`, which changes sign on the box, and neither
/// dominates in Gappa's enclosures (they are not tight enough, the
/// certificate needs its sign cases); Gappa's enclosure of the exact
/// entry then contains 0 and it finds no bound of the relative error at
/// all, on the whole box or on the sub-boxes (which cut the `p_i` first).
/// Both are proved with hints written by hand (entry 1 in three cases of
/// `Jy - Jz`) by the test below (about 7 minutes of CPU: ignored in the
/// default run, run by `.ci/run` in a step of its own).
const NOT_PROVED_BY_GAPPA: &[(&str, &[usize])] = &[
    ("roll_yaw_tunable_f64", &[1, 2]),
    ("roll_yaw_tunable_f32", &[1, 2]),
];

/// Whether gappa can be run here (a missing gappa fails under
/// `POLESYNTH_REQUIRE_GAPPA`).
fn gappa_available() -> bool {
    if Command::new("gappa").arg("--version").output().is_ok() {
        return true;
    }
    assert!(
        std::env::var_os("POLESYNTH_REQUIRE_GAPPA").is_none(),
        "gappa is required (POLESYNTH_REQUIRE_GAPPA) but not installed"
    );
    eprintln!("gappa not installed: the certificates are not confirmed here");
    false
}

/// The scripts of one spec of `specs/`, to be written under `dir`.
fn scripts(name: &str, dir: &Path) -> Vec<Output> {
    let spec = Spec::load(&root().join(format!("specs/{name}.toml"))).unwrap();
    let gains: Vec<_> = (0..spec.pole_sets.len())
        .map(|i| polesynth::derive::derive(&spec, i).unwrap())
        .collect();
    let unit = polesynth::pipeline::lower(&spec, &gains).unwrap();
    for f in &unit.functions {
        assert!(
            f.certificate.is_some(),
            "{name}_{}: no certificate",
            f.pole_set
        );
    }
    gappa_scripts(&spec, &unit, dir)
}

fn stem(path: &Path) -> String {
    path.file_stem().unwrap().to_string_lossy().into_owned()
}

/// Writes `text` to `path`, runs gappa on it: (proved, stderr).
fn run_gappa(path: &Path, text: &str) -> (bool, String) {
    std::fs::write(path, text).unwrap();
    let out = Command::new("gappa").arg(path).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The script with its goal cut to one claim, for each claim in order:
/// the same hypotheses and definitions, `H -> (no flush) /\ claim_k` (the
/// goals `|…| >= λ` and `@FIX(…, -k)` that flush-to-zero never acts are
/// kept in every script: the claim holds under flush-to-zero only with
/// them), and only
/// the hints about that claim's entry (a hint about another entry can only
/// slow Gappa down).
fn one_claim_each(text: &str) -> Vec<String> {
    let (head, rest) = text.split_once("  ->\n").expect("a goal");
    let (goal, hints) = rest.split_once("\n}\n").expect("a closed goal");
    let (no_flush, claims): (Vec<&str>, Vec<&str>) = goal
        .split("/\\\n")
        .map(str::trim)
        .partition(|g| g.contains("| >= 0x1p-") || g.starts_with("@FIX("));
    claims
        .into_iter()
        .map(|claim| {
            // `|(tW - eW) / eW| <= b`: the hints about W rewrite `(… - eW) / eW`.
            let exact = claim
                .split_once(" - ")
                .and_then(|(_, r)| r.split_once(')'))
                .map(|(e, _)| e)
                .expect("a claim |(t - e) / e| <= b");
            let about = format!("- {exact}) / {exact} ->");
            let hints: String = hints
                .lines()
                .filter(|h| h.contains(&about))
                .map(|h| format!("{h}\n"))
                .collect();
            let goal: Vec<&str> = no_flush.iter().copied().chain([claim]).collect();
            format!("{head}  ->\n  {}\n}}\n{hints}", goal.join(" /\\\n  "))
        })
        .collect()
}

/// `(function, entry, sub-box)` of a per-sub-box script's file stem
/// `<function>_entry<i>_box<k>`, `None` for a whole-box script.
fn sub_box_of(stem: &str) -> Option<(String, usize, usize)> {
    let (head, k) = stem.rsplit_once("_box")?;
    let (function, i) = head.rsplit_once("_entry")?;
    Some((function.to_string(), i.parse().ok()?, k.parse().ok()?))
}

#[test]
fn gappa_proves_every_claimed_bound() {
    if !gappa_available() {
        return;
    }
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gappa");
    std::fs::create_dir_all(&dir).unwrap();
    let mut all = Vec::new();
    for name in ["roll_yaw", "pitch"] {
        all.extend(scripts(name, &dir));
    }
    // The per-sub-box scripts, by (function, entry): the sub-box indices.
    let mut sub_boxes: Vec<(String, usize, Vec<usize>)> = Vec::new();
    for script in &all {
        if let Some((function, entry, k)) = sub_box_of(&stem(&script.path)) {
            match sub_boxes
                .iter_mut()
                .find(|(f, e, _)| *f == function && *e == entry)
            {
                Some((_, _, ks)) => ks.push(k),
                None => sub_boxes.push((function, entry, vec![k])),
            }
        }
    }
    // Each claim split into sub-boxes has the sub-boxes 0, 1, ..., n - 1
    // (the cover; its tiling of the box is the unit test
    // `certify::gappa::tests::sub_boxes_tile_the_box`).
    for (function, entry, ks) in &sub_boxes {
        assert!(ks.len() > 1, "{function} entry {entry}: one sub-box");
        assert_eq!(*ks, (0..ks.len()).collect::<Vec<_>>());
    }
    let unproved = |function: &str, entry: usize| {
        NOT_PROVED_BY_GAPPA
            .iter()
            .any(|(f, es)| *f == function && es.contains(&entry))
    };
    // (label, path, text, kind) of every run: kind 0 a whole script, 1 a
    // claim alone, 2 a claim on a sub-box.
    let mut jobs: Vec<(String, PathBuf, String, usize)> = Vec::new();
    let mut written = 0;
    for script in &all {
        let file = stem(&script.path);
        if let Some((function, entry, k)) = sub_box_of(&file) {
            if !unproved(&function, entry) {
                let label = format!("{function} entry {entry} sub-box {k}");
                jobs.push((label, script.path.clone(), script.text.clone(), 2));
            }
            continue;
        }
        written += 1;
        let split = |e: usize| sub_boxes.iter().any(|(f, x, _)| *f == file && *x == e);
        let listed = NOT_PROVED_BY_GAPPA.iter().any(|(n, _)| *n == file);
        if !listed && !sub_boxes.iter().any(|(f, _, _)| *f == file) {
            jobs.push((file, script.path.clone(), script.text.clone(), 0));
            continue;
        }
        let claims = one_claim_each(&script.text);
        // Every entry of these functions has a claim, so the k-th claim
        // is entry k.
        assert_eq!(claims.len(), 4, "{file}: one claim per entry");
        for (k, text) in claims.into_iter().enumerate() {
            if !unproved(&file, k) && !split(k) {
                let path = dir.join(format!("{file}_entry{k}.g"));
                jobs.push((format!("{file} entry {k}"), path, text, 1));
            }
        }
    }
    // The runs are independent: two at a time (the longest take several
    // seconds each).
    let results: Vec<(bool, String)> = jobs
        .chunks(2)
        .flat_map(|pair| {
            std::thread::scope(|s| {
                let handles: Vec<_> = pair
                    .iter()
                    .map(|(_, path, text, _)| s.spawn(move || run_gappa(path, text)))
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join().unwrap())
                    .collect::<Vec<_>>()
            })
        })
        .collect();
    let mut proved = [0usize; 3];
    for ((label, path, _, kind), (ok, err)) in jobs.iter().zip(&results) {
        assert!(ok, "gappa did not prove {}:\n{err}", path.display());
        eprintln!("gappa proved {label}");
        proved[*kind] += 1;
    }
    // 4 roll/yaw and 3 pitch functions and the two updates' fast paths,
    // two formats each.
    assert_eq!(written, 18);
    // Whole: pitch (6), roll_yaw deadbeat and smooth (4), the fast paths
    // of the roll/yaw and pitch updates (4: absolute bounds per state).
    assert_eq!(proved[0], 14);
    // Alone: charpoly entry 0 in both formats.
    assert_eq!(proved[1], 2);
    // On sub-boxes: tunable entries 0 and 3 (4 sub-boxes each), charpoly
    // entries 1 and 2 (2 each) and 3 (4), in both formats.
    assert_eq!(proved[2], 2 * (4 + 4 + 2 + 2 + 4));
    // Every claim of these functions not listed as unproved is proved,
    // on the whole box or on every sub-box of its cover.
    let listed: usize = NOT_PROVED_BY_GAPPA.iter().map(|(_, e)| e.len()).sum();
    assert_eq!(listed, 4);
}

/// Every claim `<= d.dde-N` of a script's goal divided by 100.
fn claims_divided_by_100(text: &str) -> (String, usize) {
    let mut changed = 0;
    let lines: Vec<String> = text
        .lines()
        .map(|line| {
            // Comments (the header's description of the flush terms) hold
            // no claim.
            if line.starts_with('#') {
                return line.to_string();
            }
            let Some((head, claim)) = line.rsplit_once("| <= ") else {
                return line.to_string();
            };
            let (value, rest) = claim.split_at(claim.find([' ', ')']).unwrap_or(claim.len()));
            let (mantissa, exp) = value.split_once('e').expect("a claim d.dde-N");
            let exp: i32 = exp.parse().expect("a decimal exponent");
            changed += 1;
            format!("{head}| <= {mantissa}e{}{rest}", exp - 2)
        })
        .collect();
    (lines.join("\n") + "\n", changed)
}

#[test]
fn gappa_rejects_claims_a_hundred_times_too_small() {
    if !gappa_available() {
        return;
    }
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gappa-too-small");
    std::fs::create_dir_all(&dir).unwrap();
    // The pitch scripts: each is proved in well under a second as written
    // (the test above), so a failure here is the claim's, not the budget's.
    // Left out: `pitch_deadbeat_f64`, the single quotient `-1/h`, where
    // Gappa, refuted on the whole box, bisects `h` without end (more than
    // 15 minutes measured) instead of answering.
    // Also left out: `pitch_step_envelope_f64`, whose refutation takes
    // Gappa twice as long as the f32 one's (9 s against 4.5 s measured);
    // the f32 script is the update's fast path's rejection.
    let mut rejected = 0;
    for script in scripts("pitch", &dir) {
        if ["pitch_deadbeat_f64", "pitch_step_envelope_f64"].contains(&stem(&script.path).as_str())
        {
            continue;
        }
        let (text, changed) = claims_divided_by_100(&script.text);
        assert!(changed > 0, "{}: no claim found", script.path.display());
        let (ok, err) = run_gappa(&script.path, &text);
        assert!(
            !ok,
            "gappa proved claims 100 times below the certificate in {}",
            script.path.display()
        );
        // A refusal to parse would also fail: require one of Gappa's two
        // verdicts on an unproved goal.
        assert!(
            err.contains("some properties were not satisfied")
                || err.contains("no contradiction was found"),
            "{}: gappa failed for another reason:\n{err}",
            script.path.display()
        );
        eprintln!("gappa rejected {} with claims / 100", stem(&script.path));
        rejected += 1;
    }
    assert_eq!(rejected, 6);
}

/// Hints written by hand, in the generated names of `roll_yaw_tunable`
/// (docs/certificates.md §4): the dominance hint of entry 1 (`e58 = e53 +
/// e57`, `e57` dominant), the small term's error through its relative
/// error and the ratio, and the ratio with the common factors cancelled
/// and `e₂/e₄` of the `1 − p_i` written as a sum over pairs, and the exact
/// entry as the dominant term times `1 + ratio` (so that Gappa proves
/// `e58 ≠ 0` where the terms have opposite signs). Gappa checks each
/// rewriting and its guards, so they cannot make a false claim provable.
const TUNABLE_ENTRY_1_HINTS: &str = "\
e58 -> e57 * (e53 / e57 + 1) { e57 <> 0 };
(t53 + t57 - e58) / e58 -> ((t53 - e53) / e57 + (t57 - e57) / e57) / (e53 / e57 + 1) { e57 <> 0, e58 <> 0 };
(t53 - e53) / e57 -> ((t53 - e53) / e53) * (e53 / e57) { e53 <> 0, e57 <> 0 };
e53 / e57 -> e41 * e44 * (e41 * e44 / e54 - e46 * (1 / (e29 * e34) + 1 / (e26 * e34) + 1 / (e26 * e29) + 1 / (e25 * e34) + 1 / (e25 * e29) + 1 / (e25 * e26))) / (e46 * e46) { e52 <> 0, e56 <> 0, e54 <> 0, e25 <> 0, e26 <> 0, e29 <> 0, e34 <> 0 };
";

/// Hints written by hand for entry 2 of `roll_yaw_tunable` (`e64 = e60 −
/// e63`, `e63 = e42 + e62`, `e60` dominant), the same four kinds as
/// [`TUNABLE_ENTRY_1_HINTS`]; the ratio `e63/e60` is `e42/e60` plus
/// `e62/e60` with the common factors cancelled.
const TUNABLE_ENTRY_2_HINTS: &str = "\
(t60 - t63 - e64) / e64 -> ((t60 - e60) / e60 - (t63 - e63) / e60) / (1 - e63 / e60) { e60 <> 0, e64 <> 0 };
(t63 - e63) / e60 -> ((t63 - e63) / e63) * (e63 / e60) { e63 <> 0, e60 <> 0 };
e63 / e60 -> e42 / e60 + e44 * (e41 * e44 / e54 - e46 * (1 / (e29 * e34) + 1 / (e26 * e34) + 1 / (e26 * e29) + 1 / (e25 * e34) + 1 / (e25 * e29) + 1 / (e25 * e26))) / (Jx * Jy * Jy) { e60 <> 0, e61 <> 0, e59 <> 0, e55 <> 0, e54 <> 0, e25 <> 0, e26 <> 0, e29 <> 0, e34 <> 0 };
e64 -> e60 * (1 - e63 / e60) { e60 <> 0 };
";

/// `roll_yaw_tunable` entries 1 and 2, proved by hand in both formats.
/// Entry 2: the generated claim alone (the whole box, the certificate's
/// claim unchanged) with [`TUNABLE_ENTRY_2_HINTS`].
/// Entry 1: the
/// generated claim alone (the whole box, the certificate's claim
/// unchanged) with [`TUNABLE_ENTRY_1_HINTS`], in three cases of `Jy − Jz`
/// added as a hypothesis, whose union covers the range of `Jy − Jz` on the
/// box (so the claim holds on the whole box). Not in the default run
/// (about 50 s of CPU per script, eight scripts); `.ci/run` runs it:
/// `cargo test -p polesynth-tests --test gappa -- --ignored`.
#[test]
#[ignore = "about 7 minutes of CPU"]
fn gappa_proves_tunable_entries_1_and_2_with_hand_hints() {
    if !gappa_available() {
        return;
    }
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gappa-by-hand");
    std::fs::create_dir_all(&dir).unwrap();
    // The cases: contiguous, and covering [Jy_lo - Jz_hi, Jy_hi - Jz_lo].
    let cases: [(i64, i64); 3] = [(-17000, -2000), (-2000, 2000), (2000, 90000)];
    assert!(cases.windows(2).all(|w| w[0].1 == w[1].0));
    let spec = Spec::load(&root().join("specs/roll_yaw.toml")).unwrap();
    let iv = |n: &str| spec.envelope.get(n).cloned().expect("in the envelope");
    let (jy, jz) = (iv("Jy"), iv("Jz"));
    let (lo, hi) = (
        rug::Rational::from(&jy.lo - &jz.hi),
        rug::Rational::from(&jy.hi - &jz.lo),
    );
    assert!(lo >= cases[0].0 && hi <= cases[2].1, "{lo} .. {hi}");
    let mut jobs: Vec<(PathBuf, String)> = Vec::new();
    for script in scripts("roll_yaw", &dir) {
        let file = stem(&script.path);
        if !file.starts_with("roll_yaw_tunable_f") || sub_box_of(&file).is_some() {
            continue;
        }
        let claim = one_claim_each(&script.text).swap_remove(1);
        assert!(claim.contains("  |(t58 - e58) / e58| <= "), "{claim}");
        for (k, (a, b)) in cases.iter().enumerate() {
            let text = claim.replacen("{\n", &format!("{{\n  Jy - Jz in [{a}, {b}] /\\\n"), 1)
                + TUNABLE_ENTRY_1_HINTS;
            jobs.push((dir.join(format!("{file}_entry1_case{k}.g")), text));
        }
        let claim = one_claim_each(&script.text).swap_remove(2);
        assert!(claim.contains("  |(t64 - e64) / e64| <= "), "{claim}");
        jobs.push((
            dir.join(format!("{file}_entry2_by_hand.g")),
            claim + TUNABLE_ENTRY_2_HINTS,
        ));
    }
    assert_eq!(jobs.len(), 8);
    for pair in jobs.chunks(2) {
        std::thread::scope(|s| {
            let handles: Vec<_> = pair
                .iter()
                .map(|(path, text)| (path, s.spawn(move || run_gappa(path, text))))
                .collect();
            for (path, h) in handles {
                let (ok, err) = h.join().unwrap();
                assert!(ok, "gappa did not prove {}:\n{err}", path.display());
                eprintln!("gappa proved {}", path.display());
            }
        });
    }
}
