//! Oracles from outside the project: flexarm's inertia matrix, RNEA, bias, gravity and forward
//! dynamics against dynibo (an independent Rust rigid-body library) loading the same URDF, on
//! every shipped model and on seeded random spatial chains with tilted axes, prismatic joints,
//! fixed joints, rotated joint origins, inertial frames with non-zero `rpy` and `xyz` and full
//! inertia tensors. dynibo has no springs, damping or armature: those enter the comparison as the
//! generalised forces they are (`[tau; -K_s delta - K_d delta_dot] - B v`) and as `diag(armature)`
//! on the inertia, so the rigid-body part of flexarm is checked entirely by dynibo's code.

use crate::{self as dy, Data};
use flexarm_model::fixtures::*;
use flexarm_model::{Model, Sources};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use std::fmt::Write as _;
use std::path::PathBuf;

/// dynibo's gravity: (0, 0, -9.80665) in the base frame.
const G: &str = "gravity: (0.0, 0.0, -9.80665)";

fn with_dynibo_gravity(ron: &str) -> String {
    let i = ron.find("gravity:").expect("the description states gravity");
    let j = i + ron[i..].find(')').unwrap() + 1;
    format!("{}{G}{}", &ron[..i], &ron[j..])
}

/// dynibo loading `text` (it reads files only): written to a file of this process, loaded, removed.
fn dynibo_robot(name: &str, text: &str) -> Result<dynibo::Robot, String> {
    let p = std::env::temp_dir().join(format!("flexarm-oracle-{}-{name}.urdf", std::process::id()));
    std::fs::write(&p, text).unwrap();
    let robot = dynibo::Robot::from_urdf(&p).map_err(|e| e.to_string());
    std::fs::remove_file(&p).unwrap();
    robot
}

/// Compares flexarm and dynibo on `states` random states; returns the largest relative differences.
fn compare(name: &str, ron: &str, urdf: &str, states: u64) -> [f64; 5] {
    let ron = with_dynibo_gravity(ron);
    let model = Model::from_strs(&ron, urdf, Sources { ron: "oracle.ron", urdf: "oracle.urdf" })
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut rb = dynibo_robot(name, urdf).unwrap_or_else(|e| panic!("{name}: dynibo: {e}"));
    let nv = model.nv();
    assert_eq!(rb.generalized_count(), nv, "{name}: same number of moving joints");
    // dynibo DOF d <-> flexarm coordinate, by joint name.
    let perm: Vec<usize> = (0..nv)
        .map(|d| {
            let joint = rb.joint_name(d).unwrap().to_string();
            let body = model.body_by_joint(&joint).unwrap_or_else(|| panic!("{name}: joint {joint}"));
            model.coords().coord_of(body).0
        })
        .collect();
    let to_dy = |v: &DVector<f64>| perm.iter().map(|&c| v[c]).collect::<Vec<f64>>();
    let from_dy = |v: &[f64]| {
        let mut out = DVector::zeros(nv);
        for (d, &c) in perm.iter().enumerate() {
            out[c] = v[d];
        }
        out
    };
    let (n, m) = (model.n(), model.m());
    let arm = DVector::from_column_slice(model.armature());
    let mut data = Data::<f64>::new(&model);
    let mut worst = [0.0f64; 5];
    let rel = |a: &DVector<f64>, b: &DVector<f64>| (a - b).amax() / (1.0 + b.amax());
    for seed in 0..states {
        let x = pseudo_random(seed, nv, 1.2);
        let v = pseudo_random(seed + 1000, nv, 1.5);
        let a = pseudo_random(seed + 2000, nv, 2.0);
        let (q, qd, qdd) = (to_dy(&x), to_dy(&v), to_dy(&a));
        // Inertia.
        let mut mm = vec![0.0; nv * nv];
        rb.mass_matrix(&q, &mut mm).unwrap();
        let A = dy::inertia(&model, &mut data, &x).clone() - DMatrix::from_diagonal(&arm);
        let mut dM: f64 = 0.0;
        for r in 0..nv {
            for c in 0..nv {
                dM = dM.max((A[(perm[r], perm[c])] - mm[r + c * nv]).abs());
            }
        }
        worst[0] = worst[0].max(dM / (1.0 + A.amax()));
        // Gravity.
        let mut g = vec![0.0; nv];
        rb.gravity(&q, &[], &mut g).unwrap();
        worst[1] = worst[1].max(rel(dy::gravity(&model, &mut data, &x), &from_dy(&g)));
        // Bias = velocity products + gravity.
        let mut c = vec![0.0; nv];
        rb.velocity_product_forces(&q, &qd, &mut c).unwrap();
        let bias_dy = from_dy(&c) + from_dy(&g);
        worst[2] = worst[2].max(rel(dy::bias(&model, &mut data, &x, &v), &bias_dy));
        // RNEA (flexarm's includes armature * a).
        let mut tau = vec![0.0; nv];
        rb.inverse_dynamics(&q, &qd, &qdd, &[], &mut tau).unwrap();
        let ours = dy::rnea(&model, &mut data, &x, &v, &a).clone() - arm.component_mul(&a);
        worst[3] = worst[3].max(rel(&ours, &from_dy(&tau)));
        // Forward dynamics with springs, damping and armature moved into the generalised forces:
        // dynibo's M xdd = F - C with F = [tau_q; -K_s delta - K_d delta_dot] - B v - armature * xdd.
        let tau_q = pseudo_random(seed + 3000, n, 20.0);
        let xdd = dy::forward_dynamics(&model, &mut data, &x, &v, &tau_q).clone();
        let mut F = DVector::zeros(nv);
        for i in 0..n {
            F[i] = tau_q[i] - model.damping()[i] * v[i];
        }
        for k in 0..m {
            F[n + k] = -model.stiffness()[k] * x[n + k] - model.spring_damping()[k] * v[n + k];
        }
        F -= arm.component_mul(&xdd);
        let mut acc = vec![0.0; nv];
        rb.forward_dynamics(&q, &qd, &to_dy(&F), &[], &mut acc).unwrap();
        worst[4] = worst[4].max(rel(&xdd, &from_dy(&acc)));
    }
    worst
}

fn check(name: &str, ron: &str, urdf: &str) {
    let w = compare(name, ron, urdf, 8);
    println!(
        "{name}: max rel. diff M {:.1e}, g {:.1e}, bias {:.1e}, RNEA {:.1e}, FD {:.1e}",
        w[0], w[1], w[2], w[3], w[4]
    );
    for (what, d) in ["M", "gravity", "bias", "RNEA", "forward dynamics"].iter().zip(w) {
        assert!(d < 1e-10, "{name}: {what} differs from dynibo by {d:e}");
    }
}

#[test]
fn shipped_models_agree_with_dynibo() {
    for name in ["bodur_sezer_2link", "planar_3r", "puma560", "puma560_3j", "puma560_flex"] {
        let (ron, urdf) = flexarm_model::sample::shipped_text(name).unwrap();
        check(name, ron, urdf);
    }
}

/// A seeded random spatial chain: revolute, prismatic and fixed joints with tilted axes, rotated
/// origins, inertial frames with `rpy` and `xyz`, full inertia tensors; one joint fictitious.
fn random_chain(seed: u64, links: usize) -> (String, String) {
    let mut s = flexarm_numeric::rng::XorShift64::new(seed);
    let mut u = move || s.unit();
    let mut urdf = String::from("<robot name=\"rand\">\n  <link name=\"l0\"/>\n");
    let mut fictitious = String::new();
    let mut actuators = Vec::new();
    for i in 1..=links {
        let kind = if i == 3 {
            "fixed"
        } else if i == 2 {
            "prismatic"
        } else {
            "revolute"
        };
        let axis = Vector3::new(u() - 0.5, u() - 0.5, u() + 0.2).normalize();
        let _ = writeln!(
            urdf,
            "  <joint name=\"j{i}\" type=\"{kind}\"><parent link=\"l{}\"/><child link=\"l{i}\"/><origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/><axis xyz=\"{} {} {}\"/></joint>",
            i - 1,
            0.3 * (u() - 0.5),
            0.3 * (u() - 0.5),
            0.1 + 0.3 * u(),
            2.0 * (u() - 0.5),
            2.0 * (u() - 0.5),
            2.0 * (u() - 0.5),
            axis.x,
            axis.y,
            axis.z
        );
        // A physically valid tensor with principal moments (a, b, c), rotated by a random R.
        let (a, b) = (0.01 + 0.04 * u(), 0.01 + 0.04 * u());
        let c = (a - b).abs() + 0.9 * u() * (a + b - (a - b).abs()) + 1e-4;
        let R = Rotation3::from_euler_angles(3.0 * u(), 3.0 * u(), 3.0 * u()).into_inner();
        let I: Matrix3<f64> = R * Matrix3::from_diagonal(&Vector3::new(a, b, c)) * R.transpose();
        let _ = writeln!(
            urdf,
            "  <link name=\"l{i}\"><inertial><origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/><mass value=\"{}\"/><inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/></inertial></link>",
            0.2 * (u() - 0.5),
            0.2 * (u() - 0.5),
            0.2 * u(),
            2.0 * (u() - 0.5),
            2.0 * (u() - 0.5),
            2.0 * (u() - 0.5),
            0.5 + 2.5 * u(),
            I[(0, 0)],
            I[(0, 1)],
            I[(0, 2)],
            I[(1, 1)],
            I[(1, 2)],
            I[(2, 2)]
        );
        if kind == "fixed" {
            continue;
        }
        if i == 4 {
            fictitious = format!("(joint: \"j{i}\", stiffness: {}, damping: {})", 100.0 + 400.0 * u(), u());
        } else {
            actuators.push(format!(
                "(joint: \"j{i}\", reflected_inertia: {}, damping: Some({}))",
                0.3 * u(),
                0.5 * u()
            ));
        }
    }
    urdf.push_str("</robot>\n");
    let ron = format!(
        "ModelDescription(name: \"rand\", urdf: \"rand.urdf\", fictitious: [{fictitious}], actuators: [{}], end_point: (link: \"l{links}\", offset: (0.1, 0.0, 0.0)), task_space: Position, gravity: (0.0, -9.81, 0.0))",
        actuators.join(", ")
    );
    (ron, urdf)
}

#[test]
fn random_spatial_chains_agree_with_dynibo() {
    // 4 to 7 links (CRBA carries its entries frame by frame), then 10 to 14 (from
    // `CRBA_WORLD_FROM` bodies on, base-frame products).
    for seed in 0..17 {
        let links = if seed < 12 { 4 + (seed as usize % 4) } else { seed as usize - 2 };
        let (ron, urdf) = random_chain(seed, links);
        check(&format!("random_chain_{seed} ({links} links)"), &ron, &urdf);
    }
}

/// CRBA's two forms of the entries above the diagonal, carried frame by frame and as base-frame
/// products (chosen at `Data::new` by `CRBA_WORLD_FROM`), agree to 1e-14 on every shipped model
/// and on random chains of 5 to 14 links with prismatic joints and tilted axes, at seeded states.
/// The diagonal is the same computation in both.
#[test]
fn crba_forms_agree() {
    let mut models: Vec<(String, Model)> = Vec::new();
    for name in ["bodur_sezer_2link", "planar_3r", "puma560", "puma560_3j", "puma560_flex"] {
        let (ron, urdf) = flexarm_model::sample::shipped_text(name).unwrap();
        models.push((name.into(), Model::from_strs(ron, urdf, Sources { ron: name, urdf: name }).unwrap()));
    }
    for links in [5, 9, 14] {
        let (ron, urdf) = random_chain(40 + links as u64, links);
        models.push((
            format!("random chain of {links} links"),
            Model::from_strs(&ron, &urdf, Sources { ron: "r", urdf: "r" }).unwrap(),
        ));
    }
    let mut s = flexarm_numeric::rng::Lcg64::from_state(0x0bad_5eed);
    let mut next = move || (s.unit() - 0.5) * 3.0;
    let mut world_seen = 0;
    for (name, model) in &models {
        let mut chosen = Data::<f64>::new(model);
        assert_eq!(chosen.crba_world, chosen.bodies.len() >= crate::CRBA_WORLD_FROM, "{name}");
        world_seen += usize::from(chosen.crba_world);
        let mut other = chosen.clone();
        other.crba_world = !chosen.crba_world;
        for _ in 0..10 {
            let x = DVector::from_fn(model.nv(), |_, _| next());
            let a = dy::inertia(model, &mut chosen, &x).clone();
            let b = dy::inertia(model, &mut other, &x).clone();
            let d = (&a - &b).amax() / (1.0 + b.amax());
            assert!(d < 1e-14, "{name}: the CRBA forms differ by {d:e}");
            assert_eq!(a, a.transpose(), "{name}: symmetric");
        }
    }
    assert!(world_seen >= 2, "the base-frame form went untested");
}

/// The oracle can fail: an inertial `rpy` that flexarm ignored would show. Zeroing every inertial
/// `rpy` in the URDF given to flexarm only (dynibo keeps the original) changes M visibly.
#[test]
fn the_oracle_sees_an_ignored_inertial_rotation() {
    let (ron, urdf) = random_chain(3, 5);
    let ron = with_dynibo_gravity(&ron);
    let mut tampered = String::new();
    for line in urdf.lines() {
        if let Some(i) = line.find("<inertial><origin") {
            let j = line[i..].find("rpy=\"").unwrap() + i + 5;
            let k = line[j..].find('"').unwrap() + j;
            tampered.push_str(&line[..j]);
            tampered.push_str("0 0 0");
            tampered.push_str(&line[k..]);
        } else {
            tampered.push_str(line);
        }
        tampered.push('\n');
    }
    assert_ne!(tampered, urdf);
    let model = Model::from_strs(&ron, &tampered, Sources { ron: "t.ron", urdf: "t.urdf" }).unwrap();
    let mut rb = dynibo_robot("tampered_reference", &urdf).unwrap();
    let nv = model.nv();
    let x = pseudo_random(1, nv, 1.0);
    let perm: Vec<usize> =
        (0..nv).map(|d| model.coords().coord_of(model.body_by_joint(rb.joint_name(d).unwrap()).unwrap()).0).collect();
    let q: Vec<f64> = perm.iter().map(|&c| x[c]).collect();
    let mut mm = vec![0.0; nv * nv];
    rb.mass_matrix(&q, &mut mm).unwrap();
    let arm = DVector::from_column_slice(model.armature());
    let A = dy::inertia(&model, &mut Data::<f64>::new(&model), &x).clone() - DMatrix::from_diagonal(&arm);
    let d = (0..nv)
        .flat_map(|r| (0..nv).map(move |c| (r, c)))
        .map(|(r, c)| (A[(perm[r], perm[c])] - mm[r + c * nv]).abs())
        .fold(0.0, f64::max);
    assert!(d > 1e-4, "a dropped inertial rotation must change M visibly: {d:e}");
}

/// The ROS-style tree (world link, base frame, camera, tool frames, a two-finger gripper) loaded by
/// dynibo as the whole tree, fingers as moving joints held at the positions flexarm locks them at
/// with zero rate and acceleration: the chain block of dynibo's inertia, its gravity, bias and
/// inverse dynamics on the chain joints equal flexarm's folded chain, and flexarm's forward
/// dynamics solves dynibo's chain block (the fingers held by their constraint forces). dynibo
/// cannot load a `<mimic>`, so it reads the file without that element.
#[test]
fn a_ros_style_tree_agrees_with_dynibo_loading_the_whole_tree() {
    let ron = format!(
        r#"ModelDescription(name: "rosarm", urdf: "rosarm.urdf", end_point: (link: "ee_link"), task_space: Position,
            {G}, locked: [(joint: "finger_joint1", position: 0.01), (joint: "finger_joint2", position: 0.03)])"#
    );
    let urdf = ros_style_urdf();
    assert!(urdf.contains("<mimic"), "the tree has a mimic joint for dynibo to be spared");
    let model = Model::from_strs(&ron, &urdf, Sources { ron: "rosarm.ron", urdf: "rosarm.urdf" }).unwrap();
    let w = held_tree_agreement(&model, &urdf, "rosarm_tree", 8);
    println!(
        "rosarm tree vs dynibo: max rel. diff M {:.1e}, g {:.1e}, bias {:.1e}, RNEA {:.1e}, FD {:.1e}",
        w[0], w[1], w[2], w[3], w[4]
    );
    for (what, d) in ["M", "gravity", "bias", "RNEA", "forward dynamics"].iter().zip(w) {
        assert!(d < 1e-10, "the tree's {what} differs from dynibo by {d:e}");
    }
}

/// The public descriptions of common arms, as their ROS packages publish them (the copies in
/// example-robot-data, which `.ci/run` fetches from PyPI and names in `FLEXARM_PUBLIC_URDFS`):
/// each loads with the RON a user would write (end point, the gripper locked), and its chain
/// agrees with dynibo loading the whole file with the locked joints held.
const PUBLIC_ARMS: &[(&str, &str, &str, &str)] = &[
    // (name, file under robots/, end-point link, locked)
    ("UR3", "ur_description/urdf/ur3_robot.urdf", "tool0", ""),
    ("UR5", "ur_description/urdf/ur5_robot.urdf", "tool0", ""),
    ("UR10", "ur_description/urdf/ur10_robot.urdf", "tool0", ""),
    (
        "Franka Panda",
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        r#"(joint: "panda_finger_joint1", position: 0.02), (joint: "panda_finger_joint2", position: 0.02)"#,
    ),
    ("Kinova Jaco j2s6s200", "kinova_description/robots/kinova.urdf", "j2s6s200_end_effector", ""),
    ("Unitree Z1", "z1_description/urdf/z1.urdf", "link06", r#"(joint: "jointGripper", position: 0.0)"#),
    ("UFactory xArm7", "xarm_description/urdf/xarm7.urdf", "link_eef", ""),
    ("SO-101", "so_arm_description/urdf/so101.urdf", "gripper_frame_link", r#"(joint: "gripper", position: 0.0)"#),
];

#[test]
fn public_arm_descriptions_load_and_agree_with_dynibo() {
    let Some(dir) = std::env::var_os("FLEXARM_PUBLIC_URDFS") else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but FLEXARM_PUBLIC_URDFS is not: the public descriptions would be skipped silently (run `cargo xtask test`)"
        );
        println!(
            "FLEXARM_PUBLIC_URDFS is not set: the public descriptions are not checked here (cargo xtask test sets it)"
        );
        return;
    };
    let dir = PathBuf::from(dir);
    for &(name, file, end, locked) in PUBLIC_ARMS {
        let path = dir.join(file);
        let urdf = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{name}: {}: {e}", path.display()));
        let ron = format!(
            r#"ModelDescription(name: "{name}", urdf: "{file}", end_point: (link: "{end}"), task_space: Position, {G}, locked: [{locked}])"#
        );
        let model = Model::from_strs(&ron, &urdf, Sources { ron: "public.ron", urdf: file })
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        if !locked.is_empty() {
            // Without the locks the gripper is refused, naming its joint.
            let bare = ron.replace(locked, "");
            let e = Model::from_strs(&bare, &urdf, Sources { ron: "public.ron", urdf: file }).unwrap_err();
            assert!(e.to_string().contains("locked"), "{name}: {e}");
        }
        let w = held_tree_agreement(&model, &urdf, name, 16);
        println!(
            "{name}: n = {}, mass {:.3} kg: max rel. diff M {:.1e}, g {:.1e}, bias {:.1e}, RNEA {:.1e}, FD {:.1e}",
            model.n(),
            model.total_mass(),
            w[0],
            w[1],
            w[2],
            w[3],
            w[4]
        );
        for (what, d) in ["M", "gravity", "bias", "RNEA", "forward dynamics"].iter().zip(w) {
            assert!(d < 1e-10, "{name}: {what} differs from dynibo by {d:e}");
        }
    }
}

/// dynibo loads the whole tree (without `<mimic>`, which it refuses; held joints make it moot),
/// the locked joints held at their positions with zero rate and acceleration; flexarm's chain is
/// compared with the chain block (relative differences: M, gravity, bias, RNEA, forward dynamics
/// with the URDF damping and the armature).
fn held_tree_agreement(model: &Model, urdf: &str, name: &str, states: u64) -> [f64; 5] {
    let mut text = urdf.to_string();
    while let Some(i) = text.find("<mimic") {
        let j = i + text[i..].find("/>").expect("<mimic .../>") + 2;
        text.replace_range(i..j, "");
    }
    let file: String = name.chars().filter(|c| c.is_ascii_alphanumeric()).collect();
    let mut rb = dynibo_robot(&format!("held_{file}"), &text).unwrap_or_else(|e| panic!("{name}: dynibo: {e}"));
    let nd = rb.generalized_count();
    let nv = model.nv();
    let map: Vec<(Option<usize>, f64)> = (0..nd)
        .map(|d| {
            let j = rb.joint_name(d).unwrap();
            match model.body_by_joint(j) {
                Some(b) => (Some(model.coords().coord_of(b).0), 0.0),
                None => {
                    let l = model.locked().iter().find(|l| l.joint == j);
                    (
                        None,
                        l.unwrap_or_else(|| panic!("{name}: dynibo's joint {j} is neither moving nor locked")).position,
                    )
                }
            }
        })
        .collect();
    let spread = |v: &DVector<f64>, held: bool| -> Vec<f64> {
        map.iter().map(|&(c, p)| c.map_or(if held { p } else { 0.0 }, |c| v[c])).collect()
    };
    let gather = |v: &[f64]| {
        let mut out = DVector::zeros(nv);
        for (d, &(c, _)) in map.iter().enumerate() {
            if let Some(c) = c {
                out[c] = v[d];
            }
        }
        out
    };
    let rel = |a: &DVector<f64>, b: &DVector<f64>| (a - b).amax() / (1.0 + b.amax());
    let arm = DMatrix::from_diagonal(&DVector::from_column_slice(model.armature()));
    let mut data = Data::<f64>::new(model);
    let mut w = [0.0f64; 5];
    for seed in 0..states {
        let x = pseudo_random(seed, nv, 1.5);
        let v = pseudo_random(seed + 100, nv, 1.5);
        let a = pseudo_random(seed + 200, nv, 2.0);
        let (q, qd, qdd) = (spread(&x, true), spread(&v, false), spread(&a, false));
        let mut mm = vec![0.0; nd * nd];
        rb.mass_matrix(&q, &mut mm).unwrap();
        let mut Mc = DMatrix::zeros(nv, nv);
        for (r, &(cr, _)) in map.iter().enumerate() {
            for (c, &(cc, _)) in map.iter().enumerate() {
                if let (Some(i), Some(j)) = (cr, cc) {
                    Mc[(i, j)] = mm[r + c * nd];
                }
            }
        }
        let A = dy::inertia(model, &mut data, &x).clone() - &arm;
        w[0] = w[0].max((&A - &Mc).amax() / (1.0 + Mc.amax()));
        let mut g = vec![0.0; nd];
        rb.gravity(&q, &[], &mut g).unwrap();
        let g = gather(&g);
        w[1] = w[1].max(rel(dy::gravity(model, &mut data, &x), &g));
        let mut c = vec![0.0; nd];
        rb.velocity_product_forces(&q, &qd, &mut c).unwrap();
        let bias = gather(&c) + &g;
        w[2] = w[2].max(rel(dy::bias(model, &mut data, &x, &v), &bias));
        let mut tau = vec![0.0; nd];
        rb.inverse_dynamics(&q, &qd, &qdd, &[], &mut tau).unwrap();
        let ours = dy::rnea(model, &mut data, &x, &v, &a).clone() - &arm * &a;
        w[3] = w[3].max(rel(&ours, &gather(&tau)));
        let u = pseudo_random(seed + 300, model.n(), 5.0);
        let xdd = dy::forward_dynamics(model, &mut data, &x, &v, &u).clone();
        let mut F = -&bias;
        for i in 0..model.n() {
            F[i] += u[i] - model.damping()[i] * v[i];
        }
        for k in 0..model.m() {
            F[model.n() + k] -= model.stiffness()[k] * x[model.n() + k] + model.spring_damping()[k] * v[model.n() + k];
        }
        let expect = (Mc + &arm).lu().solve(&F).expect("a positive definite chain block");
        w[4] = w[4].max(rel(&xdd, &expect));
    }
    w
}
