//! f64 backend (nalgebra).
