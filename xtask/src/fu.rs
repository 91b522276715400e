//! Fu, Gonzalez & Lee's joint-space controllers (§§5.2-5.6) in `cargo xtask reproduce`: a figure
//! per controller (joint errors on its four plants) and the readings the issue asks for, computed
//! here from runs of the shipped scenarios (report.md section and `summary.json` key `fu_joint_space`).

use crate::figures::write_figure;
use anyhow::{Context, Result};
use flexarm_control::ControllerSpec;
use flexarm_control::pd_servo::{PdServoConfig, PdServoDesign};
use flexarm_control::resolved_motion::{NullSpace, RmrcConfig};
use flexarm_control::spec::LawConfig;
use flexarm_dynamics as dy;
use flexarm_model::Model;
use flexarm_report::plot::{Panel, Style};
use flexarm_sim::{self as sim, Scenario, Trace};
use nalgebra::{DMatrix, DVector};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The Fu joint-space laws, by controller name (the scenario stem is `<plant>_<law>`).
pub const LAWS: [&str; 5] =
    ["pd_servo", "computed_torque_ne", "near_min_time", "variable_structure", "nonlinear_decoupled"];
/// Their plants.
pub const PLANTS: [&str; 4] = ["puma560", "puma560_3j", "puma560_flex", "bodur_sezer_2link"];

const COLORS: [&str; 6] = ["#1f4e9c", "#b22222", "#2e8b57", "#8b5a00", "#6a3d9a", "#444444"];

/// Fu's resolved motion scenarios (§5.7): rate control on square, redundant and flexible plants
/// (collocated and, on the flexible PUMA, with the measured end point), acceleration control.
pub const RESOLVED: [&str; 19] = [
    "puma560_rmrc",
    "puma560_position_rmrc_redundant",
    "planar_3r_xy_rmrc_redundant",
    "puma560_flex_rmrc",
    "puma560_flex_rmrc_measured",
    "bodur_sezer_2link_rmrc",
    "puma560_rmac",
    "puma560_3j_rmac",
    "puma560_flex_rmac",
    "bodur_sezer_2link_rmac",
    "puma560_rmfc",
    "puma560_rmfc_plain",
    "bodur_sezer_2link_rmfc",
    "puma560_rmfc_contact",
    "puma560_3j_mrac",
    "puma560_3j_ar_self_tuning",
    "puma560_3j_ar_self_tuning_effort",
    "puma560_3j_adaptive_perturbation",
    "puma560_resolved_motion_adaptive",
];

/// The scenario names of the Fu comparison rows: the joint-space laws on their plants, then §5.7.
pub fn scenario_names() -> Vec<String> {
    PLANTS
        .iter()
        .flat_map(|p| LAWS.iter().map(move |l| format!("{p}_{l}")))
        .chain(RESOLVED.iter().map(|s| s.to_string()))
        .collect()
}

/// The hand position error `|p^d - p|` (m) along a run.
fn hand_error(tr: &Trace, np: usize) -> Vec<f64> {
    (0..tr.len()).map(|k| (0..np).map(|i| tr.error(k, i).powi(2)).sum::<f64>().sqrt()).collect()
}

/// The resolved-motion figures: hand error on every plant and the joint rates of the square PUMA
/// run, per controller; and the redundancy figure (with and without the null-space posture cost).
pub fn resolved_figures(root: &Path, out: &Path, runs: &BTreeMap<String, (Scenario, Model, Trace)>) -> Result<()> {
    for (law, caption) in [
        ("rmrc", "Fu (5.7-18), (5.7-23): resolved motion rate control, hand error and joint rates"),
        ("rmac", "Fu (5.7-36): resolved motion acceleration control, hand error and joint rates"),
    ] {
        let mut a = Panel::new("(a) hand position error", "t (s)", "|p^d - p| (mm)");
        let mut c = 0;
        for name in RESOLVED.iter().filter(|n| n.contains(law)) {
            let Some((_, model, tr)) = runs.get(*name) else { continue };
            let np = sim::metrics::task_position_dims(model.task_space());
            let e: Vec<f64> = hand_error(tr, np).iter().map(|v| v * 1e3).collect();
            a = a.line(name, &tr.t, &e, Style::Solid, COLORS[c % COLORS.len()]);
            c += 1;
        }
        let mut panels = vec![a];
        if let Some((_, _, tr)) = runs.get(&format!("puma560_{law}")) {
            let nv = tr.n + tr.m;
            let mut b = Panel::new("(b) joint rates, puma560", "t (s)", "q_dot (rad/s)");
            for i in 0..tr.n {
                let v: Vec<f64> = (0..tr.len()).map(|k| tr.v[k * nv + i]).collect();
                b = b.line(&format!("joint {}", i + 1), &tr.t, &v, Style::Solid, COLORS[i % COLORS.len()]);
            }
            panels.push(b);
        }
        write_figure(out, &format!("fu_{law}"), caption, &panels, 760.0, 260.0)?;
    }
    // RMFC: hand error, joint rates, and the force (sensor reading and contact force).
    let mut a = Panel::new("(a) hand position error", "t (s)", "|p^d - p| (mm)");
    for (c, name) in ["puma560_rmfc", "puma560_rmfc_plain", "bodur_sezer_2link_rmfc"].iter().enumerate() {
        if let Some((_, model, tr)) = runs.get(*name) {
            let np = sim::metrics::task_position_dims(model.task_space());
            let e: Vec<f64> = hand_error(tr, np).iter().map(|v| v * 1e3).collect();
            a = a.line(name, &tr.t, &e, Style::Solid, COLORS[c]);
        }
    }
    let mut panels = vec![a];
    if let Some((_, _, tr)) = runs.get("puma560_rmfc") {
        let nv = tr.n + tr.m;
        let mut b = Panel::new("(b) joint rates, puma560_rmfc", "t (s)", "q_dot (rad/s)");
        for i in 0..tr.n {
            let v: Vec<f64> = (0..tr.len()).map(|k| tr.v[k * nv + i]).collect();
            b = b.line(&format!("joint {}", i + 1), &tr.t, &v, Style::Solid, COLORS[i % COLORS.len()]);
        }
        panels.push(b);
    }
    if let Some((_, _, tr)) = runs.get("puma560_rmfc_contact") {
        let f: Vec<f64> = (0..tr.len()).map(|k| tr.contact_force[k * 3 + 2]).collect();
        let w: Vec<f64> =
            (0..tr.len()).map(|k| (0..3).map(|i| tr.wrench[k * 6 + i].powi(2)).sum::<f64>().sqrt()).collect();
        let target = vec![20.0; tr.len()];
        panels.push(
            Panel::new("(c) puma560_rmfc_contact: force on the plane", "t (s)", "N")
                .line("contact force f_env (normal)", &tr.t, &f, Style::Solid, COLORS[0])
                .line("commanded 20 N", &tr.t, &target, Style::Dashed, COLORS[5])
                .line("|wrist sensor force|", &tr.t, &w, Style::Dotted, COLORS[1]),
        );
    }
    write_figure(out, "fu_rmfc", "Fu (5.7-44), (5.7-45): resolved motion force control", &panels, 760.0, 240.0)?;
    // MRAC: joint errors against q^d and against the reference model's output.
    if let Some((_, _, tr)) = runs.get("puma560_3j_mrac") {
        let n = tr.n;
        let nd = tr.diag_names.len();
        let mut a = Panel::new("(a) q^d - q", "t (s)", "mrad");
        let mut b = Panel::new("(b) model-following error y - q (5.8-4)", "t (s)", "mrad");
        for i in 0..n {
            let e: Vec<f64> = (0..tr.len()).map(|k| tr.joint_error(k, i).unwrap_or(f64::NAN) * 1e3).collect();
            let m: Vec<f64> =
                (0..tr.len()).map(|k| (tr.diag[k * nd + 2 * n + i] - tr.x[k * (tr.n + tr.m) + i]) * 1e3).collect();
            a = a.line(&format!("joint {}", i + 1), &tr.t, &e, Style::Solid, COLORS[i]);
            b = b.line(&format!("joint {}", i + 1), &tr.t, &m, Style::Solid, COLORS[i]);
        }
        write_figure(
            out,
            "fu_mrac",
            "Fu (5.8-1)-(5.8-8): model-referenced adaptive control, puma560_3j",
            &[a, b],
            760.0,
            260.0,
        )?;
    }
    // AR self-tuning: joint errors with and without the effort weight, and the b^1 estimates.
    if let (Some((_, m0, t0)), Some((_, _, t1))) =
        (runs.get("puma560_3j_ar_self_tuning"), runs.get("puma560_3j_ar_self_tuning_effort"))
    {
        let n = t0.n;
        let mut a = Panel::new("(a) q^d - q, gamma = 0 (solid) and 1e-14 (dashed)", "t (s)", "urad");
        for i in 0..n {
            let e0: Vec<f64> = (0..t0.len()).map(|k| t0.joint_error(k, i).unwrap_or(f64::NAN) * 1e6).collect();
            let e1: Vec<f64> = (0..t1.len()).map(|k| t1.joint_error(k, i).unwrap_or(f64::NAN) * 1e6).collect();
            a = a.line(&format!("joint {}", i + 1), &t0.t, &e0, Style::Solid, COLORS[i]);
            a = a.line(&format!("joint {}, gamma > 0", i + 1), &t1.t, &e1, Style::Dashed, COLORS[i]);
        }
        let nd = t0.diag_names.len();
        let per = nd / n;
        let order = (per - 1) / 2;
        let mut b = Panel::new("(b) b^1 estimate over its design-model ZOH value", "t (s)", "ratio");
        for i in 0..n {
            let first = t0.diag[i * per + 1 + order];
            let r: Vec<f64> = (0..t0.len()).map(|k| t0.diag[k * nd + i * per + 1 + order] / first).collect();
            b = b.line(&format!("joint {}", i + 1), &t0.t, &r, Style::Solid, COLORS[i]);
        }
        let _ = m0;
        write_figure(
            out,
            "fu_ar_self_tuning",
            "Fu (5.8-9)-(5.8-17): AR self-tuning control, puma560_3j",
            &[a, b],
            760.0,
            260.0,
        )?;
    }
    // Redundancy: the same redundant run with and without the null-space cost.
    let (sc, model) = load(root, "puma560_position_rmrc_redundant")?;
    let mut plain = sc.clone();
    if let LawConfig::Rmrc(RmrcConfig { null_space, .. }) = &mut plain.controller.law {
        *null_space = NullSpace::None;
    }
    let with = sim::run_scenario(&model, &sc)?;
    let without = sim::run_scenario(&model, &plain)?;
    let rest = match &sc.controller.law {
        LawConfig::Rmrc(RmrcConfig { null_space: NullSpace::RestPosture { rest, .. }, .. }) => rest.clone(),
        _ => anyhow::bail!("the redundant scenario has a rest-posture cost"),
    };
    let posture = |tr: &Trace| -> Vec<f64> {
        let nv = tr.n + tr.m;
        (0..tr.len()).map(|k| (0..tr.n).map(|i| (tr.x[k * nv + i] - rest[i]).powi(2)).sum::<f64>().sqrt()).collect()
    };
    let a = Panel::new("(a) hand position error", "t (s)", "|p^d - p| (mm)")
        .line(
            "with the rest-posture cost",
            &with.t,
            &hand_error(&with, 3).iter().map(|v| v * 1e3).collect::<Vec<_>>(),
            Style::Solid,
            COLORS[0],
        )
        .line(
            "without",
            &without.t,
            &hand_error(&without, 3).iter().map(|v| v * 1e3).collect::<Vec<_>>(),
            Style::Dashed,
            COLORS[1],
        );
    let b = Panel::new("(b) distance of the posture from q_rest", "t (s)", "|q - q_rest| (rad)")
        .line("with the rest-posture cost", &with.t, &posture(&with), Style::Solid, COLORS[0])
        .line("without", &without.t, &posture(&without), Style::Dashed, COLORS[1]);
    write_figure(
        out,
        "fu_rmrc_redundancy",
        "Redundant RMRC (5.7-23), PUMA 560, task Position: null-space posture cost",
        &[a, b],
        760.0,
        260.0,
    )
}

/// The joint error the figure shows: `q^d - q` along the reference, or `q_f - q` for the
/// near-minimum-time law (which goes to its target, not along the reference).
fn joint_errors(sc: &Scenario, tr: &Trace) -> Vec<Vec<f64>> {
    let (n, nv) = (tr.n, tr.n + tr.m);
    let target = match &sc.controller.law {
        LawConfig::NearMinTime(c) => Some(c.target.clone()),
        _ => None,
    };
    (0..n)
        .map(|i| {
            (0..tr.len())
                .map(|k| match &target {
                    Some(q_f) => q_f[i] - tr.x[k * nv + i],
                    None => tr.joint_error(k, i).unwrap_or(f64::NAN),
                })
                .collect()
        })
        .collect()
}

/// A figure per law: joint errors (mrad) on each plant.
pub fn figures(out: &Path, runs: &BTreeMap<String, (Scenario, Model, Trace)>) -> Result<()> {
    for law in LAWS {
        let mut panels = Vec::new();
        for (p, plant) in PLANTS.iter().enumerate() {
            let Some((sc, _, tr)) = runs.get(&format!("{plant}_{law}")) else { continue };
            let what = if law == "near_min_time" { "q_f - q" } else { "q^d - q" };
            let mut panel =
                Panel::new(&format!("({}) {plant}", (b'a' + p as u8) as char), "t (s)", &format!("{what} (mrad)"));
            for (i, e) in joint_errors(sc, tr).iter().enumerate() {
                let mrad: Vec<f64> = e.iter().map(|v| v * 1e3).collect();
                panel = panel.line(&format!("joint {}", i + 1), &tr.t, &mrad, Style::Solid, COLORS[i % COLORS.len()]);
            }
            panel.vlines.push(tr.trajectory_duration);
            panels.push(panel);
        }
        let caption = match law {
            "pd_servo" => "Fu (5.3-27): PUMA servo, armature voltages through dc motors",
            "computed_torque_ne" => "Fu (5.3-69): computed torque, Newton-Euler form",
            "near_min_time" => "Fu (5.4): near-minimum-time bang-bang to q_f",
            "variable_structure" => "Fu (5.5): variable structure control (tracking extension, boundary layer)",
            _ => "Fu (5.6-20): nonlinear decoupled feedback (set-point input)",
        };
        write_figure(out, &format!("fu_{law}"), caption, &panels, 760.0, 220.0)?;
    }
    Ok(())
}

fn load(root: &Path, name: &str) -> Result<(Scenario, Model)> {
    let file = root.join("models/scenarios").join(format!("{name}.ron"));
    Scenario::load(&file).with_context(|| format!("loading {}", file.display()))
}

fn servo_config(spec: &ControllerSpec) -> Option<PdServoConfig> {
    match &spec.law {
        LawConfig::PdServo(c) => Some(c.clone()),
        _ => None,
    }
}

/// Natural frequencies (rad/s) of `K_s` against the inertia `S` (m x m, symmetric positive):
/// `sqrt(eig(L^-1 K L^-T))` with `S = L L^T`, ascending.
fn modes(S: &DMatrix<f64>, K: &DVector<f64>) -> Vec<f64> {
    let L = S.clone().cholesky().expect("an inertia is positive definite").l();
    let Li = L.clone().try_inverse().expect("invertible");
    let A = &Li * DMatrix::from_diagonal(K) * Li.transpose();
    let mut w: Vec<f64> = A.symmetric_eigen().eigenvalues.iter().map(|v| v.max(0.0).sqrt()).collect();
    w.sort_by(|a, b| a.partial_cmp(b).unwrap());
    w
}

/// The readings: the servo's design and resonance check on the flexible PUMA (iii), the
/// near-minimum-time arrival against `t*`, the sliding-mode chattering with and without the
/// boundary layer, and computed torque (N-E) under model error. Returns the report section.
pub fn readings(root: &Path, json_out: &mut serde_json::Map<String, Value>) -> Result<String> {
    let mut s = String::from(
        "\n## Fu's joint-space controllers: readings (§§5.2-5.6)\n\nComputed by `cargo xtask reproduce` from the shipped scenarios; the single-joint checks of (5.3-29), (5.3-48), (5.3-53), (5.3-56), the error poles of (5.3-67), the minimum time on the linear model, the sliding decay (5.5-7) and the step response (5.6-24) are tests (`tests/it/fu_joint.rs`; docs/reproduction.md).\n\n",
    );
    // (iii) The servo on the flexible PUMA.
    let (sc, model) = load(root, "puma560_flex_pd_servo")?;
    let config = servo_config(&sc.controller).context("a servo scenario")?;
    let seed = sc.seed(&model);
    let design = PdServoDesign::new(&model, &config, sc.T, &seed).map_err(|(f, r)| anyhow::anyhow!("{f}: {r}"))?;
    let (n, m) = (model.n(), model.m());
    let mut data = dy::Data::<f64>::new(&model);
    let mut x = DVector::zeros(model.nv());
    x.rows_mut(0, n).copy_from_slice(&seed);
    let M = dy::inertia(&model, &mut data, &x).clone_owned();
    let Ks = DVector::from_column_slice(model.stiffness());
    let Mdd = M.view((n, n), (m, m)).clone_owned();
    let Mqq = M.view((0, 0), (n, n)).clone_owned();
    let Mqd = M.view((0, n), (n, m)).clone_owned();
    let schur = &Mdd - Mqd.transpose() * Mqq.clone().try_inverse().context("M_qq")? * &Mqd;
    let clamped = modes(&Mdd, &Ks);
    let free = modes(&schur, &Ks);
    s.push_str("### (iii) The servo's resonance bound on `puma560_flex`\n\n`k_stiff` of joint i is the K_s of the fictitious joint in its link; `omega_r = sqrt(k_stiff / D_ii)` (5.3-42) with `D_ii` the arm's joint-side inertia (with armature) at the start pose; `omega_n = omega_r / 2` (5.3-39); gains (5.3-36), (5.3-38) at zeta = 1 with the motor-side `J_eff = n^2 D_ii`, `f_eff = n^2 b_i`.\n\n| joint | D_ii (kg m^2) | k_stiff (N m/rad) | omega_r (rad/s) | omega_n (rad/s) | K_p (V/rad) | K_v (V s/rad) |\n|---|---|---|---|---|---|---|\n");
    let mut joints = Vec::new();
    for i in 0..n {
        let D_ii = design.J_eff[i] / (config.motors[i].n * config.motors[i].n);
        let _ = writeln!(
            s,
            "| {} | {:.4} | {:.0} | {:.2} | {:.2} | {:.4} | {:.4} |",
            i + 1,
            D_ii,
            model.stiffness()[i],
            design.omega_r[i],
            design.omega_n[i],
            design.K_p[i],
            design.K_v[i]
        );
        joints.push(json!({"D_ii": D_ii, "k_stiff": model.stiffness()[i], "omega_r": design.omega_r[i], "omega_n": design.omega_n[i], "K_p": design.K_p[i], "K_v": design.K_v[i]}));
    }
    let min_r = design.omega_r.iter().copied().fold(f64::INFINITY, f64::min);
    let _ = writeln!(
        s,
        "\nThe linearised arm at the start pose (springs only, gravity stiffness left out): lowest flexible mode {:.2} rad/s with the actual joints clamped, {:.2} rad/s with them free (all modes clamped: {}; free: {}). The lowest Fu `omega_r` is {min_r:.2} rad/s: {:.2} times the clamped and {:.2} times the free lowest mode. Fu's single-joint (5.3-42) puts the whole link inertia `D_ii` on the spring; the arm's modes see only what is outboard of each spring (clamped) or the coupled inertia (free), so the per-joint bound is a different number from the arm's lowest mode.",
        clamped[0],
        free[0],
        clamped.iter().map(|w| format!("{w:.1}")).collect::<Vec<_>>().join(", "),
        free.iter().map(|w| format!("{w:.1}")).collect::<Vec<_>>().join(", "),
        min_r / clamped[0],
        min_r / free[0]
    );
    // Residual vibration at omega_n = omega_r/2 and omega_n = omega_r.
    let vib = |tr: &Trace| sim::RunMetrics::of(tr, &sc.trajectory, model.task_space()).residual_vibration_rad;
    let half = sim::run_scenario(&model, &sc)?;
    let mut at_r = sc.clone();
    if let LawConfig::PdServo(flexarm_control::pd_servo::PdServoConfig { omega_n, allow_resonance, .. }) =
        &mut at_r.controller.law
    {
        *omega_n = design.omega_r.clone();
        *allow_resonance = true;
    }
    let mut refused = at_r.clone();
    if let LawConfig::PdServo(flexarm_control::pd_servo::PdServoConfig { allow_resonance, .. }) =
        &mut refused.controller.law
    {
        *allow_resonance = false;
    }
    let refusal = match sim::run_scenario(&model, &refused) {
        Err(e) => e.to_string(),
        Ok(_) => "accepted (unexpected)".into(),
    };
    let full = sim::run_scenario(&model, &start_as(at_r, &half))?;
    let (v_half, v_full) = (vib(&half), vib(&full));
    let diverged =
        full.divergence.as_ref().map(|d| format!(" (diverged at t = {:.3} s: {})", d.t, d.what)).unwrap_or_default();
    let _ = writeln!(
        s,
        "\nResidual vibration (the largest standard deviation of a deflection over the 2 s after the move, as in the comparison table): {v_half:.3e} rad at omega_n = omega_r/2, {v_full:.3e} rad at omega_n = omega_r{diverged}; ratio {:.2}. Without `allow_resonance` the second design is refused: \"{refusal}\".",
        v_full / v_half
    );
    json_out.insert(
        "pd_servo_puma560_flex".into(),
        json!({"joints": joints, "clamped_modes_rad_s": clamped, "free_modes_rad_s": free,
            "residual_vibration_half_rad": v_half, "residual_vibration_full_rad": v_full,
            "residual_vibration_ratio": v_full / v_half, "full_diverged": full.divergence.is_some()}),
    );
    // Near-minimum-time: arrival against t*.
    s.push_str("\n### Near-minimum-time (5.4)\n\nTime to enter (for good) the 1-mrad ball about `q_f`, against the slowest decoupled minimum time `t* = sqrt(2 |zeta_i(0)| (1/v+ + 1/|v-|))` of (5.4-15), (5.4-16) with `c = -g(q_f)`.\n\n| plant | t* (s) | 1-mrad ball after (s) | ratio | peak |tau| (N m) |\n|---|---|---|---|---|\n");
    let mut nmt = Vec::new();
    for plant in PLANTS {
        let (sc, model) = load(root, &format!("{plant}_near_min_time"))?;
        let LawConfig::NearMinTime(flexarm_control::near_min_time::NearMinTimeConfig { target, u_max, .. }) =
            &sc.controller.law
        else {
            continue;
        };
        let tr = sim::run_scenario(&model, &sc)?;
        let (n, nv) = (model.n(), model.nv());
        let (D, g) = flexarm_control::near_min_time::NearMinTime::<f64>::linearisation(&model, target);
        let xi0 = DVector::from_iterator(n, (0..n).map(|i| tr.x[i] - target[i]));
        let z0 = &D * xi0;
        let t_star = (0..n)
            .map(|i| (2.0 * z0[i].abs() * (1.0 / (u_max[i] - g[i]) + 1.0 / (u_max[i] + g[i]))).sqrt())
            .fold(0.0, f64::max);
        let last_out = (0..tr.len()).rev().find(|&k| (0..n).any(|i| (tr.x[k * nv + i] - target[i]).abs() > 1e-3));
        let t_ball = match last_out {
            Some(k) if k + 1 < tr.len() => tr.t[k + 1],
            Some(_) => f64::NAN,
            None => 0.0,
        };
        let peak = tr.tau.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let _ = writeln!(s, "| {plant} | {t_star:.3} | {} | {} | {peak:.1} |", fmt(t_ball, 3), fmt(t_ball / t_star, 2));
        nmt.push(json!({"plant": plant, "t_star_s": t_star, "t_1mrad_s": t_ball, "peak_abs_tau_nm": peak}));
    }
    json_out.insert("near_min_time".into(), Value::Array(nmt));
    // Variable structure: chattering with and without the boundary layer, residual vibration.
    s.push_str("\n### Variable structure (5.5): chattering and residual vibration\n\nThe shipped scenarios (boundary layer phi = 0.05) against the same with the pure sign (phi = 0). Reversals: samples per second at which some joint's torque increment changes sign; total variation of the torques over the run.\n\n| plant | phi | torque reversals (1/s) | torque total variation (N m) | residual vibration (rad) | max joint error (rad) |\n|---|---|---|---|---|---|\n");
    let mut vsc = Vec::new();
    for plant in PLANTS {
        let (sc, model) = load(root, &format!("{plant}_variable_structure"))?;
        let base = sim::run_scenario(&model, &sc)?;
        for phi_v in [0.05, 0.0] {
            let mut sc = start_as(sc.clone(), &base);
            if let LawConfig::VariableStructure(flexarm_control::variable_structure::VariableStructureConfig {
                phi,
                ..
            }) = &mut sc.controller.law
            {
                *phi = phi_v;
            }
            let tr = sim::run_scenario(&model, &sc)?;
            let n = model.n();
            let tau = |k: usize, i: usize| tr.tau[k * n + i];
            let reversals = (2..tr.len())
                .filter(|&k| (0..n).any(|i| (tau(k, i) - tau(k - 1, i)) * (tau(k - 1, i) - tau(k - 2, i)) < 0.0))
                .count() as f64
                / (tr.len() as f64 * tr.T);
            let tv: f64 = (1..tr.len()).map(|k| (0..n).map(|i| (tau(k, i) - tau(k - 1, i)).abs()).sum::<f64>()).sum();
            let metrics = sim::RunMetrics::of(&tr, &sc.trajectory, model.task_space());
            let _ = writeln!(
                s,
                "| {plant} | {phi_v} | {reversals:.0} | {tv:.1} | {} | {} |",
                if metrics.residual_vibration_rad.is_finite() {
                    format!("{:.2e}", metrics.residual_vibration_rad)
                } else {
                    "-".into()
                },
                fmt(metrics.max_joint_err_rad, 5)
            );
            vsc.push(json!({"plant": plant, "phi": phi_v, "reversals_per_s": reversals, "torque_total_variation_nm": tv,
                "residual_vibration_rad": metrics.residual_vibration_rad, "max_joint_err_rad": metrics.max_joint_err_rad}));
        }
    }
    json_out.insert("variable_structure_chattering".into(), Value::Array(vsc));
    // Computed torque N-E under model error.
    s.push_str("\n### Computed torque, N-E form (5.3-69), under model error\n\nThe `puma560_3j_computed_torque_ne` move with the plant changed and the design model kept.\n\n| plant | max joint error (rad) | max position error (m) |\n|---|---|---|\n");
    let (sc, model) = load(root, "puma560_3j_computed_torque_ne")?;
    let mut ne = Vec::new();
    for (label, payload, inertia) in [
        ("exact", None, None),
        ("2.5 kg payload (the PUMA 560's rated maximum)", Some(2.5), None),
        ("+-10 % inertia error (seed 7)", None, Some(0.1)),
    ] {
        let mut sc = sc.clone();
        sc.plant.payload = payload.map(|mass| sim::Payload { mass, com: (0.0, 0.0, 0.0), inertia: (0.0, 0.0, 0.0) });
        sc.plant.inertia_error = inertia.map(|fraction| sim::InertiaError { fraction, seed: 7 });
        let tr = sim::run_scenario(&model, &sc)?;
        let mt = sim::RunMetrics::of(&tr, &sc.trajectory, model.task_space());
        let _ = writeln!(s, "| {label} | {:.3e} | {:.3e} |", mt.max_joint_err_rad, mt.max_pos_err_m);
        ne.push(json!({"plant": label, "max_joint_err_rad": mt.max_joint_err_rad, "max_pos_err_m": mt.max_pos_err_m}));
    }
    json_out.insert("computed_torque_ne_model_error".into(), Value::Array(ne));
    s.push_str(&resolved_readings(root, json_out)?);
    Ok(s)
}

/// Resolved motion readings: tracking on every plant (exact, 10 % inertia error, 2.5-kg payload),
/// and whether the non-collocated RMRC on the flexible PUMA is stable.
fn resolved_readings(root: &Path, json_out: &mut serde_json::Map<String, Value>) -> Result<String> {
    let mut s = String::from(
        "\n### Resolved motion (5.7): tracking under model error\n\nMax hand position error (m) and orientation error (rad, yaw-pitch-roll tasks) of each scenario with the plant exact, with a +-10 % inertia error (seed 7) and with a 2.5-kg payload (the PUMA 560's rated maximum; 1 kg on the planar arms; added to the force-control scenarios' own load), the design model kept; the varied runs start where the exact run started.\n\n| scenario | exact | 10 % inertia error | payload | diverged |\n|---|---|---|---|---|\n",
    );
    let mut rows = Vec::new();
    for name in RESOLVED {
        let (sc, model) = load(root, name)?;
        let payload_kg = if name.starts_with("puma") { 2.5 } else { 1.0 };
        let mut cells = Vec::new();
        let mut any_div = Vec::new();
        let mut js = serde_json::Map::new();
        let exact = sim::run_scenario(&model, &sc)?;
        for (label, inertia, payload) in
            [("exact", None, None), ("inertia_error", Some(0.1), None), ("payload", None, Some(payload_kg))]
        {
            // The varied plants start where the exact run started (a changed plant may have no
            // static equilibrium under the controller's first torque), and keep the scenario's
            // own payload (the force-control load): a payload variation adds to it.
            let mut sc = if label == "exact" { sc.clone() } else { start_as(sc.clone(), &exact) };
            sc.plant.inertia_error = inertia.map(|fraction| sim::InertiaError { fraction, seed: 7 });
            if let Some(mass) = payload {
                let own = sc.plant.payload.as_ref().map_or(0.0, |p| p.mass);
                let inertia = sc.plant.payload.as_ref().map_or((0.0, 0.0, 0.0), |p| p.inertia);
                sc.plant.payload = Some(sim::Payload { mass: own + mass, com: (0.0, 0.0, 0.0), inertia });
            }
            let tr = if label == "exact" { exact.clone() } else { sim::run_scenario(&model, &sc)? };
            let m = sim::RunMetrics::of(&tr, &sc.trajectory, model.task_space());
            cells.push(if m.max_orient_err_rad.is_finite() {
                format!("{:.2e} / {:.2e}", m.max_pos_err_m, m.max_orient_err_rad)
            } else {
                format!("{:.2e}", m.max_pos_err_m)
            });
            if let Some(d) = &tr.divergence {
                any_div.push(format!("{label}: t = {:.3} s", d.t));
            }
            js.insert(label.into(), json!({"max_pos_err_m": m.max_pos_err_m, "max_orient_err_rad": m.max_orient_err_rad, "diverged": m.diverged, "residual_vibration_rad": m.residual_vibration_rad}));
        }
        let _ = writeln!(
            s,
            "| `{name}` | {} | {} | {} | {} |",
            cells[0],
            cells[1],
            cells[2],
            if any_div.is_empty() { "no".into() } else { any_div.join(", ") }
        );
        rows.push(json!({"scenario": name, "runs": Value::Object(js)}));
    }
    json_out.insert("resolved_motion".into(), Value::Array(rows));
    s.push_str(&rmfc_readings(root, json_out)?);
    Ok(s)
}

/// RMFC: the steady hand error against the load with and without force convergence (free
/// motion), and the contact force against the environment's stiffness.
fn rmfc_readings(root: &Path, json_out: &mut serde_json::Map<String, Value>) -> Result<String> {
    let (sc, model) = load(root, "puma560_rmfc")?;
    let arm_mass = model.total_mass();
    let mut s = format!(
        "\n### Resolved motion force control (5.7.3)\n\nFree motion (`puma560_rmfc`): the load beyond the wrist sensor varied, the controller's `M` (5.7-43) matched to it; hand position error at the end of the run (2 s after the move) and its maximum, with force convergence (N = 1) and plain (5.7-44). The PUMA 560's links weigh {arm_mass:.2} kg.\n\n| load (kg) | final error, converged (m) | max, converged (m) | final error, plain (m) | max, plain (m) |\n|---|---|---|---|---|\n"
    );
    let end = |tr: &Trace| (0..3).map(|i| tr.error(tr.len() - 1, i).powi(2)).sum::<f64>().sqrt();
    let mut free = Vec::new();
    for mass in [0.5, 2.0, 5.0, 10.0, 20.0] {
        let mut cells = Vec::new();
        let mut js = serde_json::Map::new();
        for converged in [true, false] {
            let mut sc = sc.clone();
            if let LawConfig::Rmfc(flexarm_control::resolved_motion::RmfcConfig { mass: m, convergence, .. }) =
                &mut sc.controller.law
            {
                *m = mass;
                if !converged {
                    *convergence = None;
                }
            }
            if let Some(p) = &mut sc.plant.payload {
                p.mass = mass;
            }
            let tr = sim::run_scenario(&model, &sc)?;
            let m = sim::RunMetrics::of(&tr, &sc.trajectory, model.task_space());
            let div = tr.divergence.as_ref().map(|d| format!(" (diverged at {:.2} s)", d.t)).unwrap_or_default();
            cells.push(format!("{:.2e}{div}", end(&tr)));
            cells.push(format!("{:.2e}", m.max_pos_err_m));
            js.insert(
                if converged { "converged" } else { "plain" }.into(),
                json!({"final_err_m": end(&tr), "max_err_m": m.max_pos_err_m, "diverged": m.diverged}),
            );
        }
        let _ = writeln!(s, "| {mass} | {} | {} | {} | {} |", cells[0], cells[1], cells[2], cells[3]);
        free.push(json!({"load_kg": mass, "runs": Value::Object(js)}));
    }
    json_out.insert("rmfc_free_motion".into(), Value::Array(free));
    s.push_str("\nContact (`puma560_rmfc_contact`, an extension): 20 N commanded along the plane's normal, position control tangentially, contact damping 200 N s/m; the first time after which the contact force stays within 2 % of 20 N up to t = 2 s, the largest error over 0.5-2 s and over 2-3 s, and the samples out of contact.\n\n| k_e (N/m) | within 2 % from (s) | max error 0.5-2 s | max error 2-3 s | samples out of contact |\n|---|---|---|---|---|\n");
    let (sc, model) = load(root, "puma560_rmfc_contact")?;
    let mut contact = Vec::new();
    for k_e in [1e4, 3e4, 1e5] {
        let mut sc = sc.clone();
        if let Some(e) = &mut sc.environment {
            e.stiffness = k_e;
        }
        let tr = sim::run_scenario(&model, &sc)?;
        let f: Vec<f64> = (0..tr.len()).map(|k| tr.contact_force[k * 3 + 2]).collect();
        let lost = f.iter().skip(1).filter(|v| **v <= 0.0).count();
        let window = |t0: f64, t1: f64| {
            (0..tr.len())
                .filter(|&k| tr.t[k] >= t0 && tr.t[k] <= t1)
                .map(|k| (f[k] - 20.0).abs() / 20.0)
                .fold(0.0, f64::max)
        };
        let settle = (0..tr.len())
            .find(|&k| (k..tr.len()).filter(|&j| tr.t[j] <= 2.0).all(|j| (f[j] - 20.0).abs() <= 0.4))
            .map_or(f64::NAN, |k| tr.t[k]);
        let (mid, late) = (window(0.5, 2.0), window(2.0, 3.0));
        let _ =
            writeln!(s, "| {k_e:.0e} | {} | {:.2} % | {:.2} % | {lost} |", fmt(settle, 3), mid * 100.0, late * 100.0);
        contact.push(json!({"k_e": k_e, "settle_s": settle, "max_rel_err_0_5_2s": mid, "max_rel_err_2_3s": late, "samples_out_of_contact": lost}));
    }
    json_out.insert("rmfc_contact".into(), Value::Array(contact));
    Ok(s)
}

/// `sc` started where `base` started (for variants whose first torque has no smooth static
/// equilibrium, such as the pure sign of sliding-mode control).
fn start_as(mut sc: Scenario, base: &Trace) -> Scenario {
    let nv = base.n + base.m;
    sc.initial = sim::Initial::Given { x: base.x[..nv].to_vec(), v: base.v[..nv].to_vec() };
    sc
}

fn fmt(v: f64, digits: usize) -> String {
    if v.is_finite() { format!("{v:.digits$}") } else { "-".into() }
}
