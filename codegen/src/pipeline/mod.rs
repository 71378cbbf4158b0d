//! The one path from a validated spec to what the printers format:
//! refusals → derivation → the envelope's decisions → lowering to the IR →
//! round-off certification → the checked function ASTs ([`emit::Unit`]).
//!
//! `polesynth generate`, `derive`, `report` and the `gains!` macro all go
//! through these functions, so every refusal (poles that do not decay, a
//! validity condition that can vanish on the `[envelope]`, an unobservable
//! pair) is decided once and the command line and the macro cannot
//! disagree. The printers ([`emit::c`], [`emit::rust`]) only format a
//! [`emit::Unit`]; nothing else builds one.
//!
//! ```
//! use polesynth::{pipeline, Spec};
//!
//! let text = r#"
//! name = "pitch"
//! synthesis = "observer"
//! parameters = ["h"]
//! [values]
//! h = "0.5"
//! [system]
//! A = [["1", "h"], ["0", "1"]]
//! C = [["1", "0"]]
//! [[poles]]
//! name = "deadbeat"
//! values = ["0", "0"]
//! "#;
//! let spec = Spec::from_str(std::path::Path::new("pitch.toml"), text)?;
//! let unit = pipeline::generate(&spec, &pipeline::Budget::unlimited(), &pipeline::Quiet)?;
//! assert_eq!(unit.functions.len(), 1);
//! let c = polesynth::emit::c::source(&unit);
//! assert!(c.contains(
//!     "int pitch_deadbeat(double h, double gain[PITCH_DEADBEAT_ROWS * PITCH_DEADBEAT_COLS])"
//! ));
//!
//! // A pole outside the unit circle is refused, by the CLI and `gains!` alike.
//! let unstable = text.replace(r#"values = ["0", "0"]"#, r#"values = ["2", "0"]"#);
//! let spec = Spec::from_str(std::path::Path::new("pitch.toml"), &unstable)?;
//! let e = pipeline::generate(&spec, &pipeline::Budget::unlimited(), &pipeline::Quiet).unwrap_err();
//! assert_eq!(e.class, polesynth::ExitClass::BadInput);
//! assert_eq!(e.key.as_deref(), Some("poles[0]"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::certify::{self, Decision};
use crate::derive::{self, DeriveError, DerivedGain};
use crate::emit::{self, ast, FastPath, Function, StepFastPath, Unit};
use crate::error::ExitClass;
use crate::ir::{self, Program};
use crate::spec::{Interval, Spec, Synthesis};
use std::fmt;

pub use crate::derive::budget::{Budget, Exceeded};

/// A failure anywhere in the pipeline: its class (exit code), where in the
/// spec it is, and the message.
///
/// Displayed as `<file>[:<line>]: [key `<key>`: ][pole set `<set>`: ]<message>`,
/// the one-line form every command and the macro print.
#[derive(Debug)]
pub struct Error {
    pub class: ExitClass,
    /// The spec file as the user named it.
    pub file: Box<str>,
    /// The line of `key` (or of the pole set) in the spec file.
    pub line: Option<usize>,
    /// The spec key to fix or that the failure concerns.
    pub key: Option<Box<str>>,
    /// The pole set concerned, when the message does not name it already.
    pub pole_set: Option<Box<str>>,
    pub message: Box<str>,
    source: Option<Box<dyn std::error::Error + Send + Sync + 'static>>,
}

impl Error {
    fn new(spec: &Spec, class: ExitClass, message: impl Into<String>) -> Error {
        Error {
            class,
            file: spec.path.display().to_string().into(),
            line: None,
            key: None,
            pole_set: None,
            message: message.into().into(),
            source: None,
        }
    }

    /// At `key`, on its line when the spec has one (or that of the
    /// enclosing table, `poles[0].values` → `poles[0]` → `poles`).
    fn at(mut self, spec: &Spec, key: &str) -> Error {
        self.line = spec
            .line_of(key)
            .or_else(|| key.rsplit_once('.').and_then(|(k, _)| spec.line_of(k)))
            .or_else(|| spec.line_of(key.split(['[', '.']).next().unwrap_or(key)));
        self.key = Some(key.into());
        self
    }

    fn in_set(mut self, set: &str) -> Error {
        self.pole_set = Some(set.into());
        self
    }

    fn caused_by(mut self, e: impl std::error::Error + Send + Sync + 'static) -> Error {
        self.source = Some(Box::new(e));
        self
    }

    /// A derivation's failure for pole set `set`.
    fn derivation(spec: &Spec, set: &str, e: DeriveError) -> Error {
        let error = Error::new(spec, e.class(), e.message());
        let error = match (&e, e.key()) {
            // The message of an entry or pole error names what it needs.
            (DeriveError::Entry { .. } | DeriveError::Poles { .. }, Some(key)) => {
                error.at(spec, key)
            }
            (_, Some(key)) => error.at(spec, key).in_set(set),
            (_, None) => error.in_set(set),
        };
        error.caused_by(e)
    }
}

impl Error {
    /// The message after the file and line: `[key `<key>`: ][pole set
    /// `<set>`: ]<message>` (what `gains!` shows at the span of the key).
    pub fn located_message(&self) -> String {
        let mut out = String::new();
        if let Some(key) = &self.key {
            out.push_str(&format!("key `{key}`: "));
        }
        if let Some(set) = &self.pole_set {
            out.push_str(&format!("pole set `{set}`: "));
        }
        out.push_str(&self.message);
        out
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        write!(f, ": {}", self.located_message())
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source
            .as_deref()
            .map(|e| e as &(dyn std::error::Error + 'static))
    }
}

/// What a long run reports as it goes (the command line's progress bar).
pub trait Progress {
    /// A pole set's derivation starts (`<spec>/<set>`).
    fn start(&self, _what: &str) {}
    /// It finished.
    fn advance(&self) {}
}

/// Reports nothing.
pub struct Quiet;

impl Progress for Quiet {}

/// Everything `generate` and `gains!` do before printing: the refusals, the
/// derivation of every pole set, the envelope's decisions, lowering and
/// certification, all within `budget`.
pub fn generate(spec: &Spec, budget: &Budget, progress: &dyn Progress) -> Result<Unit, Error> {
    refuse_unstable(spec)?;
    let gains = derive_sets(spec, &spec.selected_pole_sets(), budget, progress)?;
    if let Some(e) = condition_vanishing_at_values(spec, &gains) {
        // The generated functions would return that condition's code at the
        // spec's own operating point: bad input, like an unstable pole set.
        let message = format!(
            "{}; generate refuses to write code that fails at the spec's own values (fix \
             [values] or the model)",
            e.message
        );
        return Err(Error {
            message: message.into(),
            ..e
        });
    }
    decide_envelope(spec, &gains)?;
    // The state feedback of `[[control_poles]]`: the same refusals and
    // derivation, run on the controller the spec is by duality.
    let control = match spec.control_view() {
        Some(view) => {
            refuse_unstable(&view).map_err(in_spec)?;
            let sets = view.selected_pole_sets();
            let control = derive_sets(&view, &sets, budget, progress).map_err(in_spec)?;
            decide_envelope(&view, &control).map_err(in_spec)?;
            Some((view, control))
        }
        None => None,
    };
    // Lowering does engine work too (factored forms of the gains).
    let over = |e: Exceeded| Error::new(spec, ExitClass::JobFailed, e.to_string()).caused_by(e);
    let control = control.as_ref().map(|(v, g)| (v, g.as_slice()));
    let unit = budget
        .run(|| lower_with_control(spec, &gains, control))
        .map_err(over)??;
    budget.check().map_err(over)?;
    Ok(unit)
}

/// The first validity condition of a derived gain that vanishes at the
/// spec's `[values]` (every symbol it mentions given there), exactly, as
/// an error at the `[values]` key of its first symbol (bad input): the
/// formula is undefined at the values. `derive` prints it as a warning
/// (its formulas hold wherever the condition does), `generate` and
/// `gains!` refuse the spec ([`generate`]); `place` meets the same point
/// as a failed placement. Conditions on run-time arguments the values do
/// not give are not judged.
pub fn condition_vanishing_at_values(spec: &Spec, gains: &[DerivedGain]) -> Option<Error> {
    if spec.values.is_empty() {
        return None;
    }
    let value = |name: &str| spec.values.iter().find(|(n, _)| n == name).map(|(_, q)| q);
    for g in gains {
        let vars = g.ring.vars();
        for c in &g.conditions {
            let used = c.factor.variables();
            if used.iter().any(|&k| value(&vars[k]).is_none()) {
                continue;
            }
            let point: Vec<rug::Rational> = vars
                .iter()
                .map(|v| value(v).cloned().unwrap_or_default())
                .collect();
            if !matches!(c.factor.eval_rational(&point), Ok(q) if q == 0) {
                continue;
            }
            let at: Vec<String> = used
                .iter()
                .map(|&k| {
                    format!(
                        "{} = {}",
                        vars[k],
                        crate::linalg::scalar::exact_decimal(&point[k])
                    )
                })
                .collect();
            // The key of the symbol the [values] table gives first.
            let key = spec
                .values
                .iter()
                .find(|(n, _)| used.iter().any(|&k| vars[k] == *n))
                .map_or_else(|| "values".to_string(), |(n, _)| format!("values.{n}"));
            return Some(
                Error::new(
                    spec,
                    ExitClass::BadInput,
                    format!(
                        "the condition `{} ≠ 0` vanishes at the spec's values ({}): the gain's \
                         formula is undefined there",
                        c.factor,
                        at.join(", ")
                    ),
                )
                .at(spec, &key)
                .in_set(&g.pole_set),
            );
        }
    }
    None
}

/// Flight code for poles that do not decay is refused unless the pole set
/// says `allow_unstable = true`.
pub fn refuse_unstable(spec: &Spec) -> Result<(), Error> {
    for i in spec.selected_pole_sets() {
        let set = &spec.pole_sets[i];
        if set.allow_unstable {
            continue;
        }
        if let Some(why) = crate::place::instability_at_spec_values(spec, i) {
            let key = format!("poles[{i}]");
            let mut e = Error::new(
                spec,
                ExitClass::BadInput,
                format!(
                    "{why}; generate refuses to write flight code for it \
                     (add `allow_unstable = true` to the pole set if that is intended)"
                ),
            )
            .at(spec, &key);
            e.line = e.line.or(Some(set.line));
            return Err(e);
        }
    }
    Ok(())
}

/// Derives every pole set (or only the one named `only`) within `budget`.
pub fn derive_all(
    spec: &Spec,
    only: Option<&str>,
    budget: &Budget,
    progress: &dyn Progress,
) -> Result<Vec<DerivedGain>, Error> {
    if let Some(name) = only {
        if !spec.pole_sets.iter().any(|p| p.name == name) {
            return Err(Error::new(
                spec,
                ExitClass::BadInput,
                format!("has no pole set `{name}`"),
            ));
        }
    }
    let sets: Vec<usize> = (0..spec.pole_sets.len())
        .filter(|&i| only.is_none_or(|n| n == spec.pole_sets[i].name))
        .collect();
    derive_sets(spec, &sets, budget, progress)
}

/// Derives the `[[control_poles]]` of the spec whose
/// [`Spec::control_view`] is `view` (or only the one named `only`, a
/// name with [`crate::spec::CONTROL_PREFIX`]) within `budget`; errors are
/// at the spec's keys (`control_poles[0]`).
pub fn derive_control(
    view: &Spec,
    only: Option<&str>,
    budget: &Budget,
    progress: &dyn Progress,
) -> Result<Vec<DerivedGain>, Error> {
    let sets: Vec<usize> = (0..view.pole_sets.len())
        .filter(|&i| only.is_none_or(|n| n == view.pole_sets[i].name))
        .collect();
    derive_sets(view, &sets, budget, progress).map_err(in_spec)
}

/// The feed-forward N̄ of each control gain in `gains` (derived through
/// `spec`'s control view) when `spec` declares `[system] reference`; empty
/// otherwise. Errors are at the spec's keys.
pub fn derive_references(
    spec: &Spec,
    gains: &[DerivedGain],
) -> Result<Vec<derive::reference::ReferenceGain>, Error> {
    let mut out = Vec::new();
    for g in gains {
        if let Some(r) = derive::reference::derive(spec, g)
            .map_err(|e| Error::derivation(spec, &g.pole_set, e))?
        {
            out.push(r);
        }
    }
    Ok(out)
}

/// An error of a [`Spec::control_view`] as one of the spec it was made
/// from: the view's `poles[i]` is the spec's `control_poles[i]` (the line
/// is already the spec's, the view keeps its lines).
pub fn in_spec(mut e: Error) -> Error {
    if let Some(key) = e.key.take() {
        e.key = Some(crate::spec::control_key(&key).into());
    }
    e
}

/// Derives the pole sets `sets` (indices, in order) within `budget`.
fn derive_sets(
    spec: &Spec,
    sets: &[usize],
    budget: &Budget,
    progress: &dyn Progress,
) -> Result<Vec<DerivedGain>, Error> {
    let mut out = Vec::new();
    for &i in sets {
        let set = &spec.pole_sets[i];
        progress.start(&format!("{}/{}", spec.name, set.name));
        let gain = derive::derive_within(spec, i, budget)
            .map_err(|e| Error::derivation(spec, &set.name, e))?;
        out.push(gain);
        progress.advance();
    }
    Ok(out)
}

/// Each gain's validity conditions decided on the spec's `[envelope]`
/// (`None` for a condition that mentions an unbounded name); a failed job
/// when a condition can vanish on the box or could not be decided, naming
/// the condition and an exact point.
pub fn decide_envelope(
    spec: &Spec,
    gains: &[DerivedGain],
) -> Result<Vec<Vec<Option<Decision>>>, Error> {
    if spec.envelope.is_empty() {
        return Ok(gains
            .iter()
            .map(|g| vec![None; g.conditions.len()])
            .collect());
    }
    let mut all = Vec::with_capacity(gains.len());
    for g in gains {
        let decisions = certify::decide_conditions(g, &spec.envelope);
        for (c, d) in g.conditions.iter().zip(&decisions) {
            let vars = c.factor.variables();
            let at = |p: &[rug::Rational]| certify::show_point(&g.arguments, &vars, p);
            let why = match d {
                None | Some(Decision::Margin { .. }) => continue,
                Some(Decision::Zero { point }) => {
                    format!("vanishes on the envelope at the exact point {}", at(point))
                }
                Some(Decision::SignChange { a, b }) => format!(
                    "vanishes on the envelope: it changes sign between the exact points ({}) and ({})",
                    at(a),
                    at(b)
                ),
                Some(Decision::Undecided { near }) => format!(
                    "could not be proved nonzero on the envelope within {} sub-boxes (smallest |value| met at {})",
                    certify::conditions::MAX_BOXES,
                    at(near)
                ),
            };
            return Err(Error::new(
                spec,
                ExitClass::JobFailed,
                format!("condition `{} ≠ 0` {why}", c.factor),
            )
            .at(spec, "envelope")
            .in_set(&g.pole_set));
        }
        all.push(decisions);
    }
    Ok(all)
}

/// The program of a derived gain: the IR of its formulas
/// (`derive::lowering` prepares them, `ir::build` chooses the plan).
pub fn program(spec: &Spec, gain: &DerivedGain) -> Result<Program, ir::BuildError> {
    derive::lowering::program(spec, gain)
}

/// The observer update of an observer spec as a program; `None` for a
/// controller spec.
pub fn step_program(spec: &Spec) -> Result<Option<ir::StepProgram>, ir::BuildError> {
    match spec.synthesis {
        Synthesis::Observer => Ok(Some(ir::step(&derive::lowering::step_model(spec)?)?)),
        Synthesis::Controller => Ok(None),
    }
}

/// The round-off certificate of a program over the spec's `[envelope]`,
/// when the envelope bounds every argument (what [`lower`] attaches).
pub fn certificate(spec: &Spec, program: &Program) -> Option<certify::Certificate> {
    certify::certify(program, &spec.envelope)
}

/// Lowers the derived pole sets of `spec` (in spec order; those the
/// `[emit]` selection leaves out are ignored) into the unit the printers
/// format: each gain's program, its certificate over the envelope, its
/// checked ASTs and its fast path; the observer update; the unit-wide
/// return codes; the traceability text — exactly the functions the
/// selection writes ([`emit::select`]), with every generated name checked
/// ([`emit::names::check`]).
pub fn lower(spec: &Spec, gains: &[DerivedGain]) -> Result<Unit, Error> {
    lower_with_control(spec, gains, None)
}

/// [`lower`] with the derived `[[control_poles]]` of `spec` as well
/// (`control`: its [`Spec::control_view`] and the view's gains), written
/// after the observer gains as `<name>_control_<set>`.
pub fn lower_with_control(
    spec: &Spec,
    gains: &[DerivedGain],
    control: Option<(&Spec, &[DerivedGain])>,
) -> Result<Unit, Error> {
    let failed = |e: emit::EmitError| match e {
        emit::EmitError::Spec { key, message } => {
            Error::new(spec, ExitClass::BadInput, message).at(spec, &key)
        }
        e => Error::new(spec, ExitClass::JobFailed, e.to_string()),
    };
    let sel = &spec.emit.selection;
    let mut functions = gains
        .iter()
        .filter(|g| sel.has_pole_set(&g.pole_set))
        .map(|g| function(spec, g))
        .collect::<Result<Vec<_>, emit::EmitError>>()
        .map_err(failed)?;
    if let Some((view, control)) = control {
        let view_sel = &view.emit.selection;
        for g in control
            .iter()
            .filter(|g| view_sel.has_pole_set(&g.pole_set))
        {
            functions.push(function(view, g).map_err(failed)?);
        }
    }
    let step = if sel.step(spec.synthesis) {
        step_program(spec).map_err(|e| failed(e.into()))?
    } else {
        None
    };
    let step_ast = step
        .as_ref()
        .map(|s| ast::step(&spec.emit, s))
        .transpose()
        .map_err(|e| failed(e.into()))?;
    // The control law, for every unit with a state feedback.
    let law = functions
        .iter()
        .find(|f| f.gain == Synthesis::Controller)
        .map(|f| ir::control_law(f.program.cols, f.program.rows))
        .transpose()
        .map_err(|e| failed(e.into()))?;
    let law_ast = law
        .as_ref()
        .map(|s| ast::law(&spec.emit, s))
        .transpose()
        .map_err(|e| failed(e.into()))?;
    let step_envelope = match &step {
        Some(s) if sel.envelope(!spec.envelope.is_empty()) => {
            step_fast_path(spec, s, &functions).map_err(failed)?
        }
        _ => None,
    };
    let mut unit = Unit {
        name: spec.name.clone(),
        spec_file: emit::display_path(&spec.path),
        spec_hash: emit::sha256_hex(&spec.source),
        synthesis: spec.synthesis,
        functions,
        step,
        step_ast,
        law,
        law_ast,
        step_envelope,
        options: spec.emit.clone(),
        precisions: [(sel.f64, emit::Float::F64), (sel.f32, emit::Float::F32)]
            .into_iter()
            .filter_map(|(on, ty)| on.then_some(ty))
            .collect(),
        general: sel.general,
        codes: emit::codes::Table::default(),
        model: emit::trace::model_lines(spec),
        values: if spec.emit.values_header.unwrap_or(true) {
            spec.values.clone()
        } else {
            Vec::new()
        },
    };
    emit::select(spec, &unit).map_err(failed)?;
    unit.codes = emit::codes::Table::of(&unit);
    let conditions = unit
        .codes
        .entries
        .iter()
        .filter(|e| matches!(e.condition, emit::codes::Condition::Factor { .. }))
        .count();
    if conditions > ast::MAX_CONDITIONS {
        return Err(failed(emit::EmitError::Ast(ast::AstError(format!(
            "{conditions} distinct condition factors, more than the {} return codes allow",
            ast::MAX_CONDITIONS
        )))));
    }
    emit::names::check(spec, &unit).map_err(failed)?;
    Ok(unit)
}

/// The generated function of the derived gain `g` of `spec` (an
/// observer or controller spec, or a [`Spec::control_view`]): its
/// program, its certificate over the envelope, its checked ASTs and its
/// fast path where the `[emit]` selection and the certificate allow one.
fn function(spec: &Spec, g: &DerivedGain) -> Result<Function, emit::EmitError> {
    let fast_paths = spec.emit.selection.envelope(!spec.envelope.is_empty());
    let program = program(spec, g)?;
    let certificate = certificate(spec, &program);
    let fast = certificate.as_ref().filter(|_| fast_paths);
    let envelope = match fast_path_box(spec, g, &program, fast) {
        Some(bx) => Some(FastPath {
            ast: ast::envelope(&program, &bx)?,
            bx,
        }),
        None => None,
    };
    Ok(Function {
        poles: emit::trace::poles_text(spec, &g.pole_set),
        formulas: g
            .gain
            .iter()
            .flat_map(|row| row.iter().map(|e| derive::form::best(e).0))
            .collect(),
        pole_set: g.pole_set.clone(),
        gain: spec.synthesis,
        ast: ast::gain(&spec.emit, &program)?,
        certificate,
        envelope,
        program,
    })
}

/// The box of a function's fast path over the envelope: only for a
/// function with a certificate in both formats (which needs every argument
/// bounded, so an unbounded input means no fast path) whose every validity
/// condition is proved nonzero on the box — conditions that are not
/// denominators included, since the formula is the gain only where they
/// hold. [`generate`] refuses a spec with a condition that can vanish on
/// its box; this check makes the rule hold for every caller of [`lower`].
fn fast_path_box(
    spec: &Spec,
    g: &DerivedGain,
    program: &Program,
    certificate: Option<&certify::Certificate>,
) -> Option<Vec<Interval>> {
    certificate?;
    let bx = spec.envelope.box_of(&program.arguments)?;
    certify::decide_conditions(g, &spec.envelope)
        .iter()
        .all(|d| matches!(d, Some(Decision::Margin { .. })))
        .then_some(bx)
}

/// The observer update's fast path over its box, when the `[envelope]`
/// bounds the update's inputs (`x`, `y`, `u`; `None` when it bounds none
/// of them): every argument bounded — the parameters by `[envelope]`, the
/// states, measurements and known inputs by its `x`, `y` and `u`, the gain
/// entries by [`gain_box`] — every condition of the update proved nonzero
/// on the box and its round-off certified in both formats. Bad input at
/// `envelope` when one of these fails: the spec asked for the fast path.
fn step_fast_path(
    spec: &Spec,
    s: &ir::StepProgram,
    functions: &[Function],
) -> Result<Option<StepFastPath>, emit::EmitError> {
    let bounds = &spec.envelope.step;
    let given = bounds.y.is_some() || bounds.x.iter().chain(&bounds.u).any(Option::is_some);
    if !given {
        return Ok(None);
    }
    // The spec asks for the update's fast path: what it cannot have is bad
    // input at the key to fix, not a function silently left out.
    let refuse = |key: &str, why: String| {
        Err(emit::EmitError::Spec {
            key: key.to_string(),
            message: format!(
                "the [envelope] bounds the observer update's inputs, but its fast path \
                 {}_step_envelope cannot be written: {why}",
                spec.emit.prefix.as_deref().unwrap_or(&spec.name)
            ),
        })
    };
    let states = spec.state_names();
    if let Some(j) = bounds.x.iter().position(Option::is_none) {
        return refuse(
            "envelope.x",
            format!(
                "state `{}` is unbounded (add envelope.x.{})",
                states[j], states[j]
            ),
        );
    }
    if bounds.y.is_none() {
        return refuse(
            "envelope",
            "the measurement is unbounded (add envelope.y)".into(),
        );
    }
    if let Some(l) = bounds.u.iter().position(Option::is_none) {
        let name = &s.input_names[l];
        return refuse(
            "envelope.u",
            format!("known input `{name}` is unbounded (add envelope.u.{name})"),
        );
    }
    let Some(gains) = gain_box(functions, s.n * s.m) else {
        return refuse(
            "envelope",
            "no selected pole set has a certified fast path over the [envelope], so the \
             gain the update takes is unbounded"
                .into(),
        );
    };
    let p = &s.program;
    let mut bx = Vec::with_capacity(p.arguments.len());
    for (i, name) in p.arguments.iter().enumerate() {
        let iv = match s.argument(i) {
            ir::StepArgument::Parameter(_) => spec.envelope.get(name).cloned(),
            ir::StepArgument::Gain(row, col) => Some(gains[row * s.m + col].clone()),
            ir::StepArgument::State(j) => bounds.x[j].clone(),
            ir::StepArgument::Measurement(_) => bounds.y.clone(),
            ir::StepArgument::Input(l) => bounds.u[l].clone(),
        };
        let Some(iv) = iv else {
            return refuse("envelope", format!("parameter `{name}` is unbounded"));
        };
        bx.push(iv);
    }
    // The update's conditions are factors of the denominators of A, B, C,
    // polynomials in the parameters: nonzero on the box where the
    // enclosure of |factor| (a node of the program) excludes zero.
    let enclosure = certify::roundoff::enclosures(p, &bx);
    let unproved = p
        .guards
        .iter()
        .find(|g| enclosure.as_ref().is_none_or(|e| e[g.magnitude].0 <= 0.0));
    if let Some(g) = unproved {
        return refuse(
            "envelope",
            format!("its condition `{} ≠ 0` is not proved on the box", g.text),
        );
    }
    let Some(certificate) = certify::certify_step(p, &bx) else {
        return refuse(
            "envelope",
            "its round-off cannot be certified on the box (an intermediate may overflow)".into(),
        );
    };
    Ok(Some(StepFastPath {
        ast: ast::step_envelope(s, &bx)?,
        bx,
        certificate,
    }))
}

/// The box of the update's gain entries (`entries` of them, row-major):
/// the hull over the pole sets with a fast path of each entry's enclosure
/// on their box ([`certify::roundoff::enclosures`]), widened by the larger
/// of their certified f64 and f32 errors (`B · max_i |g_i|`), so that it
/// holds every gain those fast paths return in either precision. `None`
/// without a fast path.
fn gain_box(functions: &[Function], entries: usize) -> Option<Vec<Interval>> {
    let mut hull: Option<Vec<(f64, f64)>> = None;
    // The update reads an observer gain, never a `[[control_poles]]` one.
    for f in functions.iter().filter(|f| f.gain == Synthesis::Observer) {
        let (Some(fast), Some(c)) = (&f.envelope, &f.certificate) else {
            continue;
        };
        let p = &f.program;
        if p.outputs.len() != entries {
            return None;
        }
        let nodes = certify::roundoff::enclosures(p, &fast.bx)?;
        let outs: Vec<(f64, f64)> = p.outputs.iter().map(|&o| nodes[o]).collect();
        let size = outs
            .iter()
            .map(|&(lo, hi)| lo.abs().max(hi.abs()))
            .fold(0.0f64, f64::max);
        let err = (c.f64.normwise.max(c.f32.normwise) * size).next_up();
        let widened = outs
            .iter()
            .map(|&(lo, hi)| ((lo - err).next_down(), (hi + err).next_up()));
        hull = Some(match hull {
            None => widened.collect(),
            Some(h) => h
                .iter()
                .zip(widened)
                .map(|(&(a, b), (c, d))| (a.min(c), b.max(d)))
                .collect(),
        });
    }
    hull?
        .into_iter()
        .map(|(lo, hi)| {
            Some(Interval {
                lo: rug::Rational::from_f64(lo)?,
                hi: rug::Rational::from_f64(hi)?,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn spec(text: &str) -> Spec {
        Spec::from_str(Path::new("t.toml"), text).unwrap()
    }

    const PITCH: &str = r#"
name = "pitch"
synthesis = "observer"
parameters = ["h"]
[system]
A = [["1", "h"], ["0", "1"]]
C = [["1", "0"]]
[[poles]]
name = "deadbeat"
values = ["0", "0"]
"#;

    #[test]
    fn an_unobservable_pair_is_a_failed_job_at_system_c() {
        let s = spec(&PITCH.replace(r#"C = [["1", "0"]]"#, r#"C = [["0", "1"]]"#));
        let e = generate(&s, &Budget::unlimited(), &Quiet).unwrap_err();
        assert_eq!(e.class, ExitClass::JobFailed);
        assert_eq!(e.key.as_deref(), Some("system.C"));
        assert_eq!(e.pole_set.as_deref(), Some("deadbeat"));
        // The typed cause is kept, not only its text.
        let cause = std::error::Error::source(&e).unwrap();
        assert!(cause.downcast_ref::<DeriveError>().is_some());
        assert!(e
            .to_string()
            .starts_with("t.toml:7: key `system.C`: pole set `deadbeat`: "));
    }

    #[test]
    fn an_envelope_condition_that_vanishes_is_refused() {
        let s = spec(&format!("{PITCH}[envelope]\nh = [\"-1\", \"1\"]\n"));
        let e = generate(&s, &Budget::unlimited(), &Quiet).unwrap_err();
        assert_eq!(e.class, ExitClass::JobFailed);
        assert_eq!(e.key.as_deref(), Some("envelope"));
        assert!(
            e.message
                .contains("condition `h ≠ 0` vanishes on the envelope"),
            "{e}"
        );
    }

    #[test]
    fn a_stable_spec_gives_one_function_per_pole_set_and_the_update() {
        let u = generate(&spec(PITCH), &Budget::unlimited(), &Quiet).unwrap();
        assert_eq!(u.functions.len(), 1);
        assert!(u.step.is_some());
    }
}
