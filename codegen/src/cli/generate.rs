//! `polesynth generate [SPEC…] [--out DIR] [--check]` (docs/contract.md).
//!
//! Derives every pole set of every spec, builds the IR and writes
//! `DIR/c/<name>.h`, `DIR/c/<name>.c` and `DIR/src/<name>.rs`, and the crate
//! root `DIR/src/lib.rs` (`GainError`, one `pub mod` per spec of the run). Everything is
//! rendered in memory first, so a failing spec writes nothing; each file is
//! written to a temporary file in its own directory and renamed over the
//! old one, so a reader never sees a half-written file. `--check` writes
//! nothing and fails (exit 1) listing the files that would change.

use super::progress::Progress;
use super::{CliError, GenerateArgs};
use crate::derive::budget::{Budget, Exceeded};
use crate::derive::{derive_within, DeriveError};
use crate::emit;
use crate::spec::Spec;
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

fn derive_error(spec: &Spec, e: DeriveError) -> CliError {
    let msg = match e {
        DeriveError::Rank(_) => format!("{}: {e}", super::rank_location(spec)),
        _ => format!("{}: {e}", spec.path.display()),
    };
    match e {
        DeriveError::Entry { .. } | DeriveError::Poles { .. } => CliError::input(msg),
        DeriveError::Rank(_) | DeriveError::Algebra(_) | DeriveError::Budget(_) => {
            CliError::job(msg)
        }
    }
}

/// Renders the three files of one spec under `out`.
pub fn render(spec: &Spec, out: &Path) -> Result<Vec<Output>, CliError> {
    render_within(spec, out, &Budget::unlimited(), None, &Extras::default())
}

/// The ACSL contracts and EVA driver of a unit, under `dir`.
pub fn acsl_file(spec: &Spec, unit: &emit::Unit, dir: &Path) -> Option<Output> {
    crate::certify::acsl::envelope_file(spec, unit).map(|text| Output {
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
}

/// [`render`] within `budget`, reporting each derivation to `progress`.
fn render_within(
    spec: &Spec,
    out: &Path,
    budget: &Budget,
    progress: Option<&Progress>,
    extras: &Extras,
) -> Result<Vec<Output>, CliError> {
    let over = |e: Exceeded| CliError::job(format!("{}: {e}", spec.path.display()));
    // Flight code for poles that do not decay is refused unless asked for.
    for i in spec.selected_pole_sets() {
        let set = &spec.pole_sets[i];
        if set.allow_unstable {
            continue;
        }
        if let Some(why) = crate::place::instability_at_spec_values(spec, i) {
            let key = format!("poles[{i}]");
            let line = spec.line_of(&key).unwrap_or(set.line);
            return Err(CliError::input(format!(
                "{}:{line}: key `{key}`: {why}; generate refuses to write flight code for it \
                 (add `allow_unstable = true` to the pole set if that is intended)",
                spec.path.display()
            )));
        }
    }
    let gains = spec
        .selected_pole_sets()
        .into_iter()
        .map(|i| (i, &spec.pole_sets[i]))
        .map(|(i, set)| {
            if let Some(p) = progress {
                p.start(&format!("{}/{}", spec.name, set.name));
            }
            let g = derive_within(spec, i, budget).map_err(|e| match e {
                DeriveError::Budget(b) => CliError::job(format!(
                    "{}: pole set `{}`: {b}",
                    spec.path.display(),
                    set.name
                )),
                e => derive_error(spec, e),
            });
            if let Some(p) = progress {
                p.advance();
            }
            g
        })
        .collect::<Result<Vec<_>, _>>()?;
    super::envelope::decide(spec, &gains)?;
    // Emission does engine work too (factored forms of the gains).
    let unit = budget
        .run(|| emit::unit(spec, &gains))
        .map_err(over)?
        .map_err(|e| super::emit_error(spec, e))?;
    budget.check().map_err(over)?;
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
    let mut files = vec![
        Output {
            path: out.join("c").join(format!("{}.h", spec.name)),
            text: emit::c::header(&unit),
        },
        Output {
            path: out.join("c").join(format!("{}.c", spec.name)),
            text: emit::c::source(&unit),
        },
        Output {
            path: out.join("src").join(format!("{}.rs", spec.name)),
            text: emit::rust::module(&unit).map_err(|e| job(e.to_string()))?,
        },
    ];
    files.extend(scripts);
    files.extend(contracts);
    files.extend(benchmarks);
    Ok(files)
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
    for (path, spec) in specs.iter().zip(&loaded) {
        if names.contains(&spec.name) {
            return Err(CliError::input(format!(
                "{}: spec name `{}` is used by another spec of this run",
                path.display(),
                spec.name
            )));
        }
        names.push(spec.name.clone());
        outputs.extend(render_within(
            spec,
            &dir,
            &budget,
            Some(&progress),
            &Extras {
                gappa: args.gappa.as_deref(),
                acsl: args.acsl.as_deref(),
                fpcore: args.fpcore.as_deref(),
            },
        )?);
    }
    // The crate root, so that DIR/src compiles by itself.
    outputs.push(Output {
        path: dir.join("src").join("lib.rs"),
        text: emit::rust::crate_root(&names),
    });
    progress.phase("comparing with the files on disk");
    write_or_check(
        &outputs,
        args.check,
        "generated files",
        "polesynth generate",
        out,
    )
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
