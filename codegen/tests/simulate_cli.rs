//! `polesynth simulate` as users drive it: the paper's table, the JSON shape,
//! output files, and exit codes 0 / 1 / 2 with located messages.

use serde_json::Value;
use std::path::PathBuf;

mod support;
use support::run;

fn tmp(name: &str) -> PathBuf {
    support::scratch_file("simulate-cli", name)
}

fn spec_file(name: &str, text: &str) -> PathBuf {
    let p = tmp(&format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

const BOTH: [&str; 3] = ["simulate", "specs/roll_yaw.toml", "specs/pitch.toml"];

#[test]
fn default_output_is_the_papers_table_with_settling_steps() {
    let r = run(&BOTH);
    assert_eq!(r.code, 0, "{}", r.stderr);
    for want in ["omega_x", "omega_y", "theta_dot", "estimate", "error"] {
        assert!(r.stdout.contains(want), "{want} missing:\n{}", r.stdout);
    }
    // f64: ω_x at four decimals from step 8, ω_y from 4, pitch from 2.
    assert!(r
        .stdout
        .contains("omega_x: |error| < 5e-5 (0.0000 at four decimals) from step 8"));
    assert!(r
        .stdout
        .contains("omega_y: |error| < 5e-5 (0.0000 at four decimals) from step 4"));
    assert!(r
        .stdout
        .contains("theta_dot: |error| < 5e-5 (0.0000 at four decimals) from step 2"));
    assert!(r.stdout.contains("NOT usable"), "{}", r.stdout);
}

#[test]
fn exact_arithmetic_reports_exact_zeros() {
    let r = run(&[BOTH[0], BOTH[1], BOTH[2], "--arith", "exact"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("exactly 0 from step 4"));
    assert!(r.stdout.contains("exactly 0 from step 2"));
}

#[test]
fn json_has_one_record_per_step_with_the_specs_state_names() {
    let r = run(&[BOTH[0], BOTH[1], BOTH[2], "--json", "--steps", "5"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v: Value = serde_json::from_str(&r.stdout).expect("JSON");
    let steps = v["steps"].as_array().expect("steps array");
    assert_eq!(steps.len(), 6);
    let names = ["gamma", "omega_x", "psi", "omega_y", "theta", "theta_dot"];
    for (k, s) in steps.iter().enumerate() {
        assert_eq!(s["k"], k);
        for key in ["true", "estimate", "error"] {
            let obj = s[key].as_object().expect("object");
            assert_eq!(obj.len(), names.len());
            for n in names {
                assert!(obj[n].is_f64(), "{key}.{n} at {k}");
            }
        }
    }
    // The estimate starts at zero; the truth at the paper's state.
    assert_eq!(steps[0]["estimate"]["omega_x"], 0.0);
    assert_eq!(steps[0]["true"]["omega_x"], 0.005);
    assert_eq!(v["arith"], "f64");
    assert_eq!(v["plant"], "linear");
    let c = &v["channels"][0]["conditioning"];
    assert!(c["gain_norm"].as_f64().unwrap() > 1e9);
    assert_eq!(c["nilpotent_at"], 4);
}

#[test]
fn csv_and_plot_files_are_written() {
    let csv = tmp("run.csv");
    let svg = tmp("fig.svg");
    let png = tmp("fig.png");
    for p in [&csv, &svg, &png] {
        let _ = std::fs::remove_file(p);
    }
    let r = run(&[
        BOTH[0],
        BOTH[1],
        BOTH[2],
        "--steps",
        "4",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 5);
    assert!(text.starts_with("k,true_gamma,"));
    assert!(std::fs::metadata(&svg).unwrap().len() > 1000);
    let r = run(&[
        "simulate",
        "specs/pitch.toml",
        "--plant",
        "nonlinear",
        "--steps",
        "3",
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
}

#[test]
fn nonlinear_plant_runs_both_channels_on_one_body() {
    let r = run(&[BOTH[0], BOTH[1], BOTH[2], "--plant", "nonlinear", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v: Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(v["plant"], "nonlinear");
    // ϑ̇(0) is the paper's 0.003 (relative pitch rate).
    let td = v["steps"][0]["true"]["theta_dot"].as_f64().unwrap();
    assert!((td - 0.003).abs() < 1e-15);
}

#[test]
fn bad_input_exits_2_with_a_located_message() {
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["simulate".into(), "no/such.toml".into()],
            "no/such.toml",
        ),
        (
            vec![
                "simulate".into(),
                "specs/pitch.toml".into(),
                "--arith".into(),
                "f16".into(),
            ],
            "f16",
        ),
        (
            vec![
                "simulate".into(),
                "specs/pitch.toml".into(),
                "--poles".into(),
                "nope".into(),
            ],
            "nope",
        ),
        (
            vec![
                "simulate".into(),
                "specs/pitch.toml".into(),
                "--steps".into(),
                "0".into(),
            ],
            "--steps",
        ),
        (
            vec![
                "simulate".into(),
                "specs/pitch.toml".into(),
                "--plot".into(),
                "x.gif".into(),
            ],
            ".svg or .png",
        ),
        (
            vec![
                "simulate".into(),
                "specs/pitch.toml".into(),
                "--x0".into(),
                "nope=1".into(),
            ],
            "nope",
        ),
        (
            vec![
                "simulate".into(),
                "specs/pitch.toml".into(),
                "--set".into(),
                "q=1".into(),
            ],
            "`q`",
        ),
        (
            vec![
                "simulate".into(),
                "specs/pitch.toml".into(),
                "--poles".into(),
                "tunable".into(),
            ],
            "--set p1",
        ),
        (
            vec![
                "simulate".into(),
                "specs/pitch.toml".into(),
                "--arith".into(),
                "exact".into(),
                "--steps".into(),
                "2001".into(),
            ],
            "at most 2000 in exact arithmetic",
        ),
        (
            vec![
                "simulate".into(),
                "specs/roll_yaw.toml".into(),
                "specs/roll_yaw.toml".into(),
            ],
            "two channels",
        ),
    ];
    for (args, needle) in cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let r = run(&a);
        assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains(needle), "{args:?}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{args:?}: {}", r.stderr);
    }
}

#[test]
fn spec_errors_name_file_line_and_key() {
    let bad = spec_file(
        "sim_bad_entry",
        "name = \"x\"\nsynthesis = \"observer\"\nparameters = [\"h\"]\n[system]\nA = [[\"1\", \"h\"], [\"0\", \"1\"]]\nC = [[\"1\", \"0\"]]\n[[poles]]\nname = \"deadbeat\"\nvalues = [\"0\", \"0\"]\n",
    );
    let r = run(&["simulate", bad.to_str().unwrap()]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    // h has no value: the message points at the spec and the key.
    assert!(r.stderr.contains("sim_bad_entry.toml:"), "{}", r.stderr);
    assert!(r.stderr.contains("key `"), "{}", r.stderr);

    let di = spec_file(
        "sim_di",
        "name = \"di\"\nsynthesis = \"observer\"\nparameters = [\"h\"]\n[values]\nh = \"0.5\"\n[system]\nA = [[\"1\", \"h\"], [\"0\", \"1\"]]\nC = [[\"1\", \"0\"]]\n[[poles]]\nname = \"deadbeat\"\nvalues = [\"0\", \"0\"]\n",
    );
    // States without [initial] or --x0 start at zero, and the header says
    // so (never the paper's values); the nonlinear plant needs known names.
    let r = run(&["simulate", di.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stdout
            .contains("x(0): x1 = 0 (not given), x2 = 0 (not given)"),
        "{}",
        r.stdout
    );
    let r = run(&[
        "simulate",
        di.to_str().unwrap(),
        "--x0",
        "x1=1",
        "--x0",
        "x2=0",
        "--arith",
        "exact",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("exactly 0 from step 2"), "{}", r.stdout);
    let r = run(&[
        "simulate",
        di.to_str().unwrap(),
        "--x0",
        "x1=1",
        "--x0",
        "x2=0",
        "--plant",
        "nonlinear",
    ]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("no state `x1`"), "{}", r.stderr);
}

#[test]
fn an_unobservable_pair_fails_the_job() {
    let un = spec_file(
        "sim_unobservable",
        "name = \"u\"\nsynthesis = \"observer\"\nparameters = []\nstates = [\"theta\", \"theta_dot\"]\n[system]\nA = [[\"1\", \"0\"], [\"0\", \"1\"]]\nC = [[\"1\", \"0\"]]\n[[poles]]\nname = \"deadbeat\"\nvalues = [\"0\", \"0\"]\n",
    );
    let r = run(&["simulate", un.to_str().unwrap()]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("not observable"), "{}", r.stderr);
}

#[test]
fn derive_reports_the_conditioning_of_each_numeric_pole_set() {
    let r = run(&["derive", "specs/roll_yaw.toml", "--poles", "deadbeat"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stdout
            .contains("conditioning at the spec's values (white measurement noise σ = 1e-3 on each output, the spec's [noise])"),
        "{}",
        r.stdout
    );
    assert!(r.stdout.contains("(A + L C)^4 = 0 exactly"), "{}", r.stdout);
    assert!(r.stdout.contains("NOT usable"), "{}", r.stdout);
    let r = run(&["derive", "specs/roll_yaw.toml", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v: Value = serde_json::from_str(&r.stdout).unwrap();
    // A new key beside the contract's; symbolic pole sets have none.
    let c = &v["gains"]["deadbeat"]["conditioning"];
    assert_eq!(c["nilpotent_at"], 4);
    let std_wx = c["error_std"]["omega_x"].as_f64().unwrap();
    assert!(std_wx > 1e4, "{std_wx:e}");
    assert!(v["gains"]["tunable"].get("conditioning").is_none());
    assert!(v["gains"]["deadbeat"]["matrix"].is_array());
}

/// The `--compare` table's rows: pole set → the numbers after its name.
fn compare_rows(stdout: &str, sets: &[&str]) -> Vec<(String, Vec<f64>)> {
    stdout
        .lines()
        .filter_map(|l| {
            let mut w = l.split_whitespace();
            let name = w.next()?;
            sets.contains(&name)
                .then(|| (name.to_string(), w.filter_map(|x| x.parse().ok()).collect()))
        })
        .collect()
}

#[test]
fn noise_run_matches_the_predicted_steady_state_std() {
    // The linear pitch model under its own [noise] table: the RMS error of
    // the second half of 20000 steps against the exact Lyapunov std. The
    // deadbeat and smooth errors decorrelate within a few steps, so the
    // 10001 samples hold thousands of independent ones and the RMS is
    // within ~1.5 % (1σ) of the std: a 5 % band is more than 3σ, and the
    // seed is fixed, so the check is deterministic and still meaningful.
    let r = run(&[
        "simulate",
        "specs/pitch.toml",
        "--compare",
        "deadbeat,smooth",
        "--measurement-noise",
        "--process-noise",
        "--steps",
        "20000",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let rows = compare_rows(&r.stdout, &["deadbeat", "smooth"]);
    assert_eq!(rows.len(), 2, "{}", r.stdout);
    for (set, v) in &rows {
        // theta: rms, predicted, ratio; theta_dot: rms, predicted, ratio.
        assert_eq!(v.len(), 6, "{set}: {v:?}");
        for s in 0..2 {
            let (rms, predicted, ratio) = (v[3 * s], v[3 * s + 1], v[3 * s + 2]);
            assert!((rms / predicted - ratio).abs() < 1e-3, "{set}: {v:?}");
            assert!((ratio - 1.0).abs() < 0.05, "{set}: ratio {ratio} ({v:?})");
        }
    }
    // Same seed, same realization (byte-identical); another seed differs.
    let again = run(&[
        "simulate",
        "specs/pitch.toml",
        "--compare",
        "deadbeat,smooth",
        "--measurement-noise",
        "--process-noise",
        "--steps",
        "20000",
    ]);
    assert_eq!(again.stdout, r.stdout);
    let other = run(&[
        "simulate",
        "specs/pitch.toml",
        "--compare",
        "deadbeat,smooth",
        "--measurement-noise",
        "--process-noise",
        "--steps",
        "20000",
        "--seed",
        "2",
    ]);
    assert_eq!(other.code, 0, "{}", other.stderr);
    assert_ne!(other.stdout, r.stdout);
}

#[test]
fn torques_act_on_the_rigid_body_and_noise_needs_its_table() {
    // Gravity gradient and a torque change the nonlinear run; without them
    // the run is the torque-free one.
    let base = [
        "simulate",
        "specs/pitch.toml",
        "--plant",
        "nonlinear",
        "--steps",
        "40",
        "--json",
    ];
    let free = run(&base);
    assert_eq!(free.code, 0, "{}", free.stderr);
    let gg = run(&[&base[..], &["--gravity-gradient"]].concat());
    assert_eq!(gg.code, 0, "{}", gg.stderr);
    assert_ne!(gg.stdout, free.stdout);
    let torque = run(&[&base[..], &["--disturbance", "0,0,0.1"]].concat());
    assert_eq!(torque.code, 0, "{}", torque.stderr);
    // A constant 0.1 N·m about z over 20 s adds about 0.1·20/Jz to the
    // pitch rate (Jz = 238845 kg·m², the paper's): 8.4e-6 rad/s.
    let rate = |s: &str| -> f64 {
        let v: Value = serde_json::from_str(s).unwrap();
        let last = v["steps"].as_array().unwrap().last().unwrap().clone();
        last["true"]["theta_dot"].as_f64().unwrap()
    };
    let d = rate(&torque.stdout) - rate(&free.stdout);
    let expected = 0.1 * 20.0 / 238845.0;
    assert!((d - expected).abs() < 0.02 * expected, "{d} vs {expected}");
    // Misuse is bad input (exit 2), with the reason.
    let process_on_body = run(&[&base[..], &["--process-noise"]].concat());
    assert_eq!(process_on_body.code, 2);
    assert!(
        process_on_body.stderr.contains("--torque-noise"),
        "{}",
        process_on_body.stderr
    );
    let torque_on_linear = run(&["simulate", "specs/pitch.toml", "--torque-noise", "0.1"]);
    assert_eq!(torque_on_linear.code, 2);
    assert!(
        torque_on_linear.stderr.contains("--process-noise"),
        "{}",
        torque_on_linear.stderr
    );
    let no_table = spec_file(
        "no_noise_table",
        "name = \"di\"\nsynthesis = \"observer\"\nparameters = [\"h\"]\n[values]\nh = \"0.5\"\n\
         [system]\nA = [[\"1\", \"h\"], [\"0\", \"1\"]]\nC = [[\"1\", \"0\"]]\n\
         [[poles]]\nname = \"deadbeat\"\nvalues = [\"0\", \"0\"]\n",
    );
    let r = run(&[
        "simulate",
        no_table.to_str().unwrap(),
        "--measurement-noise",
    ]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("[noise]"), "{}", r.stderr);
}

/// Nothing about the sensor is assumed: a spec without `[noise]` gets its
/// error stds per unit of measurement noise and no verdict; `simulate
/// --noise` states them for the σ given, and the stds scale with it.
#[test]
fn conditioning_noise_comes_from_the_spec_or_the_command_line() {
    let r = run(&["derive", "tests/data/gyro_bias.toml"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stdout
            .contains("white measurement noise σ = 1 on each output, in the outputs' units"),
        "{}",
        r.stdout
    );
    assert!(!r.stdout.contains("usable"), "{}", r.stdout);
    let std_of = |sigma: &str| -> f64 {
        let r = run(&[
            "simulate",
            "specs/pitch.toml",
            "--poles",
            "smooth",
            "--steps",
            "3",
            "--json",
            "--noise",
            sigma,
        ]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
        let c = &v["channels"][0]["conditioning"];
        assert_eq!(c["sigma_source"], "option");
        c["error_std"]["theta"].as_f64().unwrap()
    };
    let (one, two) = (std_of("1e-3"), std_of("2e-3"));
    // Each std is g·σ in f64, one rounding each: the ratio is 2 within a
    // few ulps.
    assert!((two / one - 2.0).abs() < 1e-12, "{one:e} {two:e}");
}
