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
    for (label, N, both, design, plant) in &cases {
        let mut cells = Vec::new();
        let mut row = json!({"plant": label, "N": N, "two_flexible": both});
        let mut hz_h = (0.0, 0.0);
        for c in controllers {
            let (mut sc, _) = flexarm_sim::Scenario::load(root.join(format!("models/scenarios/{c}.ron")))?;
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
        }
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
            "\nSimulation time of the collocated run (4 s of path + 2 s of hold): {:.2} s with the 16-segment plant against {:.2} s with the one-segment plant, {ratio:.1}x (goal <= 10x: {}; wall times on this 2-core machine vary by up to 2x between runs): the 16-segment plant's highest mode ({:.0} Hz) needs an RK4 step {:.1} times shorter, and it has {} coordinates instead of {}.",
            wall.get(&16).copied().unwrap_or(f64::NAN),
            wall.get(&1).copied().unwrap_or(f64::NAN),
            if ratio <= 10.0 { "met" } else { "not met" },
            s16.1,
            s1.2 / s16.2,
            s16.3,
            s1.3
        );
    }
    json_out.insert("reduced_models".into(), json!({"rows": rows, "wall_ratio_16_vs_1": ratio}));
    Ok(s)
}
