//! The model layer: the three-joint PUMA against the six-joint one with its wrist at rest (fixed
//! joints folded vs. moving joints held), payloads against the point-mass gravity torque, and the
//! seeded inertia error.

use crate::common::*;
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::sample;
use nalgebra::{DVector, Matrix3, Vector3};

/// `puma560_3j` folds links 4-6 into link 3 at q4..6 = 0; `puma560` keeps them as moving joints.
/// With the wrist at rest at zero, their inertia, bias and gravity over joints 1-3 must agree:
/// two descriptions of the same arm, folded by the loader in one case and moved by RNEA/CRBA in the other.
#[test]
fn three_joint_puma_is_the_six_joint_one_with_its_wrist_locked() {
    let (p3, p6) = (sample::puma560_3j(), sample::puma560());
    assert_eq!((p3.n(), p3.m(), p3.task_space().dim()), (3, 0, 3));
    assert!((p3.total_mass() - p6.total_mass()).abs() < 1e-12);
    let (mut d3, mut d6) = (Data::<f64>::new(&p3), Data::<f64>::new(&p6));
    for seed in 0..5 {
        let q = pseudo_random(seed, 3, 1.5);
        let qd = pseudo_random(seed + 100, 3, 1.0);
        let x3 = q.clone();
        let x6 = DVector::from_iterator(6, q.iter().copied().chain([0.0; 3]));
        let v6 = DVector::from_iterator(6, qd.iter().copied().chain([0.0; 3]));
        let A3 = dy::inertia(&p3, &mut d3, &x3).clone();
        let A6 = dy::inertia(&p6, &mut d6, &x6).view((0, 0), (3, 3)).into_owned();
        assert!(maxdiff(&A3, &A6) < 1e-12, "A: {}", maxdiff(&A3, &A6));
        let b3 = dy::bias(&p3, &mut d3, &x3, &qd).clone();
        let b6 = dy::bias(&p6, &mut d6, &x6, &v6).rows(0, 3).into_owned();
        assert!((b3 - b6).amax() < 1e-11);
        let p_3 = dy::end_point(&p3, &mut d3, &x3).clone();
        let p_6 = dy::end_point(&p6, &mut d6, &x6).rows(0, 3).into_owned();
        assert!((p_3 - p_6).amax() < 1e-14);
    }
}

/// A point payload at the end frame adds `-m J^T g` to the gravity torque (`J` the position
/// Jacobian of the end point) and `m J^T J` to the inertia: the merged body against the closed form.
#[test]
fn payload_adds_the_point_mass_terms() {
    let model = sample::puma560_3j();
    let mass = 2.5;
    let loaded = model.with_payload(mass, Vector3::zeros(), Matrix3::zeros()).unwrap();
    assert!((loaded.total_mass() - model.total_mass() - mass).abs() < 1e-12);
    let (mut d0, mut d1) = (Data::<f64>::new(&model), Data::<f64>::new(&loaded));
    for seed in 0..4 {
        let q = pseudo_random(seed, 3, 1.2);
        let J = dy::jacobian(&model, &mut d0, &q).clone();
        let g = model.gravity();
        let dg = dy::gravity(&loaded, &mut d1, &q).clone() - dy::gravity(&model, &mut d0, &q).clone();
        let expect = -(J.transpose() * DVector::from_column_slice(g.as_slice())) * mass;
        assert!((&dg - &expect).amax() < 1e-10, "{dg} vs {expect}");
        let dA = dy::inertia(&loaded, &mut d1, &q).clone() - dy::inertia(&model, &mut d0, &q).clone();
        assert!(maxdiff(&dA, &(J.transpose() * &J * mass)) < 1e-10);
    }
    // Bad payloads are refused with the end link named.
    let e = model.with_payload(-1.0, Vector3::zeros(), Matrix3::zeros()).unwrap_err();
    assert!(e.to_string().contains("payload on"), "{e}");
    let e =
        model.with_payload(1.0, Vector3::zeros(), Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 5.0))).unwrap_err();
    assert!(e.to_string().contains("not physically consistent"), "{e}");
}

#[test]
fn inertia_error_is_seeded_and_bounded() {
    let model = sample::puma560();
    let a = model.with_inertia_error(0.1, 7).unwrap();
    let b = model.with_inertia_error(0.1, 7).unwrap();
    let c = model.with_inertia_error(0.1, 8).unwrap();
    assert_eq!(a, b, "same seed, same copy");
    assert_ne!(a, c, "another seed, another copy");
    for (orig, err) in model.bodies().iter().zip(a.bodies()) {
        if orig.mass > 0.0 {
            let r = err.mass / orig.mass;
            assert!((0.9..=1.1).contains(&r), "{r}");
            assert!(((err.inertia_com - orig.inertia_com * r).amax()) < 1e-15);
        }
    }
    assert!(model.with_inertia_error(0.0, 1).unwrap() == model);
    assert!(model.with_inertia_error(1.0, 1).is_err());
    assert!(model.with_inertia_error(f64::NAN, 1).is_err());
}

/// Every number read from a file is checked finite and in range, names are unique, and a
/// misspelled RON field is an error, not a silent default: one case per class, each naming the
/// element and the field.
#[test]
fn bad_model_inputs_are_refused_by_name() {
    use flexarm_model::{Model, ModelError, Sources};
    let (ron, urdf) = sample::shipped_text("bodur_sezer_2link").unwrap();
    let load = |r: &str, u: &str| Model::from_strs(r, u, Sources { ron: "m.ron", urdf: "m.urdf" });
    assert!(load(ron, urdf).is_ok());
    let msg = |r: &str, u: &str| match load(r, u) {
        Ok(_) => panic!("accepted a bad model:\n{r}\n{u}"),
        Err(e) => e.to_string(),
    };
    // A misspelled field (a mistyped `fictitious` used to make the arm silently rigid).
    let e = msg(&ron.replace("fictitious:", "fictitous:"), urdf);
    assert!(e.contains("fictitous"), "{e}");
    // Duplicate joint name.
    let dup = urdf.replacen("name=\"q2\"", "name=\"q1\"", 1);
    assert!(
        matches!(
            load(ron, &dup),
            Err(ModelError::DuplicateName { kind: "joint", .. }) | Err(ModelError::BadJointRole { .. })
        ),
        "{:?}",
        load(ron, &dup).err()
    );
    // Non-finite origin and rpy, huge mass, non-finite end-point offset and gravity.
    let first_origin = urdf.find("<origin xyz=\"").unwrap();
    let nan_xyz = format!("{}<origin xyz=\"NaN{}", &urdf[..first_origin], &urdf[first_origin + 14..]);
    let e = msg(ron, &nan_xyz);
    assert!(e.contains("origin xyz") && e.contains("finite"), "{e}");
    let i = urdf.find("rpy=\"").unwrap();
    let inf_rpy = format!("{}rpy=\"inf{}", &urdf[..i], &urdf[i + 6..]);
    let e = msg(ron, &inf_rpy);
    assert!(e.contains("rpy") && e.contains("finite"), "{e}");
    let i = urdf.find("<mass value=\"").unwrap() + 13;
    let j = urdf[i..].find('"').unwrap() + i;
    let heavy = format!("{}1e308{}", &urdf[..i], &urdf[j..]);
    let e = msg(ron, &heavy);
    assert!(e.contains("mass") && e.contains("1e6"), "{e}");
    let e = msg(&ron.replace("offset: (0.0, 0.0, 0.0)", "offset: (0.0, NaN, 0.0)"), urdf);
    assert!(e.contains("end_point") && e.contains("offset"), "{e}");
    let e = msg(&ron.replace("gravity: (0.0, -9.81, 0.0)", "gravity: (0.0, -inf, 0.0)"), urdf);
    assert!(e.contains("gravity") && e.contains("finite"), "{e}");
    // K_s <= 0 (a zero spring is a free joint, and K_s is divided by).
    let e = msg(&ron.replace("stiffness: 400.0", "stiffness: 0.0"), urdf);
    assert!(e.contains("stiffness") && e.contains("> 0"), "{e}");
    assert!(sample::bodur_sezer_2link().with_stiffness(&[0.0]).is_err());
    // Negative damping (URDF and RON).
    let e = msg(ron, &urdf.replace("damping=\"2.12\"", "damping=\"-2.12\""));
    assert!(e.contains("damping") && e.contains("q1"), "{e}");
    let e = msg(
        &ron.replace(
            "(joint: \"q2\", reflected_inertia: 1.30)",
            "(joint: \"q2\", reflected_inertia: 1.30, damping: Some(NaN))",
        ),
        urdf,
    );
    assert!(e.contains("damping") && e.contains("q2"), "{e}");
}

#[test]
fn messages_say_what_is_allowed() {
    use flexarm_model::{Model, Sources};
    let (ron, urdf) = sample::shipped_text("bodur_sezer_2link").unwrap();
    let load = |r: &str, u: &str| Model::from_strs(r, u, Sources { ron: "m.ron", urdf: "m.urdf" });
    // A file with no links is not a robot (it used to be reported as a link `` closing a loop).
    let e = load(ron, "<robot name=\"empty\"></robot>").unwrap_err().to_string();
    assert!(e.contains("not a robot description"), "{e}");
    // An unknown joint type is reported with the joint's name (the URDF parser gave none).
    let e = load(ron, &urdf.replacen("name=\"q2\" type=\"revolute\"", "name=\"q2\" type=\"revolut\"", 1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("q2") && e.contains("revolut"), "{e}");
    // The triangle-inequality error names its exemption.
    let bad = urdf.replacen(
        "iyy=\"0.010416666666666666\" iyz=\"0\" izz=\"0.010416666666666666\"",
        "iyy=\"0.01\" iyz=\"0\" izz=\"0.5\"",
        1,
    );
    let e = load(ron, &bad).unwrap_err().to_string();
    assert!(e.contains("unchecked_inertia_links"), "{e}");
}
