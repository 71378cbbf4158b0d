//! Compiles the checked-in generated C (`generated/c/*.c`) into a static
//! library for the `gains` benchmark, which calls it through FFI: gcc at
//! -O2, each unit its own translation unit (no inlining into the caller),
//! in ISO C mode without contraction into fused multiply-adds, as the
//! units' own comment asks. The strict-warning compile and the numeric
//! checks of the same C are in `tests/emit_c.rs`.

fn main() {
    let c_dir = std::path::Path::new("..").join("generated").join("c");
    let units = ["pitch", "roll_yaw"];
    let mut build = cc::Build::new();
    build
        .opt_level(2)
        .std("c99")
        .flag("-ffp-contract=off")
        .warnings(true)
        .include(&c_dir);
    for unit in units {
        let src = c_dir.join(format!("{unit}.c"));
        println!("cargo:rerun-if-changed={}", src.display());
        println!(
            "cargo:rerun-if-changed={}",
            c_dir.join(format!("{unit}.h")).display()
        );
        build.file(src);
    }
    build.compile("polesynth_generated_c");
    println!("cargo:rerun-if-changed=build.rs");
}
