//! The model layer: the three-joint PUMA against the six-joint one with its wrist at rest (fixed
//! joints folded vs. moving joints held), payloads against the point-mass gravity torque, and the
//! seeded inertia error.

use crate::common::*;
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::{Model, sample};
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

/// A declared inertia error scales each body's mass and inertia by its own factor, exactly.
#[test]
fn declared_inertia_scales_scale_each_body() {
    let model = sample::puma560_3j();
    let k = [1.1, 0.9, 1.1];
    let s = model.with_inertia_scales(&k).unwrap();
    for ((o, e), k) in model.bodies().iter().zip(s.bodies()).zip(k) {
        assert_eq!(e.mass, o.mass * k);
        assert_eq!(e.inertia_com, o.inertia_com * k);
        assert_eq!(e.com, o.com);
    }
    // Scaling every body by the same factor scales the links' part of the inertia matrix (not the
    // motors' reflected inertia, the armature) and the gravity torque by it.
    let u = model.with_inertia_scales(&[1.3; 3]).unwrap();
    let (mut d0, mut d1) = (Data::<f64>::new(&model), Data::<f64>::new(&u));
    let x = DVector::from_vec(vec![0.3, 0.9, 2.4]);
    let arm = nalgebra::DMatrix::from_diagonal(&DVector::from_column_slice(model.armature()));
    let (A0, A1) = (dy::inertia(&model, &mut d0, &x).clone() - &arm, dy::inertia(&u, &mut d1, &x).clone() - &arm);
    assert!(maxdiff(&(A0 * 1.3), &A1) < 1e-12);
    let (g0, g1) = (dy::gravity(&model, &mut d0, &x).clone(), dy::gravity(&u, &mut d1, &x).clone());
    assert!((g0 * 1.3 - g1).amax() < 1e-12);
    assert!(model.with_inertia_scales(&[1.0, 1.0]).is_err());
    assert!(model.with_inertia_scales(&[1.0, -1.0, 1.0]).is_err());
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

fn ros_style(locked: &str) -> Result<Model, flexarm_model::ModelError> {
    let ron = format!(
        r#"ModelDescription(name: "rosarm", urdf: "rosarm.urdf", end_point: (link: "ee_link"), task_space: Position,
            gravity: (0.0, 0.0, -9.81), locked: [{locked}])"#
    );
    Model::from_strs(&ron, &ros_style_urdf(), flexarm_model::Sources { ron: "rosarm.ron", urdf: "rosarm.urdf" })
}

/// The chain is found in the tree: three coordinates; the fixed camera and frames and the locked
/// gripper are folded (the moving mass is every link's but the fixed base's); the mimic finger on
/// the locked branch is accepted; unlocked fingers are refused with a message naming them.
#[test]
fn a_ros_style_tree_loads_its_chain() {
    let e = ros_style("").unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, flexarm_model::ModelError::MovingBranch { .. }), "{msg}");
    assert!(msg.contains("finger_joint1") && msg.contains("locked"), "{msg}");
    let m = ros_style(r#"(joint: "finger_joint1", position: 0.01), (joint: "finger_joint2", position: 0.01)"#).unwrap();
    assert_eq!(m.n(), 3);
    let names: Vec<&str> = m.bodies().iter().map(|b| b.joint.as_str()).collect();
    assert_eq!(names, ["shoulder", "elbow", "wrist"]);
    // Moving mass: links 1-3, the camera and the fingers (the base and world are fixed to the ground).
    assert!((m.total_mass() - (3.0 + 2.0 + 1.0 + 0.3 + 0.05 + 0.05)).abs() < 1e-12, "{}", m.total_mass());
}

/// Locking a finger at two positions changes the hand's folded inertia by the parallel-axis
/// amount of the finger's mass moved by the difference (closed form).
#[test]
fn locking_a_finger_moves_its_mass_by_the_parallel_axis_amount() {
    let lock = |p: f64| {
        ros_style(&format!(r#"(joint: "finger_joint1", position: {p}), (joint: "finger_joint2", position: 0.0)"#))
            .unwrap()
    };
    let (a, b) = (lock(0.0), lock(0.04));
    let (ba, bb) = (&a.bodies()[2], &b.bodies()[2]);
    // Inertia about the body origin: I_c + m (|c|^2 I - c c^T).
    let about_origin = |body: &flexarm_model::Body| {
        body.inertia_com
            + (nalgebra::Matrix3::identity() * body.com.norm_squared() - body.com * body.com.transpose()) * body.mass
    };
    // The finger's centre in link3's frame: tool0 at x = 0.1, the finger joint 0.02 further, its COM 0.01 further, and y = position.
    let m_f = 0.05;
    let r = |y: f64| nalgebra::Vector3::new(0.13, y, 0.0);
    let pa = |r: nalgebra::Vector3<f64>| (nalgebra::Matrix3::identity() * r.norm_squared() - r * r.transpose()) * m_f;
    let expect = pa(r(0.04)) - pa(r(0.0));
    let got = about_origin(bb) - about_origin(ba);
    assert!((got - expect).abs().max() < 1e-12, "got {got}, expected {expect}");
    assert!((ba.mass - bb.mass).abs() < 1e-15);
}

/// Bad locks and a mimic joint on the chain are refused, each naming the joint.
#[test]
fn bad_locks_and_a_mimic_on_the_chain_are_refused() {
    use flexarm_model::ModelError;
    let f2 = r#"(joint: "finger_joint2", position: 0.0)"#;
    let e = ros_style(&format!(r#"(joint: "finger_joint1", position: 0.5), {f2}"#)).unwrap_err();
    assert!(matches!(e, ModelError::BadLock { ref joint, .. } if joint == "finger_joint1"), "{e}");
    let e = ros_style(&format!(r#"(joint: "no_such", position: 0.0), {f2}"#)).unwrap_err();
    assert!(matches!(e, ModelError::BadLock { ref joint, .. } if joint == "no_such"), "{e}");
    let e = ros_style(&format!(r#"(joint: "camera_joint", position: 0.0), {f2}"#)).unwrap_err();
    assert!(matches!(e, ModelError::BadLock { ref joint, .. } if joint == "camera_joint"), "{e}");
    // The end point on a finger puts the mimic finger on the chain.
    let ron = r#"ModelDescription(name: "rosarm", urdf: "rosarm.urdf", end_point: (link: "finger2"), task_space: Position,
        gravity: (0.0, 0.0, -9.81), locked: [(joint: "finger_joint1", position: 0.0)])"#;
    let e =
        Model::from_strs(ron, &ros_style_urdf(), flexarm_model::Sources { ron: "r.ron", urdf: "r.urdf" }).unwrap_err();
    assert!(matches!(e, ModelError::MimicOnChain { ref joint } if joint == "finger_joint2"), "{e}");
    // A frozen wrist on the chain removes its coordinate.
    let m = ros_style(&format!(r#"(joint: "finger_joint1", position: 0.0), {f2}, (joint: "wrist", position: 0.3)"#))
        .unwrap();
    assert_eq!(m.n(), 2);
}

/// The ROS-style tree with the fingers locked at 0.01 and 0.03 m, and the same arm written by hand
/// as a serial chain of three bodies whose single `<inertial>` each is the test's own sum of the
/// links rigidly attached (parallel-axis theorem, computed here): the inertia matrix, gravity,
/// bias and end point agree to 1e-12 on random states.
#[test]
fn a_ros_style_tree_matches_a_hand_built_serial_arm() {
    let tree =
        ros_style(r#"(joint: "finger_joint1", position: 0.01), (joint: "finger_joint2", position: 0.03)"#).unwrap();
    // (mass, centre in the body frame, diagonal inertia about the centre), all inertial rpy = 0.
    type Part = (f64, Vector3<f64>, Vector3<f64>);
    let lump = |parts: &[Part]| {
        let m: f64 = parts.iter().map(|p| p.0).sum();
        let c = parts.iter().map(|p| p.1 * p.0).sum::<Vector3<f64>>() / m;
        let mut i = Matrix3::zeros();
        for (mi, ci, di) in parts {
            let r = ci - c;
            i += Matrix3::from_diagonal(di) + (Matrix3::identity() * r.norm_squared() - r * r.transpose()) * *mi;
        }
        (m, c, i)
    };
    let link = Vector3::new(0.002, 0.01, 0.01);
    let b1 = lump(&[(3.0, Vector3::new(0.15, 0.0, 0.0), link)]);
    let b2 =
        lump(&[(2.0, Vector3::new(0.12, 0.0, 0.0), link), (0.3, Vector3::new(0.1, 0.05, 0.02), Vector3::repeat(1e-4))]);
    let b3 = lump(&[
        (1.0, Vector3::new(0.05, 0.0, 0.0), link),
        (0.05, Vector3::new(0.13, 0.01, 0.0), Vector3::repeat(1e-5)),
        (0.05, Vector3::new(0.13, -0.03, 0.0), Vector3::repeat(1e-5)),
    ]);
    let inertial = |(m, c, i): (f64, Vector3<f64>, Matrix3<f64>)| {
        format!(
            r#"<inertial><origin xyz="{:e} {:e} {:e}"/><mass value="{m:e}"/><inertia ixx="{:e}" ixy="{:e}" ixz="{:e}" iyy="{:e}" iyz="{:e}" izz="{:e}"/></inertial>"#,
            c.x,
            c.y,
            c.z,
            i[(0, 0)],
            i[(0, 1)],
            i[(0, 2)],
            i[(1, 1)],
            i[(1, 2)],
            i[(2, 2)]
        )
    };
    let serial = format!(
        r#"<robot name="serial">
  <link name="base_link"/>
  <joint name="shoulder" type="revolute"><parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="link1">{}</link>
  <joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0.3 0 0" rpy="1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="link2">{}</link>
  <joint name="wrist" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0.25 0 0"/><axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="5" velocity="1"/></joint>
  <link name="link3">{}</link>
</robot>"#,
        inertial(b1),
        inertial(b2),
        inertial(b3)
    );
    let ron = r#"ModelDescription(name: "serial", urdf: "s.urdf", end_point: (link: "link3", offset: (0.12, 0.0, 0.0)),
        task_space: Position, gravity: (0.0, 0.0, -9.81))"#;
    let hand = Model::from_strs(ron, &serial, flexarm_model::Sources { ron: "s.ron", urdf: "s.urdf" }).unwrap();
    assert!((tree.total_mass() - hand.total_mass()).abs() < 1e-12);
    let (mut dt, mut dh) = (Data::<f64>::new(&tree), Data::<f64>::new(&hand));
    for seed in 0..6 {
        let x = pseudo_random(seed, 3, 2.0);
        let v = pseudo_random(seed + 50, 3, 1.5);
        let At = dy::inertia(&tree, &mut dt, &x).clone();
        let Ah = dy::inertia(&hand, &mut dh, &x).clone();
        assert!(maxdiff(&At, &Ah) < 1e-12, "M: {}", maxdiff(&At, &Ah));
        let gt = dy::gravity(&tree, &mut dt, &x).clone();
        assert!((gt - dy::gravity(&hand, &mut dh, &x)).amax() < 1e-12);
        let bt = dy::bias(&tree, &mut dt, &x, &v).clone();
        assert!((bt - dy::bias(&hand, &mut dh, &x, &v)).amax() < 1e-12);
        // The tree's world joint lifts the base by 0.1 m.
        let pt = dy::end_point(&tree, &mut dt, &x).clone();
        let ph = dy::end_point(&hand, &mut dh, &x).clone() + DVector::from_vec(vec![0.0, 0.0, 0.1]);
        assert!((pt - ph).amax() < 1e-12);
    }
}

/// The model summary lists every folded link with the body it went to, the folded mass per body,
/// and the locks (side branch or chain); the folded masses add up to the bodies' masses.
#[test]
fn the_model_summary_lists_what_was_folded_and_locked() {
    let m = ros_style(
        r#"(joint: "finger_joint1", position: 0.01), (joint: "finger_joint2", position: 0.03), (joint: "wrist", position: 0.2)"#,
    )
    .unwrap();
    let s = m.summary();
    println!("{s}");
    for want in [
        "camera_link",
        "finger1",
        "tool0",
        "ee_link",
        "(fixed base)",
        "locked joint `finger_joint1` at 0.01 (on a side branch)",
        "locked joint `wrist` at 0.2 (on the chain: its coordinate removed)",
    ] {
        assert!(s.contains(want), "summary lacks {want:?}:\n{s}");
    }
    let onto = |link: &str| m.folded().iter().find(|f| f.link == link).unwrap().onto.clone();
    assert_eq!(onto("camera_link").as_deref(), Some("link2"));
    // With the wrist locked, link3 and the fingers fold into link2's body.
    assert_eq!(onto("link3").as_deref(), Some("link2"));
    assert_eq!(onto("finger2").as_deref(), Some("link2"));
    assert_eq!(onto("base_link"), None);
    let f2 = m.folded().iter().find(|f| f.link == "finger2").unwrap();
    assert!(f2.side_branch && f2.behind_lock);
    for b in m.bodies() {
        let folded: f64 =
            m.folded().iter().filter(|f| f.onto.as_deref() == Some(b.link.as_str())).map(|f| f.mass).sum();
        let own = if b.link == "link1" { 3.0 } else { 2.0 };
        assert!((b.mass - own - folded).abs() < 1e-12, "{}: {} != {own} + {folded}", b.link, b.mass);
    }
    assert!((m.bodies()[1].mass - (2.0 + 0.3 + 1.0 + 0.1)).abs() < 1e-12);
}

/// The end point below a gripper's leading finger joint: its mimicking twin would have to move
/// with a coordinate while held rigid; refused naming both (locking the leader makes it load).
/// Two roots and an end-point link that is not in the tree are refused naming the links.
#[test]
fn an_end_point_below_a_finger_two_roots_and_a_missing_end_link_are_refused() {
    use flexarm_model::{ModelError, Sources};
    let src = Sources { ron: "r.ron", urdf: "r.urdf" };
    let ron = |end: &str, locked: &str| {
        format!(
            r#"ModelDescription(name: "rosarm", urdf: "r.urdf", end_point: (link: "{end}"), task_space: Position,
            gravity: (0.0, 0.0, -9.81), locked: [{locked}])"#
        )
    };
    for locked in ["", r#"(joint: "finger_joint2", position: 0.0)"#] {
        let e = Model::from_strs(&ron("finger1", locked), &ros_style_urdf(), src).unwrap_err();
        assert!(
            matches!(e, ModelError::MimicOfChainJoint { ref joint, ref leader } if joint == "finger_joint2" && leader == "finger_joint1"),
            "{e}"
        );
        assert!(e.to_string().contains("end point"), "{e}");
    }
    let both = r#"(joint: "finger_joint1", position: 0.02), (joint: "finger_joint2", position: 0.02)"#;
    let m = Model::from_strs(&ron("finger1", both), &ros_style_urdf(), src).unwrap();
    assert_eq!(m.n(), 3, "with the leader locked the finger is a rigid part of the hand");
    let e = Model::from_strs(&ron("gripper_pad", both), &ros_style_urdf(), src).unwrap_err();
    assert!(matches!(e, ModelError::UnknownLink { ref link, .. } if link == "gripper_pad"), "{e}");
    let two_roots = ros_style_urdf().replace("</robot>", r#"<link name="table"/></robot>"#);
    let e = Model::from_strs(&ron("ee_link", both), &two_roots, src).unwrap_err();
    assert!(matches!(e, ModelError::MultipleRoots { count: 2, .. }), "{e}");
    assert!(e.to_string().contains("table") && e.to_string().contains("world"), "{e}");
}
