//! `[emit]` options: each variant of the roll/yaw spec is
//! generated, compiled with gcc under the strict flags of its language level
//! and called from a harness: the prefix renames functions and macros, type
//! names and the header-only mode change no arithmetic (bit-identical gains),
//! C89 output compiles as C89, and the guard threshold moves where a
//! near-degenerate inertia is rejected.

use polesynth::derive::derive;
use polesynth::emit;
use polesynth::spec::Spec;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Generates the roll/yaw spec with `emit` appended into `dir`.
fn generate(dir: &Path, name: &str, emit_table: &str) -> emit::Unit {
    let text = std::fs::read_to_string(root().join("specs/roll_yaw.toml")).unwrap();
    let text = text.replacen("name = \"roll_yaw\"", &format!("name = \"{name}\""), 1) + emit_table;
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, &text).unwrap();
    let spec = Spec::from_str(&path, &text).unwrap();
    let gains: Vec<_> = (0..spec.pole_sets.len())
        .map(|i| derive(&spec, i).unwrap())
        .collect();
    let unit = polesynth::pipeline::lower(&spec, &gains).unwrap();
    std::fs::write(dir.join(format!("{name}.h")), emit::c::header(&unit)).unwrap();
    std::fs::write(dir.join(format!("{name}.c")), emit::c::source(&unit)).unwrap();
    unit
}

fn gcc(dir: &Path, std: &str, extra: &[&str], files: &[&str], out: &str) {
    let mut cmd = Command::new("gcc");
    cmd.current_dir(dir).args([
        &format!("-std={std}"),
        "-Wall",
        "-Wextra",
        "-Wpedantic",
        "-Wconversion",
        "-Wdouble-promotion",
        "-Wfloat-equal",
        "-Wdeclaration-after-statement",
        "-Werror",
        "-O2",
        "-ffp-contract=off",
        "-I.",
    ]);
    cmd.args(extra).args(files).args(["-o", out]);
    let o = cmd.output().expect("gcc runs");
    assert!(
        o.status.success() && o.stderr.is_empty(),
        "gcc -std={std} {files:?}:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn run(dir: &Path, exe: &str) -> String {
    let o = Command::new(dir.join(exe)).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

/// A harness printing the deadbeat gain's bits at the spec's values, the
/// return code at a near-degenerate Jz (Jx − Jz = 1e-8·Jx: relative size
/// ~5e-9) and the pitch-free step of one sample.
fn harness(prefix: &str, header: &str, float64: &str) -> String {
    let up = prefix.to_ascii_uppercase();
    format!(
        r#"#include <stdio.h>
#include <string.h>
#include "{header}"
int main(void)
{{
    {float64} g[{up}_DEADBEAT_ROWS * {up}_DEADBEAT_COLS];
    {float64} x[{up}_STATES] = {{0.1, 0.005, -0.1, 0.002}}, y[{up}_MEASUREMENTS] = {{0.1}}, xn[{up}_STATES];
    unsigned long long b;
    int i, rc;
    rc = {prefix}_deadbeat(77521.0, 274021.0, 238845.0, 0.00113, 0.5, g);
    printf("%d", rc);
    for (i = 0; i < {up}_DEADBEAT_ROWS * {up}_DEADBEAT_COLS; i++) {{ memcpy(&b, &g[i], 8); printf(" %llx", b); }}
    rc = {prefix}_step(77521.0, 274021.0, 238845.0, 0.00113, 0.5, x, y, g, xn);
    printf(" | %d", rc);
    for (i = 0; i < {up}_STATES; i++) {{ memcpy(&b, &xn[i], 8); printf(" %llx", b); }}
    printf(" | %d\n", {prefix}_deadbeat(77521.0, 274021.0, 77521.0 * (1.0 - 1e-8), 0.00113, 0.5, g));
    return 0;
}}
"#
    )
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("emit_config")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Default output, as the reference for every variant (computed once: the
/// tests run in parallel and share it).
fn reference() -> String {
    static OUT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    OUT.get_or_init(build_reference).clone()
}

fn build_reference() -> String {
    let d = tmp("default");
    generate(&d, "ry", "");
    std::fs::write(d.join("main.c"), harness("ry", "ry.h", "double")).unwrap();
    gcc(&d, "c99", &[], &["main.c", "ry.c"], "main");
    run(&d, "main")
}

fn without_guard_code(s: &str) -> &str {
    s.rsplit_once(" | ").map_or(s, |(a, _)| a)
}

#[test]
fn prefix_and_type_names_rename_without_changing_arithmetic() {
    let want = reference();
    // The default rejects the near-degenerate Jz (condition Jx − Jz, code −6)?
    // Its relative size 5e-9 is above 2^-40: accepted (0).
    assert!(want.trim_end().ends_with("| 0"), "{want}");

    let d = tmp("prefix");
    let unit = generate(
        &d,
        "ry",
        "\n[emit]\nprefix = \"gnc_roll\"\nfloat64 = \"float64_t\"\nfloat32 = \"float32_t\"\n",
    );
    let h = emit::c::header(&unit);
    assert!(h.contains("typedef double float64_t;") && h.contains("typedef float float32_t;"));
    assert!(h.contains("int gnc_roll_deadbeat(float64_t Jx"));
    assert!(h.contains("#define GNC_ROLL_CONDITION_4 (-7)"));
    std::fs::write(d.join("main.c"), harness("gnc_roll", "ry.h", "float64_t")).unwrap();
    gcc(&d, "c99", &[], &["main.c", "ry.c"], "main");
    assert_eq!(run(&d, "main"), want);

    // With a project types header instead of the typedefs.
    let d = tmp("types_header");
    std::fs::write(
        d.join("project_types.h"),
        "#ifndef PT_H\n#define PT_H\ntypedef double float64_t;\ntypedef float float32_t;\n#endif\n",
    )
    .unwrap();
    let unit = generate(
        &d,
        "ry",
        "\n[emit]\nfloat64 = \"float64_t\"\nfloat32 = \"float32_t\"\ntypes_header = \"project_types.h\"\n",
    );
    let h = emit::c::header(&unit);
    assert!(h.contains("#include \"project_types.h\"") && !h.contains("typedef double"));
    std::fs::write(d.join("main.c"), harness("ry", "ry.h", "float64_t")).unwrap();
    gcc(&d, "c99", &[], &["main.c", "ry.c"], "main");
    assert_eq!(run(&d, "main"), want);
}

#[test]
fn header_only_mode_needs_no_source_file() {
    let want = reference();
    let d = tmp("header_only");
    generate(&d, "ry", "\n[emit]\nheader_only = true\n");
    // A second header-only unit in the same translation unit: helpers must
    // not collide.
    generate(&d, "ry2", "\n[emit]\nheader_only = true\n");
    let main = harness("ry", "ry.h", "double")
        .replace("#include \"ry.h\"", "#include \"ry.h\"\n#include \"ry2.h\"");
    std::fs::write(d.join("main.c"), main).unwrap();
    gcc(&d, "c99", &[], &["main.c"], "main");
    assert_eq!(run(&d, "main"), want);
    // The .c file still compiles on its own (it only includes the header).
    gcc(&d, "c99", &["-c"], &["ry.c"], "ry.o");
}

#[test]
fn c89_output_compiles_as_c89() {
    let want = reference();
    let d = tmp("c89");
    generate(&d, "ry", "\n[emit]\nc_standard = \"c89\"\n");
    std::fs::write(d.join("main.c"), harness("ry", "ry.h", "double")).unwrap();
    gcc(
        &d,
        "c89",
        &["-Wdeclaration-after-statement", "-Wno-long-long"],
        &["main.c", "ry.c"],
        "main",
    );
    assert_eq!(run(&d, "main"), want);
}

#[test]
fn guard_threshold_moves_the_rejection() {
    let want = reference();
    let d = tmp("guard");
    let unit = generate(
        &d,
        "ry",
        "\n[emit]\nguard_bits_f64 = 20\nguard_bits_f32 = 8\n",
    );
    assert!(emit::c::header(&unit).contains("tol = 2^-20 for f64, 2^-8 for f32"));
    let rust = emit::rust::module(&unit).unwrap();
    assert!(
        rust.contains("0.00000095367431640625_f64") || rust.contains("9.5367431640625e-7_f64"),
        "{rust}"
    );
    std::fs::write(d.join("main.c"), harness("ry", "ry.h", "double")).unwrap();
    gcc(&d, "c99", &[], &["main.c", "ry.c"], "main");
    let got = run(&d, "main");
    // Same gain at the nominal point; the near-degenerate inertia
    // (relative size 5e-9 < 2^-20) is now rejected with Jx − Jz's code
    // (the unit's CONDITION_4, -7).
    assert_eq!(without_guard_code(&got), without_guard_code(&want));
    assert!(emit::c::header(&unit).contains("#define RY_CONDITION_4 (-7) /* the factor Jx - Jz "));
    assert!(got.trim_end().ends_with("| -7"), "{got}");
}

#[test]
fn bad_emit_options_are_exit_2_errors_naming_the_key() {
    let cases = [
        ("guard_bits_f64 = 60", "emit.guard_bits_f64"),
        ("c_standard = \"c11\"", "emit.c_standard"),
        (
            "header_only = true\nc_standard = \"c89\"",
            "emit.header_only",
        ),
        ("types_header = \"../x.h\"", "emit.types_header"),
        ("prefix = \"int\"", "emit.prefix"),
        ("colour = \"blue\"", "emit.colour"),
    ];
    let text = std::fs::read_to_string(root().join("specs/roll_yaw.toml")).unwrap();
    for (table, key) in cases {
        let t = format!("{text}\n[emit]\n{table}\n");
        let e = Spec::from_str(Path::new("x.toml"), &t).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(&format!("key `{key}`")), "{table}: {msg}");
        assert!(e.line.is_some(), "{table}: {msg}");
    }
}
