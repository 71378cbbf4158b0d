//! `polesynth generate [SPEC…] [--out DIR] [--check]` (docs/contract.md).
//!
//! Derives every pole set of every spec, builds the IR and writes, per
//! language of the spec (`--lang`, else `[emit] languages`),
//! `DIR/c/<name>.h` and `DIR/c/<name>.c` (with `[values]`, also
//! `DIR/c/<name>_values.h`), `DIR/src/<name>.rs`,
//! `DIR/matlab/<function>.m` and `DIR/python/<name>.py`; with Rust, the
//! crate root `DIR/src/lib.rs` (`GainError`, one `pub mod` per Rust module
//! of the run) and, with an explicit `--out`, `DIR/Cargo.toml`. Everything is
//! rendered in memory first, so a failing spec writes nothing; each file is
//! written to a temporary file in its own directory and renamed over the
//! old one, so a reader never sees a half-written file. `--check` writes
//! nothing and fails (exit 1) listing the files that would change.

use super::progress::Progress;
use super::{CliError, GenerateArgs};
use crate::derive::budget::Budget;
use crate::emit;
use crate::pipeline;
use crate::spec::{Language, Spec};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One file to write.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Output {
    pub path: PathBuf,
    pub text: String,
}

/// The specs `generate` reads without arguments: `specs/*.toml`, sorted.
pub fn default_specs() -> Result<Vec<PathBuf>, CliError> {
    let dir = Path::new("specs");
    let entries =
        std::fs::read_dir(dir).map_err(|e| CliError::input(format!("{}: {e}", dir.display())))?;
    let mut specs: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    specs.sort();
    if specs.is_empty() {
        return Err(CliError::input(format!(
            "{}: no *.toml specs",
            dir.display()
        )));
    }
    Ok(specs)
}

/// Renders the files of one spec under `out` (the spec's `[emit] languages`).
pub fn render(spec: &Spec, out: &Path) -> Result<Vec<Output>, CliError> {
    render_within(
        spec,
        out,
        &Budget::unlimited(),
        &pipeline::Quiet,
        &Extras::default(),
    )
}

/// The ACSL contracts and EVA driver of a unit, under `dir`.
pub fn acsl_file(spec: &Spec, unit: &emit::Unit, dir: &Path) -> Option<Output> {
    crate::emit::acsl::envelope_file(spec, unit).map(|text| Output {
        path: dir.join(format!("{}_envelope.c", unit.name)),
        text,
    })
}

/// The Gappa scripts of a unit's certified functions, under `dir`: the
/// whole-box script `<name>.g` of each function and format, and for each
/// claim whose certificate needed a cover of more than one sub-box the
/// per-sub-box scripts `<name>_entry<i>_box<k>.g`
/// ([`crate::certify::gappa::sub_box_scripts`]).
pub fn gappa_scripts(spec: &Spec, unit: &emit::Unit, dir: &Path) -> Vec<Output> {
    use crate::certify::gappa;
    let mut out = Vec::new();
    for f in &unit.functions {
        let (Some(c), Some(bx)) = (&f.certificate, spec.envelope.box_of(&f.program.arguments))
        else {
            continue;
        };
        for (fmt, b) in unit.precisions.iter().map(|ty| formats(*ty, c)) {
            let name = format!("{}_{}_{}", unit.c_prefix(), f.pole_set, fmt.name());
            if let Some(text) = gappa::script(&name, &f.program, &bx, fmt, b) {
                out.push(Output {
                    path: dir.join(format!("{name}.g")),
                    text,
                });
                for sub in gappa::sub_box_scripts(&name, &f.program, &bx, fmt, b) {
                    out.push(Output {
                        path: dir.join(format!("{name}_entry{}_box{}.g", sub.entry, sub.index)),
                        text: sub.text,
                    });
                }
            }
        }
    }
    // The update's fast path: one script per format over its box.
    if let (Some(s), Some(fast)) = (&unit.step, &unit.step_envelope) {
        for &ty in &unit.precisions {
            let fmt = match ty {
                emit::Float::F64 => crate::certify::Format::Binary64,
                emit::Float::F32 => crate::certify::Format::Binary32,
            };
            let name = format!("{}_step_envelope_{}", unit.c_prefix(), fmt.name());
            let bounds = fast.certificate.get(fmt);
            if let Some(text) = gappa::step_script(&name, &s.program, &fast.bx, fmt, bounds) {
                out.push(Output {
                    path: dir.join(format!("{name}.g")),
                    text,
                });
            }
        }
    }
    out
}

/// The certificate format of a written precision and its bound.
fn formats(
    ty: emit::Float,
    c: &crate::certify::Certificate,
) -> (crate::certify::Format, &crate::certify::Bound) {
    match ty {
        emit::Float::F64 => (crate::certify::Format::Binary64, &c.f64),
        emit::Float::F32 => (crate::certify::Format::Binary32, &c.f32),
    }
}

/// The FPCore benchmarks of a unit's certified functions, under `dir`.
pub fn fpcore_files(spec: &Spec, unit: &emit::Unit, dir: &Path) -> Vec<Output> {
    use crate::certify::fpcore;
    let mut out = Vec::new();
    for f in &unit.functions {
        let (Some(c), Some(bx)) = (&f.certificate, spec.envelope.box_of(&f.program.arguments))
        else {
            continue;
        };
        for (fmt, b) in unit.precisions.iter().map(|ty| formats(*ty, c)) {
            let name = format!("{}_{}_{}", unit.c_prefix(), f.pole_set, fmt.name());
            out.push(Output {
                path: dir.join(format!("{name}.fpcore")),
                text: fpcore::benchmarks(&name, &f.program, &bx, fmt, b),
            });
        }
    }
    out
}

/// Where the optional confirmation files go (`--gappa`, `--acsl`,
/// `--fpcore`); `None` writes none.
#[derive(Default)]
struct Extras<'a> {
    gappa: Option<&'a Path>,
    acsl: Option<&'a Path>,
    fpcore: Option<&'a Path>,
    /// `--lang`: the languages of every spec (empty: each spec's own).
    languages: &'a [crate::spec::Language],
}

/// [`render`] within `budget`, reporting each derivation to `progress`.
fn render_within(
    spec: &Spec,
    out: &Path,
    budget: &Budget,
    progress: &dyn pipeline::Progress,
    extras: &Extras,
) -> Result<Vec<Output>, CliError> {
    let unit = pipeline::generate(spec, budget, progress)?;
    let job = |e: String| CliError::job(format!("{}: {e}", spec.path.display()));
    let scripts = extras
        .gappa
        .map(|d| gappa_scripts(spec, &unit, d))
        .unwrap_or_default();
    let contracts = extras.acsl.and_then(|d| acsl_file(spec, &unit, d));
    let benchmarks = extras
        .fpcore
        .map(|d| fpcore_files(spec, &unit, d))
        .unwrap_or_default();
    let mut files = Vec::new();
    for lang in languages(spec, extras.languages) {
        files.extend(language_files(&unit, out, lang).map_err(job)?);
    }
    files.extend(scripts);
    files.extend(contracts);
    files.extend(benchmarks);
    Ok(files)
}

/// The languages written for `spec`: `--lang` if given, else the spec's
/// `[emit] languages`.
fn languages(spec: &Spec, lang: &[Language]) -> Vec<Language> {
    let mut l = if lang.is_empty() {
        spec.emit.languages.clone()
    } else {
        lang.to_vec()
    };
    l.sort();
    l.dedup();
    l
}

/// The files of one language of a unit under `out`: `c/<name>.h` and
/// `.c` (and `c/<name>_values.h` with `[values]`), `src/<name>.rs`, `matlab/<function>.m` per function,
/// `python/<name>.py`.
pub fn language_files(
    unit: &emit::Unit,
    out: &Path,
    lang: Language,
) -> Result<Vec<Output>, String> {
    let name = &unit.name;
    Ok(match lang {
        Language::C => [
            Output {
                path: out.join("c").join(format!("{name}.h")),
                text: emit::c::header(unit),
            },
            Output {
                path: out.join("c").join(format!("{name}.c")),
                text: emit::c::source(unit),
            },
        ]
        .into_iter()
        .chain(emit::c::values_header(unit).map(|text| Output {
            path: out.join("c").join(format!("{name}_values.h")),
            text,
        }))
        .collect(),
        Language::Rust => vec![Output {
            path: out.join("src").join(format!("{name}.rs")),
            text: emit::rust::module(unit).map_err(|e| e.to_string())?,
        }],
        Language::Matlab => emit::matlab::files(unit)
            .into_iter()
            .map(|(file, text)| Output {
                path: out.join("matlab").join(file),
                text,
            })
            .collect(),
        Language::Python => vec![Output {
            path: out.join("python").join(format!("{name}.py")),
            text: emit::python::module(unit),
        }],
    })
}

/// Runs `generate`.
pub fn run(args: &GenerateArgs, out: &mut String) -> Result<(), CliError> {
    let specs = if args.specs.is_empty() {
        default_specs()?
    } else {
        args.specs.clone()
    };
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("generated"));
    let budget = args.budget.budget();
    let loaded = specs
        .iter()
        .map(|p| Spec::load(p))
        .collect::<Result<Vec<_>, _>>()?;
    let progress = Progress::new(loaded.iter().map(|s| s.selected_pole_sets().len()).sum());
    let mut outputs = Vec::new();
    let mut names: Vec<String> = Vec::new();
    let mut rust_modules: Vec<String> = Vec::new();
    for (path, spec) in specs.iter().zip(&loaded) {
        if names.contains(&spec.name) {
            return Err(CliError::input(format!(
                "{}: spec name `{}` is used by another spec of this run",
                path.display(),
                spec.name
            )));
        }
        names.push(spec.name.clone());
        if languages(spec, &args.lang).contains(&Language::Rust) {
            rust_modules.push(spec.name.clone());
        }
        outputs.extend(render_within(
            spec,
            &dir,
            &budget,
            &progress,
            &Extras {
                gappa: args.gappa.as_deref(),
                acsl: args.acsl.as_deref(),
                fpcore: args.fpcore.as_deref(),
                languages: &args.lang,
            },
        )?);
    }
    // The crate root, so that DIR/src compiles by itself, and with an
    // explicit `--out` its manifest, so that DIR builds with `cargo build`.
    if !rust_modules.is_empty() {
        outputs.push(Output {
            path: dir.join("src").join("lib.rs"),
            text: emit::rust::crate_root(&rust_modules),
        });
        if args.out.is_some() {
            outputs.extend(manifest(&dir, &loaded)?);
        }
    }
    progress.phase("comparing with the files on disk");
    write_or_check(
        &outputs,
        args.check,
        "generated files",
        "polesynth generate",
        out,
    )
}

/// The first line of a manifest `generate` writes: a `Cargo.toml` without
/// it is the user's, and `generate` leaves it alone.
const MANIFEST_MARK: &str = "# Generated by polesynth generate";

/// `DIR/Cargo.toml` of `generate --out DIR` (none when DIR already has a
/// manifest not written by `generate`, e.g. the workspace's `generated/`).
/// The package is named by the specs' `[emit] crate` (which must agree
/// when several specs set it), else by the spec's name when the run has
/// one spec, else `polesynth-gains`.
fn manifest(dir: &Path, specs: &[Spec]) -> Result<Option<Output>, CliError> {
    let path = dir.join("Cargo.toml");
    if let Ok(old) = std::fs::read_to_string(&path) {
        if !old.starts_with(MANIFEST_MARK) {
            return Ok(None);
        }
    }
    let mut named: Option<(&str, &Spec)> = None;
    for s in specs {
        if let Some(c) = s.emit.crate_name.as_deref() {
            match named {
                Some((n, first)) if n != c => {
                    let line = s
                        .line_of("emit.crate")
                        .map(|l| format!(":{l}"))
                        .unwrap_or_default();
                    return Err(CliError::input(format!(
                        "{}{line}: key `emit.crate`: `{c}` differs from `{n}` of {}; the specs of \
                         one `generate --out` run make one crate",
                        s.path.display(),
                        first.path.display()
                    )));
                }
                Some(_) => {}
                None => named = Some((c, s)),
            }
        }
    }
    let name = match (named, specs) {
        (Some((n, _)), _) => n.to_string(),
        (None, [one]) => one.name.clone(),
        (None, _) => "polesynth-gains".to_string(),
    };
    Ok(Some(Output {
        path,
        text: format!(
            "{MANIFEST_MARK} {} -- do not edit; regenerate with `polesynth generate --out`.\n\
             # The gain functions of the specs of the run: no_std, no dependencies.\n\
             [package]\n\
             name = \"{name}\"\n\
             version = \"0.1.0\"\n\
             edition = \"2021\"\n\
             publish = false\n\
             \n\
             [lib]\n\
             path = \"src/lib.rs\"\n\
             \n\
             [dependencies]\n\
             \n\
             # A crate of its own wherever DIR is, also inside another workspace.\n\
             [workspace]\n",
            env!("CARGO_PKG_VERSION")
        ),
    }))
}

/// Compares `outputs` with the files on disk; with `check`, fails (exit 1)
/// listing the stale ones and writes nothing, otherwise writes each stale
/// file atomically. `what` and `command` name them in the messages.
pub fn write_or_check(
    outputs: &[Output],
    check: bool,
    what: &str,
    command: &str,
    out: &mut String,
) -> Result<(), CliError> {
    let stale: Vec<&Output> = outputs
        .iter()
        .filter(|o| std::fs::read_to_string(&o.path).ok().as_deref() != Some(o.text.as_str()))
        .collect();
    if check {
        if stale.is_empty() {
            let _ = writeln!(out, "{} {what} up to date", outputs.len());
            return Ok(());
        }
        let list: Vec<String> = stale.iter().map(|o| o.path.display().to_string()).collect();
        return Err(CliError::job(format!(
            "{what} are stale (run `{command}`):\n  {}",
            list.join("\n  ")
        )));
    }
    for o in outputs {
        crate::atomic_file::remove_stale_temporaries(&o.path);
    }
    for o in &stale {
        crate::atomic_file::write(&o.path, &o.text)
            .map_err(|e| CliError::job(format!("{}: {e}", o.path.display())))?;
        let _ = writeln!(out, "wrote {}", o.path.display());
    }
    let _ = writeln!(out, "{} {what}, {} changed", outputs.len(), stale.len());
    Ok(())
}
