//! The `polesynth` command line (docs/contract.md).
//!
//! Exit codes: 0 success, 1 the job failed (e.g. the pair is unobservable),
//! 2 bad input (the message names the file, line and key).

mod derive;
mod envelope;
pub mod generate;
pub mod place;
mod progress;
pub mod report;
pub mod simulate;
pub mod tune;

use clap::{Parser, Subcommand};
use std::fmt;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Exact pole placement (Zubov et al.) for observers and controllers.
#[derive(Parser, Debug)]
#[command(name = "polesynth", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// f64 gains from the matrix algorithm at the spec's values, verified.
    Place(PlaceArgs),
    /// Closed-form gains and their validity conditions.
    Derive(DeriveArgs),
    /// Emit C99 and Rust gain functions (default: specs/*.toml into generated/).
    Generate(GenerateArgs),
    /// Write the review report of each spec (default: specs/*.toml into docs/formulas/).
    Report(ReportArgs),
    /// Run the observer against the model or the nonlinear spacecraft (f64, f32, exact).
    Simulate(Box<simulate::SimulateArgs>),
    /// Noise-aware design: the Kalman bound, each pole set against it, recommended sets.
    Tune(TuneArgs),
}

#[derive(clap::Args, Debug)]
pub struct TuneArgs {
    /// The spec file (TOML) with a [noise] table.
    pub spec: PathBuf,
    /// Print JSON: {"kalman", "pole_sets", "recommended"}.
    #[arg(long)]
    pub json: bool,
    /// Append the recommended sets to the spec as [[poles]] (comments kept).
    #[arg(long)]
    pub write: bool,
    /// Override a parameter or give a pole symbol's value: NAME=VALUE.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Print the double integrator's closed-form Kalman gain as C or Rust.
    #[arg(long, value_name = "LANG", conflicts_with_all = ["json", "write"])]
    pub closed_form: Option<tune::ClosedFormLanguage>,
}

#[derive(clap::Args, Debug)]
pub struct GenerateArgs {
    /// Spec files (default: every `specs/*.toml`).
    pub specs: Vec<PathBuf>,
    /// Output directory (default: `generated`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write nothing; exit 1 listing the files that would change.
    #[arg(long)]
    pub check: bool,
    /// Also write one Gappa script per function and format into DIR
    /// (`<name>_<pole set>_<f64|f32>.g`): the envelope's box, the emitted
    /// operation order and the certified bounds, for `gappa` to prove.
    #[arg(long, value_name = "DIR")]
    pub gappa: Option<PathBuf>,
    /// Also write `<name>_envelope.c` per spec with an envelope into DIR:
    /// ACSL contracts requiring the box, and a Frama-C EVA driver
    /// (`frama-c -eva generated/c/<name>.c DIR/<name>_envelope.c`).
    #[arg(long, value_name = "DIR")]
    pub acsl: Option<PathBuf>,
    /// Also write `<function>_<f64|f32>.fpcore` per certified function into
    /// DIR: each gain entry in the emitted operation order over the box, for
    /// FPTaylor, Daisy or any FPBench tool.
    #[arg(long, value_name = "DIR")]
    pub fpcore: Option<PathBuf>,
    #[command(flatten)]
    pub budget: BudgetArgs,
}

/// Resource bounds of a derivation (`derive`, `generate`).
#[derive(clap::Args, Debug, Clone)]
pub struct BudgetArgs {
    /// Fail (exit 1, nothing written) when any polynomial of the
    /// derivation would exceed N terms: the expressions explode.
    #[arg(long, value_name = "N", default_value_t = crate::derive::budget::DEFAULT_MAX_TERMS as u64,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub max_terms: u64,
    /// Fail (exit 1, nothing written) when the whole command takes longer
    /// than SECS seconds (decimals allowed; default: no limit).
    #[arg(long, value_name = "SECS", value_parser = parse_seconds)]
    pub timeout: Option<std::time::Duration>,
}

impl BudgetArgs {
    /// The budget, its clock started now.
    pub fn budget(&self) -> crate::derive::budget::Budget {
        crate::derive::budget::Budget::new(
            Some(usize::try_from(self.max_terms).unwrap_or(usize::MAX)),
            self.timeout,
        )
    }
}

fn parse_seconds(s: &str) -> Result<std::time::Duration, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 1e9 => Ok(std::time::Duration::from_secs_f64(v)),
        _ => Err(format!(
            "`{s}` is not a number of seconds (a positive decimal, e.g. 30 or 0.5)"
        )),
    }
}

#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// Spec files (default: every `specs/*.toml`).
    pub specs: Vec<PathBuf>,
    /// Output directory (default: `docs/formulas`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write nothing; exit 1 listing the reports that would change.
    #[arg(long)]
    pub check: bool,
    #[command(flatten)]
    pub budget: BudgetArgs,
}

#[derive(clap::Args, Debug)]
pub struct DeriveArgs {
    /// The spec file (TOML).
    pub spec: PathBuf,
    /// Print JSON (the shape of docs/contract.md).
    #[arg(long, conflicts_with_all = ["latex", "markdown"])]
    pub json: bool,
    /// Print LaTeX.
    #[arg(long, conflicts_with = "markdown")]
    pub latex: bool,
    /// Print a Markdown report with LaTeX formulas.
    #[arg(long)]
    pub markdown: bool,
    /// Only this pole set (default: all of them).
    #[arg(long = "poles", value_name = "NAME")]
    pub poles: Option<String>,
    #[command(flatten)]
    pub budget: BudgetArgs,
}

#[derive(clap::Args, Debug)]
pub struct PlaceArgs {
    /// The spec file (TOML).
    pub spec: PathBuf,
    /// Print JSON (the shape of docs/contract.md).
    #[arg(long)]
    pub json: bool,
    /// Override a parameter value or give a pole symbol's value: NAME=VALUE,
    /// VALUE in the expression syntax (e.g. `h=1/4`, `p1=0.5`).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Only this pole set (default: all of them).
    #[arg(long = "poles", value_name = "NAME")]
    pub poles: Option<String>,
}

/// A failure with its exit code.
#[derive(Debug)]
pub struct CliError {
    pub code: u8,
    pub message: String,
}

impl CliError {
    /// Bad input (exit 2).
    pub fn input(message: impl Into<String>) -> Self {
        CliError {
            code: 2,
            message: message.into(),
        }
    }

    /// The job failed (exit 1).
    pub fn job(message: impl Into<String>) -> Self {
        CliError {
            code: 1,
            message: message.into(),
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl From<crate::spec::SpecError> for CliError {
    fn from(e: crate::spec::SpecError) -> Self {
        CliError::input(e.to_string())
    }
}

/// Runs the command line and returns the process exit code.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // clap prints help/version to stdout with exit 0, usage errors
            // to stderr; usage errors are bad input (2), as clap's own code.
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    let mut out = String::new();
    let result = match &cli.command {
        Command::Place(args) => place::run(args, &mut out),
        Command::Derive(args) => derive::run(args, &mut out),
        Command::Generate(args) => generate::run(args, &mut out),
        Command::Report(args) => report::run(args, &mut out),
        Command::Simulate(args) => simulate::run(args, &mut out),
        Command::Tune(args) => tune::run(args, &mut out),
    };
    match result {
        Ok(()) => {
            let mut stdout = std::io::stdout().lock();
            if stdout
                .write_all(out.as_bytes())
                .and_then(|_| stdout.flush())
                .is_err()
            {
                return ExitCode::from(1);
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("polesynth: error: {e}");
            ExitCode::from(e.code)
        }
    }
}

/// `FILE:LINE: key `system.C`` (`system.B` for a controller): where an
/// unobservable (uncontrollable) pair is reported — the matrix that fails
/// to reach every level, as the `gains!` macro reports it too.
pub(crate) fn rank_location(spec: &crate::spec::Spec) -> String {
    let key = match spec.synthesis {
        crate::spec::Synthesis::Observer => "system.C",
        crate::spec::Synthesis::Controller => "system.B",
    };
    let line = spec
        .line_of(key)
        .map(|l| format!(":{l}"))
        .unwrap_or_default();
    format!("{}{line}: key `{key}`", spec.path.display())
}

/// Splits `NAME=VALUE` arguments.
pub fn parse_assignments(args: &[String]) -> Result<Vec<(String, String)>, CliError> {
    args.iter()
        .map(|a| match a.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => {
                Ok((k.trim().to_string(), v.trim().to_string()))
            }
            _ => Err(CliError::input(format!(
                "--set {a}: expected NAME=VALUE, e.g. --set h=0.25"
            ))),
        })
        .collect()
}

/// An emission error as a CLI error: an `[emit]` selection or a name the
/// spec gives that cannot be honoured is bad input at its key (exit 2,
/// `FILE:LINE: key `…`: …`); anything else is a failed job (exit 1).
pub(crate) fn emit_error(spec: &crate::spec::Spec, e: crate::emit::EmitError) -> CliError {
    let file = spec.path.display();
    match e.key().map(|k| (k, spec.line_of(k))) {
        Some((_, Some(line))) => CliError::input(format!("{file}:{line}: {e}")),
        Some((_, None)) => CliError::input(format!("{file}: {e}")),
        None => CliError::job(format!("{file}: {e}")),
    }
}
