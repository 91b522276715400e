//! Unit tests of model loading: the shipped models' structure and every bad-input path.

use crate::sample::shipped_text;
use crate::*;

fn load(ron: &str, urdf: &str) -> Result<Model, ModelError> {
    Model::from_strs(ron, urdf, Sources { ron: "test.ron", urdf: "test.urdf" })
}

fn two_link() -> (String, String) {
    let (r, u) = shipped_text("bodur_sezer_2link").unwrap();
    (r.to_string(), u.to_string())
}

#[test]
fn reference_arm_coordinate_order() {
    let m = sample::bodur_sezer_2link();
    assert_eq!((m.n(), m.m()), (2, 1));
    let joints: Vec<&str> = m.bodies().iter().map(|b| b.joint.as_str()).collect();
    assert_eq!(joints, ["q1", "delta1", "q2"], "chain order from the base");
    // Coordinates [q1, q2, delta1] as in eq. (2.1).
    assert_eq!(m.coords().coord_of(BodyIdx(0)), CoordIdx(0));
    assert_eq!(m.coords().coord_of(BodyIdx(1)), CoordIdx(2));
    assert_eq!(m.coords().coord_of(BodyIdx(2)), CoordIdx(1));
    assert_eq!(m.coords().body_of(CoordIdx(2)), BodyIdx(1));
    assert_eq!(m.coords().kind(CoordIdx(2)), CoordKind::Fictitious);
    assert_eq!(m.armature(), &[6.35, 1.30, 0.0]);
    assert_eq!(m.damping(), &[2.12, 0.43], "damping from URDF <dynamics>");
    assert_eq!(m.stiffness(), &[400.0]);
    assert!((m.total_mass() - 20.0).abs() < 1e-12);
    // The fixed tip joint is folded into link 2: end point 0.5 m along its x axis.
    assert_eq!(m.end_point().body, BodyIdx(2));
    assert!((m.end_point().offset - nalgebra::Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
    // Uniform rod: Izz about the COM = m l^2 / 12.
    assert!((m.bodies()[2].inertia_com[(2, 2)] - 10.0 * 0.25 / 12.0).abs() < 1e-15);
}

#[test]
fn shipped_models_load() {
    assert_eq!(sample::planar_3r().nv(), 3);
    let p = sample::puma560();
    assert_eq!((p.n(), p.m()), (6, 0));
    assert!((p.total_mass() - (17.4 + 4.8 + 0.82 + 0.34 + 0.09)).abs() < 1e-12);
    let f = sample::puma560_flex();
    assert_eq!((f.n(), f.m()), (6, 6));
    assert!((f.total_mass() - p.total_mass()).abs() < 1e-12, "split halves the mass");
}

#[test]
fn fixed_joint_merges_inertia() {
    let (ron, urdf) = two_link();
    // Give the tip a 1 kg point mass: link 2 body gets 11 kg, COM moves out.
    let urdf = urdf.replace(
        "<link name=\"tip\"/>",
        "<link name=\"tip\"><inertial><mass value=\"1\"/><inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/></inertial></link>",
    );
    let m = load(&ron, &urdf).unwrap();
    let b = &m.bodies()[2];
    assert!((b.mass - 11.0).abs() < 1e-12);
    let c = (10.0 * 0.25 + 1.0 * 0.5) / 11.0;
    assert!((b.com.x - c).abs() < 1e-12);
    // Parallel axis: 10/12*0.25 + 10 (0.25-c)^2 + 1 (0.5-c)^2.
    let izz = 10.0 * 0.25 / 12.0 + 10.0 * (0.25 - c).powi(2) + (0.5 - c).powi(2);
    assert!((b.inertia_com[(2, 2)] - izz).abs() < 1e-12);
}

#[test]
fn missing_file_names_the_path() {
    let e = Model::from_file("/nonexistent/arm.ron").unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/arm.ron"), "{e}");
}

#[test]
fn malformed_ron_gives_line() {
    let (ron, urdf) = two_link();
    let bad = ron.replace("task_space: PlanarXY,", "task_space: PlanarXY\n    gravity_typo: 3,");
    match load(&bad, &urdf).unwrap_err() {
        ModelError::Ron { line, file, .. } => {
            assert_eq!(file, "test.ron");
            assert!(line > 1);
        }
        e => panic!("wrong error {e}"),
    }
}

#[test]
fn malformed_urdf() {
    let (ron, urdf) = two_link();
    let e = load(&ron, &urdf.replace("</robot>", "")).unwrap_err();
    assert!(matches!(e, ModelError::Urdf { .. }), "{e}");
    assert!(e.to_string().contains("test.urdf"));
}

#[test]
fn unknown_joint_and_link() {
    let (ron, urdf) = two_link();
    let e = load(&ron.replace("joint: \"delta1\"", "joint: \"delta9\""), &urdf).unwrap_err();
    assert!(matches!(e, ModelError::UnknownJoint { ref joint, .. } if joint == "delta9"), "{e}");
    let e = load(&ron.replace("link: \"tip\"", "link: \"tip2\""), &urdf).unwrap_err();
    assert!(matches!(e, ModelError::UnknownLink { ref link, .. } if link == "tip2"), "{e}");
    let e = load(&ron.replace("joint: \"q2\"", "joint: \"tip_joint\""), &urdf).unwrap_err();
    assert!(matches!(e, ModelError::BadJointRole { .. }), "{e}");
}

#[test]
fn branching_and_closed_chains() {
    let (ron, urdf) = two_link();
    let branch = urdf.replace(
        "</robot>",
        "<link name=\"extra\"/><joint name=\"x\" type=\"fixed\"><parent link=\"link1a\"/><child link=\"extra\"/></joint></robot>",
    );
    // A fixed side branch (here a massless frame) folds into the body it hangs on.
    let plain = load(&ron, &urdf).unwrap();
    let folded = load(&ron, &branch).unwrap();
    assert_eq!(plain.bodies(), folded.bodies());
    // A moving side branch is refused naming the link and the joint, unless locked.
    let moving = urdf.replace(
        "</robot>",
        "<link name=\"finger\"><inertial><mass value=\"0.1\"/><inertia ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"1e-4\" iyz=\"0\" izz=\"1e-4\"/></inertial></link><joint name=\"x\" type=\"prismatic\"><parent link=\"link1a\"/><child link=\"finger\"/><axis xyz=\"0 1 0\"/><limit lower=\"0\" upper=\"0.04\" effort=\"1\" velocity=\"1\"/></joint></robot>",
    );
    let e = load(&ron, &moving).unwrap_err();
    assert!(
        matches!(e, ModelError::MovingBranch { ref link, ref joints, .. } if link == "link1a" && joints.contains("`x`")),
        "{e}"
    );
    let locked_ron =
        ron.replacen("ModelDescription(", "ModelDescription(locked: [(joint: \"x\", position: 0.02)], ", 1);
    let m = load(&locked_ron, &moving).unwrap();
    assert!((m.total_mass() - plain.total_mass() - 0.1).abs() < 1e-12, "the finger's mass is folded");
    let outside = ron.replacen("ModelDescription(", "ModelDescription(locked: [(joint: \"x\", position: 0.05)], ", 1);
    assert!(matches!(load(&outside, &moving).unwrap_err(), ModelError::BadLock { ref joint, .. } if joint == "x"));
    // A loop of links disconnected from the root (each with one parent) is a closed chain, not a hang.
    let island = urdf.replace(
        "</robot>",
        "<link name=\"p\"/><link name=\"r\"/><joint name=\"pq\" type=\"fixed\"><parent link=\"p\"/><child link=\"r\"/></joint><joint name=\"qp\" type=\"fixed\"><parent link=\"r\"/><child link=\"p\"/></joint></robot>",
    );
    assert!(matches!(load(&ron, &island).unwrap_err(), ModelError::ClosedChain { .. }));
    let unknown = ron.replacen("ModelDescription(", "ModelDescription(locked: [(joint: \"nope\", position: 0.0)], ", 1);
    assert!(matches!(load(&unknown, &moving).unwrap_err(), ModelError::BadLock { ref joint, .. } if joint == "nope"));
    let closed = urdf.replace(
        "</robot>",
        "<joint name=\"x\" type=\"fixed\"><parent link=\"tip\"/><child link=\"link1b\"/></joint></robot>",
    );
    let e = load(&ron, &closed).unwrap_err();
    assert!(matches!(e, ModelError::ClosedChain { ref link, parents: 2 } if link == "link1b"), "{e}");
}

#[test]
fn unsupported_joint_type() {
    let (ron, urdf) = two_link();
    let e = load(&ron, &urdf.replace("name=\"q2\" type=\"revolute\"", "name=\"q2\" type=\"floating\"")).unwrap_err();
    assert!(matches!(e, ModelError::UnsupportedJoint { ref joint, .. } if joint == "q2"), "{e}");
}

#[test]
fn non_positive_mass() {
    let (ron, urdf) = two_link();
    let e = load(&ron, &urdf.replace("<mass value=\"8.0\"/>", "<mass value=\"-8.0\"/>")).unwrap_err();
    assert!(matches!(e, ModelError::NonPositiveMass { ref link, .. } if link == "link1b"), "{e}");
    let e = load(&ron, &urdf.replace("<mass value=\"8.0\"/>", "<mass value=\"0.0\"/>")).unwrap_err();
    assert!(matches!(e, ModelError::NonPositiveMass { ref link, mass } if link == "link1b" && mass == 0.0), "{e}");
    // Declared massless, it loads.
    let ok = ron.replace("gravity:", "massless_links: [\"link1b\"],\n    gravity:");
    let zero = urdf.replace("<mass value=\"8.0\"/>", "<mass value=\"0.0\"/>");
    assert!(load(&ok, &zero).is_ok());
}

#[test]
fn inconsistent_inertia() {
    let (ron, urdf) = two_link();
    // Link 2's rod: izz = iyy = 0.2083; a negative principal moment:
    let neg = urdf.replacen("ixx=\"0\"", "ixx=\"-0.1\"", 3);
    let e = load(&ron, &neg).unwrap_err();
    assert!(matches!(e, ModelError::InconsistentInertia { .. }), "{e}");
    assert!(e.to_string().contains("negative principal moment"), "{e}");
    // Triangle inequality: ixx = 1 > iyy + izz.
    let tri = urdf.replacen("ixx=\"0\"", "ixx=\"1.0\"", 3);
    let e = load(&ron, &tri).unwrap_err();
    assert!(e.to_string().contains("triangle inequality"), "{e}");
    assert!(e.to_string().contains("link1a"), "the first offending link is named: {e}");
}

#[test]
fn negative_stiffness_and_damping() {
    let (ron, urdf) = two_link();
    let e = load(&ron.replace("stiffness: 400.0", "stiffness: -400.0"), &urdf).unwrap_err();
    assert!(
        matches!(e, ModelError::NegativeStiffness { ref joint, value } if joint == "delta1" && value == -400.0),
        "{e}"
    );
    let e = load(&ron.replace("reflected_inertia: 6.35", "reflected_inertia: -1.0"), &urdf).unwrap_err();
    assert!(matches!(e, ModelError::NegativeParameter { field: "reflected_inertia", .. }), "{e}");
    let m = sample::bodur_sezer_2link();
    assert!(matches!(m.with_stiffness(&[-1.0]), Err(ModelError::NegativeStiffness { .. })));
    assert_eq!(m.with_stiffness(&[1e6]).unwrap().stiffness(), &[1e6]);
}

#[test]
fn degenerate_axis() {
    let (ron, urdf) = two_link();
    let e = load(&ron, &urdf.replacen("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>", 1)).unwrap_err();
    assert!(matches!(e, ModelError::BadAxis { ref joint, .. } if joint == "q1"), "{e}");
}

#[test]
fn generated_chains() {
    for (n, m) in [(2, 1), (3, 3), (5, 3), (6, 6), (6, 0), (2, 0)] {
        let model = generate::chain(n, m).unwrap();
        assert_eq!((model.n(), model.m()), (n, m));
        assert_eq!(model.task_space().dim(), n);
    }
    assert!(generate::chain(4, 1).is_err());
    assert!(generate::chain(3, 4).is_err());
}

/// Published descriptions' tool extensions load, ignored and named in the summary: attributes
/// of an undeclared `drake:` prefix (as a UR e-series description has on its `<limit>`s), a
/// `<drake:...>` element, `<gazebo>`, `<mujoco>` and `<transmission>` blocks; the model equals the
/// one without them. A declared prefix is kept and not reported; a really malformed file is still
/// refused.
#[test]
fn urdf_tool_extensions_are_ignored_and_named() {
    let (ron, urdf) = two_link();
    let plain = load(&ron, &urdf).unwrap();
    assert!(plain.urdf_ignored().is_empty());
    let first_limit = urdf.find("<dynamics").expect("the arm has joint dynamics");
    let mut ext = urdf.clone();
    ext.insert_str(first_limit + "<dynamics".len(), r#" drake:acceleration="2.5""#);
    let ext = ext.replacen(
        "</robot>",
        r#"<gazebo reference="link1"><material>Gazebo/Blue</material><self_collide>false</self_collide></gazebo>
<mujoco><compiler meshdir="meshes" balanceinertia="true"/></mujoco>
<transmission name="t1"><type>transmission_interface/SimpleTransmission</type></transmission>
<drake:collision_filter_group name="g"><drake:member link="link1"/></drake:collision_filter_group>
<!-- a comment with <gazebo> in it, left alone -->
</robot>"#,
        1,
    );
    assert!(ext.contains("drake:acceleration"));
    let raw = urdf_rs::read_from_string(&ext);
    assert!(raw.is_err(), "the parser alone refuses the unbound prefix");
    let m = load(&ron, &ext).unwrap();
    assert_eq!(m.bodies(), plain.bodies());
    assert_eq!(m.damping(), plain.damping());
    assert_eq!(
        m.urdf_ignored(),
        [
            "attribute drake:acceleration (1)",
            "element <drake:collision_filter_group> (1)",
            "element <gazebo> (1)",
            "element <mujoco> (1)",
            "element <transmission> (1)",
        ]
    );
    assert!(m.summary().contains("ignored in the URDF (not used by flexarm): attribute drake:acceleration (1)"));
    // A declared prefix: kept for the parser (which accepts it), not reported.
    let declared = ext.replacen("<robot ", r#"<robot xmlns:drake="http://drake.mit.edu" "#, 1);
    assert!(declared.contains("xmlns:drake"));
    let d = load(&ron, &declared).unwrap();
    assert!(d.urdf_ignored().iter().all(|s| !s.contains("drake")), "{:?}", d.urdf_ignored());
    // Really malformed: still refused, naming the file.
    let broken = urdf.replacen("</robot>", "<link name=\"x\"></robot>", 1);
    let e = load(&ron, &broken).unwrap_err().to_string();
    assert!(e.contains("test.urdf"), "{e}");
    // The stripper leaves a file without extensions byte for byte.
    assert_eq!(crate::extensions::strip(&urdf).0, urdf);
}
