//! The expansion of `gains!`, as plain functions over `proc_macro2` so that
//! tests can call them outside a macro invocation.
//!
//! This is an adapter, not a second implementation: the spec goes through
//! [`Spec::from_str`] (the CLI's validation), every pole set through
//! [`derive`], and the module through [`emit::unit`] and
//! [`emit::rust::module`] — the very text `polesynth generate` writes to
//! `generated/src/<name>.rs`. The adapter only
//! 1. re-parses that text with `syn` and wraps it in `pub mod <name> { … }`
//!    (inner attributes and docs stay as they are);
//! 2. replaces the module's `use crate::GainError;` by the definition of
//!    [`GainError`](gain_error_items) (a copy of the one in
//!    `polesynth-generated`, kept equal by a test), or, with
//!    `error = some::Path`, by `pub use some::Path as GainError;`;
//! 3. adds `const _: &[u8] = include_bytes!("<absolute spec path>");` so that
//!    cargo rebuilds the calling crate when the spec changes.

use polesynth::derive::{derive, DeriveError};
use polesynth::emit;
use polesynth::spec::{Spec, Synthesis};
use proc_macro2::TokenStream as TokenStream2;
use quote::{format_ident, quote};
use std::path::Path;

/// Options of one `gains!` invocation besides the spec.
#[derive(Clone, Default)]
pub struct Options {
    /// `error = path`: the `GainError` type the functions return. `None`
    /// defines one inside the module.
    pub error: Option<syn::Path>,
}

/// Expands the spec file `rel` (as written in the invocation, relative to
/// `manifest_dir`, the calling crate's `CARGO_MANIFEST_DIR`).
///
/// Errors are one-line messages (`<file>:<line>: key `<key>`: <message>`
/// where the spec names a line), meant for `compile_error!`.
pub fn expand_spec_file(
    manifest_dir: &Path,
    rel: &str,
    options: &Options,
) -> Result<TokenStream2, String> {
    let abs = manifest_dir.join(rel);
    let text = std::fs::read_to_string(&abs)
        .map_err(|e| format!("{rel}: cannot read the spec file (paths are relative to the calling crate's CARGO_MANIFEST_DIR): {e}"))?;
    // Messages and the provenance comment name the file as the user wrote
    // it, so the expansion does not depend on where the crate is checked out.
    let spec = Spec::from_str(Path::new(rel), &text).map_err(|e| e.to_string())?;
    let module = expand_spec(&spec, options).map_err(|e| {
        let file = spec.path.display();
        match e.key.as_deref().and_then(|k| spec.line_of(k)) {
            Some(line) => format!("{file}:{line}: {}", e.message),
            None => format!("{file}: {}", e.message),
        }
    })?;
    let tracked = abs.to_string_lossy().into_owned();
    Ok(quote! {
        #module
        // Rebuild when the spec changes (cargo tracks included files).
        const _: &[u8] = include_bytes!(#tracked);
    })
}

/// An error after validation, with the spec key it concerns (for a line
/// number or a span); the message names the key but not the file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExpandError {
    pub key: Option<String>,
    pub message: String,
}

impl ExpandError {
    fn whole(message: impl Into<String>) -> ExpandError {
        ExpandError {
            key: None,
            message: message.into(),
        }
    }
}

/// Expands a validated spec: derivation, IR, the Rust emitter, and the
/// wrapping described in the module documentation.
pub fn expand_spec(spec: &Spec, options: &Options) -> Result<TokenStream2, ExpandError> {
    let gains = (0..spec.pole_sets.len())
        .map(|i| derive(spec, i).map_err(|e| derive_error(spec, &e)))
        .collect::<Result<Vec<_>, _>>()?;
    let unit = emit::unit(spec, &gains).map_err(|e| ExpandError::whole(e.to_string()))?;
    let text = emit::rust::module(&unit).map_err(ExpandError::whole)?;
    let parsed = syn::parse_file(&text).map_err(|e| {
        ExpandError::whole(format!("internal: the emitted module does not parse: {e}"))
    })?;
    let inner = &parsed.attrs;
    let error_items = match &options.error {
        Some(path) => quote!(pub use #path as GainError;),
        None => gain_error_items(),
    };
    let mut replaced = false;
    let mut items = Vec::with_capacity(parsed.items.len());
    for item in &parsed.items {
        if is_use_crate_gain_error(item) {
            items.push(error_items.clone());
            replaced = true;
        } else {
            items.push(quote!(#item));
        }
    }
    if !replaced {
        return Err(ExpandError::whole(
            "internal: the emitted module has no `use crate::GainError;` to replace",
        ));
    }
    let name = format_ident!("{}", spec.name);
    Ok(quote! {
        pub mod #name {
            #(#inner)*
            #(#items)*
        }
    })
}

/// The key of a derivation error and its message (``key `…`: …``). An
/// unobservable (uncontrollable) pair is reported at `system.C`
/// (`system.B`), the matrix that fails to reach every level.
fn derive_error(spec: &Spec, e: &DeriveError) -> ExpandError {
    match e {
        DeriveError::Entry { key, .. } | DeriveError::Poles { key, .. } => ExpandError {
            key: Some(key.clone()),
            message: e.to_string(),
        },
        DeriveError::Rank(m) => {
            let key = match spec.synthesis {
                Synthesis::Observer => "system.C",
                Synthesis::Controller => "system.B",
            };
            ExpandError {
                key: Some(key.to_string()),
                message: format!("key `{key}`: {m}"),
            }
        }
        DeriveError::Algebra(_) => ExpandError::whole(e.to_string()),
    }
}

fn is_use_crate_gain_error(item: &syn::Item) -> bool {
    let syn::Item::Use(u) = item else {
        return false;
    };
    let syn::UseTree::Path(p) = &u.tree else {
        return false;
    };
    p.ident == "crate" && matches!(&*p.tree, syn::UseTree::Name(n) if n.ident == "GainError")
}

/// The `GainError` type of `polesynth-generated` (`generated/src/lib.rs`),
/// token for token; `tests::gain_error_matches_generated` keeps them equal.
///
/// A proc-macro crate cannot export types, so a crate that depends only on
/// `polesynth-macros` gets the type defined in each expanded module
/// (`<name>::GainError`); pass `error = path` to share one.
pub fn gain_error_items() -> TokenStream2 {
    quote! {
        /// Why a generated gain function refused its inputs.
        ///
        /// The numeric codes are the negative return values of the C functions in
        /// `generated/c/`, so Rust and C report failures identically.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum GainError {
            /// An input was NaN or infinite, or a gain entry overflowed to ±∞
            /// (the formula's result is not representable at these inputs).
            NonFinite,
            /// Validity condition `index` (numbered from 0 in the function's
            /// documentation) is too close to zero for the formula to hold.
            Condition(u16),
        }

        impl GainError {
            /// The C return code: −1 for non-finite input, −(2 + index) for a
            /// condition.
            pub const fn code(self) -> i32 {
                match self {
                    GainError::NonFinite => -1,
                    GainError::Condition(i) => -2 - i as i32,
                }
            }

            /// The error for a C return code, if it is one.
            pub const fn from_code(code: i32) -> Option<GainError> {
                match code {
                    -1 => Some(GainError::NonFinite),
                    c if c <= -2 && c >= -2 - u16::MAX as i32 => {
                        Some(GainError::Condition((-2 - c) as u16))
                    }
                    _ => None,
                }
            }
        }

        impl core::fmt::Display for GainError {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                match self {
                    GainError::NonFinite => {
                        f.write_str("an input is NaN or infinite, or the gain overflowed")
                    }
                    GainError::Condition(i) => write!(f, "validity condition {i} is too close to zero"),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn workspace() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    #[test]
    fn gain_error_matches_generated() {
        let text = std::fs::read_to_string(workspace().join("generated/src/lib.rs")).unwrap();
        let file = syn::parse_file(&text).unwrap();
        let theirs: Vec<String> = file
            .items
            .iter()
            .filter(|i| match i {
                syn::Item::Enum(e) => e.ident == "GainError",
                syn::Item::Impl(im) => {
                    matches!(&*im.self_ty, syn::Type::Path(p) if p.path.is_ident("GainError"))
                }
                _ => false,
            })
            // Doc comments parsed from text print as raw strings (`r"…"`).
            .map(|i| quote!(#i).to_string().replace("= r\"", "= \""))
            .collect();
        let ours: syn::File = syn::parse2(gain_error_items()).unwrap();
        let ours: Vec<String> = ours
            .items
            .iter()
            .map(|i| quote!(#i).to_string().replace("= r\"", "= \""))
            .collect();
        assert_eq!(theirs.len(), 3);
        assert_eq!(ours, theirs);
    }

    /// The expansion of the paper's roll/yaw channel, pretty-printed, with
    /// the checkout's absolute path redacted: any change in the engine or
    /// the emitter shows up here as a reviewable diff.
    #[test]
    fn roll_yaw_expansion_is_locked() {
        let root = workspace().canonicalize().unwrap();
        let start = std::time::Instant::now();
        let tokens = expand_spec_file(&root, "specs/roll_yaw.toml", &Options::default()).unwrap();
        let elapsed = start.elapsed();
        let file: syn::File = syn::parse2(tokens).unwrap();
        let text = prettyplease::unparse(&file).replace(&*root.to_string_lossy(), "$WORKSPACE");
        insta::assert_snapshot!("roll_yaw_expansion", text);
        // Record of the macro's work (run with --nocapture to see it).
        eprintln!("expand_spec_file(specs/roll_yaw.toml): {elapsed:?}");
    }

    #[test]
    fn error_path_replaces_the_definition() {
        let error: syn::Path = syn::parse_quote!(::polesynth_generated::GainError);
        let options = Options { error: Some(error) };
        let tokens = expand_spec_file(&workspace(), "specs/pitch.toml", &options).unwrap();
        let text = tokens.to_string();
        assert!(text.contains("pub use :: polesynth_generated :: GainError as GainError ;"));
        assert!(!text.contains("enum GainError"));
        assert!(!text.contains("crate :: GainError"));
    }

    #[test]
    fn missing_file_names_the_path() {
        let e = expand_spec_file(&workspace(), "specs/nope.toml", &Options::default()).unwrap_err();
        assert!(
            e.starts_with("specs/nope.toml: cannot read the spec file"),
            "{e}"
        );
    }
}
