//! The crate's tests, here rather than in the integration crate so that `cargo mutants -p
//! flexarm-dynamics` runs them without building the crates above: the private helpers (this file),
//! the dynamics against dynibo loading the same URDF (`oracle`), against closed forms, finite
//! differences and energy (`physics`), and ABA against CRBA + Cholesky (`aba`).

#![allow(clippy::print_stdout)]

mod aba;
mod kernels;
mod linear;
mod oracle;
mod physics;

use crate::dynamics::cholesky_solve;
use crate::{Real, axis_angle};
use nalgebra::{DMatrix, DVector, Vector3};

#[test]
fn rodrigues_is_a_rotation_about_the_axis() {
    let a = Vector3::new(1.0, 2.0, -0.5).normalize();
    let r = axis_angle(&a, 0.7_f64);
    assert!((r * r.transpose() - nalgebra::Matrix3::identity()).norm() < 1e-15);
    assert!((r * a - a).norm() < 1e-15);
    let expect = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(a), 0.7);
    assert!((r - expect.matrix()).norm() < 1e-15);
}

fn solve<T: Real>(A: DMatrix<T>, b: DVector<T>) -> DVector<T> {
    let mut L = DMatrix::zeros(A.nrows(), A.nrows());
    let mut x = b;
    cholesky_solve(&A, &mut L, &mut x);
    x
}

#[test]
fn cholesky_solves_spd_and_flags_indefinite_with_nan() {
    let A = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
    let b = DVector::from_vec(vec![1.0, -2.0, 0.5]);
    let x = solve(A.clone(), b.clone());
    assert!((&A * &x - &b).norm() < 1e-14);
    let bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
    let x = solve(bad, DVector::from_vec(vec![1.0, 1.0]));
    assert!(x.iter().any(|v: &f64| v.is_nan()), "an indefinite matrix must not give a finite answer");
    // A singular one (a zero pivot): every entry NaN, not an infinity that a sum could cancel.
    let singular = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
    let x = solve(singular, DVector::from_vec(vec![1.0, 2.0]));
    assert!(x.iter().all(|v: &f64| v.is_nan()), "{x}");
}

/// The `+z` and planar fast paths (chosen at `Data::new` from the model) against the general
/// code: every shipped model, a seeded state, the kernels that branch on `axis_z`, `rot_z` and
/// `planar`.
#[test]
fn z_axis_fast_paths_equal_the_general_path() {
    use flexarm_model::Model;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    let (mut seen, mut planar) = (0, 0);
    // The shipped models, and planar_3r with its joint origins moved off the x axis (y and z
    // offsets, a yaw in each origin) and an end offset with y and z parts: every term of the
    // planar path is exercised.
    let mut models: Vec<(String, Model)> = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) == Some("ron") {
            models.push((path.display().to_string(), Model::from_file(&path).unwrap()));
        }
    }
    let urdf = std::fs::read_to_string(dir.join("planar_3r.urdf")).unwrap();
    let urdf = urdf
        .replace(r#"<origin xyz="1.0 0 0" rpy="0 0 0"/>"#, r#"<origin xyz="1.0 0.2 0.05" rpy="0 0 0.3"/>"#)
        .replace(r#"<origin xyz="0.8 0 0" rpy="0 0 0"/>"#, r#"<origin xyz="0.8 -0.1 0.02" rpy="0 0 -0.7"/>"#);
    let ron = std::fs::read_to_string(dir.join("planar_3r.ron")).unwrap();
    let ron = ron.replace("offset: (0.0, 0.0, 0.0)", "offset: (0.1, 0.07, 0.02)");
    assert!(urdf.contains("0.2 0.05") && ron.contains("0.07"), "the variant of planar_3r was not made");
    // The end point on a tool frame yawed off the tip: the end frame's rotation enters.
    let urdf = urdf.replace(
        "</robot>",
        r#"<joint name="tool_fix" type="fixed"><parent link="tip"/><child link="tool"/><origin xyz="0.05 0.01 0" rpy="0 0 0.4"/></joint><link name="tool"/></robot>"#,
    );
    let ron = ron.replace(r#"end_point: (link: "tip""#, r#"end_point: (link: "tool""#);
    assert!(ron.contains(r#"link: "tool""#), "the tool frame was not made");
    let shifted =
        Model::from_strs(&ron, &urdf, flexarm_model::Sources { ron: "<variant>", urdf: "<variant>" }).unwrap();
    assert!(crate::Data::<f64>::new(&shifted).planar, "still planar");
    models.push(("planar_3r, origins shifted, a yawed tool frame".into(), shifted));
    // A +z joint whose origin is pitched (a rotation about y: exact zeros at (2, 1) and (0, 1)):
    // not a rotation about z, so not the rot_z path.
    let pitched_urdf = std::fs::read_to_string(dir.join("planar_3r.urdf"))
        .unwrap()
        .replace(r#"<origin xyz="1.0 0 0" rpy="0 0 0"/>"#, r#"<origin xyz="1.0 0 0" rpy="0 0.3 0"/>"#);
    assert!(pitched_urdf.contains("0 0.3 0"));
    let pitched = Model::from_strs(
        &std::fs::read_to_string(dir.join("planar_3r.ron")).unwrap(),
        &pitched_urdf,
        flexarm_model::Sources { ron: "<pitched>", urdf: "<pitched>" },
    )
    .unwrap();
    let d = crate::Data::<f64>::new(&pitched);
    assert_eq!(d.bodies.iter().filter(|b| b.rot_z).count(), 2, "the pitched origin is not about z");
    assert!(!d.planar);
    models.push(("planar_3r, one origin pitched".into(), pitched));
    // An origin tilted by 1e-9 rad about x, and one about y: cos(1e-9) is 1.0 exactly, so R_22 = 1
    // and only the off-diagonal entries (1e-9) tell the tilt; the links beyond leave the plane by
    // about 1e-9 m, which the planar path would drop (the oracle case of `about_z`: each of its
    // conditions decides one of these or the pitched one).
    for (axis, rpy) in [("x", "1e-9 0 0"), ("y", "0 1e-9 0")] {
        let urdf = std::fs::read_to_string(dir.join("planar_3r.urdf"))
            .unwrap()
            .replace(r#"<origin xyz="1.0 0 0" rpy="0 0 0"/>"#, &format!(r#"<origin xyz="1.0 0 0" rpy="{rpy}"/>"#));
        assert!(urdf.contains(rpy));
        let tilted = Model::from_strs(
            &std::fs::read_to_string(dir.join("planar_3r.ron")).unwrap(),
            &urdf,
            flexarm_model::Sources { ron: "<tilted>", urdf: "<tilted>" },
        )
        .unwrap();
        let b = tilted.bodies().iter().find(|b| b.origin_rot != nalgebra::Matrix3::identity()).unwrap();
        assert_eq!(b.origin_rot[(2, 2)], 1.0, "cos(1e-9) rounds to 1");
        let d = crate::Data::<f64>::new(&tilted);
        assert_eq!(d.bodies.iter().filter(|b| b.rot_z).count(), 2, "the origin tilted about {axis} is not about z");
        assert!(!d.planar);
        models.push((format!("planar_3r, one origin tilted by 1e-9 rad about {axis}"), tilted));
    }
    // Spatial chains with joints about x, y and z and identity origins (the coordinate-axis path).
    for (n, m) in [(5, 3), (6, 6)] {
        models.push((format!("generate::chain({n}, {m})"), flexarm_model::generate::chain(n, m).unwrap()));
    }
    for (path, model) in models {
        let mut fast = crate::Data::<f64>::new(&model);
        let mut slow = fast.clone();
        let n_z = fast.bodies.iter().filter(|b| b.axis_z).count();
        for b in &mut slow.bodies {
            b.axis_z = false;
            b.rot_z = false;
            b.axis_k = None;
            b.origin_identity = false;
        }
        slow.planar = false;
        planar += usize::from(fast.planar);
        let nv = model.nv();
        // A seeded LCG: states in (-1.5, 1.5).
        let mut s = flexarm_numeric::rng::Lcg64::from_state(0x2545_f491_4f6c_dd1d);
        let mut next = || (s.unit() - 0.5) * 3.0;
        let x = DVector::from_fn(nv, |_, _| next());
        let v = DVector::from_fn(nv, |_, _| next());
        let a = DVector::from_fn(nv, |_, _| next());
        let rel = |p: &DMatrix<f64>, q: &DMatrix<f64>| (p - q).norm() / (1.0 + q.norm());
        let A_fast = crate::inertia(&model, &mut fast, &x).clone();
        let A_slow = crate::inertia(&model, &mut slow, &x).clone();
        assert!(rel(&A_fast, &A_slow) < 1e-14, "{}: CRBA {:e}", path, rel(&A_fast, &A_slow));
        let t_fast = DMatrix::from_column_slice(nv, 1, crate::rnea(&model, &mut fast, &x, &v, &a).as_slice());
        let t_slow = DMatrix::from_column_slice(nv, 1, crate::rnea(&model, &mut slow, &x, &v, &a).as_slice());
        assert!(rel(&t_fast, &t_slow) < 1e-14, "{}: RNEA", path);
        crate::forward_kinematics(&model, &mut fast, &x);
        crate::forward_kinematics(&model, &mut slow, &x);
        for i in 0..fast.bodies.len() {
            assert!((fast.R_world[i] - slow.R_world[i]).norm() < 1e-14, "{}: R_world", path);
            assert!((fast.p_world[i] - slow.p_world[i]).norm() < 1e-14, "{}: p_world", path);
        }
        assert!(
            (fast.end_pos - slow.end_pos).norm() < 1e-14 && (fast.end_rot_world - slow.end_rot_world).norm() < 1e-14
        );
        let J_fast = crate::jacobian(&model, &mut fast, &x).clone();
        let J_slow = crate::jacobian(&model, &mut slow, &x).clone();
        assert!(rel(&J_fast, &J_slow) < 1e-14, "{}: Jacobian", path);
        seen += usize::from(n_z > 0);
        // And the fast paths do less: forward kinematics counted by the counting scalar.
        use flexarm_opcount::{Counted, measure};
        let mut cf = crate::Data::<Counted>::new(&model);
        let mut cs = cf.clone();
        for b in &mut cs.bodies {
            b.axis_z = false;
            b.rot_z = false;
            b.axis_k = None;
            b.origin_identity = false;
        }
        cs.planar = false;
        let special = cf.bodies.iter().any(|b| b.rot_z || (b.axis_k.is_some() && b.origin_identity)) || cf.planar;
        let xc = x.map(Counted);
        let (of, _) = measure(|| {
            crate::forward_kinematics(&model, &mut cf, &xc);
        });
        let (os, _) = measure(|| {
            crate::forward_kinematics(&model, &mut cs, &xc);
        });
        if special {
            assert!(of.mul < os.mul, "{path}: fast FK {} mul, general {}", of.mul, os.mul);
        }
    }
    assert!(seen >= 3, "only {seen} shipped models have a +z joint: the fast path went untested");
    assert!(planar >= 2, "only {planar} shipped models are planar: the planar path went untested");
}

/// A workspace knows its size, and a kernel refuses a workspace made for another model or a state
/// of the wrong length, naming which (not an index panic deep inside).
#[test]
fn data_knows_its_size_and_kernels_refuse_a_mismatch() {
    use flexarm_model::sample;
    let (two, puma) = (sample::bodur_sezer_2link(), sample::puma560());
    let d2 = crate::Data::<f64>::new(&two);
    assert_eq!((d2.nv(), crate::Data::<f64>::new(&puma).nv()), (two.nv(), puma.nv()));
    assert_ne!(two.nv(), puma.nv());
    let message = |f: &dyn Fn()| {
        let e = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).expect_err("must panic");
        e.downcast_ref::<String>().cloned().or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string())).unwrap()
    };
    let x = DVector::zeros(puma.nv());
    let e = message(&|| {
        let mut d = crate::Data::<f64>::new(&two);
        crate::inertia(&puma, &mut d, &x);
    });
    assert!(e.contains("Data was built for another model"), "{e}");
    let short = DVector::zeros(puma.nv() - 1);
    let e = message(&|| {
        let mut d = crate::Data::<f64>::new(&puma);
        crate::rnea(&puma, &mut d, &short, &x, &x);
    });
    assert!(e.contains("state vector has 5 entries, the model has 6 coordinates"), "{e}");
}

/// `forward_dynamics_implicit` against its defining equation, evaluated with the public kernels
/// and nalgebra's LU: `(A(x) + h/2 D + h^2/4 K) a = tau - C(x, v) - K x_lin - D v_lin - h/2 K v_lin`;
/// and with `h = 0` about `(x, v)` it is `forward_dynamics`. Every shipped model with springs or
/// damping, and a beam of 16 segments.
#[test]
fn implicit_springs_solve_their_defining_equation() {
    use flexarm_model::{beam::BeamRule, fixtures::pseudo_random, generate, sample};
    let models = [
        ("bodur_sezer_2link", sample::bodur_sezer_2link()),
        ("puma560_flex", sample::puma560_flex()),
        ("spatial_rpr", flexarm_model::fixtures::spatial_rpr()),
        ("beam_on_hub(16)", generate::beam_on_hub(16, BeamRule::Hencky, 2.0, 3.0, 1.5, 0.1, 0.02).unwrap()),
    ];
    for (name, model) in models {
        let (n, nv) = (model.n(), model.nv());
        assert!(model.m() > 0, "{name} has springs");
        let mut d = crate::Data::<f64>::new(&model);
        for seed in 0..4u64 {
            let x = pseudo_random(seed, nv, 0.5);
            let v = pseudo_random(seed + 10, nv, 1.0);
            let (xl, vl) = (pseudo_random(seed + 20, nv, 0.5), pseudo_random(seed + 30, nv, 1.0));
            let tau = DVector::from_fn(nv, |i, _| if i < n { pseudo_random(seed + 40, n, 5.0)[i] } else { 0.0 });
            let tau_q = tau.rows(0, n).into_owned();
            let plain = crate::forward_dynamics(&model, &mut d, &x, &v, &tau_q).clone();
            let same = crate::forward_dynamics_implicit(&model, &mut d, &x, &v, (&x, &v), &tau, 0.0).clone();
            assert!((&same - &plain).amax() < 1e-12 * (1.0 + plain.amax()), "{name}: h = 0 is forward_dynamics");
            let h = 0.003;
            let a = crate::forward_dynamics_implicit(&model, &mut d, &x, &v, (&xl, &vl), &tau, h).clone();
            let A = crate::inertia(&model, &mut d, &x).clone();
            let C = crate::bias(&model, &mut d, &x, &v).clone();
            let Dg =
                DVector::from_fn(nv, |i, _| if i < n { model.damping()[i] } else { model.spring_damping()[i - n] });
            let Kg = DVector::from_fn(nv, |i, _| if i < n { 0.0 } else { model.stiffness()[i - n] });
            let S = &A + DMatrix::from_diagonal(&(&Dg * (h / 2.0) + &Kg * (h * h / 4.0)));
            let rhs = &tau - &C - Kg.component_mul(&xl) - Dg.component_mul(&vl) - Kg.component_mul(&vl) * (h / 2.0);
            let expect = S.lu().solve(&rhs).unwrap();
            let e = (&a - &expect).amax() / (1.0 + expect.amax());
            assert!(e < 1e-11, "{name}: {e:e}");
            // The springs matter at this h: without them the answer differs.
            assert!((&a - &plain).amax() > 1e-6, "{name}");
        }
    }
}
