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

/// The LU of `flexarm-numeric` on an `n x n` matrix, counted by hand: factor the `n` reciprocals
/// `1 / U_ii` (one division a pivot), `sum_k (n-k-1)` multipliers as products by them and
/// `sum_k (n-k-1)^2` multiply-subtracts; a solve `n(n-1)/2`
/// multiply-subtracts forward, `n(n-1)/2` backward and `n` multiplications by the reciprocals.
/// (Pivot comparisons use `abs`, which is free.)
#[test]
fn lu_count_matches_the_hand_count() {
    for n in 1..7usize {
        let a = nalgebra::DMatrix::from_fn(n, n, |i, j| {
            c(if i == j { 4.0 + i as f64 } else { 1.0 / (1.0 + (i + 2 * j) as f64) })
        });
        let mut lu = flexarm_numeric::Lu::<Counted>::new(n);
        let (ops, ok) = measure(|| lu.factor(&a));
        assert!(ok);
        let multipliers: u64 = (0..n).map(|k| (n - k - 1) as u64).sum();
        let mulsub: u64 = (0..n).map(|k| ((n - k - 1) * (n - k - 1)) as u64).sum();
        let want = Ops { add: mulsub, mul: mulsub + multipliers, div: n as u64, ..Ops::default() };
        assert_eq!(ops, want, "factor n = {n}");
        let mut b = nalgebra::DVector::from_fn(n, |i, _| c(i as f64 + 1.0));
        let (ops, _) = measure(|| lu.solve_in_place(&mut b));
        let tri = (n * (n - 1)) as u64;
        assert_eq!(ops, Ops { add: tri, mul: tri + n as u64, ..Ops::default() }, "solve n = {n}");
    }
}

/// A spatial chain of `n` identical revolute joints about their local y axes (origins rotated, so
/// the chain is not planar), full inertia tensors: every body costs the same, so an algorithm's
/// count is an exact polynomial in `n`.
fn uniform_chain(n: usize) -> flexarm_model::Model {
    let mut urdf = String::from("<robot name=\"u\">\n  <link name=\"base\"/>\n");
    let mut parent = "base".to_string();
    for i in 0..n {
        let origin = if i == 0 { "0 0 0.1" } else { "0.3 0 0" };
        urdf += &format!(
            "  <joint name=\"j{i}\" type=\"revolute\"><parent link=\"{parent}\"/><child link=\"l{i}\"/><origin xyz=\"{origin}\" rpy=\"0.3 0 0.2\"/><axis xyz=\"0 1 0\"/></joint>\n  <link name=\"l{i}\"><inertial><origin xyz=\"0.15 0.01 0\"/><mass value=\"2\"/><inertia ixx=\"0.002\" ixy=\"0.0001\" ixz=\"0\" iyy=\"0.015\" iyz=\"0\" izz=\"0.015\"/></inertial></link>\n"
        );
        parent = format!("l{i}");
    }
    urdf += "</robot>";
    let ron = format!(
        "ModelDescription(name: \"u\", urdf: \"u.urdf\", end_point: (link: \"{parent}\", offset: (0.3, 0.0, 0.0)), task_space: Position, gravity: (0.0, 0.0, -9.81))"
    );
    flexarm_model::Model::from_strs(&ron, &urdf, flexarm_model::Sources { ron: "u.ron", urdf: "u.urdf" }).unwrap()
}

/// `k`-th finite differences of a sequence.
fn differences(v: &[i64], k: usize) -> Vec<i64> {
    let mut d = v.to_vec();
    for _ in 0..k {
        d = d.windows(2).map(|w| w[1] - w[0]).collect();
    }
    d
}

/// The coefficients (constant first) of the polynomial of degree `deg` through `(n, v_n)`, n = 1..=deg+1.
fn interpolate(v: &[i64], deg: usize) -> Vec<f64> {
    let k = deg + 1;
    let V = nalgebra::DMatrix::from_fn(k, k, |r, c| ((r + 1) as f64).powi(c as i32));
    let b = nalgebra::DVector::from_iterator(k, v[..k].iter().map(|&x| x as f64));
    V.lu().solve(&b).unwrap().iter().copied().collect()
}

/// Fu §5.3.4: the L-E computed torque is O(n^4), the N-E one O(n). Counted on uniform chains
/// n = 1..8: flexarm's literal L-E (`dynamics::reference::lagrange_euler`) is an exact polynomial
/// of degree 4 (fifth differences zero, fourth not), RNEA an exact polynomial of degree 1; printed
/// beside the seed's Table 5.1 row for the N-E equations, 117n - 24 multiplications and 103n - 21
/// additions (the seed gives no polynomial for L-E, only O(n^4)).
#[test]
fn lagrange_euler_is_quartic_and_rnea_linear_in_n() {
    use flexarm_dynamics as dy;
    let (mut le_mul, mut le_add, mut ne_mul, mut ne_add) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for n in 1..=8 {
        let model = uniform_chain(n);
        let vec = |s: f64| nalgebra::DVector::from_fn(n, |i, _| Counted(s * (i as f64 + 1.0).sin()));
        let (x, v, a) = (vec(0.7), vec(1.3), vec(-0.4));
        let (ops, _) = measure(|| dy::reference::lagrange_euler(&model, &x, &v));
        le_mul.push(ops.mul_div() as i64);
        le_add.push(ops.add as i64);
        let mut data = dy::Data::<Counted>::new(&model);
        let (ops, _) = measure(|| {
            dy::rnea(&model, &mut data, &x, &v, &a);
        });
        ne_mul.push(ops.mul_div() as i64);
        ne_add.push(ops.add as i64);
    }
    for (name, v, deg) in
        [("L-E mul", &le_mul, 4), ("L-E add", &le_add, 4), ("RNEA mul", &ne_mul, 1), ("RNEA add", &ne_add, 1)]
    {
        assert!(differences(v, deg + 1).iter().all(|&d| d == 0), "{name}: {v:?} is a polynomial of degree <= {deg}");
        assert!(differences(v, deg).iter().all(|&d| d != 0), "{name}: of degree exactly {deg}");
        let c = interpolate(v, deg);
        let poly: Vec<String> = c.iter().enumerate().rev().map(|(p, a)| format!("{a:.3} n^{p}")).collect();
        println!("{name}: {v:?} = {}", poly.join(" + "));
    }
    let seed_mul: Vec<i64> = (1..=8).map(|n| 117 * n - 24).collect();
    let seed_add: Vec<i64> = (1..=8).map(|n| 103 * n - 21).collect();
    println!("seed (Table 5.1, N-E equations): multiplications {seed_mul:?}, additions {seed_add:?}");
}

/// Table 2's claims, measured with the counting scalar on the same arms as `cargo xtask
/// reproduce` (the paper's arm at (2, 1), generated chains otherwise), against the paper's printed
/// values (the paper's, labelled): the whole step (kinematics, RLSE, inversion, `c^e`, fast gains,
/// control law) at or below the printed totals, additions and multiplications+divisions apart;
/// the RLSE additions of the literal pairing equal to the printed ones, its multiplications below;
/// inversion + control law (the same work as the paper's two rows, `A^e` applied by solves rather
/// than formed) below the printed sum; the measured totals pinned exactly, and the counted
/// update accepted by the estimator (not rejected, which would count less).
#[test]
fn adaptive_step_counts_are_within_the_papers_table_2() {
    use flexarm_control::adaptive::{AdaptiveConfig, AdaptiveCore, Pairing, model_theta};
    use flexarm_dynamics::{self as dy, Data};
    use nalgebra::DVector;
    // (n, m), printed: RLSE add / mul, inversion add / mul, control law add / mul, total add / mul.
    let printed: [((usize, usize), [u64; 8]); 4] = [
        ((2, 1), [57, 76, 36, 30, 34, 22, 224, 251]),
        ((3, 3), [176, 219, 252, 222, 63, 48, 692, 741]),
        ((5, 3), [289, 353, 576, 520, 111, 82, 1259, 1307]),
        ((6, 6), [602, 720, 1872, 1740, 162, 132, 3074, 3132]),
    ];
    for ((n, m), p) in printed {
        let model = if (n, m) == (2, 1) {
            flexarm_model::sample::bodur_sezer_2link()
        } else {
            flexarm_model::generate::chain(n, m).unwrap()
        };
        let x = DVector::from_fn(n + m, |i, _| {
            if i < n { 0.3 + 0.4 * (i as f64 + 1.0).sin() + if i == 1 { 0.6 } else { 0.0 } } else { 0.01 }
        });
        let theta0 = model_theta(&model, &x, &DVector::zeros(n + m), 0.005).unwrap().map(Counted);
        let xc = x.map(Counted);
        let pd = DVector::from_fn(n, |i, _| c(0.5 + 0.01 * i as f64));
        let run = |pairing: Pairing| {
            let config = AdaptiveConfig { pairing, ..AdaptiveConfig::bodur_sezer_1993() };
            let mut core = AdaptiveCore::<Counted>::new(
                n,
                m,
                model.stiffness(),
                model.spring_damping(),
                &config,
                0.005,
                theta0.clone(),
            )
            .unwrap();
            let mut data = Data::<Counted>::new(&model);
            let mut parts = [Ops::default(); 6];
            // Counted after warm-up (the regression needs two samples of history).
            for k in 0..4 {
                let p = DVector::from_fn(n, |i, _| c(0.5 + 0.001 * (k * (i + 1)) as f64));
                let eps = DVector::from_fn(m, |j, _| c(0.01 * ((k + j) as f64).sin()));
                let kin = measure(|| {
                    dy::end_point(&model, &mut data, &xc);
                })
                .0;
                let rls = measure(|| core.update_estimator(&p, &eps, &pd)).0;
                // The counted sample's update ran and was accepted (a rejected update counts less).
                assert!(!core.report.estimator_rejected, "({n}, {m}) k = {k}: the estimator rejected the sample");
                let (inv, ok) = measure(|| core.invert_estimate());
                let (ce, ok_ce) = measure(|| core.offset_estimate());
                assert!(ok && ok_ce, "({n}, {m}): the estimate must be regular");
                let fg = measure(|| core.estimate_fast_gains(true)).0;
                let law = measure(|| core.apply_law(k, &p, &eps, &pd, &pd, &pd)).0;
                parts = [kin, rls, inv, law, ce, fg];
            }
            parts
        };
        let parts = run(Pairing::Centred);
        let (add, mul) = parts.iter().fold((0, 0), |(a, b), o| (a + o.add, b + o.mul_div()));
        println!(
            "({n}, {m}) whole step {add} / {mul}; parts {:?}",
            parts.iter().map(|o| (o.add, o.mul_div())).collect::<Vec<_>>()
        );
        // The measured totals pinned (add / mul+div, as docs/benchmarks.md and reproduce's Table 2
        // section report them): a change of the step's arithmetic shows here first.
        let pinned = match (n, m) {
            (2, 1) => (133, 165),
            (3, 3) => (452, 555),
            (5, 3) => (897, 1098),
            _ => (2147, 2544),
        };
        assert_eq!((add, mul), pinned, "({n}, {m}) the measured whole-step counts moved");
        assert!(
            add <= p[6] && mul <= p[7],
            "({n}, {m}) whole step {add} / {mul} against the printed {} / {}",
            p[6],
            p[7]
        );
        let (ia, im) = (parts[2].add + parts[3].add, parts[2].mul_div() + parts[3].mul_div());
        assert!(ia < p[2] + p[4] && im < p[3] + p[5], "({n}, {m}) inversion + law {ia} / {im}");
        assert!(parts[2].add < p[2] && parts[2].mul_div() < p[3], "({n}, {m}) inversion {:?}", parts[2]);
        let literal = run(Pairing::Literal)[1];
        assert_eq!(literal.add, p[0], "({n}, {m}) RLSE additions, the literal pairing");
        assert!(literal.mul_div() < p[1], "({n}, {m}) RLSE multiplications {}", literal.mul_div());
        assert!(parts[1].mul_div() < p[1], "({n}, {m}) RLSE multiplications, the centred pairing");
    }
}
