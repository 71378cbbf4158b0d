//! The one classification of failures every command and the `gains!`
//! macro share: was the input bad, or did a well-formed job fail?

/// What kind of failure an error is, and so the process exit code.
///
/// ```
/// use polesynth::ExitClass;
/// assert_eq!(ExitClass::BadInput.code(), 2);
/// assert_eq!(ExitClass::JobFailed.code(), 1);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ExitClass {
    /// The spec or an argument is wrong; fixing the input fixes it (exit 2).
    BadInput,
    /// The input is well formed but the job cannot be done: the pair is
    /// unobservable, a condition vanishes on the envelope, a budget ran out
    /// (exit 1).
    JobFailed,
}

impl ExitClass {
    /// The process exit code of the class.
    pub const fn code(self) -> u8 {
        match self {
            ExitClass::BadInput => 2,
            ExitClass::JobFailed => 1,
        }
    }
}
