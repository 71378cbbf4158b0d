//! Which names a spec may use as identifiers in generated C99 and Rust.
//!
//! Every name a user chooses (spec name, parameters, pole symbols, pole set
//! names, state names) ends up in generated code: as a function-name prefix,
//! as a parameter, or inside a function name. A name is accepted only when it
//! is the same valid identifier in both languages and cannot clash with what
//! the compilers, the standard headers or our own generated code already use.

use std::fmt;

/// Longest identifier accepted: C99 guarantees 63 significant characters for
/// internal identifiers (5.2.4.1); longer names could silently collide.
pub const MAX_IDENT_LEN: usize = 63;

/// Why a name cannot be used as an identifier.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum IdentError {
    /// Not of the form `[A-Za-z_][A-Za-z0-9_]*` (or the lone `_`).
    Syntax(String),
    /// Longer than [`MAX_IDENT_LEN`].
    TooLong(usize),
    /// A C keyword (C99, C11 and C23, which made `bool`, `true`, … keywords).
    CKeyword,
    /// A Rust keyword, strict or reserved (all editions up to 2024).
    RustKeyword,
    /// A form the C standard reserves (`__x`, `_X`; for file-scope names any `_x`).
    CReserved,
    /// A name the generated code or its standard headers already use.
    Generated(&'static str),
}

impl fmt::Display for IdentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IdentError::Syntax(why) => write!(f, "not a C/Rust identifier: {why}"),
            IdentError::TooLong(n) => {
                write!(
                    f,
                    "identifier is {n} characters long (at most {MAX_IDENT_LEN})"
                )
            }
            IdentError::CKeyword => f.write_str("is a C keyword"),
            IdentError::RustKeyword => f.write_str("is a Rust keyword"),
            IdentError::CReserved => f.write_str("is reserved by the C standard"),
            IdentError::Generated(why) => write!(f, "is reserved: {why}"),
        }
    }
}

impl IdentError {
    /// True for the syntax and length errors (as opposed to a valid identifier
    /// that is reserved); the spec reports the two as different error kinds.
    pub fn is_syntax(&self) -> bool {
        matches!(self, IdentError::Syntax(_) | IdentError::TooLong(_))
    }
}

/// Where a name is used, which decides the reservation rules that apply.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IdentRole {
    /// The spec name: a prefix of external C functions and a Rust module name.
    SpecName,
    /// A parameter or pole symbol: a function parameter in both languages.
    Argument,
    /// A pole set name: the middle part of a function name.
    PoleSet,
    /// A state name: used in documentation and accessor names.
    State,
}

#[rustfmt::skip]
const C_KEYWORDS: &[&str] = &[
    // C99
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else",
    "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register",
    "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef",
    "union", "unsigned", "void", "volatile", "while", "_Bool", "_Complex", "_Imaginary",
    // C11
    "_Alignas", "_Alignof", "_Atomic", "_Generic", "_Noreturn", "_Static_assert",
    "_Thread_local",
    // C23 (and the C11 header macros they replace: <stdbool.h>, <stdalign.h>, …)
    "alignas", "alignof", "bool", "constexpr", "false", "nullptr", "static_assert",
    "thread_local", "true", "typeof", "typeof_unqual",
];

#[rustfmt::skip]
const RUST_KEYWORDS: &[&str] = &[
    // strict
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum",
    "extern", "false", "fn", "for", "if", "impl", "in", "let", "loop", "match", "mod", "move",
    "mut", "pub", "ref", "return", "self", "Self", "static", "struct", "super", "trait", "true",
    "type", "unsafe", "use", "where", "while",
    // reserved
    "abstract", "become", "box", "do", "final", "gen", "macro", "override", "priv", "try",
    "typeof", "unsized", "virtual", "yield",
];

/// Names that would break generated code in either language although they are
/// valid identifiers: macros of the C headers it includes (<math.h>,
/// <stddef.h>, <stdint.h>), the math functions it may call, and Rust prelude
/// variants (a function parameter named `None` is parsed as a pattern).
#[rustfmt::skip]
const LIBRARY_NAMES: &[&str] = &[
    "NULL", "EOF", "NAN", "INFINITY", "HUGE_VAL", "HUGE_VALF", "HUGE_VALL", "errno", "assert",
    "offsetof", "fabs", "fabsf", "sqrt", "sqrtf", "pow", "powf", "isfinite", "isnan", "isinf",
    "signbit", "fpclassify", "Some", "None", "Ok", "Err",
];

/// Checks `name` for use in `role`.
pub fn check_identifier(name: &str, role: IdentRole) -> Result<(), IdentError> {
    let bytes = name.as_bytes();
    let Some(&first) = bytes.first() else {
        return Err(IdentError::Syntax("the name is empty".into()));
    };
    if !(first == b'_' || first.is_ascii_alphabetic()) {
        return Err(IdentError::Syntax(match name.chars().next() {
            Some(c) if c.is_ascii_digit() => "it starts with a digit".into(),
            Some(c) => format!("it starts with `{}`", c.escape_default()),
            None => "the name is empty".into(),
        }));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(*c == '_' || c.is_ascii_alphanumeric()))
    {
        return Err(IdentError::Syntax(format!(
            "`{}` is not allowed (only ASCII letters, digits and `_`)",
            c.escape_default()
        )));
    }
    if name == "_" {
        return Err(IdentError::Syntax(
            "`_` is a wildcard in Rust, not a name".into(),
        ));
    }
    if name.len() > MAX_IDENT_LEN {
        return Err(IdentError::TooLong(name.len()));
    }
    if C_KEYWORDS.contains(&name) {
        return Err(IdentError::CKeyword);
    }
    if RUST_KEYWORDS.contains(&name) {
        return Err(IdentError::RustKeyword);
    }
    if name.starts_with("__")
        || (first == b'_' && bytes[1..].first().is_some_and(u8::is_ascii_uppercase))
    {
        return Err(IdentError::CReserved);
    }
    // The spec name prefixes functions with external linkage; C reserves every
    // file-scope name starting with `_` (7.1.3).
    if role == IdentRole::SpecName && first == b'_' {
        return Err(IdentError::CReserved);
    }
    if name.starts_with("polesynth") {
        return Err(IdentError::Generated(
            "names starting with `polesynth` are the generated code's own",
        ));
    }
    if role != IdentRole::PoleSet {
        if name == "gain" {
            return Err(IdentError::Generated(
                "`gain` is the output argument of generated functions",
            ));
        }
        if name.len() > 1 && first == b't' && bytes[1..].iter().all(u8::is_ascii_digit) {
            return Err(IdentError::Generated(
                "`t` followed by digits names generated temporaries",
            ));
        }
        if LIBRARY_NAMES.contains(&name) {
            return Err(IdentError::Generated(
                "used by the C headers, math functions or Rust prelude of the generated code",
            ));
        }
    }
    if role == IdentRole::SpecName && matches!(name, "core" | "std" | "alloc") {
        return Err(IdentError::Generated(
            "a Rust module of this name would shadow a standard crate",
        ));
    }
    // `<name>_<set>_f32` is the float variant of `<name>_<set>`: a set named
    // `x_f32` would collide with the float variant of a set named `x`.
    if role == IdentRole::PoleSet && name.ends_with("_f32") {
        return Err(IdentError::Generated(
            "the suffix `_f32` marks the generated float variants",
        ));
    }
    // `<name>_<set>_envelope` is the fast path of `<name>_<set>` over the
    // envelope: a set named `x_envelope` would collide with it.
    if role == IdentRole::PoleSet && name.ends_with("_envelope") {
        return Err(IdentError::Generated(
            "the suffix `_envelope` marks the generated fast paths over the envelope",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use IdentRole::*;

    fn ok(name: &str, role: IdentRole) -> bool {
        check_identifier(name, role).is_ok()
    }

    #[test]
    fn accepts_ordinary_names() {
        for n in [
            "h", "a13", "Jx", "Omega", "roll_yaw", "x_1", "_h", "t", "tx", "t1x", "gains",
        ] {
            assert!(ok(n, Argument), "{n}");
        }
        assert!(ok(&"a".repeat(63), Argument));
    }

    #[test]
    fn rejects_bad_syntax() {
        for n in ["", "1a", "a-b", "a b", "é", "a.b", "_", "ω"] {
            let e = check_identifier(n, Argument).unwrap_err();
            assert!(e.is_syntax(), "{n}: {e}");
        }
        assert_eq!(
            check_identifier(&"a".repeat(64), Argument),
            Err(IdentError::TooLong(64))
        );
    }

    #[test]
    fn rejects_keywords() {
        for n in [
            "int", "double", "restrict", "_Bool", "bool", "true", "typeof",
        ] {
            assert!(!ok(n, Argument), "{n}");
        }
        assert_eq!(
            check_identifier("register", Argument),
            Err(IdentError::CKeyword)
        );
        for n in [
            "fn", "mut", "self", "Self", "yield", "gen", "async", "dyn", "abstract", "priv",
        ] {
            assert_eq!(
                check_identifier(n, Argument),
                Err(IdentError::RustKeyword),
                "{n}"
            );
        }
    }

    #[test]
    fn rejects_c_reserved_forms() {
        for n in ["__x", "__", "_X", "_Foo"] {
            assert_eq!(
                check_identifier(n, Argument),
                Err(IdentError::CReserved),
                "{n}"
            );
        }
        assert!(ok("_x", Argument));
        assert_eq!(check_identifier("_x", SpecName), Err(IdentError::CReserved));
    }

    #[test]
    fn rejects_generated_names() {
        for n in [
            "gain",
            "t0",
            "t12",
            "polesynth",
            "polesynth_x",
            "NAN",
            "fabs",
            "None",
            "Some",
        ] {
            assert!(
                matches!(check_identifier(n, Argument), Err(IdentError::Generated(_))),
                "{n}"
            );
        }
        assert!(matches!(
            check_identifier("std", SpecName),
            Err(IdentError::Generated(_))
        ));
        assert!(ok("std", Argument));
        assert!(matches!(
            check_identifier("fast_f32", PoleSet),
            Err(IdentError::Generated(_))
        ));
        assert!(matches!(
            check_identifier("smooth_envelope", PoleSet),
            Err(IdentError::Generated(_))
        ));
        assert!(ok("envelope", PoleSet));
        // Pole set names sit inside `<name>_<set>`, so `gain` or `t1` are harmless there.
        assert!(ok("t1", PoleSet));
        assert!(ok("gain", PoleSet));
    }
}
