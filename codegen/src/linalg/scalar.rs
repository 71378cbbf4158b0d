//! Scalars of the fields the pipeline computes in, and the crossings
//! between them: an exact rational rounded to the nearest f64, and written
//! back exactly in the spec's syntax. (The matrices over each field are in
//! the sibling modules named for the field.)

use rug::Rational;

/// The f64 nearest to `q` (ties to even), unlike `Rational::to_f64`, which
/// truncates toward zero. Correct rounding is what lets tests speak of errors
/// in ulps.
pub fn to_f64_nearest(q: &Rational) -> f64 {
    let t = q.to_f64();
    if t.is_nan() || Rational::from_f64(t).is_some_and(|r| r == *q) {
        return t;
    }
    if t.is_infinite() {
        return t;
    }
    let away = if *q > 0 { t.next_up() } else { t.next_down() };
    let Some(away_q) = Rational::from_f64(away) else {
        // `t` is ±f64::MAX: beyond it by half an ulp or more rounds to infinity.
        let half_ulp =
            Rational::from_f64(f64::MAX - f64::MAX.next_down()).unwrap_or_default() / 2u32;
        let excess = (q - Rational::from_f64(t).unwrap_or_default()).abs();
        return if excess >= half_ulp { away } else { t };
    };
    let t_q = Rational::from_f64(t).unwrap_or_default();
    let to_t = Rational::from(q - &t_q).abs();
    let to_away = Rational::from(&away_q - q).abs();
    match to_t.cmp(&to_away) {
        std::cmp::Ordering::Less => t,
        std::cmp::Ordering::Greater => away,
        std::cmp::Ordering::Equal => {
            if t.to_bits() & 1 == 0 {
                t
            } else {
                away
            }
        }
    }
}

/// The f32 nearest to `q` (ties to even): rounding through f64 first could
/// round twice.
pub fn to_f32_nearest(q: &Rational) -> f32 {
    let t = to_f64_nearest(q) as f32;
    if !t.is_finite() {
        return t;
    }
    let dist = |x: f32| Rational::from_f32(x).map(|r| Rational::from(&r - q).abs());
    let mut best = t;
    for c in [t.next_down(), t.next_up()] {
        if let (Some(dc), Some(db)) = (dist(c), dist(best)) {
            if dc < db || (dc == db && c.to_bits() & 1 == 0) {
                best = c;
            }
        }
    }
    best
}

/// `q` written exactly: as a decimal when it has a finite one (its
/// denominator is 2^a 5^b: `0.1`, `-0.00113`, `12.5`, `3`), else as `p/q`.
/// Both read back to the same rational in the spec syntax.
pub fn exact_decimal(q: &Rational) -> String {
    let den = q.denom().clone();
    let mut d = den.clone();
    let (mut twos, mut fives) = (0u32, 0u32);
    while d.is_divisible_u(2) {
        d /= 2u32;
        twos += 1;
    }
    while d.is_divisible_u(5) {
        d /= 5u32;
        fives += 1;
    }
    if d != 1 {
        return q.to_string();
    }
    let digits = twos.max(fives);
    let scaled = Rational::from(q * rug::Integer::from(rug::Integer::u_pow_u(10, digits)));
    let n = scaled.numer().clone();
    let neg = n < 0;
    let s = n.abs().to_string();
    let d = digits as usize;
    let body = if d == 0 {
        s
    } else if s.len() > d {
        format!("{}.{}", &s[..s.len() - d], &s[s.len() - d..])
    } else {
        format!("0.{}{s}", "0".repeat(d - s.len()))
    };
    if neg {
        format!("-{body}")
    } else {
        body
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_decimals_read_back() {
        for (text, shown) in [
            ("0.1", "0.1"),
            ("-0.00113", "-0.00113"),
            ("12.5", "12.5"),
            ("3", "3"),
            ("1/3", "1/3"),
            ("-7/40", "-0.175"),
            ("238845", "238845"),
        ] {
            // The engine's expression reader, which the spec's values go
            // through.
            let read = |t: &str| {
                crate::algebra::expr::Expr::parse(t)
                    .unwrap()
                    .eval_rational(&|_| None)
                    .unwrap()
            };
            let q = read(text);
            let s = exact_decimal(&q);
            assert_eq!(s, shown);
            assert_eq!(read(&s), q);
        }
    }

    #[test]
    fn nearest_rounding() {
        let third = Rational::from((1, 3));
        assert_eq!(to_f64_nearest(&third), 1.0 / 3.0);
        assert_eq!(to_f64_nearest(&-third), -1.0 / 3.0);
        let tenth = Rational::from((1, 10));
        assert_eq!(to_f64_nearest(&tenth), 0.1);
        // 2/3 truncates to the f64 below; nearest is the one above.
        let two_thirds = Rational::from((2, 3));
        assert_eq!(to_f64_nearest(&two_thirds), 2.0 / 3.0);
        // Halfway between 1 and 1 + 2^-52 goes to even (1).
        let half = Rational::from(1) + Rational::from((1, 1u64 << 53));
        assert_eq!(to_f64_nearest(&half), 1.0);
        let big = Rational::from_f64(f64::MAX).unwrap() * 2u32;
        assert_eq!(to_f64_nearest(&big), f64::INFINITY);
    }
}
