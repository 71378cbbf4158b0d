//! Placeholder until the spec branch lands (replaced by the merge).
/// Which gain the spec asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Synthesis {
    Observer,
    Controller,
}
