//! Every metric of `RunMetrics` and every number of the comparison table's row, recomputed by hand
//! from the trace's raw arrays (a separate implementation: its own windows, norms, a Welford
//! variance, the path sizes from the trajectory's own numbers, saturation from the applied torques
//! at the limits), on runs that exercise each branch: a planar circle with a flexible link, a task
//! with orientation, a joint reference, a straight line, a joint move, torque limits that cut,
//! degraded steps (a path out of reach) and a divergence.

use flexarm_sim::{Case, Path, RunMetrics};

/// The metrics by hand; `limits`: the scenario's torque limits.
struct ByHand {
    max_joint: f64,
    max_pos: f64,
    max_orient: f64,
    pct: f64,
    residual: f64,
    peak: f64,
    rms: f64,
    saturated: usize,
    degraded: usize,
    diverged: bool,
}

fn by_hand(case: &Case, tr: &flexarm_sim::Trace, limits: &[f64]) -> ByHand {
    let sc = case.scenario();
    let (n, m, dim) = (tr.n, tr.m, tr.dim);
    let nv = n + m;
    // The position coordinates: x, y for the planar tasks (PlanarXY, PlanarXYTheta), x, y, z else.
    let np = match case.model().task_space() {
        flexarm_model::TaskSpace::PlanarXY | flexarm_model::TaskSpace::PlanarXYTheta => 2,
        _ => 3,
    };
    let dur = sc.trajectory.duration;
    let (mut max_pos, mut max_orient, mut max_joint) = (0.0f64, 0.0f64, 0.0f64);
    let (mut any_path, mut after) = (false, Vec::new());
    for k in 0..tr.t.len() {
        let t = tr.t[k];
        if t <= dur + 1e-9 {
            any_path = true;
            let e: Vec<f64> = (0..dim).map(|i| tr.pd[k * dim + i] - tr.p[k * dim + i]).collect();
            max_pos = max_pos.max(e[..np].iter().map(|v| v * v).sum::<f64>().sqrt());
            if dim > np {
                max_orient = max_orient.max(e[np..].iter().map(|v| v * v).sum::<f64>().sqrt());
            }
            if !tr.qd.is_empty() {
                for i in 0..n {
                    max_joint = max_joint.max((tr.qd[k * n + i] - tr.x[k * nv + i]).abs());
                }
            }
        } else if t <= dur + 2.0 + 1e-9 {
            after.push(k);
        }
    }
    assert!(any_path);
    // Welford's variance of each deflection over the 2 s after the path.
    let residual = if after.is_empty() {
        f64::NAN
    } else {
        let mut worst = 0.0f64;
        for j in 0..m {
            let (mut mean, mut s2) = (0.0, 0.0);
            for (c, &k) in after.iter().enumerate() {
                let v = tr.x[k * nv + n + j];
                let d = v - mean;
                mean += d / (c + 1) as f64;
                s2 += d * (v - mean);
            }
            worst = worst.max((s2 / after.len() as f64).sqrt());
        }
        worst
    };
    let size = match &sc.trajectory.path {
        Path::Circle { radius, .. } => *radius,
        Path::Line { from, to } => (0..np).map(|i| (to[i] - from[i]).powi(2)).sum::<f64>().sqrt(),
        _ => {
            // The largest distance of the desired position from its start, over the reference.
            let r = case.reference().unwrap();
            (0..r.samples())
                .map(|k| {
                    let (a, b) = (r.pd(0), r.pd(k as isize));
                    (0..np).map(|i| (b[i] - a[i]).powi(2)).sum::<f64>().sqrt()
                })
                .fold(0.0, f64::max)
        }
    };
    let (mut peak, mut sum2) = (0.0f64, 0.0);
    let mut saturated = 0;
    for k in 0..tr.t.len() {
        let row = &tr.tau[k * n..(k + 1) * n];
        for v in row {
            peak = peak.max(v.abs());
            sum2 += v * v;
        }
        if !limits.is_empty() && row.iter().zip(limits).any(|(v, l)| v.abs() == *l) {
            saturated += 1;
        }
    }
    ByHand {
        max_joint: if tr.qd.is_empty() { f64::NAN } else { max_joint },
        max_pos,
        max_orient: if dim > np { max_orient } else { f64::NAN },
        pct: max_pos / size * 100.0,
        residual,
        peak,
        rms: (sum2 / tr.tau.len() as f64).sqrt(),
        saturated,
        degraded: tr.degraded.iter().filter(|d| **d).count(),
        diverged: tr.divergence.is_some(),
    }
}

fn same(a: f64, b: f64, what: &str) {
    assert!(
        (a.is_nan() && b.is_nan()) || (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300),
        "{what}: by hand {a}, metric {b}"
    );
}

/// A case from a shipped scenario with its text edited (`(from, to)` replacements).
fn case(name: &str, edits: &[(&str, &str)]) -> Case {
    let path = crate::sim::scenario_path(name);
    let mut text = std::fs::read_to_string(&path).unwrap();
    for (a, b) in edits {
        assert!(text.contains(a), "{name}: no `{a}`");
        text = text.replacen(a, b, 1);
    }
    Case::load_str(&text, &path).unwrap()
}

#[test]
fn every_metric_and_comparison_number_recomputed_by_hand() {
    let limits = [60.0, 15.0];
    let cases: Vec<(&str, Case, Vec<f64>)> = vec![
        ("planar circle, flexible link", case("noncollocated", &[]), vec![]),
        ("orientation task", case("puma560_rmrc", &[]), vec![]),
        ("joint reference", case("computed_torque", &[]), vec![]),
        ("straight line", case("puma560_3j_line_computed_torque", &[]), vec![]),
        ("joint move", case("bodur_sezer_2link_near_min_time", &[]), vec![]),
        (
            "torque limits",
            case("noncollocated", &[("T: 0.005,", "T: 0.005, torque_limits: [60.0, 15.0],")]),
            limits.to_vec(),
        ),
        (
            "out of reach",
            case(
                "collocated",
                &[(
                    "center: (0.5, 0.0), radius: 0.2, start_angle: 0.0",
                    "center: (0.6, 0.0), radius: 0.45, start_angle: 3.141592653589793",
                )],
            ),
            vec![],
        ),
        ("divergence", case("noncollocated", &[("fast: Continuous(-60.0)", "fast: Continuous(-190.0)")]), vec![]),
    ];
    let mut seen = (false, false, false, false, false);
    for (label, mut c, lim) in cases {
        let (tr, seconds) = c.run_timed().unwrap();
        let got = RunMetrics::of(&tr, &c.scenario().trajectory, c.model().task_space()).timed(&tr, seconds);
        let h = by_hand(&c, &tr, &lim);
        same(h.max_pos, got.max_pos_err_m, &format!("{label}: max_pos_err_m"));
        same(h.max_orient, got.max_orient_err_rad, &format!("{label}: max_orient_err_rad"));
        same(h.max_joint, got.max_joint_err_rad, &format!("{label}: max_joint_err_rad"));
        same(h.pct, got.max_pos_err_pct_of_path, &format!("{label}: max_pos_err_pct_of_path"));
        same(h.residual, got.residual_vibration_rad, &format!("{label}: residual_vibration_rad"));
        same(h.peak, got.peak_abs_tau_nm, &format!("{label}: peak_abs_tau_nm"));
        same(h.rms, got.rms_tau_nm, &format!("{label}: rms_tau_nm"));
        same(seconds / tr.t.len() as f64 * 1e6, got.us_per_step, &format!("{label}: us_per_step"));
        assert_eq!(h.saturated, got.saturated_steps, "{label}: saturated_steps");
        assert_eq!(h.degraded, got.degraded_steps, "{label}: degraded_steps");
        assert_eq!(h.diverged, got.diverged, "{label}: diverged");
        // The comparison row: the same numbers (with the joint reference attached for the
        // joint error, where the run had none).
        let (row, _) = flexarm_report::comparison_row(c.scenario(), c.model(), &tr, Some(seconds));
        let j = |k: &str| row[k].as_f64().unwrap_or(f64::NAN);
        same(h.max_pos, j("max_pos_err_m"), &format!("{label}: row max_pos_err_m"));
        same(h.max_orient, j("max_orient_err_rad"), &format!("{label}: row max_orient_err_rad"));
        same(h.pct, j("max_pos_err_pct_of_path"), &format!("{label}: row pct"));
        same(h.residual, j("residual_vibration_rad"), &format!("{label}: row residual"));
        same(h.peak, j("peak_abs_tau_nm"), &format!("{label}: row peak"));
        same(h.rms, j("rms_tau_nm"), &format!("{label}: row rms"));
        same(seconds / tr.t.len() as f64 * 1e6, j("us_per_step"), &format!("{label}: row us_per_step"));
        assert_eq!(row["saturated_steps"].as_u64(), Some(h.saturated as u64), "{label}");
        assert_eq!(row["degraded_steps"].as_u64(), Some(h.degraded as u64), "{label}");
        assert_eq!(row["diverged"].as_bool(), Some(h.diverged), "{label}");
        assert_eq!(row["scenario"].as_str(), Some(c.scenario().name.as_str()));
        if tr.qd.is_empty() {
            // The row attaches the scenario's joint reference: its joint error by hand from it.
            let r = flexarm_sim::deploy::reference_for(c.model(), c.scenario(), true).unwrap();
            if r.has_joint() {
                let nv = tr.n + tr.m;
                let mut worst = 0.0f64;
                for k in (0..tr.t.len()).filter(|&k| tr.t[k] <= c.scenario().trajectory.duration + 1e-9) {
                    for i in 0..tr.n {
                        worst = worst.max((r.q(k as isize)[i] - tr.x[k * nv + i]).abs());
                    }
                }
                same(worst, j("max_joint_err_rad"), &format!("{label}: row max_joint_err_rad"));
            }
        } else {
            same(h.max_joint, j("max_joint_err_rad"), &format!("{label}: row max_joint_err_rad"));
        }
        // Each branch is exercised where it should be.
        seen.0 |= h.max_orient.is_finite();
        seen.1 |= !h.max_joint.is_nan();
        seen.2 |= h.saturated > 0;
        seen.3 |= h.degraded > 0;
        seen.4 |= h.diverged;
        if label == "planar circle, flexible link" {
            assert!(h.residual > 0.0);
        }
    }
    assert_eq!(seen, (true, true, true, true, true), "orientation, joint error, saturation, degraded, divergence");
}
