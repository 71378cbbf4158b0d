use super::*;
use crate::spec::Spec;
use std::path::Path;

const DI: &str = r#"name = "di"
synthesis = "observer"
parameters = ["h"]
[system]
A = [["1", "h"], ["0", "1"]]
C = [["1", "0"]]
[[poles]]
name = "deadbeat"
values = ["0", "0"]
[[poles]]
name = "smooth"
values = ["0.5", "0.6"]
[envelope]
h = ["0.25", "1"]
"#;

fn certificate(set: usize) -> (Certificate, Program) {
    let spec = Spec::from_str(Path::new("di.toml"), DI).unwrap();
    let g = crate::derive::derive(&spec, set).unwrap();
    let p = crate::derive::lowering::program(&spec, &g).unwrap();
    (certify(&p, &spec.envelope).unwrap(), p)
}

#[test]
fn one_division_of_exact_operands_costs_one_rounding() {
    // L = (−2, −1/h): −2 is held exactly; −1/h is one correctly rounded
    // division of exact operands, relative error ≤ u (and the bound adds
    // only the outward rounding of its own arithmetic).
    let (c, _) = certificate(0);
    let u = f64::EPSILON / 2.0;
    assert_eq!(c.f64.entries[0], Some(0.0));
    let b = c.f64.entries[1].unwrap();
    assert!((u..=u * 1.0001).contains(&b), "{b:e}");
    let u32 = f64::from(f32::EPSILON) / 2.0;
    let b32 = c.f32.entries[1].unwrap();
    assert!((u32..=u32 * 1.0001).contains(&b32), "{b32:e}");
}

#[test]
fn rounded_constants_enter_the_bound() {
    // L = (−9/10, −1/(5h)): −0.9 and −0.2 are not binary; their rounding
    // errors are part of the bound, and the search never exceeds it.
    let (c, p) = certificate(1);
    let q = |s: &str| crate::spec::parse_constant(s).unwrap();
    let held = Rational::from_f64(-0.9).unwrap();
    let rel = crate::linalg::scalar::to_f64_nearest(&((held - q("-0.9")) / q("0.9")).abs());
    let b0 = c.f64.entries[0].unwrap();
    assert!(b0 >= rel && b0 <= rel * 1.0001, "{b0:e} vs {rel:e}");
    let spec = Spec::from_str(Path::new("di.toml"), DI).unwrap();
    let bx = spec.envelope.box_of(&p.arguments).unwrap();
    for (fmt, b) in [(Format::Binary64, &c.f64), (Format::Binary32, &c.f32)] {
        let o = search::worst_error(&p, &bx, fmt, 300, 3);
        assert!(o.normwise <= b.normwise && o.normwise > 0.0);
        assert!(
            b.normwise / o.normwise <= 4.0,
            "{} {}",
            b.normwise,
            o.normwise
        );
    }
}
