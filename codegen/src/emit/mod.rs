//! Printers for [`crate::ir::Program`]s: C99 and Rust.
