//! The figures of `cargo xtask reproduce`: Figs. 2-7 of the paper and the adaptive run's estimates.

use anyhow::Result;
use flexarm_dynamics as dy;
use flexarm_model::Model;
use flexarm_report::plot::{self, Panel, Style};
use flexarm_sim::{Scenario, Trace};
use std::fs;
use std::path::Path;

pub fn write_figure(out: &Path, stem: &str, title: &str, panels: &[Panel], width: f64, panel_h: f64) -> Result<()> {
    let svg = plot::svg(title, panels, width, panel_h);
    fs::write(out.join(format!("{stem}.svg")), &svg)?;
    fs::write(out.join(format!("{stem}.png")), plot::png(&svg)?)?;
    Ok(())
}

/// Fig. 4-7 layout: (a) tracking errors in % of the radius, (b) fictitious joint displacement.
pub fn response_figure(out: &Path, stem: &str, caption: &str, tr: &Trace, radius: f64) -> Result<()> {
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
/// The entries of E drawn in the estimate figures, with their colours.
pub const E_ENTRIES: [(usize, usize, &str); 5] =
    [(0, 0, "#1f4e9c"), (1, 1, "#b22222"), (2, 2, "#2e8b57"), (2, 0, "#8a2be2"), (2, 1, "#e07b00")];

/// The adaptive law's estimate of entry (r, c) of E at every sample (from its diagnostics).
pub fn estimated_entry(tr: &Trace, r: usize, c: usize) -> Vec<f64> {
    let (cols, ndiag) = (tr.n + tr.m + 1, tr.diag_names.len());
    (0..tr.len()).map(|k| tr.diag[k * ndiag + r * cols + c]).collect()
}

/// `model`'s E (`model_theta`) at every recorded state of the run.
pub fn model_theta_along(model: &Model, tr: &Trace) -> Vec<Option<nalgebra::DMatrix<f64>>> {
    let N = tr.n + tr.m;
    (0..tr.len())
        .map(|k| {
            let x = nalgebra::DVector::from_column_slice(&tr.x[k * N..(k + 1) * N]);
            let v = nalgebra::DVector::from_column_slice(&tr.v[k * N..(k + 1) * N]);
            flexarm_control::adaptive::model_theta(model, &x, &v, tr.T)
        })
        .collect()
}

pub fn estimates_figure(out: &Path, model: &Model, tr: &Trace) -> Result<(usize, f64)> {
    let N = tr.n + tr.m;
    let cols = N + 1;
    let ndiag = tr.diag_names.len();
    let mut pa =
        Panel::new("(a) estimated E (solid) and the model's E along the motion (dotted)", "t (s)", "entry of E");
    let mut worst_rel: f64 = 0.0;
    let thetas = model_theta_along(model, tr);
    let truth: Vec<Vec<f64>> = E_ENTRIES
        .iter()
        .map(|&(r, c, _)| thetas.iter().map(|th| th.as_ref().map_or(f64::NAN, |t| t[(r, c)])).collect())
        .collect();
    for (i, &(r, c, col)) in E_ENTRIES.iter().enumerate() {
        let est = estimated_entry(tr, r, c);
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
pub fn fig2(out: &Path, model: &Model, sc: &Scenario, tr: &Trace) -> Result<()> {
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
pub fn fig3(out: &Path, sc: &Scenario, T: f64) -> Result<()> {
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
