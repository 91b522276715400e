//! The counting scalar counts every operation exactly as documented, and a kernel's count derived
//! by hand is what it measures: the base of Tables 1-2.

use flexarm_opcount::{Counted, Ops, measure};
use nalgebra::{ComplexField, RealField};

fn c(x: f64) -> Counted {
    Counted(x)
}

#[test]
fn each_operation_is_counted_exactly() {
    let (a, b) = (c(3.0), c(-1.5));
    let cases: Vec<(&str, Ops, f64, f64)> = vec![
        ("add", measure(|| a + b).0, (a + b).0, 1.5),
        ("sub", measure(|| a - b).0, (a - b).0, 4.5),
        ("mul", measure(|| a * b).0, (a * b).0, -4.5),
        ("div", measure(|| a / b).0, (a / b).0, -2.0),
        ("neg", measure(|| -a).0, (-a).0, -3.0),
        ("recip", measure(|| ComplexField::recip(b)).0, ComplexField::recip(b).0, -1.0 / 1.5),
        ("mul_add", measure(|| ComplexField::mul_add(a, b, a)).0, ComplexField::mul_add(a, b, a).0, -1.5),
        ("powi 3", measure(|| ComplexField::powi(a, 3)).0, ComplexField::powi(a, 3).0, 27.0),
        ("sqrt", measure(|| ComplexField::sqrt(c(4.0))).0, 2.0, 2.0),
        ("abs", measure(|| ComplexField::abs(b)).0, ComplexField::abs(b).0, 1.5),
        ("atan2", measure(|| RealField::atan2(a, b)).0, RealField::atan2(a, b).0, 3.0f64.atan2(-1.5)),
    ];
    let expect = |name: &str| match name {
        "add" | "sub" => Ops { add: 1, ..Ops::default() },
        "mul" => Ops { mul: 1, ..Ops::default() },
        "div" | "recip" => Ops { div: 1, ..Ops::default() },
        "neg" | "abs" => Ops::default(),
        "mul_add" => Ops { mul: 1, add: 1, ..Ops::default() },
        "powi 3" => Ops { mul: 2, ..Ops::default() },
        "sqrt" => Ops { sqrt: 1, ..Ops::default() },
        "atan2" => Ops { transcendental: 1, ..Ops::default() },
        _ => unreachable!(),
    };
    for (name, ops, value, truth) in cases {
        assert_eq!(ops, expect(name), "{name}");
        assert!((value - truth).abs() < 1e-15, "{name}: {value} vs {truth}");
    }
    // Compound assignment counts like the operator.
    let mut x = c(1.0);
    let (ops, _) = measure(|| {
        x -= a;
        x /= b;
    });
    assert_eq!(ops, Ops { add: 1, div: 1, ..Ops::default() });
}

/// The LU of `flexarm-numeric` on an `n x n` matrix, counted by hand: factor `sum_k (n-k-1)` divisions
/// and `sum_k (n-k-1)^2` multiply-subtracts; a solve `n(n-1)/2` multiply-subtracts forward,
/// `n(n-1)/2` backward and `n` divisions. (Pivot comparisons use `abs`, which is free.)
#[test]
fn lu_count_matches_the_hand_count() {
    for n in 1..7usize {
        let a = nalgebra::DMatrix::from_fn(n, n, |i, j| {
            c(if i == j { 4.0 + i as f64 } else { 1.0 / (1.0 + (i + 2 * j) as f64) })
        });
        let mut lu = flexarm_numeric::Lu::<Counted>::new(n);
        let (ops, ok) = measure(|| lu.factor(&a));
        assert!(ok);
        let div: u64 = (0..n).map(|k| (n - k - 1) as u64).sum();
        let mulsub: u64 = (0..n).map(|k| ((n - k - 1) * (n - k - 1)) as u64).sum();
        assert_eq!(ops, Ops { add: mulsub, mul: mulsub, div, ..Ops::default() }, "factor n = {n}");
        let mut b = nalgebra::DVector::from_fn(n, |i, _| c(i as f64 + 1.0));
        let (ops, _) = measure(|| lu.solve_in_place(&mut b));
        let tri = (n * (n - 1)) as u64;
        assert_eq!(ops, Ops { add: tri, mul: tri, div: n as u64, ..Ops::default() }, "solve n = {n}");
    }
}
