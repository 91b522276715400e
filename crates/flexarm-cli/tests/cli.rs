//! The `flexarm` binary, run as a user runs it: exit codes, outputs, and numbers equal to the
//! library's (the same code path as `cargo xtask reproduce`).

#![allow(clippy::print_stderr, missing_docs, non_snake_case)]

use flexarm_model::Model;
use flexarm_report::animation::Animation;
use flexarm_sim::Scenario;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

fn scenario(name: &str) -> PathBuf {
    root().join("models/scenarios").join(format!("{name}.ron"))
}

/// A fresh directory under cargo's per-target temporary directory.
fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn flexarm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexarm")).args(args).output().expect("the binary runs")
}

fn code(o: &Output) -> i32 {
    o.status.code().expect("exited, not killed")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn every_subcommand_has_help_with_an_example() {
    for sub in ["inspect", "run", "analyze", "compare", "sweep", "animate", "linearize"] {
        let o = flexarm(&[sub, "--help"]);
        assert_eq!(code(&o), 0, "{sub} --help");
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(out.contains("Example:") && out.contains(&format!("flexarm {sub} ")), "{sub} --help:\n{out}");
    }
    let o = flexarm(&["frobnicate"]);
    assert_eq!(code(&o), 2, "an unknown subcommand is bad input");
}

#[test]
fn inspect_reports_what_the_library_loads_on_every_shipped_model() {
    let mut seen = 0;
    for e in std::fs::read_dir(root().join("models")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "ron") {
            continue;
        }
        let o = flexarm(&["inspect", s(&p)]);
        assert_eq!(code(&o), 0, "{}: {}", p.display(), stderr(&o));
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("inertia checks") && text.contains("total moving mass"), "{text}");
        let o = flexarm(&["inspect", s(&p), "--json"]);
        assert_eq!(code(&o), 0);
        let j: Value = serde_json::from_slice(&o.stdout).unwrap();
        let model = Model::from_file(&p).unwrap();
        assert_eq!(j["n"].as_u64().unwrap() as usize, model.n());
        assert_eq!(j["m"].as_u64().unwrap() as usize, model.m());
        assert_eq!(j["total_mass_kg"].as_f64().unwrap(), model.total_mass());
        assert_eq!(j["coordinates"].as_array().unwrap().len(), model.nv());
        // The static deflection satisfies K_s delta + g_delta(q, delta) = 0, checked here with the
        // library's gravity; the modes are the library's at that state.
        let (n, m) = (model.n(), model.m());
        let delta: Vec<f64> =
            j["static_deflection"]["delta"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert_eq!(delta.len(), m);
        let mut x = nalgebra::DVector::zeros(n + m);
        for k in 0..m {
            x[n + k] = delta[k];
        }
        let mut data = flexarm_dynamics::Data::<f64>::new(&model);
        let g = flexarm_dynamics::gravity(&model, &mut data, &x).clone();
        for k in 0..m {
            let r = model.stiffness()[k] * delta[k] + g[n + k];
            assert!(r.abs() <= 1e-9 * (1.0 + g[n + k].abs()), "{}: residual {r}", p.display());
        }
        if m > 0 {
            let md = flexarm_timescale::modes::modes(&model, &x, flexarm_timescale::modes::Joints::Locked).unwrap();
            let hz = j["modes_hz"]["joints_locked"][0].as_f64().unwrap();
            assert!((hz - md.hz[0]).abs() <= 1e-9 * md.hz[0], "{hz} vs {}", md.hz[0]);
            assert!(text.contains("lowest flexible mode"));
        }
        seen += 1;
    }
    assert!(seen >= 9, "the shipped models were found ({seen})");
}

/// `flexarm run` of the paper's adaptive scenario writes the numbers of the library's run and the
/// shared comparison row (`flexarm_report::comparison_row`, which `cargo xtask reproduce` writes).
#[test]
fn run_writes_the_library_numbers_for_the_papers_adaptive_case() {
    let dir = tmp("run_adaptive");
    let sc = scenario("adaptive");
    let o = flexarm(&["run", s(&sc), "--out", s(&dir)]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    for f in [
        "trace.csv",
        "tracking.svg",
        "tracking.png",
        "deflection.svg",
        "deflection.png",
        "summary.json",
        "comparison.md",
    ] {
        assert!(dir.join(f).metadata().map(|m| m.len() > 100).unwrap_or(false), "{f} written");
    }
    assert_eq!(&std::fs::read(dir.join("tracking.png")).unwrap()[1..4], b"PNG");
    let summary = json(&dir.join("summary.json"));
    let (scn, model) = Scenario::load(&sc).unwrap();
    let tr = flexarm_sim::run_scenario(&model, &scn).unwrap();
    let (row, _) = flexarm_report::comparison_row(&scn, &model, &tr, None);
    let got = &summary["comparison"];
    for (k, v) in row.as_object().unwrap() {
        if k == "us_per_step" {
            assert!(got[k].as_f64().unwrap() > 0.0);
            continue;
        }
        assert_eq!(&got[k], v, "comparison.{k}");
    }
    assert_eq!(summary["samples"].as_u64().unwrap() as usize, tr.len());
    // The trace CSV holds the run: its last row's q1 is the library's.
    let csv = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    let last = csv.lines().last().unwrap();
    let q1: f64 = last.split(',').nth(1).unwrap().parse().unwrap();
    let nv = tr.n + tr.m;
    assert!((q1 - tr.x[(tr.len() - 1) * nv]).abs() <= 1e-9 * (1.0 + q1.abs()));
    assert_eq!(csv.lines().count(), tr.len() + 2, "comment, header and one row per sample");
}

#[test]
fn set_overrides_equal_an_edited_file() {
    let dir = tmp("set");
    let src = std::fs::read_to_string(scenario("adaptive")).unwrap();
    let edited = src
        .replace("forgetting: 0.8", "forgetting: 0.95")
        .replace("T: 0.005", "T: 0.004")
        .replace("../bodur", &format!("{}/models/bodur", root().display()));
    assert_ne!(edited, src);
    let file = dir.join("edited_adaptive.ron");
    std::fs::write(&file, &edited).unwrap();
    let a = flexarm(&[
        "run",
        s(&scenario("adaptive")),
        "--out",
        s(&dir.join("a")),
        "--set",
        "T=0.004",
        "--set",
        "controller.forgetting=0.95",
    ]);
    let b = flexarm(&["run", s(&file), "--out", s(&dir.join("b"))]);
    assert_eq!(code(&a), 0, "{}", stderr(&a));
    assert_eq!(code(&b), 0, "{}", stderr(&b));
    let (ja, jb) = (json(&dir.join("a/summary.json")), json(&dir.join("b/summary.json")));
    for k in ["max_pos_err_m", "max_joint_err_rad", "residual_vibration_rad", "rms_tau_nm"] {
        assert_eq!(ja["comparison"][k], jb["comparison"][k], "{k}");
    }
    let base = json(&dir.join("a/summary.json"));
    assert_eq!(base["overrides"].as_array().unwrap().len(), 2);
}

#[test]
fn a_diverging_run_exits_1_and_writes_its_outputs() {
    let dir = tmp("diverge");
    let o = flexarm(&["run", s(&scenario("adaptive")), "--out", s(&dir), "--set", "divergence.max_abs_delta=0.01"]);
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("diverged") && stderr(&o).contains("delta"), "{}", stderr(&o));
    let j = json(&dir.join("summary.json"));
    assert_eq!(j["comparison"]["diverged"], Value::Bool(true));
    assert!(j["divergence"]["what"].as_str().unwrap().contains("delta"));
    assert!(dir.join("trace.csv").exists() && dir.join("tracking.svg").exists());
}

const USER_URDF: &str = r#"<?xml version="1.0"?>
<robot name="my_arm">
  <link name="base"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper_a"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="200" velocity="5"/>
  </joint>
  <link name="upper_a"><inertial><origin xyz="0.15 0 0"/><mass value="1.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0115" iyz="0" izz="0.0115"/></inertial></link>
  <joint name="upper_flex" type="revolute">
    <parent link="upper_a"/><child link="upper_b"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="0" velocity="10"/>
  </joint>
  <link name="upper_b"><inertial><origin xyz="0.15 0 0"/><mass value="1.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0115" iyz="0" izz="0.0115"/></inertial></link>
  <joint name="elbow" type="revolute">
    <parent link="upper_b"/><child link="fore_a"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="100" velocity="5"/>
  </joint>
  <link name="fore_a"><inertial><origin xyz="0.125 0 0"/><mass value="1.0"/>
    <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0055" iyz="0" izz="0.0055"/></inertial></link>
  <joint name="fore_flex" type="revolute">
    <parent link="fore_a"/><child link="fore_b"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="0" velocity="10"/>
  </joint>
  <link name="fore_b"><inertial><origin xyz="0.125 0 0"/><mass value="1.0"/>
    <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0055" iyz="0" izz="0.0055"/></inertial></link>
  <joint name="tool" type="fixed"><parent link="fore_b"/><child link="tool_tip"/><origin xyz="0.25 0 0"/></joint>
  <link name="tool_tip"/>
</robot>
"#;

fn user_ron(ks_upper: f64) -> String {
    format!(
        r#"ModelDescription(
    name: "my_arm",
    urdf: "my_arm.urdf",
    fictitious: [(joint: "upper_flex", stiffness: {ks_upper}, damping: 0.5), (joint: "fore_flex", stiffness: 300.0, damping: 0.2)],
    actuators: [(joint: "shoulder", reflected_inertia: 0.5), (joint: "elbow", reflected_inertia: 0.2)],
    end_point: (link: "tool_tip", offset: (0.0, 0.0, 0.0)),
    task_space: PlanarXY,
    gravity: (0.0, -9.81, 0.0),
)
"#
    )
}

const USER_SCENARIO: &str = r#"Scenario(
    name: "my_arm_circle",
    model: "my_arm.ron",
    trajectory: Trajectory(
        path: Circle(center: (0.7, 0.0), radius: 0.1, start_angle: 0.0, turns: 1.0, counter_clockwise: true),
        duration: 3.0,
        profile: Quintic,
    ),
    controller: Collocated(pole: Continuous(-20.0), static_compensation: true),
    T: 0.005,
    h: 0.001,
    hold_after: 1.0,
    ik_seed: [0.0, 1.0],
    sensors: SensorConfig(
        q: Channel(noise_std: 0.0, quantum: 0.0),
        delta: Channel(noise_std: 0.0, quantum: 0.0),
        p: Channel(noise_std: 0.0, quantum: 0.0),
        seed: 1,
    ),
    initial: StaticEquilibrium,
    divergence: DivergenceBounds(max_abs_delta: 1.0, max_abs_p: 5.0),
)
"#;

/// A user's own arm written here (both links flexible, one fictitious joint each): inspect, run
/// and animate it with the binary.
#[test]
fn a_users_two_flexible_link_arm_runs_end_to_end() {
    let dir = tmp("user_arm");
    std::fs::write(dir.join("my_arm.urdf"), USER_URDF).unwrap();
    std::fs::write(dir.join("my_arm.ron"), user_ron(500.0)).unwrap();
    std::fs::write(dir.join("circle.ron"), USER_SCENARIO).unwrap();
    let o = flexarm(&["inspect", s(&dir.join("my_arm.ron")), "--json", "--pose", "0.3,0.8"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((j["n"].as_u64(), j["m"].as_u64()), (Some(2), Some(2)));
    assert_eq!(j["modes_hz"]["joints_locked"].as_array().unwrap().len(), 2);
    assert_eq!(j["coordinates"][2]["joint"], "upper_flex");
    assert_eq!(j["coordinates"][2]["K_s"].as_f64(), Some(500.0));
    let out = dir.join("out");
    let o = flexarm(&["run", s(&dir.join("circle.ron")), "--out", s(&out)]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let header = csv.lines().nth(1).unwrap();
    assert!(header.starts_with("t,q1,q2,delta1,delta2,"), "{header}");
    let (sc, model) = Scenario::load(dir.join("circle.ron")).unwrap();
    let tr = flexarm_sim::run_scenario(&model, &sc).unwrap();
    let (row, _) = flexarm_report::comparison_row(&sc, &model, &tr, None);
    let got = json(&out.join("summary.json"));
    assert_eq!(got["comparison"]["max_pos_err_m"], row["max_pos_err_m"]);
    assert_eq!(got["comparison"]["residual_vibration_rad"], row["residual_vibration_rad"]);
    assert!(row["max_pos_err_m"].as_f64().unwrap() < 0.1, "the arm follows its circle: {row}");
    let o = flexarm(&["animate", s(&dir.join("circle.ron")), "--out", s(&out), "--fps", "5"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(std::fs::read_to_string(out.join("animation.svg")).unwrap().contains("<animate"));
}

/// Two frames of the animation: the end-point marker is where the trace puts the end point, and
/// the drawn arm (forward kinematics of the recorded joints, magnification 1) ends there.
#[test]
fn animation_frames_put_the_end_point_where_the_trace_says() {
    let dir = tmp("animate");
    let sc = scenario("adaptive");
    let (scn, model) = Scenario::load(&sc).unwrap();
    let tr = flexarm_sim::run_scenario(&model, &scn).unwrap();
    for k_mag in [1.0, 20.0] {
        let out = dir.join(format!("k{k_mag}"));
        let o = flexarm(&[
            "animate",
            s(&sc),
            "--out",
            s(&out),
            "--fps",
            "4",
            "--frames",
            "--exaggerate",
            &k_mag.to_string(),
        ]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        let anim = Animation::new(&model, &tr, 4.0, Some(k_mag), None);
        let mut ends = Vec::new();
        for i in [2usize, 9] {
            let svg = std::fs::read_to_string(out.join(format!("frames/frame_{i:04}.svg"))).unwrap();
            let attr = |tag: &str, name: &str| -> f64 {
                let at = svg.find(tag).unwrap_or_else(|| panic!("{tag} in frame {i}"));
                let rest = &svg[at..];
                let key = format!("{name}=\"");
                let v0 = rest.find(&key).unwrap() + key.len();
                rest[v0..v0 + rest[v0..].find('"').unwrap()].parse().unwrap()
            };
            let k = attr("<svg", "data-k") as usize;
            let t = attr("<svg", "data-t");
            assert!((t - i as f64 / 4.0).abs() < 1e-9, "frame {i} at t = {t}");
            let (cx, cy) = (attr("id=\"end\"", "cx"), attr("id=\"end\"", "cy"));
            let (ax, ay) = anim.from_pixel(cx, cy);
            let (px, py) = (tr.p[k * tr.dim], tr.p[k * tr.dim + 1]);
            let tol = 1e-3 / anim_scale(&anim);
            assert!(
                (ax - px).abs() <= tol && (ay - py).abs() <= tol,
                "frame {i}: ({ax}, {ay}) vs the trace's ({px}, {py})"
            );
            // The arm's drawn tip (last point of the polyline).
            let at = svg.find("id=\"arm\" points=\"").unwrap() + "id=\"arm\" points=\"".len();
            let pts = &svg[at..at + svg[at..].find('"').unwrap()];
            let last: Vec<f64> = pts.split(' ').next_back().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
            let gap = ((last[0] - cx).powi(2) + (last[1] - cy).powi(2)).sqrt();
            if k_mag == 1.0 {
                assert!(gap < 0.02, "frame {i}: the arm ends {gap} px from the end point");
            } else {
                assert!(gap > 1.0, "frame {i}: magnified deflections move the drawn tip ({gap} px)");
            }
            ends.push((px, py, cx, cy));
        }
        // It moves as the trace says: the pixel displacement is the trace's times the scale.
        let (a, b) = (ends[0], ends[1]);
        let world = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let px = ((b.2 - a.2).powi(2) + (b.3 - a.3).powi(2)).sqrt();
        assert!(world > 0.05, "the end point moved along the circle ({world} m)");
        assert!((px / anim_scale(&anim) - world).abs() < 1e-3 * world, "{px} px vs {world} m");
    }
}

fn anim_scale(a: &Animation) -> f64 {
    let (x0, _) = a.from_pixel(0.0, 0.0);
    let (x1, _) = a.from_pixel(1.0, 0.0);
    1.0 / (x1 - x0)
}

#[test]
fn compare_writes_one_table_and_the_overlaid_figure() {
    let dir = tmp("compare");
    let o = flexarm(&["compare", s(&scenario("collocated")), s(&scenario("noncollocated")), "--out", s(&dir)]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let rows = json(&dir.join("comparison.json"));
    let names: Vec<&str> = rows.as_array().unwrap().iter().map(|r| r["scenario"].as_str().unwrap()).collect();
    assert_eq!(names, ["collocated", "noncollocated"]);
    for f in ["comparison.md", "comparison.csv", "errors.svg", "errors.png", "collocated.csv", "noncollocated.csv"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    assert_eq!(std::fs::read_to_string(dir.join("comparison.csv")).unwrap().lines().count(), 3);
}

#[test]
fn analyze_gives_the_libraries_eigen_analysis() {
    let sc = scenario("noncollocated");
    let o = flexarm(&["analyze", s(&sc), "--at", "0,2", "--json"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    let (scn, model) = Scenario::load(&sc).unwrap();
    let tr = flexarm_sim::run_scenario(&model, &scn).unwrap();
    let T = scn.T;
    let pts = flexarm_report::eigen_along(&model, &tr, &[0.0, 2.0], 1.0 / (1.0 + 20.0 * T), 1.0 / (1.0 + 60.0 * T));
    for (p, q) in pts.iter().zip(j["points"].as_array().unwrap()) {
        let a = p.analysis.as_ref().unwrap();
        assert_eq!(q["spectral_radius_discrete"].as_f64().unwrap(), a.spectral_radius);
        assert_eq!(q["spectral_radius_sampled"].as_f64().unwrap(), a.sampled_spectral_radius);
        assert!(a.spectral_radius < 1.0);
    }
}

/// Every class of bad input: exit code 2 and a message naming the file, element or field.
#[test]
fn bad_input_exits_2_with_a_message_naming_the_field() {
    let dir = tmp("bad");
    let adaptive = scenario("adaptive");
    let a = s(&adaptive);
    std::fs::write(dir.join("my_arm.urdf"), USER_URDF).unwrap();
    std::fs::write(dir.join("zero_ks.ron"), user_ron(0.0)).unwrap();
    std::fs::write(
        dir.join("typo.ron"),
        std::fs::read_to_string(&adaptive)
            .unwrap()
            .replace("hold_after", "hold_afterr")
            .replace("../bodur", &format!("{}/models/bodur", root().display())),
    )
    .unwrap();
    std::fs::write(dir.join("not_ron.ron"), "this is not a scenario").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["run".into(), "/nonexistent/scenario.ron".into()], "cannot read"),
        (vec!["run".into(), s(&dir.join("typo.ron")).into()], "hold_afterr"),
        (vec!["run".into(), s(&dir.join("not_ron.ron")).into()], "not_ron.ron"),
        (vec!["run".into(), a.into(), "--set".into(), "T=abc".into()], "--set T=abc"),
        (vec!["run".into(), a.into(), "--set".into(), "T=-0.005".into()], "T"),
        (vec!["run".into(), a.into(), "--set".into(), "hold_after=1e300".into()], "hold_after"),
        (vec!["run".into(), a.into(), "--set".into(), "controller.forgeting=0.9".into()], "forgeting"),
        (vec!["run".into(), a.into(), "--set".into(), "controller.forgetting=NaN".into()], "forgetting"),
        (vec!["run".into(), a.into(), "--set".into(), "T".into()], "FIELD=VALUE"),
        (vec!["run".into(), a.into(), "--set".into(), "T.x=1".into()], "T"),
        (vec!["run".into(), a.into(), "--out".into(), "/proc/flexarm_cannot_write_here".into()], "--out"),
        (vec!["inspect".into(), s(&dir.join("zero_ks.ron")).into()], "upper_flex"),
        (
            vec!["inspect".into(), s(&root().join("models/bodur_sezer_2link.ron")).into(), "--pose".into(), "1".into()],
            "--pose",
        ),
        (vec!["inspect".into(), "/nonexistent/model.ron".into()], "model.ron"),
        (vec!["analyze".into(), s(&scenario("collocated")).into()], "controller"),
        (vec!["analyze".into(), s(&scenario("noncollocated")).into(), "--at".into(), "-1".into()], "--at"),
        (vec!["animate".into(), a.into(), "--view".into(), "ab".into()], "--view"),
        (vec!["animate".into(), a.into(), "--exaggerate".into(), "0".into()], "--exaggerate"),
        (vec!["compare".into(), a.into(), "/nonexistent/b.ron".into()], "b.ron"),
    ];
    for (args, needle) in cases {
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = flexarm(&argv);
        let err = stderr(&o);
        assert_eq!(code(&o), 2, "{argv:?}: exit {} ({err})", code(&o));
        assert!(err.contains(needle), "{argv:?}: the message names `{needle}`: {err}");
    }
}

/// `flexarm sweep` writes the library's sweep rows (same seed, same samples), and refuses a bad
/// factor with exit code 2 before running anything.
#[test]
fn sweep_writes_the_librarys_rows() {
    use flexarm_sim::sweep::{Factor, Samples};
    let dir = tmp("sweep");
    let sc = scenario("collocated");
    let o = flexarm(&[
        "sweep",
        s(&sc),
        "--factor",
        "stiffness_scale=0.7:1.3",
        "--factor",
        "tip_payload_kg=0:0.5",
        "--samples",
        "6",
        "--seed",
        "4",
        "--set",
        "trajectory.duration=1.0",
        "--out",
        s(&dir),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let j = json(&dir.join("sweep.json"));
    let (mut scn, model) = Scenario::load(&sc).unwrap();
    scn.trajectory.duration = 1.0;
    let rows = flexarm_sim::sweep::sweep(
        &model,
        None,
        &scn,
        &Samples::Random {
            factors: vec![(Factor::StiffnessScale, 0.7, 1.3), (Factor::TipPayload, 0.0, 0.5)],
            count: 6,
            seed: 4,
        },
    );
    let got = j["rows"].as_array().unwrap();
    assert_eq!(got.len(), 6);
    for (g, r) in got.iter().zip(&rows) {
        assert_eq!(g["stiffness_scale"].as_f64().unwrap(), r.values[0]);
        assert_eq!(g["tip_payload_kg"].as_f64().unwrap(), r.values[1]);
        assert_eq!(g["max_pos_err_m"].as_f64().unwrap(), r.metrics.as_ref().unwrap().max_pos_err_m);
    }
    assert_eq!(std::fs::read_to_string(dir.join("sweep.csv")).unwrap().lines().count(), 7);
    for (factor, needle) in [
        ("bogus", "--factor bogus"),
        ("stiffness_scale=-1:-0.5", "stiffness_scale"),
        ("controller.forgeting=0.7:0.9", "forgeting"),
    ] {
        let o = flexarm(&["sweep", s(&sc), "--factor", factor, "--samples", "3"]);
        assert_eq!(code(&o), 2, "{factor}");
        assert!(stderr(&o).contains(needle), "{factor}: {}", stderr(&o));
    }
}

/// The robust adaptive variant from the command line: `flexarm sweep` takes `sensor_noise_std`
/// as a factor on it (no run of the six diverges, up to 1e-3), and a bad `controller.robust`
/// value given by `--set` exits 2 naming the field.
#[test]
fn the_robust_variant_sweeps_over_noise_and_refuses_bad_fields() {
    let dir = tmp("robust_sweep");
    let sc = scenario("adaptive_robust");
    let o = flexarm(&[
        "sweep",
        s(&sc),
        "--factor",
        "sensor_noise_std=0:1e-3",
        "--samples",
        "6",
        "--seed",
        "5",
        "--out",
        s(&dir),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let j = json(&dir.join("sweep.json"));
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    for r in rows {
        assert_eq!(r["diverged"].as_bool(), Some(false), "{r}");
        let sigma = r["sensor_noise_std"].as_f64().unwrap();
        assert!((0.0..=1e-3).contains(&sigma));
    }
    for (set, field) in [
        ("controller.robust.noise_std=-1.0", "controller.robust.noise_std"),
        ("controller.robust.max_trace=Some(-1.0)", "controller.robust.max_trace"),
        ("controller.robust.projection=Some(0.0)", "controller.robust.projection"),
    ] {
        let o = flexarm(&["run", s(&sc), "--set", set, "--out", s(&tmp("robust_bad"))]);
        assert_eq!(code(&o), 2, "{set}: {}", stderr(&o));
        assert!(stderr(&o).contains(field), "{set}: {}", stderr(&o));
    }
}

/// `flexarm linearize` on a model: ss.json with the named states, inputs and outputs, the matrices
/// of the library's linearisation at rest at the pose, poles (the eigenvalues of A: their sum is
/// its trace) and, for the square joint-angle output, zeros; figures. On a scenario: the loop's
/// margins and the closed loop's poles. Bad outputs and poses exit 2 naming them.
#[test]
fn linearize_writes_the_state_space_and_the_margins() {
    let dir = tmp("linearize_model");
    let model = root().join("models/bodur_sezer_2link.ron");
    let o = flexarm(&["linearize", s(&model), "--pose", "0.3,1.2", "--outputs", "q1,q2", "--out", s(&dir)]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let d = json(&dir.join("ss.json"));
    assert_eq!(d["states"], serde_json::json!(["q1", "q2", "delta1", "q1_dot", "q2_dot", "delta1_dot"]));
    assert_eq!(d["inputs"], serde_json::json!(["tau_q1", "tau_q2"]));
    assert_eq!(d["outputs"], serde_json::json!(["q1", "q2"]));
    let m = Model::from_file(&model).unwrap();
    let (x, v, tau) = flexarm_dynamics::statics::rest_at(&m, &[0.3, 1.2]);
    let lin = flexarm_dynamics::linear::linearise(&m, &x, &v, &tau);
    let A = d["A"].as_array().unwrap();
    assert_eq!(A.len(), 6);
    for i in 0..6 {
        for j in 0..6 {
            assert_eq!(A[i][j].as_f64().unwrap(), lin.A[(i, j)]);
        }
    }
    let poles = d["poles"].as_array().unwrap();
    assert_eq!(poles.len(), 6);
    let sum: f64 = poles.iter().map(|p| p[0].as_f64().unwrap()).sum();
    assert!((sum - lin.A.trace()).abs() < 1e-9 * (1.0 + lin.A.trace().abs()));
    // Joint angles out, torques in: the zeros are those of the clamped-joints spring, +-j w.
    let zeros = d["zeros"].as_array().unwrap();
    assert_eq!(zeros.len(), 2, "{zeros:?}");
    for f in ["bode.svg", "bode.png", "pole_zero.svg", "pole_zero.png"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let dir = tmp("linearize_scenario");
    let o = flexarm(&["linearize", s(&scenario("noncollocated")), "--at", "1", "--out", s(&dir)]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let mj = json(&dir.join("margins.json"));
    assert_eq!(mj["sample"], 200);
    assert_eq!(mj["closed_loop_stable"], true);
    assert_eq!(mj["loop_at_a_time"].as_array().unwrap().len(), 2);
    assert!(mj["loop_at_a_time"][0]["phase_margin_deg"].as_f64().unwrap().is_finite());
    assert!(mj["spectral_radius"].as_f64().unwrap() < 1.0);
    for f in ["ss.json", "margins.md", "loop_bode.png", "closed_loop_poles.svg"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    for (args, needle) in [
        (vec!["--outputs", "elbow"], "`elbow`"),
        (vec!["--pose", "0.1"], "--pose has 1 values"),
        (vec!["--at", "1"], "--at and --set are for scenarios"),
    ] {
        let mut a = vec!["linearize", s(&model)];
        a.extend(args);
        let o = flexarm(&a);
        assert_eq!(code(&o), 2);
        assert!(stderr(&o).contains(needle), "{}", stderr(&o));
    }
    let o = flexarm(&["linearize", s(&scenario("noncollocated")), "--at", "99"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("--at 99"), "{}", stderr(&o));
}
