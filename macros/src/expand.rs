//! The expansion of `gains!`, as plain functions over `proc_macro2` so that
//! tests can call them outside a macro invocation.
//!
//! This is an adapter, not a second implementation: the spec goes through
//! [`Spec::from_str`] (the CLI's validation) and [`pipeline::generate`] —
//! the refusals, derivation, lowering and certification of `polesynth
//! generate`, so a pole set `generate` refuses is refused here with the
//! same message — and the module through [`emit::rust::module`], the very
//! text `polesynth generate` writes to `generated/src/<name>.rs`. The
//! adapter only
//! 1. re-parses that text with `syn` and wraps it in `pub mod <name> { … }`
//!    (inner attributes and docs stay as they are);
//! 2. replaces the module's `use crate::GainError;` by the definition of
//!    [`GainError`](gain_error_items) (taken from the source of the one in
//!    `polesynth-generated`), or, with
//!    `error = some::Path`, by `pub use some::Path as GainError;`;
//! 3. adds `const _: &[u8] = include_bytes!("<absolute spec path>");` so that
//!    cargo rebuilds the calling crate when the spec changes.

use polesynth::emit;
use polesynth::pipeline;
use polesynth::spec::Spec;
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
    let module = expand_spec(&spec, options).map_err(|e| e.located)?;
    let tracked = abs.to_string_lossy().into_owned();
    Ok(quote! {
        #module
        // Rebuild when the spec changes (cargo tracks included files).
        const _: &[u8] = include_bytes!(#tracked);
    })
}

/// An error after validation, with the spec key it concerns (for a span);
/// `message` names the key but not the file, `located` is the whole
/// one-line message with file and line, as `polesynth generate` prints it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExpandError {
    pub key: Option<String>,
    pub message: String,
    pub located: String,
}

impl ExpandError {
    fn whole(spec: &Spec, message: impl Into<String>) -> ExpandError {
        let message = message.into();
        ExpandError {
            key: None,
            located: format!("{}: {message}", spec.path.display()),
            message,
        }
    }
}

impl From<pipeline::Error> for ExpandError {
    fn from(e: pipeline::Error) -> Self {
        ExpandError {
            key: e.key.as_deref().map(str::to_string),
            message: e.located_message(),
            located: e.to_string(),
        }
    }
}

/// Expands a validated spec: the pipeline of `polesynth generate`, the
/// Rust emitter, and the wrapping described in the module documentation.
pub fn expand_spec(spec: &Spec, options: &Options) -> Result<TokenStream2, ExpandError> {
    let unit = pipeline::generate(spec, &pipeline::Budget::unlimited(), &pipeline::Quiet)?;
    let text = emit::rust::module(&unit).map_err(|e| ExpandError::whole(spec, e.to_string()))?;
    let parsed = syn::parse_file(&text).map_err(|e| {
        ExpandError::whole(
            spec,
            format!("internal: the emitted module does not parse: {e}"),
        )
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
            spec,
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

fn is_use_crate_gain_error(item: &syn::Item) -> bool {
    let syn::Item::Use(u) = item else {
        return false;
    };
    let syn::UseTree::Path(p) = &u.tree else {
        return false;
    };
    p.ident == "crate" && matches!(&*p.tree, syn::UseTree::Name(n) if n.ident == "GainError")
}

/// The source of `polesynth-generated`'s `GainError`, read at the macro
/// crate's build: the one definition both the checked-in crate and every
/// expansion use.
const GENERATED_LIB: &str = include_str!("../../generated/src/lib.rs");

/// The `GainError` items (the enum and its impls) of `polesynth-generated`,
/// taken from its source rather than kept as a copy here.
///
/// A proc-macro crate cannot export types, so a crate that depends only on
/// `polesynth-macros` gets the type defined in each expanded module
/// (`<name>::GainError`); pass `error = path` to share one.
pub fn gain_error_items() -> TokenStream2 {
    // The file is part of this workspace and parsed by its own test suite;
    // an unparsable file yields no items, and the expansion then fails to
    // compile at the use of `GainError` rather than panicking the macro.
    let Ok(file) = syn::parse_file(GENERATED_LIB) else {
        return TokenStream2::new();
    };
    let items = file.items.into_iter().filter(|i| match i {
        syn::Item::Enum(e) => e.ident == "GainError",
        syn::Item::Impl(im) => {
            matches!(&*im.self_ty, syn::Type::Path(p) if p.path.is_ident("GainError"))
        }
        _ => false,
    });
    quote! { #(#items)* }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn workspace() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    #[test]
    fn gain_error_items_are_taken_from_the_generated_crate() {
        // The enum and its three impls (inherent, Display and
        // core::error::Error), nothing else.
        let items: syn::File = syn::parse2(gain_error_items()).unwrap();
        assert_eq!(items.items.len(), 4);
        let text = quote!(#items).to_string();
        assert!(text.contains("pub enum GainError"));
        assert!(text.contains("pub const fn code"));
        assert!(text.contains("impl core :: fmt :: Display for GainError"));
        assert!(text.contains("impl core :: error :: Error for GainError"));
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

    /// The `pub fn` names of an expansion.
    fn functions(tokens: TokenStream2) -> Vec<String> {
        let file: syn::File = syn::parse2(tokens).unwrap();
        let mut names = Vec::new();
        for item in &file.items {
            if let syn::Item::Mod(m) = item {
                for i in &m.content.as_ref().unwrap().1 {
                    if let syn::Item::Fn(f) = i {
                        if matches!(f.vis, syn::Visibility::Public(_)) {
                            names.push(f.sig.ident.to_string());
                        }
                    }
                }
            }
        }
        names
    }

    #[test]
    fn the_emit_selection_applies_to_the_expansion() {
        // One pole set, f32 only, the fast path only: nothing else.
        let tokens = expand_spec_file(
            &workspace(),
            "tests/data/roll_yaw_m4.toml",
            &Options::default(),
        )
        .unwrap();
        assert_eq!(functions(tokens), ["smooth_envelope_f32"]);
        // The default is every function (28 for roll/yaw: 4 pole sets x
        // f64/f32 x general/envelope, the update and its 4 per-set names
        // in both precisions, and the update's fast path in both).
        let all = functions(
            expand_spec_file(&workspace(), "specs/roll_yaw.toml", &Options::default()).unwrap(),
        );
        assert_eq!(all.len(), 28, "{all:?}");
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
