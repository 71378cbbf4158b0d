//! The error of loading or validating a spec.

use std::fmt;
use std::path::PathBuf;

/// What is wrong with a spec. Each class of bad input has its own kind so that
/// callers and tests can tell them apart without reading messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SpecErrorKind {
    /// The file could not be read.
    Io,
    /// The file is larger than [`super::MAX_SPEC_BYTES`].
    TooLarge,
    /// The file is not valid UTF-8 (TOML requires it).
    NotUtf8,
    /// TOML syntax error (including duplicate keys, which TOML forbids).
    Syntax,
    /// A key that the format does not define.
    UnknownKey,
    /// A required key is absent.
    MissingKey,
    /// A key holds the wrong TOML type (e.g. a number where a string is expected).
    WrongType,
    /// `synthesis` is neither `"observer"` nor `"controller"`.
    BadSynthesis,
    /// A name is not a valid C/Rust identifier (syntax or length).
    InvalidIdentifier,
    /// A valid identifier that is a keyword, a C-reserved form or a name the
    /// generated code uses.
    ReservedIdentifier,
    /// The same name twice in one list (parameters, pole symbols, states).
    DuplicateName,
    /// A pole symbol that is also a parameter.
    SymbolCollision,
    /// An expression mentions a symbol it may not use.
    UnknownSymbol,
    /// An expression does not parse, or exceeds the size limits.
    BadExpression,
    /// A matrix with no entries.
    EmptyMatrix,
    /// Rows of a matrix have different lengths.
    RaggedMatrix,
    /// A is not square.
    NotSquare,
    /// C has other than n columns, or B other than n rows.
    DimensionMismatch,
    /// The number of outputs (observer) or inputs (controller) m is 0 or exceeds n.
    BadOutputCount,
    /// `[system] reference` names no output of C, or the spec has no
    /// control law (or more than one input) for it to feed forward into.
    BadReference,
    /// An observer without C or with B, or a controller without B or with C.
    SynthesisMismatch,
    /// A pole set does not give exactly n poles (or n coefficients).
    WrongPoleCount,
    /// Two pole sets with the same name.
    DuplicatePoleSet,
    /// A pole set gives none, or more than one, of `values`, `symbols`, `coefficients`.
    PoleSetForm,
    /// A complex pole pair with imaginary part zero.
    ZeroImaginaryPart,
    /// A value that must be a constant mentions a symbol.
    NonConstant,
    /// A value that is infinite or NaN, or divides by zero.
    NonFinite,
    /// A `[values]` key or `--set` name that is not a parameter.
    NotAParameter,
    /// A numeric command needs a parameter that has no value.
    MissingValue,
    /// A discretization method other than `"euler"`.
    UnsupportedDiscretization,
    /// `discretization` or `step` without `continuous = true`.
    DiscretizationWithoutContinuous,
    /// A constant discretization step that is not positive.
    NonPositiveStep,
    /// A `[names]` entry defined through itself.
    CyclicName,
    /// An `[emit]` value the printers do not support (a guard exponent out
    /// of range, an unknown C standard, header-only C89, a bad header name).
    BadEmitOption,
    /// A `[noise]` standard deviation that is negative (or zero where it
    /// must be positive).
    BadNoise,
    /// `inputs` without an observer's `B`, or not one name per column of B.
    BadInputs,
    /// An `[initial]` key that is not a state.
    NotAState,
    /// An `[envelope]` entry that is not an interval `["lo", "hi"]`, is
    /// inverted or empty, or names neither a parameter nor a run-time symbol.
    BadEnvelope,
    /// `robust = true` where there is no choice of gain: one output
    /// (input), or poles that are not explicit values.
    RobustWithoutChoice,
}

/// An error in a spec file, pointing at the file, line and TOML key.
///
/// Displays on one line as ``<file>:<line>: key `<key>`: <message>``, the
/// `:<line>` omitted when unknown, and the key part omitted when the error
/// concerns the whole file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SpecError {
    /// The spec file as the user named it.
    pub file: PathBuf,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// Dotted key path, e.g. `system.A[1][3]` (0-based indices), `poles[0].values`;
    /// empty when the error concerns the whole file.
    pub key: String,
    /// What is wrong, for a human; never contains a newline.
    pub message: String,
    /// The class of error.
    pub kind: SpecErrorKind,
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if !self.key.is_empty() {
            // Quoted TOML keys may hold control characters ("\n"): escaped,
            // so the message stays on one line (found by the spec_loader
            // fuzz target).
            write!(f, ": key `{}`", self.key.escape_debug())?;
        }
        // One line whatever the message (toml's syntax messages span several).
        let msg: Vec<&str> = self.message.split_whitespace().collect();
        write!(f, ": {}", msg.join(" "))
    }
}

impl std::error::Error for SpecError {}
