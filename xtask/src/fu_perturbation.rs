//! Lee & Chung's adaptive perturbation control (Fu §5.8.3) in `cargo xtask reproduce`: Table 5.1
//! (operation counts of its pieces on generated chains, fitted, beside the seed's), Table 5.2
//! (`puma560_3j`, "PD" (5.3-65) against the adaptive controller under loads and a declared
//! inertia error, beside the seed's), the runs of the printed misprints, and the figures.

use crate::figures::write_figure;
use anyhow::{Context, Result};
use flexarm_control::perturbation::{self as ap, CovarianceUpdate, Discretisation};
use flexarm_dynamics::{self as dy, Data};
use flexarm_estimation::{ResetRule, Rls, RlsConfig, RlsForm};
use flexarm_model::Model;
use flexarm_numeric::Lu;
use flexarm_opcount::{Counted, measure};
use flexarm_report::plot::{Panel, Style};
use flexarm_sim::scenario::{ModelVariation, Payload};
use flexarm_sim::{self as sim, Scenario, Trace};
use nalgebra::{DMatrix, DVector};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

const COLORS: [&str; 3] = ["#1f4e9c", "#b22222", "#2e8b57"];

/// The seed's loads: none, half and the maximum 5 lb (2.27 kg), a point mass at the end point.
pub const LOADS: [(&str, f64); 3] = [("no load", 0.0), ("half max. load", 1.135), ("max. load", 2.27)];
/// The declared +-10 % inertia error of the controller's model: bodies 1, 2, 3 scaled by these.
pub const INERTIA_SCALES: [f64; 3] = [1.1, 0.9, 1.1];

/// The seed's Table 5.2 (PD then adaptive; per load and joint: max error deg, max error mm, final deg).
const SEED_5_2: [[[f64; 3]; 3]; 6] = [
    [[0.089, 1.55, 0.025], [0.098, 1.71, 0.039], [0.328, 2.86, 0.121]],
    [[0.121, 2.11, 0.054], [0.147, 2.57, 0.078], [0.480, 4.19, 0.245]],
    [[0.145, 2.53, 0.082], [0.185, 3.23, 0.113], [0.607, 5.30, 0.360]],
    [[0.020, 0.34, 0.000], [0.020, 0.36, 0.004], [0.032, 0.28, 0.002]],
    [[0.045, 0.78, 0.014], [0.065, 1.14, 0.050], [0.096, 0.83, 0.077]],
    [[0.069, 1.20, 0.023], [0.069, 1.22, 0.041], [0.066, 0.58, 0.019]],
];

fn load(root: &Path, name: &str) -> Result<(Scenario, Model)> {
    let file = root.join("models/scenarios").join(format!("{name}.ron"));
    Scenario::load(&file).with_context(|| format!("loading {}", file.display()))
}

/// One Table 5.2 case: the scenario with the plant carrying `mass` and the controller's model
/// off by [`INERTIA_SCALES`].
fn case(base: &Scenario, mass: f64) -> Scenario {
    let mut sc = base.clone();
    sc.plant = ModelVariation {
        payload: (mass > 0.0).then_some(Payload { mass, com: (0.0, 0.0, 0.0), inertia: (0.0, 0.0, 0.0) }),
        ..ModelVariation::default()
    };
    sc.controller_model = ModelVariation { inertia_scales: Some(INERTIA_SCALES.to_vec()), ..ModelVariation::default() };
    sc
}

/// Per joint: (max |e| deg over the path, max |e| x lever arm (mm), |e| at the end of the path (deg)).
fn joint_table(tr: &Trace, lever: &[f64]) -> Vec<[f64; 3]> {
    let dur = tr.trajectory_duration;
    let path: Vec<usize> = (0..tr.len()).filter(|&k| tr.t[k] <= dur + 1e-9).collect();
    let last = *path.last().unwrap_or(&0);
    (0..tr.n)
        .map(|i| {
            let e = |k: usize| tr.joint_error(k, i).unwrap_or(f64::NAN).abs();
            let max = path.iter().map(|&k| e(k)).fold(0.0, f64::max);
            [max.to_degrees(), max * lever[i] * 1e3, e(last).to_degrees()]
        })
        .collect()
}

/// The lever arm of each joint at the start pose: the distance of the end point from the joint's
/// axis, `|J_v,i|` (the norm of the position rows of the Jacobian column).
fn levers(model: &Model, q0: &[f64]) -> Vec<f64> {
    let mut d = Data::<f64>::new(model);
    let x = DVector::from_column_slice(q0);
    let J = dy::jacobian(model, &mut d, &x);
    (0..model.n()).map(|i| J.view((0, i), (3, 1)).norm()).collect()
}

fn polyfit(ns: &[f64], ys: &[f64], degree: usize) -> Vec<f64> {
    let A = DMatrix::from_fn(ns.len(), degree + 1, |r, c| ns[r].powi(c as i32));
    let y = DVector::from_column_slice(ys);
    let c = (A.transpose() * &A).lu().solve(&(A.transpose() * y)).expect("a full-rank Vandermonde system");
    c.iter().map(|v| (v * 2.0).round() / 2.0).collect()
}

fn poly(c: &[f64]) -> String {
    let mut terms = Vec::new();
    for (p, &v) in c.iter().enumerate().rev() {
        if v == 0.0 {
            continue;
        }
        let coef = if v.fract() == 0.0 { format!("{v:.0}") } else { format!("{v:.1}") };
        terms.push(match p {
            0 => coef,
            1 => format!("{coef}n"),
            _ => format!("{coef}n^{p}"),
        });
    }
    if terms.is_empty() { "0".into() } else { terms.join(" + ").replace("+ -", "- ") }
}

/// The operations of one identification update (the shared-covariance RLS, 2n outputs on the
/// 3n-vector z, (5.8-32)-(5.8-34)) and of one one-step law (5.8-39) at `n` joints, counted.
fn count_identification_and_control(n: usize) -> Result<(flexarm_opcount::Ops, flexarm_opcount::Ops)> {
    let cfg = RlsConfig { forgetting: 0.98, p0: 1000.0, reset: ResetRule::Never, form: RlsForm::ExponentiallyWeighted };
    let mut rls = Rls::<Counted>::new(2 * n, 3 * n, cfg);
    let z = DVector::from_fn(3 * n, |i, _| Counted(0.01 * (i as f64 + 1.0)));
    let obs = DVector::from_fn(2 * n, |i, _| Counted(0.02 * (i as f64 - 1.0)));
    rls.update(&z, &obs);
    let (o_id, _) = measure(|| rls.update(&z, &obs));
    let theta = DMatrix::from_fn(2 * n, 3 * n, |r, c| Counted(if r == c { 1.0 } else { 0.01 * (r + 2 * c) as f64 }));
    let qw = DVector::from_element(2 * n, Counted(1.0));
    let rw = DVector::from_element(n, Counted(1e-4));
    let dx = DVector::from_fn(2 * n, |i, _| Counted(1e-3 * (i as f64 + 1.0)));
    let (mut Fdx, mut QG, mut H, mut lu, mut du) = (
        DVector::zeros(2 * n),
        DMatrix::zeros(2 * n, n),
        DMatrix::zeros(n, n),
        Lu::<Counted>::new(n),
        DVector::zeros(n),
    );
    let (o_ct, ok) =
        measure(|| ap::one_step_optimal(&theta, &qw, &rw, &dx, &mut Fdx, &mut QG, &mut H, &mut lu, &mut du));
    anyhow::ensure!(ok, "the counted control step solved");
    Ok((o_id, o_ct))
}

/// Table 5.1: the pieces of one adaptive perturbation step counted by the counting scalar on
/// generated spatial chains n = 1..6.
fn table_5_1(s: &mut String, json_out: &mut serde_json::Map<String, Value>, step_us: f64) -> Result<()> {
    let _ = writeln!(
        s,
        "\n### Table 5.1: operations of the adaptive perturbation step\n\nCounted by the counting scalar (`flexarm-opcount`) on generated spatial chains (`generate::spatial_chain(n, 0)`), one call of each piece: *N-E* = `rnea_with_damping` (the feedforward); *identification* = one update of the shared-covariance RLS, 2n outputs on the 3n-vector z (5.8-32)-(5.8-34); *control* = `one_step_optimal` (5.8-39), including the LU solve. Additions include subtractions; multiplications include divisions. Fits: least squares over n = 1..6 with coefficients rounded to halves (exact where the fit is). The seed's values are its printed formulas.\n\n| n | N-E mul | N-E add | identification mul | identification add | control mul | control add | seed N-E mul / add | seed identification mul / add | seed control mul / add |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut rows = Vec::new();
    let (mut ne, mut id, mut ct) = (Vec::new(), Vec::new(), Vec::new());
    for n in 1..=6usize {
        let model = flexarm_model::generate::spatial_chain(n, 0)?;
        let mut d = Data::<Counted>::new(&model);
        let x = DVector::from_fn(n, |i, _| Counted(0.1 * i as f64 + 0.2));
        let damp = DVector::from_element(n, Counted(0.1));
        let mut tau = DVector::from_element(n, Counted(0.0));
        let (o_ne, _) =
            measure(|| flexarm_control::joint_target::rnea_with_damping(&model, &mut d, &x, &x, &x, &damp, &mut tau));
        let (o_id, o_ct) = count_identification_and_control(n)?;
        let nn = n as i64;
        let _ = writeln!(
            s,
            "| {n} | {} | {} | {} | {} | {} | {} | {} / {} | {} / {} | {} / {} |",
            o_ne.mul_div(),
            o_ne.add,
            o_id.mul_div(),
            o_id.add,
            o_ct.mul_div(),
            o_ct.add,
            117 * nn - 24,
            103 * nn - 21,
            30 * nn * nn + 5 * nn + 1,
            30 * nn * nn + 3 * nn - 1,
            8 * nn.pow(3) + 2 * nn * nn + 39,
            8 * nn.pow(3) - nn * nn - nn + 18
        );
        ne.push((o_ne.mul_div() as f64, o_ne.add as f64));
        id.push((o_id.mul_div() as f64, o_id.add as f64));
        ct.push((o_ct.mul_div() as f64, o_ct.add as f64));
        rows.push(json!({"n": n, "ne_mul": o_ne.mul_div(), "ne_add": o_ne.add, "ne_transcendental": o_ne.transcendental,
            "identification_mul": o_id.mul_div(), "identification_add": o_id.add,
            "control_mul": o_ct.mul_div(), "control_add": o_ct.add,
            "seed_ne_mul": 117 * nn - 24, "seed_ne_add": 103 * nn - 21,
            "seed_identification_mul": 30 * nn * nn + 5 * nn + 1, "seed_identification_add": 30 * nn * nn + 3 * nn - 1,
            "seed_control_mul": 8 * nn.pow(3) + 2 * nn * nn + 39, "seed_control_add": 8 * nn.pow(3) - nn * nn - nn + 18}));
    }
    let ns: Vec<f64> = (1..=6).map(|n| n as f64).collect();
    let fit = |v: &[(f64, f64)], deg: usize| {
        (
            polyfit(&ns, &v.iter().map(|p| p.0).collect::<Vec<_>>(), deg),
            polyfit(&ns, &v.iter().map(|p| p.1).collect::<Vec<_>>(), deg),
        )
    };
    let (ne_f, id_f, ct_f) = (fit(&ne, 1), fit(&id, 2), fit(&ct, 3));
    let _ = writeln!(
        s,
        "\n| piece | ours: multiplications | ours: additions | seed: multiplications | seed: additions |\n|---|---|---|---|---|\n| N-E | {} | {} | 117n - 24 | 103n - 21 |\n| identification | {} | {} | 30n^2 + 5n + 1 | 30n^2 + 3n - 1 |\n| control | {} | {} | 8n^3 + 2n^2 + 39 | 8n^3 - n^2 - n + 18 |",
        poly(&ne_f.0),
        poly(&ne_f.1),
        poly(&id_f.0),
        poly(&id_f.1),
        poly(&ct_f.0),
        poly(&ct_f.1)
    );
    s.push_str("\nWhere ours differs. *N-E*: ours is 3-D in body frames with the joint rotations computed (sin, cos and a 3x3 product per joint) and the 3x3 products written out (the Table 5.1 row of `tables` above shows this RNEA against the seed's count); the seed counts a Denavit-Hartenberg recursion with precomputed link transforms. *Identification*: the same algorithm (one shared 3n x 3n covariance, one triangle updated), the products `P z`, `Theta z` and the rank-one updates written out: the seed's n^2 coefficient; the linear terms are larger by the prediction error's norm (reported by each step) and the multiplication of the triangle by `1/rho`. *Control*: ours solves `(R + G^T Q G) du = -G^T Q F dx` by LU (n^3/3) instead of forming the inverse and multiplying, so its n^3 coefficient is 1.5 against the seed's 8.\n");
    // n = 3 on the PDP 11/45: MULF 7.17 us, ADDF 5.17 us, two 450-ns fetches per operation; the
    // seed's Total omits the N-E row (computed in parallel).
    let (mul3, add3) = (id[2].0 + ct[2].0, id[2].1 + ct[2].1);
    let pdp = |m: f64, a: f64| (m * (7.17 + 0.9) + a * (5.17 + 0.9)) / 1000.0;
    let seed_m = (8 * 27 + 32 * 9 + 5 * 3 + 40) as f64;
    let seed_a = (8 * 27 + 29 * 9 + 2 * 3 + 17) as f64;
    let _ = writeln!(
        s,
        "\nAt n = 3 (identification + control, the seed's Total without the N-E row): ours {mul3:.0} multiplications and {add3:.0} additions, {:.2} ms on the seed's PDP 11/45 figures (MULF 7.17 us, ADDF 5.17 us, two 450-ns fetches each); the seed's own formula gives {seed_m:.0} / {seed_a:.0}, {:.2} ms (the seed prints 7.5 ms). Our whole step (feedforward included) on `puma560_3j` takes {step_us:.2} us on this machine (mean over 20 000 steps in xtask, f64; the criterion benchmark is in docs/benchmarks.md).",
        pdp(mul3, add3),
        pdp(seed_m, seed_a)
    );
    json_out.insert(
        "fu_5_1".into(),
        json!({"rows": rows, "fits": {"ne_mul": ne_f.0, "ne_add": ne_f.1, "identification_mul": id_f.0, "identification_add": id_f.1,
            "control_mul": ct_f.0, "control_add": ct_f.1},
            "n3_ours_mul": mul3, "n3_ours_add": add3, "n3_pdp_ms_ours": pdp(mul3, add3), "n3_pdp_ms_seed_formula": pdp(seed_m, seed_a),
            "n3_pdp_ms_seed_printed": 7.5, "step_us_this_machine": step_us}),
    );
    Ok(())
}

/// The readings of §5.8.3: Tables 5.1 and 5.2, the misprints run both ways, the figures.
pub fn readings(root: &Path, out: &Path, json_out: &mut serde_json::Map<String, Value>) -> Result<String> {
    let mut s = String::from(
        "\n## Fu's adaptive perturbation control: readings (§5.8.3)\n\nComputed by `cargo xtask reproduce`. The controller: N-E feedforward on the joint reference, RLS identification of `[F | G]` with one shared covariance, F(0) and G(0) from the exact dual-number linearisation at the start (at rest under gravity), the one-step optimal law (5.8-39); scenario `puma560_3j_adaptive_perturbation` (rho = 0.98, P(0) = 1000 I, Q = diag(1e6 I, I), R = 1e-4 I, T = 2 ms, no dither).\n",
    );
    let (ap_sc, model) = load(root, "puma560_3j_adaptive_perturbation")?;
    let (pd_sc, _) = load(root, "puma560_3j_computed_torque")?;
    let step_us = step_time(&ap_sc, &model)?;
    table_5_1(&mut s, json_out, step_us)?;
    // Table 5.2.
    let lever = levers(&model, &ap_sc.seed(&model));
    let _ = writeln!(
        s,
        "\n### Table 5.2: PD (5.3-65) against adaptive perturbation control on `puma560_3j`\n\nThe trajectory (the seed does not give one): the 2-s quintic joint move of the scenarios, from q = (0, 45, 180) deg to (45.8, 67.9, 145.6) deg, then 2 s of hold. \"PD\" is the computed-torque law (5.3-65) of `puma560_3j_computed_torque` (s = -20: K_p = 400, K_v = 40), as the seed says. The load is a point mass at the end point (none, 1.135 kg, 2.27 kg = 5 lb) that neither controller's model has; both controllers' models have the declared inertia error: the masses and inertias of bodies 1, 2, 3 scaled by 1.1, 0.9, 1.1 (sign pattern +, -, +). *max error* is the largest |q^d_i - q_i| over the move; *mm* is that angle times the joint's lever arm at the start pose, the distance of the end point from the joint axis ({:.3}, {:.3}, {:.3} m; the seed's mm/rad ratios are about 1000, 1000, 500); *final* is |q^d_i - q_i| at the end of the move (t = 2 s). The seed's values (Lee & Chung's simulation) are beside ours.\n",
        lever[0], lever[1], lever[2]
    );
    s.push_str("| load | joint | ours PD: max (deg) / mm / final (deg) | ours adaptive, the seed's model (5.8-20): max / mm / final | ours adaptive, affine extension: max / mm / final | seed PD: max / mm / final | seed adaptive: max / mm / final |\n|---|---|---|---|---|---|---|\n");
    let mut rows = Vec::new();
    let mut cells: Vec<[Vec<[f64; 3]>; 3]> = Vec::new();
    let mut traces = Vec::new();
    let mut affine_sc = ap_sc.clone();
    if let flexarm_control::spec::LawConfig::AdaptivePerturbation(
        flexarm_control::perturbation::AdaptivePerturbationConfig { affine, .. },
    ) = &mut affine_sc.controller.law
    {
        *affine = true;
    }
    let f3 = |c: &[f64; 3]| format!("{:.4} / {:.3} / {:.4}", c[0], c[1], c[2]);
    for (li, (label, mass)) in LOADS.iter().enumerate() {
        let tp = sim::run_scenario(&model, &case(&pd_sc, *mass))?;
        let ta = sim::run_scenario(&model, &case(&ap_sc, *mass))?;
        let tb = sim::run_scenario(&model, &case(&affine_sc, *mass))?;
        anyhow::ensure!(
            tp.divergence.is_none() && ta.divergence.is_none() && tb.divergence.is_none(),
            "table 5.2 runs finish"
        );
        let (p, a, b) = (joint_table(&tp, &lever), joint_table(&ta, &lever), joint_table(&tb, &lever));
        for i in 0..3 {
            let (sp, sa) = (SEED_5_2[li][i], SEED_5_2[3 + li][i]);
            let _ = writeln!(
                s,
                "| {label} | {} | {} | {} | {} | {} / {} / {} | {} / {} / {} |",
                i + 1,
                f3(&p[i]),
                f3(&a[i]),
                f3(&b[i]),
                sp[0],
                sp[1],
                sp[2],
                sa[0],
                sa[1],
                sa[2]
            );
            rows.push(json!({"load": label, "mass_kg": mass, "joint": i + 1,
                "pd_max_deg": p[i][0], "pd_max_mm": p[i][1], "pd_final_deg": p[i][2],
                "adaptive_max_deg": a[i][0], "adaptive_max_mm": a[i][1], "adaptive_final_deg": a[i][2],
                "adaptive_affine_max_deg": b[i][0], "adaptive_affine_max_mm": b[i][1], "adaptive_affine_final_deg": b[i][2],
                "seed_pd": sp, "seed_adaptive": sa}));
        }
        cells.push([p, a, b]);
        traces.push((tp, ta, tb));
    }
    let below = |w: usize| cells.iter().all(|c| (0..3).all(|i| c[w][i][0] < c[0][i][0] && c[w][i][2] <= c[0][i][2]));
    let count_below =
        |w: usize| cells.iter().map(|c| (0..3).filter(|&i| c[w][i][0] < c[0][i][0]).count()).sum::<usize>();
    let worsening = (0..3).all(|i| cells[0][0][i][0] < cells[1][0][i][0] && cells[1][0][i][0] < cells[2][0][i][0]);
    let verdict = |b: bool| if b { "holds" } else { "does not hold" };
    // The readings of the max-load run that the text below states, from the runs.
    let (ts, seed_g) = g_ratios(&traces[2].1, &model, ap_sc.T)?;
    let (g2_at, g2_min) = ts
        .iter()
        .zip(&seed_g[1])
        .filter(|(t, _)| **t <= traces[2].1.trajectory_duration)
        .fold((f64::NAN, f64::INFINITY), |acc, (t, r)| if *r < acc.1 { (*t, *r) } else { acc });
    let (_, aff_g) = g_ratios(&traces[2].2, &model, ap_sc.T)?;
    let aff_lo = aff_g.iter().flatten().copied().fold(f64::INFINITY, f64::min);
    let aff_hi = aff_g.iter().flatten().copied().fold(f64::NEG_INFINITY, f64::max);
    let (dx_seed, dx_aff) = (max_dx_after_move(&traces[2].1), max_dx_after_move(&traces[2].2));
    let _ = writeln!(
        s,
        "\nThe seed's claims, checked on ours. Adaptive below PD in every cell (max and final error): with the seed's model **{}** (max error below PD in {} of 9 cells), with the affine extension **{}** ({} of 9). PD's max error growing with the load at every joint: **{}**.\n\nOur reading of the failure: the feedforward runs on the controller's wrong model, so the true perturbation dynamics are `dx(k+1) = F dx + G du + G (u_n - u_n,true)`, with a slowly varying offset that (5.8-20) has no term for; the least-squares fit can only absorb it into F and G. In the max-load run (figure `fu_adaptive_perturbation`) the seed's model keeps the one-step prediction error small (table below) while its estimate of G's joint-2 entry falls to {:.2} of the loaded plant's value (at t = {:.2} s), and after the move |dx| reaches {:.2} (rad, rad/s); with the affine extension (`affine: true`: a constant regressor appended to z, the estimated offset `b` used in (5.8-39)) the diagonal of G stays within {:.2}-{:.2} of the plant's and |dx| after the move stays under {:.3}. The affine model is our extension, not the seed's. Neither column is tuned to the seed: the scenario's rho, P(0), Q and R are used unchanged, and the sweep below shows other settings.",
        verdict(below(1)),
        count_below(1),
        verdict(below(2)),
        count_below(2),
        verdict(worsening),
        g2_min,
        g2_at,
        dx_seed,
        aff_lo,
        aff_hi,
        dx_aff,
    );

    // A sweep of rho and a declared dither on the max-load case, both models.
    s.push_str("\n#### Sweep on the max. load case: max joint error (deg) over the move\n\n| rho | seed's model, no dither | seed's model, dither +-0.5 N m | affine, no dither | affine, dither +-0.5 N m |\n|---|---|---|---|---|\n");
    let mut sweep = Vec::new();
    for rho in [0.95, 0.98, 0.99, 0.995, 0.999] {
        let mut row = Vec::new();
        for affine_on in [false, true] {
            for dither_amp in [None, Some(0.5)] {
                let mut sc = case(&ap_sc, 2.27);
                if let flexarm_control::spec::LawConfig::AdaptivePerturbation(
                    flexarm_control::perturbation::AdaptivePerturbationConfig { forgetting, dither, affine, .. },
                ) = &mut sc.controller.law
                {
                    *forgetting = rho;
                    *dither = dither_amp;
                    *affine = affine_on;
                }
                let tr = sim::run_scenario(&model, &sc)?;
                let max = joint_table(&tr, &lever).iter().map(|r| r[0]).fold(0.0, f64::max);
                row.push(if tr.divergence.is_some() { f64::NAN } else { max });
            }
        }
        let _ = writeln!(s, "| {rho} | {:.4} | {:.4} | {:.4} | {:.4} |", row[0], row[1], row[2], row[3]);
        sweep.push(json!({"rho": rho, "seed_model": row[0], "seed_model_dither": row[1], "affine": row[2], "affine_dither": row[3]}));
    }
    // The misprints, both ways, on the max-load case.
    s.push_str("\n### The misprints run both ways (max. load case)\n\n(5.8-37) as printed lacks T^2/2 and T^3/6 in G(0); (5.8-33) as printed lacks the 1/rho of exponential forgetting. Each combination, with the seed's model and with the affine extension:\n\n| F(0), G(0) | covariance (5.8-33) | model | max joint error (deg) | final (deg) | RMS one-step prediction error / RMS |dx| over the move |\n|---|---|---|---|---|---|\n");
    let mut variants = Vec::new();
    for how in [Discretisation::Exact, Discretisation::Series, Discretisation::Printed] {
        for (cov, affine_on) in [
            (CovarianceUpdate::Exponential, false),
            (CovarianceUpdate::Printed, false),
            (CovarianceUpdate::Exponential, true),
            (CovarianceUpdate::Printed, true),
        ] {
            let mut sc = case(&ap_sc, 2.27);
            if let flexarm_control::spec::LawConfig::AdaptivePerturbation(
                flexarm_control::perturbation::AdaptivePerturbationConfig {
                    discretisation, covariance, affine, ..
                },
            ) = &mut sc.controller.law
            {
                *discretisation = how;
                *covariance = cov;
                *affine = affine_on;
            }
            let tr = sim::run_scenario(&model, &sc)?;
            let t = joint_table(&tr, &lever);
            let max = t.iter().map(|r| r[0]).fold(0.0, f64::max);
            let fin = t.iter().map(|r| r[2]).fold(0.0, f64::max);
            let nd = tr.diag_names.len();
            let (mut se, mut sx, mut cnt) = (0.0, 0.0, 0);
            for k in 1..tr.len() {
                if tr.t[k] <= tr.trajectory_duration {
                    se += tr.diag[k * nd + nd - 2].powi(2);
                    sx += tr.diag[k * nd + nd - 1].powi(2);
                    cnt += 1;
                }
            }
            let ratio = (se / cnt as f64).sqrt() / (sx / cnt as f64).sqrt();
            let model_name = if affine_on { "affine" } else { "seed's" };
            let _ = writeln!(s, "| {how:?} | {cov:?} | {model_name} | {max:.4} | {fin:.4} | {ratio:.3} |");
            variants.push(
                json!({"discretisation": format!("{how:?}"), "covariance": format!("{cov:?}"), "affine": affine_on,
                "max_joint_err_deg": max, "final_err_deg": fin, "prediction_error_ratio": ratio}),
            );
        }
    }
    let best = variants
        .iter()
        .min_by(|a, b| a["max_joint_err_deg"].as_f64().partial_cmp(&b["max_joint_err_deg"].as_f64()).unwrap())
        .cloned()
        .unwrap_or(Value::Null);
    let _ = writeln!(
        s,
        "\nWhich version tracks: the smallest max error of the table is {:.4} deg, with F(0), G(0) {} and the {} covariance update ({} model). With the seed's own model no combination keeps the max error under {:.2} deg.",
        best["max_joint_err_deg"].as_f64().unwrap_or(f64::NAN),
        best["discretisation"].as_str().unwrap_or("?"),
        best["covariance"].as_str().unwrap_or("?"),
        if best["affine"].as_bool() == Some(true) { "affine" } else { "the seed's" },
        variants
            .iter()
            .filter(|v| v["affine"].as_bool() == Some(false))
            .map(|v| v["max_joint_err_deg"].as_f64().unwrap_or(f64::NAN))
            .fold(f64::INFINITY, f64::min)
    );
    json_out.insert(
        "fu_5_2".into(),
        json!({"rows": rows, "inertia_scales": INERTIA_SCALES, "levers_m": lever, "adaptive_below_pd_everywhere": below(1),
            "adaptive_affine_below_pd_everywhere": below(2), "pd_worsens_with_load": worsening,
            "misprint_variants_max_load": variants, "sweep_max_load_max_err_deg": sweep}),
    );
    figures(out, &model, &ap_sc, &traces)?;
    s.push_str(&resolved_motion_adaptive(root, out, json_out)?);
    Ok(s)
}

/// The declared inertia error of the six-joint PUMA's model: bodies 1-6 scaled by these.
pub const INERTIA_SCALES_6: [f64; 6] = [1.1, 0.9, 1.1, 0.9, 1.1, 0.9];

/// Per run: (max position error mm, max orientation error deg, position error at the end of the move mm).
fn hand_errors(tr: &Trace) -> [f64; 3] {
    let dur = tr.trajectory_duration;
    let path: Vec<usize> = (0..tr.len()).filter(|&k| tr.t[k] <= dur + 1e-9).collect();
    let pos = |k: usize| (0..3).map(|i| tr.error(k, i).powi(2)).sum::<f64>().sqrt();
    let ori = |k: usize| (3..tr.dim).map(|i| tr.error(k, i).powi(2)).sum::<f64>().sqrt();
    let last = *path.last().unwrap_or(&0);
    [
        path.iter().map(|&k| pos(k)).fold(0.0, f64::max) * 1e3,
        path.iter().map(|&k| ori(k)).fold(0.0, f64::max).to_degrees(),
        pos(last) * 1e3,
    ]
}

/// §5.8.4: resolved motion adaptive control against RMAC under loads and a declared inertia
/// error, and Table 5.3 (its stages counted at n = 6, with the time estimates).
fn resolved_motion_adaptive(root: &Path, out: &Path, json_out: &mut serde_json::Map<String, Value>) -> Result<String> {
    let mut s = String::from(
        "\n## Fu's resolved motion adaptive control: readings (§5.8.4)\n\nScenario `puma560_resolved_motion_adaptive`: the adaptive perturbation machinery on the hand state (p, Phi, v, Omega) (5.8-46), Phi the yaw-pitch-roll angles (5.7-2), (v, Omega) the hand's linear and angular velocity; the orientation rows of the hand state equation are `Phi_dot = S(Phi) Omega` (5.7-7) (the printed rows 4-6 of (5.8-49) have the opposite sign; the top-right block of (5.8-45) lost a `+ N_dot_12`: neither is used, the law identifies F and G and its F(0), G(0) come from the dual-number linearisation of the joint dynamics mapped by the hand map at rest, `F_h = H F H^-1`, `G_h = H G`). Feedforward: the hand set points resolved to q^d, q_dot^d, q_ddot^d by (5.7-11), (5.7-14), then N-E. Same rho, P(0), Q = diag(1e6 I, I), R = 1e-4 I as the joint-space scenario.\n",
    );
    let (rma_sc, model) = load(root, "puma560_resolved_motion_adaptive")?;
    let (rmac_sc, _) = load(root, "puma560_rmac")?;
    let variant = |base: &Scenario, mass: f64| {
        let mut sc = base.clone();
        sc.plant = ModelVariation {
            payload: (mass > 0.0).then_some(Payload { mass, com: (0.0, 0.0, 0.0), inertia: (0.0, 0.0, 0.0) }),
            ..ModelVariation::default()
        };
        sc.controller_model =
            ModelVariation { inertia_scales: Some(INERTIA_SCALES_6.to_vec()), ..ModelVariation::default() };
        sc
    };
    let mut affine_sc = rma_sc.clone();
    if let flexarm_control::spec::LawConfig::ResolvedMotionAdaptive(
        flexarm_control::perturbation::ResolvedMotionAdaptiveConfig(
            flexarm_control::perturbation::AdaptivePerturbationConfig { affine, .. },
        ),
    ) = &mut affine_sc.controller.law
    {
        *affine = true;
    }
    let _ = writeln!(
        s,
        "\n### Hand error against RMAC with the same errors (`puma560`)\n\nThe 2-s quintic move's cartesian image (the `puma560_rmac` path); loads at the end point 0, 1.135, 2.27 kg; every controller's model with bodies 1-6 scaled by 1.1, 0.9, 1.1, 0.9, 1.1, 0.9. RMAC is (5.7-36) with k_1 = 40/s, k_2 = 400/s^2. Columns: max position error (mm) / max orientation error (deg) over the move / position error at its end (mm).\n\n| load | RMAC (5.7-36) | resolved motion adaptive, the seed's model | resolved motion adaptive, affine extension |\n|---|---|---|---|"
    );
    let f3 = |e: &[f64; 3]| format!("{:.3} / {:.4} / {:.3}", e[0], e[1], e[2]);
    let mut rows = Vec::new();
    let mut max_load = None;
    for (label, mass) in LOADS {
        let tc = sim::run_scenario(&model, &variant(&rmac_sc, mass))?;
        let ta = sim::run_scenario(&model, &variant(&rma_sc, mass))?;
        let tb = sim::run_scenario(&model, &variant(&affine_sc, mass))?;
        let (c, a, b) = (hand_errors(&tc), hand_errors(&ta), hand_errors(&tb));
        let _ = writeln!(s, "| {label} | {} | {} | {} |", f3(&c), f3(&a), f3(&b));
        rows.push(json!({"load": label, "mass_kg": mass, "rmac": c, "rma": a, "rma_affine": b,
            "diverged": [tc.divergence.is_some(), ta.divergence.is_some(), tb.divergence.is_some()]}));
        max_load = Some((tc, ta, tb));
    }
    if let Some((tc, ta, tb)) = &max_load {
        let e = |tr: &Trace| -> Vec<f64> {
            (0..tr.len()).map(|k| (0..3).map(|i| tr.error(k, i).powi(2)).sum::<f64>().sqrt() * 1e3).collect()
        };
        let o = |tr: &Trace| -> Vec<f64> {
            (0..tr.len())
                .map(|k| (3..tr.dim).map(|i| tr.error(k, i).powi(2)).sum::<f64>().sqrt().to_degrees())
                .collect()
        };
        let mut a = Panel::new("(a) hand position error, 2.27 kg, +-10 % inertia error", "t (s)", "|p^d - p| (mm)")
            .line("RMAC (5.7-36)", &tc.t, &e(tc), Style::Dashed, COLORS[0])
            .line("RMA, seed's model", &ta.t, &e(ta), Style::Solid, COLORS[1])
            .line("RMA, affine", &tb.t, &e(tb), Style::Solid, COLORS[2]);
        a.vlines.push(tc.trajectory_duration);
        let mut b = Panel::new("(b) hand orientation error", "t (s)", "|Phi^d - Phi| (deg)")
            .line("RMAC (5.7-36)", &tc.t, &o(tc), Style::Dashed, COLORS[0])
            .line("RMA, seed's model", &ta.t, &o(ta), Style::Solid, COLORS[1])
            .line("RMA, affine", &tb.t, &o(tb), Style::Solid, COLORS[2]);
        b.vlines.push(tc.trajectory_duration);
        write_figure(
            out,
            "fu_resolved_motion_adaptive",
            "Fu 5.8.4: resolved motion adaptive control against RMAC, PUMA 560",
            &[a, b],
            760.0,
            240.0,
        )?;
    }
    s.push_str(&table_5_3(&model, &rma_sc, json_out, rows)?);
    Ok(s)
}

/// Table 5.3: the stages of resolved motion adaptive control counted at n = 6 on `puma560`.
fn table_5_3(
    model: &Model,
    sc: &Scenario,
    json_out: &mut serde_json::Map<String, Value>,
    vs_rmac: Vec<Value>,
) -> Result<String> {
    use flexarm_dynamics::{IkOptions, IkWorkspace, inverse_kinematics};
    let n = model.n();
    let q0: Vec<f64> = sc.seed(model);
    let c = |v: &[f64]| DVector::from_iterator(v.len(), v.iter().map(|&x| Counted(x)));
    let x = c(&q0);
    let qd = c(&[0.1, -0.2, 0.3, 0.1, 0.2, -0.1]);
    let mut d = Data::<Counted>::new(model);
    // Feedforward stage 1: one Newton iteration of the IK (ours is iterative; the seed's 39/32 is
    // the closed-form PUMA solution): the ops of max_iter = 1 minus those of max_iter = 0.
    let target = {
        let mut df = Data::<f64>::new(model);
        let mut q = DVector::from_column_slice(&q0);
        q[0] += 0.01;
        c(dy::end_point(model, &mut df, &q).as_slice())
    };
    let ik = |iters: usize, d: &mut Data<Counted>| {
        let mut ws = IkWorkspace::<Counted>::new(model);
        let mut xx = x.clone();
        let opts = IkOptions { max_iter: iters, ..IkOptions::standard() };
        measure(|| {
            let _ = inverse_kinematics(model, d, &mut ws, &target, &mut xx, &opts);
        })
        .0
    };
    let ik_iter = ik(1, &mut d) - ik(0, &mut d);
    // Iterations per sample along the path, warm-started (as the reference is resolved).
    let iters_per_sample = {
        let mut df = Data::<f64>::new(model);
        let mut ws = IkWorkspace::<f64>::new(model);
        let samples = 1001;
        let r = flexarm_sim::reference::Reference::resolve(model, &sc.trajectory, sc.T, samples, &q0)?;
        let mut q = DVector::from_column_slice(&q0);
        let (mut total, mut count) = (0usize, 0usize);
        for k in 0..samples as isize {
            let target = DVector::from_column_slice(r.pd(k));
            if let Ok(it) = inverse_kinematics(model, &mut df, &mut ws, &target, &mut q, &IkOptions::standard()) {
                total += it;
                count += 1;
            }
        }
        total as f64 / count.max(1) as f64
    };
    // Stage 2: q_dot^d = N^-1 (v; Omega) (5.7-11): the frame Jacobian, its LU and one solve.
    let mut lu = Lu::<Counted>::new(n);
    let mut rhs = c(&[0.1, 0.0, -0.1, 0.05, 0.0, 0.02]);
    let (st2, _) = measure(|| {
        let J = dy::frame_jacobian(model, &mut d, &x);
        lu.factor(J);
        lu.solve_in_place(&mut rhs);
    });
    // Stage 3: q_ddot^d = N^-1 ((v_dot; Omega_dot) - N_dot q_dot) (5.7-14): J_dot q_dot and one solve.
    let acc = c(&[0.2, 0.1, 0.0, 0.0, 0.1, 0.0]);
    let mut rhs3 = DVector::from_element(n, Counted(0.0));
    let (st3, _) = measure(|| {
        let jdv = dy::frame_jdot_v(model, &mut d, &x, &qd);
        for i in 0..n {
            rhs3[i] = acc[i] - jdv[i];
        }
        lu.solve_in_place(&mut rhs3);
    });
    // Stage 4: tau by N-E.
    let damp = DVector::from_element(n, Counted(0.1));
    let mut tau = DVector::from_element(n, Counted(0.0));
    let (st4, _) =
        measure(|| flexarm_control::joint_target::rnea_with_damping(model, &mut d, &x, &qd, &acc, &damp, &mut tau));
    // Feedback stage 1: the hand state (p, Phi) and (v, Omega), and the hand errors.
    let mut hand = DVector::from_element(2 * n, Counted(0.0));
    let (fb_pose, _) = measure(|| {
        let p = dy::end_point(model, &mut d, &x);
        for i in 0..n {
            hand[i] = p[i];
        }
    });
    let (fb_vel, _) = measure(|| {
        let J = dy::frame_jacobian(model, &mut d, &x);
        for r in 0..n {
            let mut s = Counted(0.0);
            for cc in 0..n {
                s += J[(r, cc)] * qd[cc];
            }
            hand[n + r] = s;
        }
    });
    let hd = DVector::from_element(2 * n, Counted(0.01));
    let mut dx = DVector::from_element(2 * n, Counted(0.0));
    let (fb_err, _) = measure(|| {
        for i in 0..2 * n {
            dx[i] = hand[i] - hd[i];
        }
    });
    // Feedback stage 2: identification (2n outputs on 3n); stage 3: the one-step law.
    let (fb_id, fb_ct) = count_identification_and_control(n)?;
    let ff_total =
        (ik_iter.mul_div() + st2.mul_div() + st3.mul_div() + st4.mul_div(), ik_iter.add + st2.add + st3.add + st4.add);
    let fb_total = (
        fb_pose.mul_div() + fb_vel.mul_div() + fb_err.mul_div() + fb_id.mul_div() + fb_ct.mul_div(),
        fb_pose.add + fb_vel.add + fb_err.add + fb_id.add + fb_ct.add,
    );
    let mut t = String::from(
        "\n### Table 5.3: operations of resolved motion adaptive control at n = 6 (`puma560`)\n\nCounted by the counting scalar, one call of each stage (additions include subtractions, multiplications include divisions; transcendental calls are counted apart and not in these columns). Stage 1 of the feedforward is the seed's closed-form PUMA IK (39 / 32); ours is Newton, counted per iteration",
    );
    let _ = writeln!(
        t,
        " (along this scenario's path, warm-started, the IK takes {iters_per_sample:.2} iterations per sample on average). The seed's values are its printed ones (n = 6 in parentheses). The identification and control stages are the pieces of Table 5.1 (the same code), whose fits over n = 1..6 are given there; the kinematic stages are counted on the PUMA only.\n\n| stage | ours: multiplications | ours: additions | ours: transcendental | seed: multiplications | seed: additions |\n|---|---|---|---|---|---|"
    );
    let row = |t: &mut String, name: &str, o: &flexarm_opcount::Ops, seed_m: &str, seed_a: &str| {
        let _ = writeln!(t, "| {name} | {} | {} | {} | {seed_m} | {seed_a} |", o.mul_div(), o.add, o.transcendental);
    };
    row(&mut t, "feedforward 1: q^d (one Newton iteration)", &ik_iter, "(39)", "(32)");
    row(&mut t, "feedforward 2: q_dot^d (5.7-11)", &st2, "n^2 + 27n + 327 (525)", "n^2 + 18n + 89 (233)");
    row(&mut t, "feedforward 3: q_ddot^d (5.7-14)", &st3, "4n^2 (144)", "4n^2 - 3n (126)");
    row(&mut t, "feedforward 4: tau by N-E", &st4, "117n - 24 (678)", "103n - 21 (597)");
    let _ = writeln!(
        t,
        "| **feedforward total** (one IK iteration) | {} | {} | | 5n^2 + 144n + 342 (1386) | 5n^2 + 118n + 100 (988) |",
        ff_total.0, ff_total.1
    );
    row(&mut t, "feedback 1: (p, Phi)", &fb_pose, "(48)", "(22)");
    row(&mut t, "feedback 1: (v, Omega)", &fb_vel, "n^2 + 27n - 21 (177)", "n^2 + 18n - 15 (129)");
    row(&mut t, "feedback 1: hand errors", &fb_err, "0", "2n (12)");
    row(&mut t, "feedback 2: identification", &fb_id, "33n^2 + 9n + 2 (1244)", "34.5n^2 - 1.5n (1233)");
    row(&mut t, "feedback 3: adaptive controller (5.8-39)", &fb_ct, "8n^3 + 4n^2 + n + 1 (1879)", "8n^3 - n (1722)");
    let _ = writeln!(
        t,
        "| **feedback total** | {} | {} | | 8n^3 + 38n^2 + 37n + 30 (3348) | printed 8n^3 + 35.5n^2 + 17.5n + 0.5 (3118) |",
        fb_total.0, fb_total.1
    );
    // The seed's feedback additions, stage by stage, at n = 6.
    let nn = 6.0f64;
    let stages = 22.0 + (nn * nn + 18.0 * nn - 15.0) + 2.0 * nn + (34.5 * nn * nn - 1.5 * nn) + (8.0 * nn.powi(3) - nn);
    let printed = 8.0 * nn.powi(3) + 35.5 * nn * nn + 17.5 * nn + 0.5;
    let corrected = 8.0 * nn.powi(3) + 35.5 * nn * nn + 17.5 * nn + 7.0;
    // Time estimates: the seed's rules (two memory fetches per operation).
    let rules = [
        ("INTEL 8087 (mul 19 us, add 17 us, fetch 9 us)", 19.0 + 18.0, 17.0 + 18.0, "233 ms"),
        ("Motorola MC68000 (mul 5.6 us, add 0.96 us, fetch 0.32 us)", 5.6 + 0.64, 0.96 + 0.64, "26.24 ms"),
        ("PDP 11/45 (mul 3.3 us, add 0.3 us, fetch 0.45 us)", 3.3 + 0.9, 0.3 + 0.9, "18 ms"),
    ];
    let _ = writeln!(
        t,
        "\nErratum: the seed's feedback additions, stage by stage at n = 6, sum to {stages:.0}; its printed total polynomial (constant 1/2; 3 in the grand total) gives {printed:.1}, with the constant 7 it gives {corrected:.0}: the constants should be 7.\n\nTime per sample by the seed's rules (feedback total; the feedforward runs in parallel):\n\n| processor | ours (ms) | seed's counts by its own rule (ms) | seed printed |\n|---|---|---|---|"
    );
    let mut times = Vec::new();
    for (name, m, a, printed) in rules {
        let ours = (fb_total.0 as f64 * m + fb_total.1 as f64 * a) / 1000.0;
        let seeds = (3348.0 * m + 3118.0 * a) / 1000.0;
        let _ = writeln!(t, "| {name} | {ours:.2} | {seeds:.2} | {printed} |");
        times.push(json!({"processor": name, "ours_ms": ours, "seed_counts_ms": seeds, "seed_printed": printed}));
    }
    let us = step_time(sc, model)?;
    let _ = writeln!(
        t,
        "\nOur whole step (feedback and feedforward's N-E; the reference is resolved at load) takes {us:.2} us on this machine (mean over 20 000 steps in xtask, f64; the criterion benchmark is in docs/benchmarks.md).",
    );
    let ops = |o: &flexarm_opcount::Ops| json!({"mul": o.mul_div(), "add": o.add, "transcendental": o.transcendental});
    json_out.insert(
        "fu_5_3".into(),
        json!({"n": 6, "feedforward": {"ik_newton_iteration": ops(&ik_iter), "ik_iterations_per_sample": iters_per_sample,
            "qdot": ops(&st2), "qddot": ops(&st3), "tau_ne": ops(&st4), "total_mul": ff_total.0, "total_add": ff_total.1},
            "feedback": {"pose": ops(&fb_pose), "velocity": ops(&fb_vel), "hand_errors": ops(&fb_err),
            "identification": ops(&fb_id), "control": ops(&fb_ct), "total_mul": fb_total.0, "total_add": fb_total.1},
            "seed_feedback_additions_stage_sum": stages, "seed_printed_total_additions": printed,
            "time_estimates": times, "step_us_this_machine": us, "hand_error_vs_rmac": vs_rmac}),
    );
    Ok(t)
}

/// The mean step time of a scenario's controller (f64) at rest at its IK seed, over 20 000 steps.
fn step_time(sc: &Scenario, model: &Model) -> Result<f64> {
    let mut c = sc.controller.build(model, sc.T, &sc.seed(model))?;
    let n = model.n();
    let dim = model.task_space().dim();
    let seed = sc.seed(model);
    let mut y = flexarm_control::Measurement::zeros(n, 0, dim);
    y.q.copy_from_slice(&seed);
    let mut j = flexarm_control::JointDesired::zeros(n);
    for v in [&mut j.now, &mut j.next, &mut j.prev] {
        v.copy_from_slice(&seed);
    }
    let mut df = Data::<f64>::new(model);
    let pd = dy::end_point(model, &mut df, &DVector::from_column_slice(&seed)).clone_owned();
    let steps = 20_000;
    let t0 = std::time::Instant::now();
    for k in 0..steps {
        y.q[0] = seed[0] + 1e-4 * ((k % 7) as f64);
        let d = flexarm_control::Desired { next: &pd, now: &pd, prev: &pd, joint: Some(&j) };
        std::hint::black_box(c.step(k, &y, &d));
    }
    Ok(t0.elapsed().as_secs_f64() * 1e6 / steps as f64)
}

/// Along a max-load run, every 25 samples: the estimated diagonal of G's velocity rows over the
/// exact ZOH of the loaded plant's linearisation at the reference and the applied torque.
fn g_ratios(tr: &Trace, model: &Model, T: f64) -> Result<(Vec<f64>, Vec<Vec<f64>>)> {
    let plant = model.with_payload(2.27, nalgebra::Vector3::zeros(), nalgebra::Matrix3::zeros())?;
    let n = model.n();
    let nd = tr.diag_names.len();
    let nv = tr.n + tr.m;
    let col = |name: &str| tr.diag_names.iter().position(|d| d == name).context("a diagnostic");
    let ks: Vec<usize> = (0..tr.len()).step_by(25).collect();
    let ts: Vec<f64> = ks.iter().map(|&k| tr.t[k]).collect();
    let mut ratios = vec![Vec::new(); n];
    for &k in &ks {
        let q = &tr.qd[k * n..(k + 1) * n];
        let v = &tr.v[k * nv..k * nv + n];
        let u = &tr.tau[k * n..(k + 1) * n];
        let (A, B) = ap::linearise(&plant, q, v, u);
        let (_, G) = ap::discretise(&A, &B, T, Discretisation::Exact);
        for (i, r) in ratios.iter_mut().enumerate() {
            let est = tr.diag[k * nd + col(&format!("G_{}_{}", n + i + 1, i + 1))?];
            r.push(est / G[(n + i, i)]);
        }
    }
    Ok((ts, ratios))
}

/// The largest `|dx|` (the diagnostic `dx_norm`) after the move ends.
fn max_dx_after_move(tr: &Trace) -> f64 {
    let nd = tr.diag_names.len();
    let ix = tr.diag_names.iter().position(|d| d == "dx_norm").unwrap_or(nd - 1);
    (0..tr.len()).filter(|&k| tr.t[k] > tr.trajectory_duration).map(|k| tr.diag[k * nd + ix]).fold(0.0, f64::max)
}

fn figures(out: &Path, model: &Model, ap_sc: &Scenario, traces: &[(Trace, Trace, Trace)]) -> Result<()> {
    // Figs. 5.16-5.18: joint errors under the three loads, adaptive (solid) and PD (dashed).
    let mut panels = Vec::new();
    for i in 0..3 {
        let mut p = Panel::new(&format!("({}) joint {}", (b'a' + i as u8) as char, i + 1), "t (s)", "q^d - q (mdeg)");
        for (li, (tp, ta, _)) in traces.iter().enumerate() {
            let e = |tr: &Trace| -> Vec<f64> {
                (0..tr.len()).map(|k| tr.joint_error(k, i).unwrap_or(f64::NAN).to_degrees() * 1e3).collect()
            };
            p = p.line(&format!("adaptive, {}", LOADS[li].0), &ta.t, &e(ta), Style::Solid, COLORS[li]);
            p = p.line(&format!("PD, {}", LOADS[li].0), &tp.t, &e(tp), Style::Dashed, COLORS[li]);
        }
        p.vlines.push(traces[0].1.trajectory_duration);
        panels.push(p);
    }
    write_figure(
        out,
        "fu_table_5_2",
        "Fu Table 5.2, Figs. 5.16-5.18: PD (5.3-65) dashed, adaptive perturbation solid",
        &panels,
        760.0,
        220.0,
    )?;
    // The identification on the max-load run: prediction error against |dx|, and the G estimate
    // against the exact discretised linearisation of the true (loaded) plant along the path.
    let ta = &traces[2].1;
    let nd = ta.diag_names.len();
    let n = model.n();
    let col = |name: &str| ta.diag_names.iter().position(|d| d == name).context("a diagnostic");
    let (ie, ix) = (col("prediction_error")?, col("dx_norm")?);
    let a = Panel::new("(a) one-step prediction error |e(k)| and |dx(k)|, max. load", "t (s)", "(rad, rad/s)")
        .line(
            "|e(k)| (5.8-29)",
            &ta.t,
            &(0..ta.len()).map(|k| ta.diag[k * nd + ie]).collect::<Vec<_>>(),
            Style::Solid,
            COLORS[0],
        )
        .line(
            "|dx(k)|",
            &ta.t,
            &(0..ta.len()).map(|k| ta.diag[k * nd + ix]).collect::<Vec<_>>(),
            Style::Dashed,
            COLORS[1],
        );
    let ratio_panel = |tr: &Trace, title: &str| -> Result<Panel> {
        let (ts, ratios) = g_ratios(tr, model, ap_sc.T)?;
        let mut b = Panel::new(title, "t (s)", "estimate / exact");
        for (i, r) in ratios.iter().enumerate() {
            b = b.line(&format!("G_{}{} (joint {})", n + i + 1, i + 1, i + 1), &ts, r, Style::Solid, COLORS[i]);
        }
        Ok(b)
    };
    let b = ratio_panel(ta, "(b) seed's model: diagonal of G's velocity rows over the exact ZOH of the loaded plant")?;
    let c = ratio_panel(&traces[2].2, "(c) the same, affine extension")?;
    write_figure(
        out,
        "fu_adaptive_perturbation",
        "Fu (5.8-18)-(5.8-39): adaptive perturbation, puma560_3j, 2.27 kg, +-10 % inertia error",
        &[a, b, c],
        760.0,
        240.0,
    )
}
