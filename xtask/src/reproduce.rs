//! `cargo xtask reproduce`: the paper's simulations (§5), figures, CSVs, report and summary.

use crate::plot::{self, Panel, Style};
use crate::project_root;
use anyhow::{Context, Result};
use flexarm_dynamics as dy;
use flexarm_model::Model;
use flexarm_sim::{self as sim, Path as TrajPath, Scenario, Trace};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::fs;
use std::path::Path;
use std::time::Instant;

/// A case of the paper: its scenario file, figure and the values the paper reports (text only).
struct Case {
    name: &'static str,
    figure: &'static str,
    caption: &'static str,
    /// The paper's reported maximum errors (% of radius), x and y, where it gives them.
    paper: Option<(f64, f64)>,
    paper_note: &'static str,
}

const CASES: &[Case] = &[
    Case {
        name: "collocated",
        figure: "fig4",
        caption: "Fig. 4. Response to collocated control",
        paper: Some((15.0, 29.0)),
        paper_note: "approximately 15 % in x and 29 % in y (§5.2)",
    },
    Case {
        name: "collocated_static",
        figure: "fig5",
        caption: "Fig. 5. Response to collocated control with static compensation",
        paper: Some((1.0, 4.0)),
        paper_note: "approximately 1 % in x and 4 % in y (§5.2)",
    },
    Case {
        name: "noncollocated",
        figure: "fig6",
        caption: "Fig. 6. Response to non-collocated control based on calculated parameters",
        paper: Some((2.0, 2.0)),
        paper_note: "approximately 2 % in both directions, no long-lasting oscillation after the trajectory (§5.3)",
    },
    Case {
        name: "noncollocated_quoted_poles",
        figure: "fig6_quoted_poles",
        caption: "Fig. 6 with the paper's printed z values (0.8333, 0.6250) at T = 0.005",
        paper: None,
        paper_note: "the paper's printed pole values; the paper does not run this reading separately",
    },
    Case {
        name: "adaptive",
        figure: "fig7",
        caption: "Fig. 7. Response to adaptive non-collocated control",
        paper: None,
        paper_note: "\"as good as the one based on calculated parameters\" (§5.3; no number given)",
    },
    Case {
        name: "adaptive_literal",
        figure: "fig7_literal_pairing",
        caption: "Fig. 7 with the literal regression pairing of (4.3)",
        paper: None,
        paper_note: "the literal reading of (4.3); not run separately in the paper",
    },
    Case {
        name: "adaptive_f32",
        figure: "fig7_f32",
        caption: "Fig. 7 with the controller in single precision (f32)",
        paper: None,
        paper_note: "f32 controller arithmetic; not in the paper",
    },
    Case {
        name: "computed_torque",
        figure: "fu_computed_torque",
        caption: "Baseline: Fu et al. computed torque (5.3-65) on the flexible arm",
        paper: None,
        paper_note: "baseline from Fu et al. ch. 5; not in Bodur & Sezer",
    },
    Case {
        name: "computed_torque_simplified",
        figure: "fu_computed_torque_simplified",
        caption: "Baseline: Fu et al. simplified computed torque (diagonal inertia, gravity) on the flexible arm",
        paper: None,
        paper_note: "baseline from Fu et al. ch. 5; not in Bodur & Sezer",
    },
];

/// Metrics of a run, as in summary.json.
struct Metrics {
    max_ex: f64,
    max_ey: f64,
    max_ex_after: f64,
    max_ey_after: f64,
    peak_delta: f64,
    std_delta_after: f64,
    initial_ex: f64,
    initial_ey: f64,
    degraded_steps: usize,
    diverged: bool,
    divergence: Option<String>,
}

fn radius_of(sc: &Scenario) -> f64 {
    match &sc.trajectory.path {
        TrajPath::Circle { radius, .. } => *radius,
        _ => 1.0,
    }
}

fn metrics(tr: &Trace, radius: f64) -> Metrics {
    let dur = tr.trajectory_duration;
    let pct = |v: f64| v / radius * 100.0;
    let during: Vec<usize> = (0..tr.len()).filter(|&k| tr.t[k] <= dur + 1e-9).collect();
    let after: Vec<usize> = (0..tr.len()).filter(|&k| tr.t[k] > dur + 1e-9).collect();
    // NaN (null in JSON, "-" in the report) over an empty window, e.g. after a divergence.
    let maxabs = |ks: &[usize], f: &dyn Fn(usize) -> f64| {
        if ks.is_empty() { f64::NAN } else { ks.iter().map(|&k| f(k).abs()).fold(0.0, f64::max) }
    };
    let d_after: Vec<f64> = after.iter().map(|&k| tr.delta(k, 0)).collect();
    let mean = d_after.iter().sum::<f64>() / d_after.len().max(1) as f64;
    let var = d_after.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / d_after.len().max(1) as f64;
    Metrics {
        max_ex: pct(maxabs(&during, &|k| tr.error(k, 0))),
        max_ey: pct(maxabs(&during, &|k| tr.error(k, 1))),
        max_ex_after: pct(maxabs(&after, &|k| tr.error(k, 0))),
        max_ey_after: pct(maxabs(&after, &|k| tr.error(k, 1))),
        peak_delta: (0..tr.len()).map(|k| tr.delta(k, 0).abs()).fold(0.0, f64::max),
        std_delta_after: if d_after.is_empty() { f64::NAN } else { var.sqrt() },
        initial_ex: if tr.is_empty() { f64::NAN } else { pct(tr.error(0, 0)) },
        initial_ey: if tr.is_empty() { f64::NAN } else { pct(tr.error(0, 1)) },
        degraded_steps: tr.degraded.iter().filter(|d| **d).count(),
        diverged: tr.divergence.is_some(),
        divergence: tr.divergence.as_ref().map(|d| format!("t = {:.3} s: {}", d.t, d.what)),
    }
}

fn csv(tr: &Trace, radius: f64) -> String {
    let (n, m, dim) = (tr.n, tr.m, tr.dim);
    let mut s = String::from("# Generated by `cargo xtask reproduce`.\nt");
    for i in 0..n {
        let _ = write!(s, ",q{}", i + 1);
    }
    for j in 0..m {
        let _ = write!(s, ",delta{}", j + 1);
    }
    for i in 0..n + m {
        let _ = write!(s, ",v{}", i + 1);
    }
    for i in 0..dim {
        let _ = write!(s, ",p{i},p{i}_meas,pd{i},e{i}_pct");
    }
    for i in 0..n {
        let _ = write!(s, ",tau{}", i + 1);
    }
    s.push_str(",degraded\n");
    let nv = n + m;
    for k in 0..tr.len() {
        let _ = write!(s, "{:.4}", tr.t[k]);
        for i in 0..nv {
            let _ = write!(s, ",{:.9e}", tr.x[k * nv + i]);
        }
        for i in 0..nv {
            let _ = write!(s, ",{:.9e}", tr.v[k * nv + i]);
        }
        for i in 0..dim {
            let _ = write!(
                s,
                ",{:.9e},{:.9e},{:.9e},{:.6e}",
                tr.p[k * dim + i],
                tr.p_meas[k * dim + i],
                tr.pd[k * dim + i],
                tr.error(k, i) / radius * 100.0
            );
        }
        for i in 0..n {
            let _ = write!(s, ",{:.9e}", tr.tau[k * n + i]);
        }
        let _ = writeln!(s, ",{}", tr.degraded[k] as u8);
    }
    s
}

fn write_figure(out: &Path, stem: &str, title: &str, panels: &[Panel], width: f64, panel_h: f64) -> Result<()> {
    let svg = plot::svg(title, panels, width, panel_h);
    fs::write(out.join(format!("{stem}.svg")), &svg)?;
    fs::write(out.join(format!("{stem}.png")), plot::png(&svg)?)?;
    Ok(())
}

/// Fig. 4-7 layout: (a) tracking errors in % of the radius, (b) fictitious joint displacement.
fn response_figure(out: &Path, stem: &str, caption: &str, tr: &Trace, radius: f64) -> Result<()> {
    let ex: Vec<f64> = (0..tr.len()).map(|k| tr.error(k, 0) / radius * 100.0).collect();
    let ey: Vec<f64> = (0..tr.len()).map(|k| tr.error(k, 1) / radius * 100.0).collect();
    let d: Vec<f64> = (0..tr.len()).map(|k| tr.delta(k, 0)).collect();
    let mut a = Panel::new("(a) tracking error", "t (s)", "error (% of radius)")
        .line("e_x (solid)", &tr.t, &ex, Style::Solid, "#1f4e9c")
        .line("e_y (dotted)", &tr.t, &ey, Style::Dotted, "#b22222");
    a.vlines.push(tr.trajectory_duration);
    let mut b = Panel::new("(b) fictitious joint displacement", "t (s)", "delta (rad)").line(
        "delta",
        &tr.t,
        &d,
        Style::Solid,
        "black",
    );
    b.vlines.push(tr.trajectory_duration);
    write_figure(out, stem, caption, &[a, b], 760.0, 300.0)
}

/// The estimates of the adaptive run against the model's true `E` along the actual motion.
fn estimates_figure(out: &Path, model: &Model, tr: &Trace) -> Result<(usize, f64)> {
    let N = tr.n + tr.m;
    let cols = N + 1;
    let ndiag = tr.diag_names.len();
    let entries =
        [(0usize, 0usize, "#1f4e9c"), (1, 1, "#b22222"), (2, 2, "#2e8b57"), (2, 0, "#8a2be2"), (2, 1, "#e07b00")];
    let mut pa =
        Panel::new("(a) estimated E (solid) and the model's E along the motion (dotted)", "t (s)", "entry of E");
    let mut worst_rel: f64 = 0.0;
    let mut truth: Vec<Vec<f64>> = vec![Vec::new(); entries.len()];
    for k in 0..tr.len() {
        let x = nalgebra::DVector::from_column_slice(&tr.x[k * N..(k + 1) * N]);
        let v = nalgebra::DVector::from_column_slice(&tr.v[k * N..(k + 1) * N]);
        let th = flexarm_control::adaptive::model_theta(model, &x, &v, tr.T);
        for (i, &(r, c, _)) in entries.iter().enumerate() {
            truth[i].push(th.as_ref().map_or(f64::NAN, |t| t[(r, c)]));
        }
    }
    for (i, &(r, c, col)) in entries.iter().enumerate() {
        let est: Vec<f64> = (0..tr.len()).map(|k| tr.diag[k * ndiag + r * cols + c]).collect();
        // Relative error after the first second (transient of the estimator excluded).
        let scale = truth[i].iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-9);
        for k in 0..tr.len() {
            if tr.t[k] > 1.0 {
                worst_rel = worst_rel.max((est[k] - truth[i][k]).abs() / scale);
            }
        }
        pa = pa.line(&format!("E_{}{} estimated", r + 1, c + 1), &tr.t, &est, Style::Solid, col).line(
            "",
            &tr.t,
            &truth[i],
            Style::Dotted,
            col,
        );
    }
    pa.vlines.push(tr.trajectory_duration);
    let resets: Vec<f64> = (0..tr.len()).map(|k| tr.diag[k * ndiag + N * cols + 1]).collect();
    let pe: Vec<f64> = (0..tr.len()).map(|k| tr.diag[k * ndiag + N * cols]).collect();
    let pb = Panel::new("(b) a-priori prediction error |y - Theta phi| and covariance resets (/100)", "t (s)", "")
        .line("prediction error", &tr.t, &pe, Style::Solid, "black")
        .line("resets / 100", &tr.t, &resets.iter().map(|r| r / 100.0).collect::<Vec<_>>(), Style::Dashed, "#b22222");
    write_figure(out, "fig7_estimates", "Adaptive run: RLS estimates against the model", &[pa, pb], 760.0, 320.0)?;
    Ok((resets.last().copied().unwrap_or(0.0) as usize, worst_rel))
}

/// Fig. 2: the arm at several instants along the desired circle, first link's deflection magnified.
fn fig2(out: &Path, model: &Model, sc: &Scenario, tr: &Trace) -> Result<()> {
    let mut data = dy::Data::<f64>::new(model);
    let mut p = Panel::new(
        &format!("desired circle and the arm every 0.5 s ({} run, true scale); grey: first link undeflected", sc.name),
        "x (m)",
        "y (m)",
    );
    p.equal_aspect = true;
    let circle: Vec<(f64, f64)> = (0..=400)
        .map(|i| {
            let mut o = [0.0; 2];
            sc.trajectory.at(sc.trajectory.duration * i as f64 / 400.0, &mut o);
            (o[0], o[1])
        })
        .collect();
    let (cx, cy): (Vec<f64>, Vec<f64>) = circle.into_iter().unzip();
    p = p.line("desired path", &cx, &cy, Style::Dashed, "#b22222");
    let nv = tr.n + tr.m;
    let step = (0.5 / tr.T).round() as usize;
    let mut k = 0;
    while k < tr.len() && tr.t[k] <= tr.trajectory_duration + 1e-9 {
        let mut x = nalgebra::DVector::from_column_slice(&tr.x[k * nv..(k + 1) * nv]);
        // The undeflected sublinks, for comparison: delta = 0 up to the first actual joint after it.
        let x_true = x.clone();
        for j in 0..tr.m {
            x[tr.n + j] = 0.0;
        }
        dy::forward_kinematics(model, &mut data, &x);
        let rigid: Vec<(f64, f64)> = data.p_world.iter().map(|v| (v.x, v.y)).collect();
        for w in rigid.windows(2).skip(1).take(1) {
            p.segments.push((w[0].0, w[0].1, w[1].0, w[1].1, 2.0, "#bbbbbb"));
        }
        dy::forward_kinematics(model, &mut data, &x_true);
        let mut pts = vec![(0.0, 0.0)];
        pts.extend(data.p_world.iter().skip(1).map(|v| (v.x, v.y)));
        pts.push((data.end_pos.x, data.end_pos.y));
        for w in pts.windows(2) {
            p.segments.push((w[0].0, w[0].1, w[1].0, w[1].1, 3.0, "#444"));
        }
        for (i, q) in pts.iter().enumerate() {
            let col =
                if i > 0 && i < pts.len() - 1 && model.bodies()[i].coord_kind == flexarm_model::CoordKind::Fictitious {
                    "#e07b00"
                } else {
                    "#1f4e9c"
                };
            p.dots.push((q.0, q.1, 3.5, col));
        }
        k += step;
    }
    write_figure(out, "fig2", "Fig. 2. Simulated flexible manipulator and the desired trajectory", &[p], 760.0, 620.0)
}

/// Fig. 3: (a) angular speed and acceleration along the path, (b) desired end-point displacements.
fn fig3(out: &Path, sc: &Scenario, T: f64) -> Result<()> {
    let total = sc.trajectory.duration + sc.hold_after;
    let t: Vec<f64> = (0..=((total / T).round() as usize)).map(|k| k as f64 * T).collect();
    let (w, a): (Vec<f64>, Vec<f64>) = t.iter().map(|&t| sc.trajectory.angular_rate(t)).unzip();
    let (px, py): (Vec<f64>, Vec<f64>) = t
        .iter()
        .map(|&t| {
            let mut o = [0.0; 2];
            sc.trajectory.at(t, &mut o);
            (o[0], o[1])
        })
        .unzip();
    let pa = Panel::new(
        &format!("(a) angular speed and acceleration ({:?} profile)", sc.trajectory.profile),
        "t (s)",
        "rad/s, rad/s^2",
    )
    .line("angular speed (solid)", &t, &w, Style::Solid, "#1f4e9c")
    .line("angular acceleration (dotted)", &t, &a, Style::Dotted, "#b22222");
    let pb = Panel::new("(b) desired end-point displacements", "t (s)", "m")
        .line("p_x^d (solid)", &t, &px, Style::Solid, "#1f4e9c")
        .line("p_y^d (dotted)", &t, &py, Style::Dotted, "#b22222");
    write_figure(out, "fig3", "Fig. 3. Description of the desired trajectory", &[pa, pb], 760.0, 300.0)
}

/// A percentage with two decimals, or "-" for an empty window.
fn f2(v: f64) -> String {
    if v.is_finite() { format!("{v:.2} %") } else { "-".into() }
}

pub fn run(out: &Path) -> Result<()> {
    fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let root = project_root();
    let mut cases_json = serde_json::Map::new();
    let mut report = String::from(
        "# flexarm reproduction of Bodur & Sezer (1993)\n\nGenerated by `cargo xtask reproduce`; every number below was computed by this run, except those in the columns labelled *paper*, which are quoted from the paper's text.\n\n",
    );
    report.push_str("## Tracking errors (§5.2-5.3)\n\nMaximum absolute tracking error in % of the circle's radius, over the 4-s trajectory and over the 2 s after it.\n\n");
    report.push_str("| case | figure | max e_x (ours) | max e_y (ours) | paper | after: max e_x | after: max e_y | initial e_x, e_y | peak abs delta (rad) | std delta after (rad) | diverged |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    let mut drawing: Option<(Model, Scenario, Trace)> = None;
    let mut notes = String::new();
    let mut composite_run: Option<(Model, Scenario, Trace)> = None;
    for (i, case) in CASES.iter().enumerate() {
        let file = root.join("models/scenarios").join(format!("{}.ron", case.name));
        eprint!("[{}/{}] {:<28}", i + 1, CASES.len(), case.name);
        let t0 = Instant::now();
        let (sc, model) = Scenario::load(&file).with_context(|| format!("loading {}", file.display()))?;
        let tr = sim::run_scenario(&model, &sc).with_context(|| format!("running {}", case.name))?;
        let radius = radius_of(&sc);
        let m = metrics(&tr, radius);
        eprintln!(" {} samples in {:.1} ms", tr.len(), t0.elapsed().as_secs_f64() * 1e3);
        fs::write(out.join(format!("{}.csv", case.name)), csv(&tr, radius))?;
        response_figure(out, case.figure, case.caption, &tr, radius)?;
        let paper = case.paper.map_or("-".to_string(), |(x, y)| format!("{x} % / {y} %"));
        let _ = writeln!(
            report,
            "| {} | {} | {} | {} | {} | {} | {} | {}, {} | {:.4} | {} | {} |",
            case.name,
            case.figure,
            f2(m.max_ex),
            f2(m.max_ey),
            paper,
            f2(m.max_ex_after),
            f2(m.max_ey_after),
            f2(m.initial_ex),
            f2(m.initial_ey),
            m.peak_delta,
            if m.std_delta_after.is_finite() { format!("{:.2e}", m.std_delta_after) } else { "-".into() },
            m.divergence.clone().unwrap_or_else(|| "no".into())
        );
        let rel = file.strip_prefix(&root).unwrap_or(&file).display().to_string();
        cases_json.insert(
            case.name.to_string(),
            json!({
                "scenario": rel,
                "figure": case.figure,
                "max_abs_ex_pct": m.max_ex,
                "max_abs_ey_pct": m.max_ey,
                "max_abs_ex_after_pct": m.max_ex_after,
                "max_abs_ey_after_pct": m.max_ey_after,
                "initial_ex_pct": m.initial_ex,
                "initial_ey_pct": m.initial_ey,
                "peak_abs_delta": m.peak_delta,
                "std_delta_after": m.std_delta_after,
                "degraded_steps": m.degraded_steps,
                "diverged": m.diverged,
                "divergence": m.divergence,
                "paper_max_abs_ex_pct": case.paper.map(|p| p.0),
                "paper_max_abs_ey_pct": case.paper.map(|p| p.1),
                "paper_note": case.paper_note,
            }),
        );
        if case.name == "adaptive" {
            let (resets, worst_rel) = estimates_figure(out, &model, &tr)?;
            let _ = writeln!(
                notes,
                "- `adaptive`: {resets} covariance resets; after t = 1 s the estimated entries of E shown in fig7_estimates stay within {:.1} % (of each entry's range) of the model's E along the motion.",
                worst_rel * 100.0
            );
            if let Some(Value::Object(o)) = cases_json.get_mut("adaptive") {
                o.insert("rls_resets".into(), json!(resets));
                o.insert("max_rel_error_E_after_1s".into(), json!(worst_rel));
            }
        }
        if case.name == "collocated_static" {
            drawing = Some((model, sc, tr));
        } else if case.name == "noncollocated" {
            composite_run = Some((model, sc, tr));
        }
    }
    if let Some((model, sc, tr)) = &drawing {
        fig2(out, model, sc, tr)?;
        fig3(out, sc, sc.T)?;
    }
    if !notes.is_empty() {
        report.push('\n');
        report.push_str(&notes);
    }
    let mut eigen = serde_json::Map::new();
    if let Some((model, _, tr)) = &composite_run {
        report.push_str(&eigen_table(model, tr, &mut eigen)?);
    }
    eprintln!("[tables] operation counts and timing");
    let mut extra = serde_json::Map::new();
    crate::tables::tables(&mut report, &mut extra)?;
    report.push_str("\nPaper values are read from the text of §5 (the figures give no tabulated numbers).\n");
    report.push_str("Errors are `e = p^d - p` of the true end point. The arm starts at rest in static equilibrium under the controller's first torque, so the initial error is the static deflection the controller leaves (column *initial*).\n");
    let summary = json!({
        "generated_by": "cargo xtask reproduce",
        "cases": Value::Object(cases_json),
        "eigen_analysis": eigen.remove("eigen_analysis").unwrap_or(Value::Null),
        "tables": extra.remove("tables").unwrap_or(Value::Null),
    });
    fs::write(out.join("summary.json"), serde_json::to_string_pretty(&summary)? + "\n")?;
    fs::write(out.join("report.md"), &report)?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

/// The closed-loop eigen-analysis of §3's decomposition along the composite run, for both pole readings.
fn eigen_table(model: &Model, tr: &Trace, cases: &mut serde_json::Map<String, Value>) -> Result<String> {
    use flexarm_timescale::analysis::analyse_state;
    let T = tr.T;
    let readings = [
        ("formula z = 1/(1 - sT): 0.9091 / 0.7692", 1.0 / (1.0 + 20.0 * T), 1.0 / (1.0 + 60.0 * T)),
        ("printed z: 0.8333 / 0.6250", 0.8333, 0.6250),
    ];
    let mut s = String::from(
        "\n## Time-scale separation (§3, Appendix)\n\nClosed-loop eigenvalues of the composite control at points of the `noncollocated` run, coefficients frozen there. *(2.7)*: the full discrete model (2.7) under (3.10)+(3.15); *sampled*: the continuous arm (2.5) with the same coefficients, exact zero-order hold over T. Ratio: slowest fast-group decay rate over fastest slow-group rate (`-ln|z|`).\n\n",
    );
    s.push_str("| poles | t (s) | spectral radius (2.7) | spectral radius (sampled) | decay-rate ratio | max dist. slow / fast from placed | verdict |\n|---|---|---|---|---|---|---|\n");
    let nv = tr.n + tr.m;
    let mut rows = Vec::new();
    for (label, zs, zf) in readings {
        for t in [0.0, 1.0, 2.0, 3.0, 4.0] {
            let k = ((t / T).round() as usize).min(tr.len() - 1);
            let x = nalgebra::DVector::from_column_slice(&tr.x[k * nv..(k + 1) * nv]);
            let v = nalgebra::DVector::from_column_slice(&tr.v[k * nv..(k + 1) * nv]);
            match analyse_state(model, &x, &v, T, zs, zf) {
                Ok(a) => {
                    let _ = writeln!(
                        s,
                        "| {label} | {t:.1} | {:.4} | {:.4} | {:.2} | {:.3} / {:.3} | {} |",
                        a.spectral_radius,
                        a.sampled_spectral_radius,
                        a.separation_ratio,
                        a.slow_deviation,
                        a.fast_deviation,
                        a.verdict
                    );
                    rows.push(json!({"poles": label, "t": t, "spectral_radius_discrete": a.spectral_radius,
                        "spectral_radius_sampled": a.sampled_spectral_radius, "separation_ratio": a.separation_ratio,
                        "eigenvalues_discrete": a.eigenvalues, "eigenvalues_sampled": a.sampled_eigenvalues, "verdict": a.verdict}));
                }
                Err(e) => {
                    let _ = writeln!(s, "| {label} | {t:.1} | - | - | - | - | analysis failed: {e} |");
                }
            }
        }
    }
    cases.insert("eigen_analysis".into(), Value::Array(rows));
    Ok(s)
}

fn collect_estimates(dir: &Path, prefix: &str, out: &mut Vec<(String, f64)>) -> Result<()> {
    for e in fs::read_dir(dir)? {
        let p = e?.path();
        if !p.is_dir() {
            continue;
        }
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name == "report" || name == "base" || name == "change" {
            continue;
        }
        if name == "new" {
            if let Ok(text) = fs::read_to_string(p.join("estimates.json")) {
                let v: Value = serde_json::from_str(&text)?;
                out.push((
                    prefix.trim_end_matches('/').to_string(),
                    v["median"]["point_estimate"].as_f64().unwrap_or(f64::NAN),
                ));
            }
            continue;
        }
        collect_estimates(&p, &format!("{prefix}{name}/"), out)?;
    }
    Ok(())
}

fn cpu_model() -> String {
    fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

/// Writes docs/benchmarks.md from the criterion medians under `target/criterion` (run `cargo bench` first).
pub fn bench_report() -> Result<()> {
    let root = project_root();
    let mut est = Vec::new();
    collect_estimates(&root.join("target/criterion"), "", &mut est)
        .context("no criterion results: run `cargo bench` first")?;
    let get = |k: &str| est.iter().find(|(n, _)| n == k).map(|(_, v)| *v);
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.0}"));
    // Anchors from the issue (measured by others on this machine kind): Pinocchio 4.1 / dynibo 0.5, median ns.
    let anchors: &[(&str, [(f64, f64); 3])] = &[
        ("fk_end_point", [(215.0, 208.0), (417.0, 368.0), (826.0, 678.0)]),
        ("jacobian", [(302.0, 250.0), (598.0, 465.0), (1190.0, 904.0)]),
        ("rnea", [(592.0, 445.0), (1201.0, 788.0), (2442.0, 1473.0)]),
        ("crba", [(289.0, 400.0), (646.0, 878.0), (1531.0, 2225.0)]),
        ("bias", [(602.0, 452.0), (1211.0, 786.0), (2454.0, 1473.0)]),
        ("forward_dynamics", [(1163.0, 1258.0), (2438.0, 2390.0), (4999.0, 4665.0)]),
    ];
    let models = ["bodur_sezer_2link", "puma560", "puma560_flex"];
    let mut s = String::from(
        "# Benchmarks\n\nGenerated by `cargo xtask bench-report` from the criterion results of `cargo bench` (medians, ns per call).\n\n",
    );
    let _ = writeln!(
        s,
        "Machine: {} ({} logical CPUs). The issue's anchors were measured on a 2-core AMD EPYC VM of this machine kind; this run's CPU is the one named here, so the *same-run* dynibo column is the fair comparison and the anchor columns are context.\n",
        cpu_model(),
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0)
    );
    s.push_str("## Dynamics kernels (flexarm-dynamics, `benches/kernels.rs`)\n\nTarget: each kernel at most 1.0x the faster of the two anchors on the same model. *ratio (same run)*: flexarm / dynibo measured together in this run.\n\n| model | kernel | flexarm | dynibo (same run) | ratio (same run) | anchor Pinocchio / dynibo (issue) | flexarm / faster anchor | verdict |\n|---|---|---|---|---|---|---|---|\n");
    for (mi, model) in models.iter().enumerate() {
        for (kernel, a) in anchors {
            let ours = get(&format!("{model}/flexarm_{kernel}"));
            let theirs = get(&format!("{model}/dynibo_{kernel}"));
            let (pa, da) = a[mi];
            let best = pa.min(da);
            let ratio_anchor = ours.map(|o| o / best);
            let ratio_run = ours.zip(theirs).map(|(o, t)| o / t);
            let verdict = match (ratio_anchor, ratio_run) {
                (Some(r), Some(q)) if r <= 1.0 && q <= 1.0 => "meets".to_string(),
                (Some(r), Some(q)) if r <= 1.0 => {
                    format!("meets the anchor; {:.0} % slower than dynibo in this run", (q - 1.0) * 100.0)
                }
                (Some(r), _) => format!("misses by {:.0} %", (r - 1.0) * 100.0),
                _ => "-".into(),
            };
            let _ = writeln!(
                s,
                "| {model} | {kernel} | {} | {} | {} | {pa:.0} / {da:.0} | {} | {verdict} |",
                fmt(ours),
                fmt(theirs),
                ratio_run.map_or("-".into(), |r| format!("{r:.2}")),
                ratio_anchor.map_or("-".into(), |r| format!("{r:.2}"))
            );
        }
        for extra in ["task_point", "task_jacobian", "jdot_v", "coriolis_matrix", "cartesian_model"] {
            if let Some(v) = get(&format!("{model}/flexarm_{extra}")) {
                let _ = writeln!(s, "| {model} | {extra} (no anchor) | {v:.0} | - | - | - | - | - |");
            }
        }
    }
    s.push_str("\n`fk_end_point` is forward kinematics of every body and the end frame; `jacobian` the geometric 6-row end-frame Jacobian (what the anchors compute); `task_point` and `task_jacobian` add the task coordinates (yaw-pitch-roll for PUMA). `bias` is RNEA at zero acceleration; `forward_dynamics` is CRBA + RNEA + Cholesky (flexarm has no ABA: for these sizes the dense solve is cheaper than the anchors' ABA).\n\n");
    s.push_str("## Control steps and closed loops\n\n| benchmark | median | target | verdict |\n|---|---|---|---|\n");
    let rows: &[(&str, &str, Option<f64>)] = &[
        (
            "adaptive_step_paper_arm/f64",
            "one adaptive step (kinematics + RLSE + inversion + control law), f64",
            Some(1000.0),
        ),
        ("adaptive_step_paper_arm/f32", "the same in f32", None),
        ("collocated_step_paper_arm", "one collocated step (5.3)", None),
        ("composite_step_paper_arm", "one composite step, parameters along the desired path", None),
        ("adaptive_closed_loop_6s", "adaptive closed loop, 4 s + 2 s (1200 samples, 6000 RK4 steps)", Some(18.7e6)),
        ("noncollocated_closed_loop_6s", "composite closed loop, 4 s + 2 s", None),
        (
            "open_loop_4s_4000_rk4_steps",
            "open loop, 4000 RK4 steps of 1 ms (Pinocchio 18.7 ms, MuJoCo 30.7 ms: issue's anchors)",
            None,
        ),
    ];
    for (key, label, target) in rows {
        let v = get(&key.replace('/', "_")).or_else(|| get(key));
        let shown =
            v.map_or("-".to_string(), |v| if v > 1e5 { format!("{:.2} ms", v / 1e6) } else { format!("{v:.0} ns") });
        let (t, verdict) = match (target, v) {
            (Some(t), Some(v)) => (
                if *t > 1e5 { format!("< {:.1} ms", t / 1e6) } else { format!("< {t:.0} ns") },
                if v < *t { "meets".to_string() } else { format!("misses by {:.0} %", (v / t - 1.0) * 100.0) },
            ),
            (Some(t), None) => (format!("{t}"), "-".into()),
            _ => ("-".into(), "-".into()),
        };
        let _ = writeln!(s, "| {label} (`{key}`) | {shown} | {t} | {verdict} |");
    }
    s.push_str("\nAll results, as criterion stored them:\n\n| benchmark | median (ns) |\n|---|---|\n");
    est.sort_by(|a, b| a.0.cmp(&b.0));
    for (k, v) in &est {
        let _ = writeln!(s, "| {k} | {v:.1} |");
    }
    let path = root.join("docs/benchmarks.md");
    fs::write(&path, s)?;
    eprintln!("wrote {}", path.display());
    Ok(())
}
