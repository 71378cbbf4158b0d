//! Shared by the tests that compile the checked-in generated C: the strict
//! warning flags and building a harness against `generated/c/`.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The flags the generated C must compile under without a diagnostic.
pub const STRICT: &[&str] = &[
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wconversion",
    "-Wdouble-promotion",
    "-Wfloat-equal",
    // C89's rule, kept in C99 too: every declaration before the first
    // statement of its block (the fast paths' box test returns before
    // the block that declares the temporaries).
    "-Wdeclaration-after-statement",
    "-Werror",
    "-O2",
    "-ffp-contract=off",
];

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A C toolchain the generated code is built with, and how its programs
/// run: the host's `gcc`, or a Debian cross compiler whose static programs
/// run under `qemu-user`.
pub struct Toolchain {
    pub name: &'static str,
    pub cc: &'static str,
    /// Extra flags for the link (`-static` for a cross target: qemu-user
    /// then needs no target sysroot).
    pub link: &'static [&'static str],
    /// The emulator a program of this toolchain runs under, if any.
    pub runner: Option<&'static str>,
}

pub const HOST: Toolchain = Toolchain {
    name: "x86-64",
    cc: "gcc",
    link: &[],
    runner: None,
};

/// The cross targets of the bit-identity test: 32-bit ARM with VFP
/// (hard-float ABI) and AArch64, whose FMA instructions make
/// `-ffp-contract=off` matter.
pub const CROSS: [Toolchain; 2] = [
    Toolchain {
        name: "armhf",
        cc: "arm-linux-gnueabihf-gcc",
        link: &["-static"],
        runner: Some("qemu-arm"),
    },
    Toolchain {
        name: "aarch64",
        cc: "aarch64-linux-gnu-gcc",
        link: &["-static"],
        runner: Some("qemu-aarch64"),
    },
];

impl Toolchain {
    /// Whether the compiler and the emulator are installed.
    pub fn available(&self) -> bool {
        let runs = |program: &str| {
            Command::new(program)
                .arg("--version")
                .output()
                .map(|o| o.status.success())
                .unwrap_or(false)
        };
        runs(self.cc) && self.runner.is_none_or(runs)
    }
}

/// Compiles `generated/c/{pitch,roll_yaw}.c` under [`STRICT`] (no output
/// at all allowed) and links them with the harness `source` into
/// `$CARGO_TARGET_TMPDIR/<name>/harness`.
pub fn build_harness(name: &str, source: &str) -> PathBuf {
    build_harness_with(&HOST, name, source)
}

/// [`build_harness`] with another toolchain, into
/// `$CARGO_TARGET_TMPDIR/<name>-<toolchain>/harness`.
pub fn build_harness_with(tc: &Toolchain, name: &str, source: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(if tc.runner.is_none() {
        name.to_string()
    } else {
        format!("{name}-{}", tc.name)
    });
    std::fs::create_dir_all(&dir).unwrap();
    let c_dir = root().join("generated").join("c");
    let mut objs = Vec::new();
    for unit in ["pitch", "roll_yaw"] {
        let obj = dir.join(format!("{unit}.o"));
        let out = Command::new(tc.cc)
            .args(STRICT)
            .arg("-c")
            .arg(c_dir.join(format!("{unit}.c")))
            .arg("-o")
            .arg(&obj)
            .output()
            .expect("the C compiler runs");
        assert!(
            out.status.success() && out.stderr.is_empty(),
            "generated {unit}.c does not compile cleanly with {}:\n{}",
            tc.cc,
            String::from_utf8_lossy(&out.stderr)
        );
        objs.push(obj);
    }
    let src = dir.join("harness.c");
    std::fs::write(&src, source).unwrap();
    let exe = dir.join("harness");
    let out = Command::new(tc.cc)
        .args(["-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Werror"])
        .arg("-I")
        .arg(&c_dir)
        .arg(&src)
        .args(&objs)
        .args(tc.link)
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("the C compiler runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

/// C for a harness's `main(argc, argv)`: `harness_mode(argc, argv)` sets
/// the FPU to flush-to-zero when the first argument is `ftz` — MXCSR FTZ
/// and DAZ (bits 15 and 6) on x86, FPSCR.FZ (bit 24, which flushes both
/// subnormal operands and results) on 32-bit ARM, FPCR.FZ (bit 24) on
/// AArch64 — and then checks that the mode is in effect (a subnormal
/// product and a subnormal operand must both read as zero, in double and
/// float), returning nonzero if it is not, so that a harness or an
/// emulator that ignores the bit fails the test instead of passing it in
/// the IEEE mode. With `ftz-only` it sets MXCSR FTZ alone (x86 only; ARM
/// has no such mode, and the harness fails there): results are flushed,
/// subnormal operands read as they are, which the check verifies too.
/// The generated code itself never touches the FPU mode.
#[allow(dead_code)] // not every test binary that includes `support` runs in both modes
pub const HARNESS_MODE_C: &str = r#"#if defined(__x86_64__) || defined(__i386__)
#include <xmmintrin.h>
#define HAVE_FTZ_ONLY 1
static void flush_to_zero(void) { _mm_setcsr(_mm_getcsr() | 0x8040u); }
static void flush_to_zero_only(void) { _mm_setcsr(_mm_getcsr() | 0x8000u); }
#elif defined(__aarch64__)
static void flush_to_zero(void)
{
    unsigned long long r;
    __asm__ volatile("mrs %0, fpcr" : "=r"(r));
    r |= 1ull << 24;
    __asm__ volatile("msr fpcr, %0" : : "r"(r));
}
#elif defined(__arm__)
static void flush_to_zero(void)
{
    unsigned int r;
    __asm__ volatile("vmrs %0, fpscr" : "=r"(r));
    r |= 1u << 24;
    __asm__ volatile("vmsr fpscr, %0" : : "r"(r));
}
#else
#error "no flush-to-zero control for this target"
#endif
static int harness_mode(int argc, char **argv)
{
    /* A product below the normal range (flushed result) and a subnormal
       compared with zero (flushed operand), in each format. */
    volatile double tiny = 0x1p-1000, small = 0x1p-30, sub = 0x1p-1070;
    volatile float tinyf = 0x1p-100f, smallf = 0x1p-30f, subf = 0x1p-140f;
    if (argc >= 2 && strcmp(argv[1], "ftz-only") == 0) {
#ifdef HAVE_FTZ_ONLY
        flush_to_zero_only();
        return !(tiny * small == 0.0 && sub != 0.0 && tinyf * smallf == 0.0f && subf != 0.0f);
#else
        return 1;
#endif
    }
    if (argc < 2 || strcmp(argv[1], "ftz") != 0) {
        return 0;
    }
    flush_to_zero();
    return !(tiny * small == 0.0 && sub == 0.0 && tinyf * smallf == 0.0f && subf == 0.0f);
}
"#;

/// The smallest normal number of binary32 (`single`) or binary64.
#[allow(dead_code)] // not every test binary that includes `support` runs in both modes
pub fn smallest_normal(single: bool) -> f64 {
    if single {
        f64::from(f32::MIN_POSITIVE)
    } else {
        f64::MIN_POSITIVE
    }
}

/// `x`, a number of binary32 (`single`) or binary64, as an FPU with
/// denormals-are-zero reads it: a subnormal is zero (the inputs and
/// results of the contract under that mode, `docs/contract.md`).
#[allow(dead_code)] // not every test binary that includes `support` runs in both modes
pub fn as_read_with_daz(x: f64, single: bool) -> f64 {
    if x.abs() < smallest_normal(single) {
        0.0
    } else {
        x
    }
}

/// Runs a harness built by [`build_harness_with`] (under the toolchain's
/// emulator, if it has one): each call is written as one line
/// `index bits…` (hex), each answer read as `code bits…`.
pub fn run_harness_with(
    tc: &Toolchain,
    exe: &Path,
    calls: &[(usize, Vec<u64>)],
) -> Vec<(i32, Vec<u64>)> {
    run_harness_in(tc, exe, false, calls)
}

/// [`run_harness_with`], with the FPU in flush-to-zero mode when
/// `flush_to_zero` (the harness includes [`HARNESS_MODE_C`]; it exits
/// nonzero, failing the run, if the mode does not take effect).
pub fn run_harness_in(
    tc: &Toolchain,
    exe: &Path,
    flush_to_zero: bool,
    calls: &[(usize, Vec<u64>)],
) -> Vec<(i32, Vec<u64>)> {
    let mode = if flush_to_zero {
        FpuMode::FlushToZeroDaz
    } else {
        FpuMode::Ieee
    };
    run_harness_mode(tc, exe, mode, calls)
}

/// The FPU modes a harness built with [`HARNESS_MODE_C`] runs in.
#[allow(dead_code)] // not every test binary that includes `support` runs every mode
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FpuMode {
    /// Gradual underflow, the IEEE default.
    Ieee,
    /// Flush-to-zero with denormals-are-zero (x86 FTZ|DAZ, ARM FZ).
    FlushToZeroDaz,
    /// Flush-to-zero alone (x86 MXCSR FTZ): subnormal arguments are read
    /// as they are.
    FlushToZeroOnly,
}

/// [`run_harness_with`] in the FPU mode `mode`.
#[allow(dead_code)] // not every test binary that includes `support` runs every mode
pub fn run_harness_mode(
    tc: &Toolchain,
    exe: &Path,
    mode: FpuMode,
    calls: &[(usize, Vec<u64>)],
) -> Vec<(i32, Vec<u64>)> {
    use std::io::Write;
    use std::process::Stdio;
    let mut input = String::new();
    for (k, args) in calls {
        input.push_str(&k.to_string());
        for a in args {
            input.push_str(&format!(" {a:x}"));
        }
        input.push('\n');
    }
    let mut command = match tc.runner {
        Some(emulator) => {
            let mut c = Command::new(emulator);
            c.arg(exe);
            c
        }
        None => Command::new(exe),
    };
    match mode {
        FpuMode::Ieee => {}
        FpuMode::FlushToZeroDaz => {
            command.arg("ftz");
        }
        FpuMode::FlushToZeroOnly => {
            command.arg("ftz-only");
        }
    }
    let mut child = command
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    // Written from another thread: the harness answers while it reads, and
    // a full pipe would otherwise block both sides.
    let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap().unwrap();
    assert!(
        out.status.success(),
        "{} harness failed ({}){}",
        tc.name,
        out.status,
        if mode != FpuMode::Ieee {
            ": is flush-to-zero honoured on this target?"
        } else {
            ""
        }
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let mut it = l.split_whitespace();
            let rc: i32 = it.next().unwrap().parse().unwrap();
            let bits = it.map(|b| u64::from_str_radix(b, 16).unwrap()).collect();
            (rc, bits)
        })
        .collect()
}

/// The unit-wide return code of every condition factor of
/// `specs/<name>.toml` (factor text, code), from the unit `generate`
/// builds: the codes the checked-in C and Rust return.
#[allow(dead_code)] // not every test binary that includes `support` reads codes
pub fn condition_codes(name: &str) -> Vec<(String, i32)> {
    condition_codes_of(&format!("specs/{name}.toml"))
}

/// [`condition_codes`] of the spec at `path` (relative to the workspace).
#[allow(dead_code)] // not every test binary that includes `support` reads codes
pub fn condition_codes_of(path: &str) -> Vec<(String, i32)> {
    let spec = polesynth::spec::Spec::load(&root().join(path)).unwrap();
    let gains: Vec<_> = spec
        .selected_pole_sets()
        .into_iter()
        .map(|i| polesynth::derive::derive(&spec, i).unwrap())
        .collect();
    let unit = polesynth::pipeline::lower(&spec, &gains).unwrap();
    unit.codes
        .entries
        .iter()
        .filter_map(|e| match &e.condition {
            polesynth::emit::codes::Condition::Factor { factor, .. } => {
                Some((factor.clone(), e.value))
            }
            _ => None,
        })
        .collect()
}
