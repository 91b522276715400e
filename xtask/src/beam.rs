//! Flexible links from beam properties in `cargo xtask reproduce`: the generated bulk model's
//! convergence to the Euler-Bernoulli continuum (clamped-free modes for both stiffness rules,
//! fitted orders, a log-log figure), the static tip deflection, the free hub with inertia, the
//! EI the paper's K_s corresponds to, and the lowest flexible modes of the shipped flexible
//! models (report.md section and `summary.json` key `beam`).

use crate::figures::write_figure;
use anyhow::{Context, Result};
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::beam::{BeamRule, CLAMPED_FREE_BETA_L, hub_beam_roots};
use flexarm_model::generate::beam_on_hub;
use flexarm_report::plot::{Panel, Style};
use flexarm_timescale::modes::{Joints, modes};
use nalgebra::DVector;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

const COLORS: [&str; 3] = ["#1f4e9c", "#b22222", "#2e8b57"];
const NS: [usize; 10] = [1, 2, 3, 4, 6, 8, 12, 16, 24, 32];
const EI: f64 = 2.0;
const RHO_A: f64 = 3.0;
const L: f64 = 1.5;

fn omega_exact(k: usize) -> f64 {
    CLAMPED_FREE_BETA_L[k].powi(2) * (EI / (RHO_A * L.powi(4))).sqrt()
}

fn fit_order(ns: &[usize], errs: &[f64]) -> f64 {
    let xs: Vec<f64> = ns.iter().map(|&n| (n as f64).ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.abs().ln()).collect();
    let k = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / k, ys.iter().sum::<f64>() / k);
    -xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>()
        / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>()
}

/// The section and `summary.json` `beam`.
pub fn readings(root: &Path, out: &Path, json_out: &mut serde_json::Map<String, Value>) -> Result<String> {
    let mut s = String::from(
        "\n## Flexible links from beam properties\n\nA uniform beam (EI = 2 N m^2, rho_A = 3 kg/m, L = 1.5 m) on a hub, declared in the RON as a beam of N segments (`generate::beam_on_hub`), against the Euler-Bernoulli continuum. Rules: *Hencky* (default) root spring 2EI/l (the root's half segment), inner EI/l; *uniform* EI/l everywhere. Modes by `flexarm_timescale::modes` (hub locked: clamped-free, beta_n L = 1.8751, 4.6941, 7.8548). Relative errors of the natural frequencies:\n\n| N | Hencky mode 1 | mode 2 | mode 3 | uniform mode 1 | mode 2 | mode 3 | Hencky tip deflection / (PL^3/3EI) - 1 |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut rows = Vec::new();
    let mut errs = [[vec![], vec![], vec![]], [vec![], vec![], vec![]]];
    for &N in &NS {
        let mut cells = Vec::new();
        let mut row = json!({"N": N});
        for (ri, rule) in [BeamRule::Hencky, BeamRule::Uniform].into_iter().enumerate() {
            let m = beam_on_hub(N, rule, EI, RHO_A, L, 0.0, 0.0)?;
            let md = modes(&m, &DVector::zeros(m.nv()), Joints::Locked).context("modes")?;
            let mut e = Vec::new();
            for k in 0..3 {
                let v = md.omega.get(k).map_or(f64::NAN, |w| w / omega_exact(k) - 1.0);
                e.push(v);
                errs[ri][k].push(v);
                cells.push(if v.is_nan() { "-".to_string() } else { format!("{:+.2e}", v) });
            }
            row[format!("{rule:?}").to_lowercase()] =
                json!({"mode_errors": e, "omega": md.omega.iter().take(3).collect::<Vec<_>>()});
        }
        // The tip compliance of the Hencky chain with the hub locked: J_d K^-1 J_d^T (y row).
        let m = beam_on_hub(N, BeamRule::Hencky, EI, RHO_A, L, 0.0, 0.0)?;
        let mut d = Data::<f64>::new(&m);
        let J = dy::jacobian(&m, &mut d, &DVector::zeros(m.nv())).clone();
        let y_tip: f64 = (0..m.m()).map(|i| J[(1, m.n() + i)].powi(2) / m.stiffness()[i]).sum();
        let tip_err = y_tip / (L.powi(3) / (3.0 * EI)) - 1.0;
        row["hencky_tip_load_error"] = json!(tip_err);
        let _ = writeln!(s, "| {N} | {} | {:+.2e} |", cells.join(" | "), tip_err);
        rows.push(row);
    }
    // Fitted orders over N = 2..32 (mode 3 from 4).
    let mut orders = json!({});
    let _ = writeln!(
        s,
        "\nFitted convergence orders (least squares of log|error| on log N, N = 2..32; mode 3 from N = 4):\n\n| rule | mode 1 | mode 2 | mode 3 |\n|---|---|---|---|"
    );
    for (ri, name) in ["Hencky", "uniform"].iter().enumerate() {
        let mut o = Vec::new();
        for (k, e) in errs[ri].iter().enumerate() {
            let pairs: Vec<(usize, f64)> = NS
                .iter()
                .copied()
                .zip(e.iter().copied())
                .filter(|(n, v)| *n >= if k == 2 { 4 } else { 2 } && v.is_finite())
                .collect();
            let (ns, es): (Vec<usize>, Vec<f64>) = pairs.into_iter().unzip();
            o.push(fit_order(&ns, &es));
        }
        let _ = writeln!(s, "| {name} | {:.2} | {:.2} | {:.2} |", o[0], o[1], o[2]);
        orders[name.to_lowercase()] = json!(o);
    }
    // Figure: log10 |error| against log10 N.
    let mut p =
        Panel::new("clamped-free frequency error against the number of segments", "log10 N", "log10 |relative error|");
    for (ri, (name, style)) in [("Hencky", Style::Solid), ("uniform EI/l", Style::Dashed)].iter().enumerate() {
        for k in 0..3 {
            let pts: Vec<(f64, f64)> = NS
                .iter()
                .zip(&errs[ri][k])
                .filter(|(_, v)| v.is_finite() && **v != 0.0)
                .map(|(n, v)| ((*n as f64).log10(), v.abs().log10()))
                .collect();
            let (x, y): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
            p = p.line(&format!("{name}, mode {}", k + 1), &x, &y, *style, COLORS[k]);
        }
    }
    write_figure(
        out,
        "beam_convergence",
        "Beam links: convergence of the bulk model to Euler-Bernoulli",
        &[p],
        760.0,
        360.0,
    )?;
    // The free hub with inertia (the rotating arm): N = 32.
    let _ = writeln!(
        s,
        "\nThe hub free (no torque) with inertia J_h = ratio rho_A L^3 (the hub joint's reflected inertia), N = 32, Hencky, against the roots of the hub-beam frequency equation (`beam::hub_beam_roots`):\n\n| J_h / (rho_A L^3) | mode 1: model / equation (rad/s) | mode 2: model / equation (rad/s) |\n|---|---|---|"
    );
    let mut hub = Vec::new();
    for ratio in [0.05, 0.3, 2.0] {
        let m = beam_on_hub(32, BeamRule::Hencky, EI, RHO_A, L, ratio * RHO_A * L.powi(3), 0.0)?;
        let md = modes(&m, &DVector::zeros(m.nv()), Joints::Free).context("modes")?;
        let roots = hub_beam_roots(ratio, 2);
        let w: Vec<f64> = roots.iter().map(|x| x * x * (EI / (RHO_A * L.powi(4))).sqrt()).collect();
        let _ = writeln!(s, "| {ratio} | {:.4} / {:.4} | {:.4} / {:.4} |", md.omega[0], w[0], md.omega[1], w[1]);
        hub.push(json!({"ratio": ratio, "model": [md.omega[0], md.omega[1]], "equation": w}));
    }
    // The paper's arm: what EI its K_s corresponds to.
    let (_, paper) = flexarm_sim::Scenario::load(root.join("models/scenarios/collocated.ron"))?;
    let spring =
        paper.bodies().iter().find(|b| b.coord_kind == flexarm_model::CoordKind::Fictitious).context("a spring")?;
    let next = paper.bodies().iter().find(|b| b.joint == "q2").context("q2")?;
    let (a, rest) = (spring.origin_pos.norm(), next.origin_pos.norm());
    let L1 = a + rest;
    let Ks = paper.stiffness()[0];
    let ei_root = Ks * L1 / 2.0;
    let ei_tip = Ks * L1.powi(3) / (3.0 * rest * rest);
    let _ = writeln!(
        s,
        "\nThe paper's arm: link 1 is {L1:.3} m long with its one spring K_s = {Ks} N m/rad {a:.3} m from joint 1. Under the default rule with N = 1 (the spring at the root, k = 2EI/L) it corresponds to EI = K_s L / 2 = {ei_root:.1} N m^2; matching the static tip deflection under a tip load of the paper's mid-link spring, (L - a)^2 / K_s, to a uniform beam's L^3 / 3EI gives EI = {ei_tip:.1} N m^2. The two differ because the paper's spring sits mid-link, where no rule of ours puts the single spring."
    );
    // Lowest flexible modes of the shipped flexible models at their start poses.
    let _ = writeln!(
        s,
        "\nLowest flexible modes of the shipped flexible models (at the scenario's start pose):\n\n| model | joints locked (Hz) | joints free, no torque (Hz) |\n|---|---|---|"
    );
    let mut shipped = Vec::new();
    for (name, scen) in [("bodur_sezer_2link", "collocated"), ("puma560_flex", "puma560_flex_computed_torque_ne")] {
        let (sc, m) = flexarm_sim::Scenario::load(root.join(format!("models/scenarios/{scen}.ron")))?;
        let mut x = DVector::zeros(m.nv());
        x.rows_mut(0, m.n()).copy_from_slice(&sc.seed(&m));
        let lk = modes(&m, &x, Joints::Locked).context("modes")?;
        let fr = modes(&m, &x, Joints::Free).context("modes")?;
        let f = |v: &[f64]| v.iter().map(|h| format!("{h:.2}")).collect::<Vec<_>>().join(", ");
        let _ = writeln!(s, "| {name} | {} | {} |", f(&lk.hz), f(&fr.hz));
        shipped.push(json!({"model": name, "locked_hz": lk.hz, "free_hz": fr.hz}));
    }
    json_out.insert(
        "beam".into(),
        json!({"EI": EI, "rho_A": RHO_A, "L": L, "rows": rows, "fitted_orders": orders, "free_hub": hub,
            "paper_arm": {"L1": L1, "spring_at": a, "K_s": Ks, "EI_root_rule_N1": ei_root, "EI_tip_compliance": ei_tip},
            "shipped_lowest_modes": shipped}),
    );
    Ok(s)
}

/// Controllers designed on the one-segment arm, run on plants of N segments per link.
pub fn reduced_study(root: &Path, json_out: &mut serde_json::Map<String, Value>) -> Result<String> {
    use flexarm_model::generate::two_link_beam_arm;
    let mut s = String::from(
        "\n## Controllers on reduced models, plants discretised finely\n\nThe paper's arm as beams (`generate::two_link_beam_arm`: links of 0.5 m and 10 kg, uniform, EI = 100 N m^2 so that the one-segment link has K_s = 400 N m/rad, at the root by the Hencky rule; the paper's own model has it mid-link with 2 + 8 kg, so these are not Figs. 4-7's numbers). Each controller of the paper's scenarios (`collocated`, `noncollocated`, `adaptive`: same path, poles, T) is designed on the one-segment model and runs on plants with N segments in link 1 (`sim::run_reduced`: it measures the link's total bending, the sum of the plant's segment angles). The RK4 step is cut so that h omega_max <= 2 for the plant's highest locked mode. Columns: max end-point error over the path (% of the radius) / residual vibration after it (largest std of a segment angle, mrad) / wall time of the run (s).\n\n| plant | highest mode (Hz) | h (ms) |",
    );
    let controllers = ["collocated", "noncollocated", "adaptive"];
    for c in controllers {
        let _ = write!(s, " {c} |");
    }
    s.push_str("\n|---|---|---|---|---|---|\n");
    let design = two_link_beam_arm(1, 100.0, None, 0.0)?;
    let mut rows = Vec::new();
    let mut wall = std::collections::BTreeMap::new();
    let run_case = |sc: &flexarm_sim::Scenario,
                    plant: &flexarm_model::Model,
                    design: &flexarm_model::Model|
     -> Result<(f64, f64, f64, Option<f64>)> {
        let t0 = std::time::Instant::now();
        let tr = flexarm_sim::run_reduced(design, plant, sc)?;
        let secs = t0.elapsed().as_secs_f64();
        let mt = flexarm_sim::metrics::RunMetrics::of(&tr, &sc.trajectory, plant.task_space());
        Ok((mt.max_pos_err_pct_of_path, mt.residual_vibration_rad * 1e3, secs, tr.divergence.as_ref().map(|d| d.t)))
    };
    let step_for = |sc: &flexarm_sim::Scenario, plant: &flexarm_model::Model| -> Result<(f64, f64)> {
        let x = DVector::zeros(plant.nv());
        let md = modes(plant, &x, Joints::Locked).context("modes")?;
        let wmax = md.omega.iter().copied().fold(0.0, f64::max);
        let base = (sc.T / sc.h).round();
        let subs = base.max((sc.T * wmax / 2.0).ceil());
        Ok((wmax / std::f64::consts::TAU, sc.T / subs))
    };
    // Link 1 flexible (the design model with one segment), then both links (one segment each).
    let design2 = two_link_beam_arm(1, 100.0, Some(1), 100.0)?;
    let mut cases = Vec::new();
    for N in [1usize, 2, 4, 8, 16] {
        cases.push((format!("link 1 in {N} segments"), N, false, &design, two_link_beam_arm(N, 100.0, None, 0.0)?));
    }
    for N in [1usize, 8] {
        cases.push((
            format!("both links in {N} segments"),
            N,
            true,
            &design2,
            two_link_beam_arm(N, 100.0, Some(N), 100.0)?,
        ));
    }
    // (N, highest mode Hz, h, nv) of the link-1 cases; divergences (controller, both, N, t).
    let mut steps: Vec<(usize, f64, f64, usize)> = Vec::new();
    let mut diverged: Vec<(&str, bool, usize, f64)> = Vec::new();
    // The same runs with the plant integrated by `ImplicitSprings` at the scenario's own step.
    let mut implicit_table = String::new();
    let mut wall_implicit = std::collections::BTreeMap::new();
    let mut worst_change: f64 = 0.0;
    for (label, N, both, design, plant) in &cases {
        let mut cells = Vec::new();
        let mut row = json!({"plant": label, "N": N, "two_flexible": both});
        let mut hz_h = (0.0, 0.0);
        let mut imp_cells = Vec::new();
        let mut imp_row = serde_json::Map::new();
        let mut h_own = 0.0;
        for c in controllers {
            let (mut sc, _) = flexarm_sim::Scenario::load(root.join(format!("models/scenarios/{c}.ron")))?;
            let mut si = sc.clone();
            si.integrator = flexarm_sim::Integrator::ImplicitSprings;
            h_own = si.h;
            let implicit = run_case(&si, plant, design);
            hz_h = step_for(&sc, plant)?;
            sc.h = hz_h.1;
            match run_case(&sc, plant, design) {
                Ok((err, vib, secs, div)) => {
                    cells.push(match div {
                        Some(t) => format!("diverges at t = {t:.2} s"),
                        None => format!("{err:.3} / {vib:.3} / {secs:.2}"),
                    });
                    row[c] = json!({"max_err_pct": err, "residual_vibration_mrad": vib, "seconds": secs, "diverged_at": div});
                    if c == "collocated" && !both {
                        wall.insert(*N, secs);
                    }
                    if let Some(t) = div {
                        diverged.push((c, *both, *N, t));
                    }
                }
                Err(e) => {
                    cells.push(format!("refused: {e}"));
                    row[c] = json!({"error": e.to_string()});
                }
            }
            match implicit {
                Ok((err, vib, secs, div)) => {
                    imp_cells.push(match div {
                        Some(t) => format!("diverges at t = {t:.2} s"),
                        None => format!("{err:.3} / {vib:.3} / {secs:.2}"),
                    });
                    // The change from the RK4 run's error (both runs finished).
                    if let (None, Some(e_rk)) = (div, row[c]["max_err_pct"].as_f64())
                        && row[c]["diverged_at"].is_null()
                    {
                        worst_change = worst_change.max((err - e_rk).abs());
                    }
                    imp_row.insert(
                        c.into(),
                        json!({"max_err_pct": err, "residual_vibration_mrad": vib, "seconds": secs, "diverged_at": div}),
                    );
                    if c == "collocated" && !both {
                        wall_implicit.insert(*N, secs);
                    }
                }
                Err(e) => {
                    imp_cells.push(format!("refused: {e}"));
                    imp_row.insert(c.into(), json!({"error": e.to_string()}));
                }
            }
        }
        row["implicit"] = json!({"h": h_own, "runs": imp_row});
        let _ = writeln!(implicit_table, "| {label} | {:.3} | {} |", h_own * 1e3, imp_cells.join(" | "));
        let _ = writeln!(s, "| {label} | {:.1} | {:.3} | {} |", hz_h.0, hz_h.1 * 1e3, cells.join(" | "));
        if !both {
            steps.push((*N, hz_h.0, hz_h.1, plant.nv()));
        }
        rows.push(row);
    }
    let ratio = wall.get(&16).copied().unwrap_or(f64::NAN) / wall.get(&1).copied().unwrap_or(f64::NAN);
    let one_link = |c: &str| diverged.iter().filter(|d| d.0 == c && !d.1).map(|d| d.2).min();
    let latest = diverged.iter().filter(|d| !d.1 && d.0 != "collocated").map(|d| d.3).fold(0.0, f64::max);
    let fmt_n = |n: Option<usize>| n.map_or("never".to_string(), |n| format!("from N = {n} on"));
    let both_one: Vec<&str> = diverged.iter().filter(|d| d.1 && d.2 == 1).map(|d| d.0).collect();
    let _ = writeln!(
        s,
        "\nWhere each controller stops working (link 1 flexible): collocated diverges {}, composite {}, adaptive {}; the latest divergence is at t = {latest:.2} s. Our reading of the divergences is spillover, the first unmodelled mode driven unstable by the fast feedback on the measured bending. The collocated law's error is the static deflection it leaves uncompensated. With both links flexible, the laws that diverge already on the one-segment plant: {}. Measured, not tuned: the paper's poles and gains unchanged.",
        fmt_n(one_link("collocated")),
        fmt_n(one_link("noncollocated")),
        fmt_n(one_link("adaptive")),
        if both_one.is_empty() { "none".to_string() } else { both_one.join(", ") }
    );
    let at = |n: usize| steps.iter().find(|s| s.0 == n).copied();
    if let (Some(s1), Some(s16)) = (at(1), at(16)) {
        let _ = writeln!(
            s,
            "\nSimulation time of the collocated run (4 s of path + 2 s of hold) by RK4: {:.2} s with the 16-segment plant against {:.2} s with the one-segment plant, {ratio:.1}x (wall times on this 2-core machine vary by up to 2x between runs): the 16-segment plant's highest mode ({:.0} Hz) needs an RK4 step {:.1} times shorter, and it has {} coordinates instead of {}.",
            wall.get(&16).copied().unwrap_or(f64::NAN),
            wall.get(&1).copied().unwrap_or(f64::NAN),
            s16.1,
            s1.2 / s16.2,
            s16.3,
            s1.3
        );
    }
    // The plant by ImplicitSprings at the scenario's step.
    let ratio_imp = wall_implicit.get(&16).copied().unwrap_or(f64::NAN) / wall.get(&1).copied().unwrap_or(f64::NAN);
    let _ = write!(
        s,
        "\nThe same runs with the plant integrated by `integrator: ImplicitSprings` (`sim::Integrator`: the springs and dampers by the trapezoidal rule, inertia, Coriolis, gravity at an explicit midpoint; second order, stable in the springs at any step) at the scenario's own step h, whatever the plant's highest mode. The largest change of a run's max error from the RK4 run above: {worst_change:.2e} % of the path (runs that finished both ways).\n\n| plant | h (ms) |"
    );
    for c in controllers {
        let _ = write!(s, " {c} |");
    }
    s.push_str("\n|---|---|---|---|---|\n");
    s.push_str(&implicit_table);
    let _ = writeln!(
        s,
        "\nSimulation time of the collocated run with the 16-segment plant by ImplicitSprings: {:.3} s, {ratio_imp:.1}x the one-segment plant's RK4 run ({:.3} s) (goal <= 10x: {}).",
        wall_implicit.get(&16).copied().unwrap_or(f64::NAN),
        wall.get(&1).copied().unwrap_or(f64::NAN),
        if ratio_imp <= 10.0 { "met" } else { "not met" },
    );
    json_out.insert(
        "reduced_models".into(),
        json!({"rows": rows, "wall_ratio_16_vs_1": ratio, "wall_ratio_16_implicit_vs_1": ratio_imp,
            "implicit_max_err_change_pct": worst_change}),
    );
    Ok(s)
}

/// Scenarios with beam links that join the comparison table (their rows follow Fu's); the PUMA
/// pairs are read by [`tube_study`].
pub const COMPARISON: &[&str] = &[
    "two_link_beam_arm_collocated_fine",
    "puma560_tubes_computed_torque_ne",
    "puma560_tubes_computed_torque_ne_fine",
    "puma560_tubes_pd_servo",
    "puma560_tubes_pd_servo_fine",
];

/// A run of the comparison loop: scenario, controller model, finer plant, trace, wall time (s).
pub type Run = (flexarm_sim::Scenario, flexarm_model::Model, Option<flexarm_model::Model>, flexarm_sim::Trace, f64);

/// Each beam's total in-plane bending (the sum of its `_bend1_` segment angles) along a run:
/// `(link, series)`.
fn tube_bending(plant: &flexarm_model::Model, tr: &flexarm_sim::Trace) -> Vec<(String, Vec<f64>)> {
    let n = plant.n();
    plant
        .beams()
        .iter()
        .map(|b| {
            let cols: Vec<usize> = b
                .joints
                .iter()
                .filter(|j| j.contains("_bend1_"))
                .filter_map(|j| plant.body_by_joint(j))
                .map(|body| plant.coords().coord_of(body).0 - n)
                .collect();
            (b.link.clone(), (0..tr.len()).map(|k| cols.iter().map(|&j| tr.delta(k, j)).sum()).collect())
        })
        .collect()
}

/// The PUMA 560 with aluminium-tube links: modes of the one- and eight-segment models, and Fu's
/// controllers designed on the one-segment model run on both plants (from the comparison runs).
pub fn tube_study(
    runs: &std::collections::BTreeMap<String, Run>,
    json_out: &mut serde_json::Map<String, Value>,
) -> Result<String> {
    let mut s = String::from(
        "\n### PUMA 560 with aluminium-tube links\n\n`puma560_tubes.ron` / `puma560_tubes_fine.ron`: Corke's PUMA 560 with the upper arm (link 2, 0.4318 m) and the forearm (link 4, 0.4318 m) as 6061-T6 tubes (E = 68.9 GPa; 2.0 in x 0.065 in wall, EI = 5309.6 N m^2; 1.5 in x 0.049 in wall, EI = 1687.7 N m^2; the links' URDF masses spread along them; in-plane bending only; 1 % damping on each tube's first mode), one segment per tube (m = 2, the controllers' model) and eight (m = 16, the plant). Modes at the start of the move, joints free (Hz):\n\n| model | coordinates | lowest modes | highest |\n|---|---|---|---|\n",
    );
    let mut models_json = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for (sc, model, plant, _, _) in runs.values().filter(|r| r.1.name().starts_with("puma560_tubes")) {
        for m in std::iter::once(model).chain(plant.as_ref()) {
            if !seen.insert(m.name().to_string()) {
                continue;
            }
            let mut x = DVector::zeros(m.nv());
            x.rows_mut(0, m.n()).copy_from_slice(&sc.seed(m));
            let md = modes(m, &x, Joints::Free).context("tube modes")?;
            let low: Vec<String> = md.hz.iter().take(4).map(|h| format!("{h:.1}")).collect();
            let _ = writeln!(s, "| {} | {} | {} | {:.0} |", m.name(), m.nv(), low.join(", "), md.hz[md.hz.len() - 1]);
            models_json.push(json!({"model": m.name(), "nv": m.nv(), "free_hz": md.hz}));
        }
    }
    s.push_str("\nFu's laws designed on the one-segment model, on the one-segment plant and on the eight-segment plant (`plant_model`; the controller reads each tube's total bending where it reads a deflection). Tube bending: the sum of a tube's segment angles; residual: its largest std over the 2 s after the move. Wall time: this run of the comparison loop.\n\n| controller | plant | max joint err (rad) | max pos err (% of path) | peak tube bending (mrad) | residual tube bending (rad) | wall time (s) |\n|---|---|---|---|---|---|---|\n");
    let mut rows = Vec::new();
    for base in ["puma560_tubes_computed_torque_ne", "puma560_tubes_pd_servo"] {
        let mut times = Vec::new();
        for name in [base.to_string(), format!("{base}_fine")] {
            let Some((sc, model, plant, tr, secs)) = runs.get(&name) else { continue };
            let p = plant.as_ref().unwrap_or(model);
            let mt = flexarm_sim::RunMetrics::of(tr, &sc.trajectory, model.task_space());
            let bend = tube_bending(p, tr);
            let dur = tr.trajectory_duration;
            let after: Vec<usize> = (0..tr.len()).filter(|&k| tr.t[k] > dur + 1e-9).collect();
            let peak = bend.iter().flat_map(|(_, v)| v.iter()).fold(0.0f64, |a, v| a.max(v.abs()));
            let resid = bend
                .iter()
                .map(|(_, v)| {
                    let w: Vec<f64> = after.iter().map(|&k| v[k]).collect();
                    let mean = w.iter().sum::<f64>() / w.len().max(1) as f64;
                    (w.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / w.len().max(1) as f64).sqrt()
                })
                .fold(0.0, f64::max);
            let _ = writeln!(
                s,
                "| {} | {} | {:.5} | {:.2} | {:.3} | {:.2e} | {:.2} |",
                tr.controller,
                p.name(),
                mt.max_joint_err_rad,
                mt.max_pos_err_pct_of_path,
                peak * 1e3,
                resid,
                secs
            );
            rows.push(json!({"scenario": name, "controller": tr.controller, "plant": p.name(),
                "max_joint_err_rad": mt.max_joint_err_rad, "max_pos_err_pct_of_path": mt.max_pos_err_pct_of_path,
                "peak_tube_bending_rad": peak, "residual_tube_bending_rad": resid, "seconds": secs,
                "diverged": mt.diverged}));
            times.push(*secs);
        }
        if let [t1, t8] = times[..] {
            let _ = writeln!(s, "| | eight-segment / one-segment wall time | | | | | {:.1}x |", t8 / t1);
        }
    }
    // The RK4 step of the fine plant: the scenario's h against h/2 and 2h.
    s.push_str("\nThe RK4 step of the eight-segment plant (max pos err, % of path, and max joint err, rad, at h/2, h and 2h; the one-segment plants run at the h of their scenarios):\n\n| scenario | h (us) | h/2 | h | 2h |\n|---|---|---|---|---|\n");
    let mut h_rows = Vec::new();
    let mut verdicts = Vec::new();
    for name in ["puma560_tubes_computed_torque_ne_fine", "puma560_tubes_pd_servo_fine"] {
        let Some((sc, model, plant, tr, _)) = runs.get(name) else { continue };
        let mut cells = Vec::new();
        let mut errs = Vec::new();
        for f in [0.5, 1.0, 2.0] {
            let t = if f == 1.0 {
                tr.clone()
            } else {
                let mut s2 = sc.clone();
                s2.h = sc.h * f;
                // 2h is above RK4's stable step, which the simulator now refuses at load; the
                // override runs it to show what the check prevents.
                s2.allow_unstable_step = f > 1.0;
                flexarm_sim::run_scenario_with(model, plant.as_ref(), &s2)?
            };
            let mt = flexarm_sim::RunMetrics::of(&t, &sc.trajectory, model.task_space());
            cells.push(format!("{:.4} % / {:.5}", mt.max_pos_err_pct_of_path, mt.max_joint_err_rad));
            errs.push(json!({"h": sc.h * f, "max_pos_err_pct_of_path": mt.max_pos_err_pct_of_path,
                "max_joint_err_rad": mt.max_joint_err_rad, "peak_abs_tau_nm": mt.peak_abs_tau_nm}));
        }
        let _ = writeln!(s, "| {name} | {:.2} | {} |", sc.h * 1e6, cells.join(" | "));
        let e = |i: usize| errs[i]["max_pos_err_pct_of_path"].as_f64().unwrap_or(f64::NAN);
        let (half, at_h, double) = (e(0), e(1), e(2));
        verdicts.push(format!(
            "`{name}`: h/2 changes the error by {:.1e} (relative); 2h {}",
            ((half - at_h) / at_h).abs(),
            if double > 10.0 * at_h {
                format!("multiplies it by {:.0}: numerically unstable, and no divergence bound tripped", double / at_h)
            } else {
                format!("changes it by {:.1e}", ((double - at_h) / at_h).abs())
            }
        ));
        let fine = plant.as_ref().unwrap_or(model);
        let mut x0 = DVector::zeros(fine.nv());
        x0.rows_mut(0, fine.n()).copy_from_slice(&sc.seed(model));
        let (h_stable, fastest) = flexarm_sim::step_check::rk4_stable_step(fine, &x0);
        let _ = writeln!(
            s,
            "| | RK4's stable step at the start (`step_check`): {:.2} us (fastest mode {:.3e} rad/s) | | | |",
            h_stable * 1e6,
            fastest
        );
        h_rows.push(json!({"scenario": name, "runs": errs, "rk4_stable_h": h_stable, "fastest_mode_rad_s": fastest}));
    }
    let _ = writeln!(
        s,
        "\n{}. Where 2h is unstable, the stiffness-proportional damping has given the finest segments large real eigenvalues, beyond RK4's stability interval, while |delta| and |p| stay inside the divergence bounds. The simulator now checks h against the plant's spectrum at load (`flexarm_sim::step_check`: the largest h with |R(h lambda)| <= 1 for RK4's stability polynomial R on every stable mode of the plant linearised at the start) and refuses a step above it, naming `h` and the bound; the 2h runs here set `allow_unstable_step: true` to show what it prevents.",
        verdicts.join("; ")
    );
    json_out.insert("puma_tubes".into(), json!({"models": models_json, "runs": rows, "step_check": h_rows}));
    Ok(s)
}

/// Why the composite law diverges on beams, and the fine scenario's design: the loop of the law
/// designed on one segment, closed around each link-1 plant and linearised exactly at the start
/// of the path (`flexarm_report::spillover`), beside the simulated runs of the fine scenario.
pub fn spillover_study(root: &Path, json_out: &mut serde_json::Map<String, Value>) -> Result<String> {
    use flexarm_control::spec::LawConfig;
    use flexarm_model::generate::{two_link_beam_arm, two_link_beam_arm_damped};
    use flexarm_report::spillover::composite_on_plant;
    use flexarm_sim::reduced::DeltaMap;
    const ZETA: f64 = 0.01;
    let (mut paper, _) = flexarm_sim::Scenario::load(root.join("models/scenarios/noncollocated.ron"))?;
    let fine_name = "two_link_beam_arm_composite_redefined";
    let (fine, _) = flexarm_sim::Scenario::load(root.join(format!("models/scenarios/{fine_name}.ron")))?;
    let poles = |sc: &flexarm_sim::Scenario| match &sc.controller.law {
        LawConfig::Composite(c) => Ok((c.slow.z(sc.T), c.fast.z(sc.T), c.output_weight, c.slow, c.fast)),
        other => anyhow::bail!("{} is not a composite scenario: {other:?}", sc.name),
    };
    let (zs, zf, _, _, _) = poles(&paper)?;
    let (fzs, fzf, alpha, fslow, ffast) = poles(&fine)?;
    let T = paper.T;
    let design = two_link_beam_arm(1, 100.0, None, 0.0)?;
    // The state at the path's start: the paper's scenario's static equilibrium on each plant.
    paper.hold_after = 0.0;
    paper.trajectory.duration = 0.5;
    paper.integrator = flexarm_sim::Integrator::ImplicitSprings;
    let start = |plant: &flexarm_model::Model| -> Result<(DVector<f64>, DVector<f64>, DeltaMap)> {
        let tr = flexarm_sim::run_reduced(&design, plant, &paper)?;
        let xp = DVector::from_column_slice(&tr.x[0..plant.nv()]);
        let (xd, map) = flexarm_report::spillover::design_view(&design, plant, &xp).map_err(anyhow::Error::msg)?;
        Ok((xd, xp, map))
    };
    let mut s = format!(
        "\n### Why the composite law diverges on beams\n\nThe composite law designed on the one-segment link, closed around each plant of the table above, linearised exactly at the start of the path (`flexarm_report::spillover`: the plant by dual numbers through the dynamics, gravity's stiffness included, discretised for the zero-order hold over T; the law's feedback `tau_k = L1 X_k + L2 X_(k-1)` on the plant's end point and link 1's total bending). Radius: the loop's largest eigenvalue modulus (> 1: unstable). Growing mode: the plant's flexible mode (joints free) holding most of the growing eigenvector's modal energy. The same loop on the plants with {:.0} % structural damping on the first mode (stiffness-proportional, `BeamDamping::FirstModeRatio`), and with the design of `{fine_name}.ron` (slow {:?}, fast {:?}, `output_weight: {alpha}`: the law feeds back `f(q, 0) + {alpha} (p - f(q, 0))`). Last column: that scenario run on each plant (max end-point error over the path, % of the radius / diverged).\n\n| plant | paper's poles: radius | growing eigenvalue (Hz, sampled) | growing mode: Hz (share of its energy) | plant's free modes (Hz) | 1 % damping: radius | `{fine_name}`: radius | `{fine_name}` simulated |\n|---|---|---|---|---|---|---|---|\n",
        ZETA * 100.0,
        fslow,
        ffast,
    );
    let mut rows = Vec::new();
    for N in [1usize, 2, 4, 8, 16] {
        let plant = two_link_beam_arm(N, 100.0, None, 0.0)?;
        let damped = two_link_beam_arm_damped(N, 100.0, None, 0.0, ZETA)?;
        let (xd, xp, map) = start(&plant)?;
        let an = |p: &flexarm_model::Model, zs: f64, zf: f64, a: f64| {
            composite_on_plant(&design, &xd, p, &xp, &map, T, zs, zf, a).map_err(anyhow::Error::msg)
        };
        let paper_loop = an(&plant, zs, zf, 1.0)?;
        let damped_loop = an(&damped, zs, zf, 1.0)?;
        let fine_loop = an(&plant, fzs, fzf, alpha)?;
        let tr = flexarm_sim::run_reduced(&design, &plant, &fine)?;
        let mt = flexarm_sim::metrics::RunMetrics::of(&tr, &fine.trajectory, plant.task_space());
        let div = tr.divergence.as_ref().map(|d| d.t);
        let w = &paper_loop.worst;
        let modes: Vec<String> = paper_loop.plant_free_hz.iter().take(3).map(|h| format!("{h:.2}")).collect();
        let _ = writeln!(
            s,
            "| link 1 in {N} segments | {:.4} | {:.2} | {:.2} ({:.0} %) | {} | {:.4} | {:.4} | {:.2} / {} |",
            paper_loop.spectral_radius,
            w.sampled_hz,
            w.dominant_hz,
            w.share * 100.0,
            modes.join(", "),
            damped_loop.spectral_radius,
            fine_loop.spectral_radius,
            mt.max_pos_err_pct_of_path,
            div.map_or("no".to_string(), |t| format!("at t = {t:.2} s")),
        );
        rows.push(json!({"N": N, "paper_radius": paper_loop.spectral_radius, "growing_sampled_hz": w.sampled_hz,
            "growing_mode": w.dominant_mode, "growing_mode_hz": w.dominant_hz, "growing_mode_share": w.share,
            "plant_free_hz": paper_loop.plant_free_hz, "damped_radius": damped_loop.spectral_radius,
            "fine_design_radius": fine_loop.spectral_radius, "fine_max_err_pct": mt.max_pos_err_pct_of_path,
            "fine_diverged_at": div}));
    }
    let worst_fine = rows.iter().filter_map(|r| r["fine_design_radius"].as_f64()).fold(0.0, f64::max);
    let _ = writeln!(
        s,
        "\nOur reading: the growing eigenvalue is the closed loop's fast mode, which the fast gains (3.8) place for the one-segment link (s = -60, about 10 Hz); on the beam it couples the first mode with the second (7.5-10 Hz with the joints free, inside the loop's bandwidth), which the one-segment design does not know. It is not an artefact of the undamped plants: with 1 % damping the loop is as unstable. The redefined output with slower poles (`{fine_name}.ron`) gives a largest modulus of at most {worst_fine:.4} on these plants (stable on 1-2 segments; on 4-16 the undamped plants' weakly coupled high modes sit on the unit circle within {:.0e} per sample, and none of the runs diverges in the 6 s), but the slow poles lose the quasi-static compensation: its error is that of the collocated law, not 1.5x the composite law's on one segment (the issue's goal, not met).",
        (worst_fine - 1.0).max(0.0)
    );
    json_out.insert(
        "spillover".into(),
        json!({"rows": rows, "damping_zeta": ZETA, "fine_scenario": fine_name, "fine_output_weight": alpha}),
    );
    Ok(s)
}

/// The spillover-safe variants (issue 30): the composite and adaptive laws designed on link 1 as
/// a beam of two segments by the chord rule, reading the plant's chords, with a washout on the
/// fast control; run on the 2-16-segment plants of the reduced-model study (undamped, and with
/// 1 % damping), beside the paper's laws designed on one segment. Reads `reduced_models` from
/// `json_out` (the paper's laws' rows and the one-segment reference).
pub fn spillover_safe_study(root: &Path, out: &Path, json_out: &mut serde_json::Map<String, Value>) -> Result<String> {
    use flexarm_model::generate::two_link_beam_arm_damped;
    use flexarm_sim::metrics::RunMetrics;
    const ZETA: f64 = 0.01;
    const NS: [usize; 4] = [2, 4, 8, 16];
    let variants = ["two_link_beam_arm_composite_fine", "two_link_beam_arm_adaptive_fine"];
    let rows_in = json_out
        .get("reduced_models")
        .and_then(|r| r["rows"].as_array())
        .cloned()
        .context("the reduced-model study runs first")?;
    let paper_row = |N: usize, c: &str| -> Value {
        rows_in
            .iter()
            .find(|r| r["N"] == json!(N) && r["two_flexible"] == json!(false))
            .map_or(Value::Null, |r| r[c].clone())
    };
    let reference = paper_row(1, "noncollocated")["max_err_pct"].as_f64().context("the one-segment composite row")?;
    let goal = 1.5 * reference;
    let mut s = format!(
        "\n### Spillover-safe composite and adaptive control\n\nWhat fixes the divergence: design on link 1 as a beam of **two** segments (m = 2 = n, so the fast gains (3.8) still place every pole) by the **chord rule** (`BeamRule::Chord`: root (2EI/l)/(1 - l/(3L)), inner EI/l, so that under a tip force the segment ends lie on the beam; `models/two_link_beam_arm_two_segments.ron`), let the law read the plant's **chords** (`sim::reduced::DeltaMap`: its two rigid segments follow the chords of the plant's inner and outer halves, so that the design's segment ends lie on the plant's beam), place the fast poles where the design's second mode (about 10 Hz) is controlled (s = -150 composite, -120 adaptive; the paper's slow pole s = -20), and **wash out** the fast control's deflection error below 2 rad/s (`washout`: the fast gains act on the vibration, not on the two-segment model's static mismatch, which they would otherwise turn into an end-point offset). The adaptive variant adds the robust estimator of `adaptive_robust.ron` and a 5 N m excitation. Settings chosen on another path (a clockwise circle of radius 0.15 m about (0.55, 0.05), 3 s) over the 2-16-segment plants, with and without damping, the worst max error minimised; then this table's path run once. Goal (issue 30): no divergence, max error at most 1.5x the paper's composite law on the one-segment plant ({reference:.3} % x 1.5 = {goal:.3} %). Cells: max end-point error (% of the radius) / residual vibration (mrad) / peak |tau| (N m), or the divergence; *loop radius*: the closed loop at the path's start, read from the law's own step (`flexarm_report::loops::loop_at`, the washout and the estimator's state frozen included), the plant linearised exactly (the undamped plants' high modes sit on the unit circle).\n\n| plant (link 1) | paper's composite (one segment) | paper's adaptive (one segment) | `two_link_beam_arm_composite_fine` | loop radius | 1 % damping | loop radius | `two_link_beam_arm_adaptive_fine` | loop radius | 1 % damping | loop radius |\n|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    let cell = |v: &Value| -> String {
        match v["diverged_at"].as_f64() {
            Some(t) => format!("diverges at t = {t:.2} s"),
            None => {
                match (v["max_err_pct"].as_f64(), v["residual_vibration_mrad"].as_f64(), v["peak_abs_tau_nm"].as_f64())
                {
                    (Some(e), Some(r), Some(t)) => format!("{e:.2} / {r:.3} / {t:.0}"),
                    (Some(e), Some(r), None) => format!("{e:.2} / {r:.3}"),
                    _ => "-".into(),
                }
            }
        }
    };
    let mut var_json: Vec<Value> = Vec::new();
    let mut table: Vec<Vec<String>> = NS.iter().map(|_| Vec::new()).collect();
    let mut worst: Vec<(f64, bool)> = Vec::new();
    let mut traces8: Vec<(String, flexarm_sim::Trace)> = Vec::new();
    for v in variants {
        let (sc, design, _) = flexarm_sim::Scenario::load_with_plant(root.join(format!("models/scenarios/{v}.ron")))?;
        let mut rows = Vec::new();
        let (mut worst_err, mut any_div) = (0.0f64, false);
        for (i, &N) in NS.iter().enumerate() {
            for zeta in [0.0, ZETA] {
                let plant = two_link_beam_arm_damped(N, 100.0, None, 0.0, zeta)?;
                let mut sc = sc.clone();
                sc.plant_model = None;
                let mut case = flexarm_sim::Case::new(sc.clone(), design.clone(), Some(plant.clone()))?;
                let tr = case.run()?;
                let mt = RunMetrics::of(&tr, &sc.trajectory, plant.task_space());
                let div = tr.divergence.as_ref().map(|d| d.t);
                let radius = flexarm_report::loops::loop_at(&mut case, &tr, 0)
                    .map(|la| la.spectral_radius)
                    .map_err(anyhow::Error::msg)?;
                let row = json!({"N": N, "damping_zeta": zeta, "max_err_pct": mt.max_pos_err_pct_of_path,
                    "residual_vibration_mrad": mt.residual_vibration_rad * 1e3, "diverged_at": div,
                    "peak_abs_tau_nm": mt.peak_abs_tau_nm, "loop_radius_at_start": radius, "within_goal": div.is_none() && mt.max_pos_err_pct_of_path <= goal});
                table[i].push(cell(&row));
                table[i].push(format!("{radius:.4}"));
                worst_err = worst_err.max(mt.max_pos_err_pct_of_path);
                any_div |= div.is_some();
                if N == 8 && zeta == 0.0 {
                    traces8.push((v.to_string(), tr));
                }
                rows.push(row);
            }
        }
        worst.push((worst_err, any_div));
        let controller = flexarm_sim::Case::new(sc.clone(), design.clone(), None)?.controller().name().to_string();
        var_json.push(json!({"scenario": v, "controller": controller, "design_model": design.name(),
            "worst_max_err_pct": worst_err, "diverged_anywhere": any_div, "rows": rows}));
    }
    for (i, &N) in NS.iter().enumerate() {
        let _ = writeln!(
            s,
            "| {N} segments | {} | {} | {} |",
            cell(&paper_row(N, "noncollocated")),
            cell(&paper_row(N, "adaptive")),
            table[i].join(" | ")
        );
    }
    let peak_composite = var_json[0]["rows"]
        .as_array()
        .map_or(f64::NAN, |r| r.iter().filter_map(|r| r["peak_abs_tau_nm"].as_f64()).fold(0.0, f64::max));
    let peak_adaptive8 = var_json[1]["rows"].as_array().map_or(f64::NAN, |r| {
        r.iter().filter(|r| r["N"] == json!(8)).filter_map(|r| r["peak_abs_tau_nm"].as_f64()).fold(0.0, f64::max)
    });
    let verdict = |(w, d): (f64, bool)| {
        format!(
            "{}, worst max error {w:.2} % ({:.1}x the reference: goal {})",
            if d { "diverges somewhere" } else { "diverges on no plant" },
            w / reference,
            if !d && w <= goal { "met" } else { "not met" }
        )
    };
    let _ = writeln!(
        s,
        "\nComposite variant: {}. Adaptive variant: {}. Where the goal is missed: the composite variant on the two-segment plant, whose Hencky root spring is 20 % softer than the design's chord-rule one (the finer plants are closer to the beam, and there it is within the goal); the adaptive variant everywhere, its estimator projected within 3 % of a model that is itself off; it also has torque bursts (peak |tau| up to {:.0} N m on the eight-segment plant, against at most {:.0} N m for the composite variant on any plant), which a real drive would clip. The paper's laws designed on one segment diverge on all of these plants.",
        verdict(worst[0]),
        verdict(worst[1]),
        peak_adaptive8,
        peak_composite
    );
    // The end-point error on the eight-segment plant: the paper's composite law against the variants.
    let mut panel = Panel::new(
        "end-point error, link 1 in 8 segments (the paper's law clipped at 20 %)",
        "t (s)",
        "|e| (% of radius)",
    );
    let (sc0, _) = flexarm_sim::Scenario::load(root.join("models/scenarios/noncollocated.ron"))?;
    let mut paper = sc0.clone();
    paper.integrator = flexarm_sim::Integrator::ImplicitSprings;
    let design1 = flexarm_model::generate::two_link_beam_arm(1, 100.0, None, 0.0)?;
    let plant8 = flexarm_model::generate::two_link_beam_arm(8, 100.0, None, 0.0)?;
    let tr_paper = flexarm_sim::run_reduced(&design1, &plant8, &paper)?;
    let radius = 0.2;
    let err = |tr: &flexarm_sim::Trace| -> Vec<f64> {
        (0..tr.len()).map(|k| (tr.error(k, 0).hypot(tr.error(k, 1)) / radius * 100.0).min(20.0)).collect()
    };
    panel = panel.line(
        "paper's composite, one-segment design (clipped at 20 %)",
        &tr_paper.t,
        &err(&tr_paper),
        Style::Dotted,
        "#b22222",
    );
    for ((name, tr), (style, color)) in traces8.iter().zip([(Style::Solid, "#1f4e9c"), (Style::Dashed, "black")]) {
        panel = panel.line(name.trim_start_matches("two_link_beam_arm_"), &tr.t, &err(tr), style, color);
    }
    panel.vlines.push(sc0.trajectory.duration);
    write_figure(out, "spillover_safe", "Spillover-safe variants on the eight-segment plant", &[panel], 760.0, 320.0)?;
    s.push_str("\n![the end-point error on the eight-segment plant](spillover_safe.png)\n");
    json_out.insert(
        "spillover_safe".into(),
        json!({"reference_max_err_pct": reference, "goal_max_err_pct": goal, "plants_N": NS, "damping_zeta": ZETA,
            "selection": "clockwise circle, radius 0.15 m about (0.55, 0.05), 3 s; the 2-16-segment plants with and without 1 % damping; the worst max error minimised",
            "variants": var_json}),
    );
    Ok(s)
}

/// Strain gauges instead of the chord map (issue 30): the spillover-safe composite variant reading
/// link 1's deflections from strain gauges at its design springs' stations (what a real arm can
/// measure), raw and through an extended Kalman filter, beside the same variant reading the
/// plant's chords (which no sensor gives), on the 2-16-segment plants (undamped, and with 1 %
/// damping). Writes `strain_gauges` into `json_out` (new key) and reads `spillover_safe`'s goal.
pub fn strain_gauge_study(root: &Path, json_out: &mut serde_json::Map<String, Value>) -> Result<String> {
    use flexarm_model::generate::two_link_beam_arm_damped;
    use flexarm_sim::metrics::RunMetrics;
    const ZETA: f64 = 0.01;
    const NS: [usize; 4] = [2, 4, 8, 16];
    let variants = [
        "two_link_beam_arm_composite_fine",
        "two_link_beam_arm_composite_gauges",
        "two_link_beam_arm_composite_gauges_kalman",
    ];
    let goal = json_out
        .get("spillover_safe")
        .and_then(|v| v["goal_max_err_pct"].as_f64())
        .context("the spillover-safe study runs first")?;
    let mut s = format!(
        "\n### Strain gauges instead of the chord map\n\nThe spillover-safe composite variant reads the plant's chords, which no sensor gives. Here its deflections come from strain gauges on link 1, one at each design spring's station (the root and mid-link), each reading the plant's bending moment there, calibrated by a static tip load (`sensors.strain_gauges`, `flexarm_sim::reduced::DeltaMap::strain_gauges`; exact for a static tip load, a test). `two_link_beam_arm_composite_gauges.ron` is the variant with the gauges and nothing else changed; `two_link_beam_arm_composite_gauges_kalman.ron` adds an extended Kalman filter on the two-segment design (`observer`). Neither was tuned to this table. Cells: max end-point error (% of the radius), or the divergence; the goal is {goal:.3} %.\n\n| plant (link 1) | chords (the oracle) | 1 % damping | gauges | 1 % damping | gauges + Kalman filter | 1 % damping |\n|---|---|---|---|---|---|---|\n"
    );
    let mut cells: Vec<Vec<String>> = NS.iter().map(|_| Vec::new()).collect();
    let mut var_json = Vec::new();
    for v in variants {
        let (sc, design, _) = flexarm_sim::Scenario::load_with_plant(root.join(format!("models/scenarios/{v}.ron")))?;
        let mut rows = Vec::new();
        for (i, &N) in NS.iter().enumerate() {
            for zeta in [0.0, ZETA] {
                let plant = two_link_beam_arm_damped(N, 100.0, None, 0.0, zeta)?;
                let mut sc = sc.clone();
                sc.plant_model = None;
                let tr = flexarm_sim::Case::new(sc.clone(), design.clone(), Some(plant.clone()))?.run()?;
                let mt = RunMetrics::of(&tr, &sc.trajectory, plant.task_space());
                let div = tr.divergence.as_ref().map(|d| d.t);
                cells[i].push(match div {
                    Some(t) => format!("diverges at t = {t:.2} s"),
                    None => format!("{:.2}", mt.max_pos_err_pct_of_path),
                });
                rows.push(json!({"N": N, "damping_zeta": zeta, "diverged_at": div,
                    "max_err_pct": if div.is_none() { json!(mt.max_pos_err_pct_of_path) } else { Value::Null },
                    "within_goal": div.is_none() && mt.max_pos_err_pct_of_path <= goal}));
            }
        }
        let stations = sc.sensors.strain_gauges.as_ref().map(|g| g.stations.clone());
        var_json.push(json!({"scenario": v, "stations": stations, "observer": sc.observer.is_some(), "rows": rows}));
    }
    for (i, &N) in NS.iter().enumerate() {
        let _ = writeln!(s, "| {N} segments | {} |", cells[i].join(" | "));
    }
    s.push_str("\nWhat the chord map hid: measured as a real arm measures it, the variant's fast control sees the plant's higher modes, which the root and mid-link moments carry and the chords average out. The two-segment plant has no higher modes, and there the gauges do well; the filter keeps the law running on every plant, at a few times the error. docs/reproduction.md reads the table.\n");
    json_out.insert(
        "strain_gauges".into(),
        json!({"goal_max_err_pct": goal, "plants_N": NS, "damping_zeta": ZETA, "variants": var_json}),
    );
    Ok(s)
}
