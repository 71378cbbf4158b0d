//! The rational-polynomial engine: expressions, sparse multivariate
//! polynomials over Q, their gcd, and rational functions in canonical form.

pub mod expr;
