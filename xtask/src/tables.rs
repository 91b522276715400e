//! Tables 1-2 regenerated from the code: operation counts measured with the counting scalar, CPU
//! time per step measured on this machine, beside the paper's formulas and printed values.

use anyhow::Result;
use flexarm_control::adaptive::{AdaptiveConfig, AdaptiveCore, model_theta};
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::Model;
use flexarm_opcount::{Counted, Ops, measure};
use nalgebra::{DMatrix, DVector};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::hint::black_box;
use std::time::Instant;

/// The paper's Table 2, as printed (labelled as the paper's wherever shown).
const PAPER_TABLE2: &[(usize, usize, [u64; 10], f64, f64)] = &[
    (2, 1, [97, 123, 57, 76, 36, 30, 34, 22, 224, 251], 0.63, 1.17),
    (3, 3, [201, 252, 176, 219, 252, 222, 63, 48, 692, 741], 1.88, 3.52),
    (5, 3, [283, 352, 289, 353, 576, 520, 111, 82, 1259, 1307], 3.35, 6.30),
    (6, 6, [438, 540, 602, 720, 1872, 1740, 162, 132, 3074, 3132], 8.09, 15.2),
];

/// The paper's Table 1 formulas `(add, mul)` per row at `(n, m)`.
fn paper_formulas(n: f64, m: f64) -> [(f64, f64); 4] {
    [
        (n * n + 30.0 * n + 31.0 * m + n * m, n * n + 39.0 * n + 39.0 * m + n * m),
        (
            3.5 * n * n + 3.5 * m * m + 7.5 * n + 8.5 * m + 7.0 * n * m + 2.0,
            4.0 * n * n + 4.0 * m * m + 11.0 * n + 12.0 * m + 8.0 * n * m + 6.0,
        ),
        (
            n.powi(3) + n * n + m.powi(3) + m * m + 3.0 * n * n * m + 3.0 * m * m * n + 2.0 * n * m,
            n.powi(3) + n + m.powi(3) + m + 3.0 * n * n * m + 3.0 * m * m * n,
        ),
        (n * n + 13.0 * n + 2.0 * m + n * m, n * n + 6.0 * n + 4.0 * m + n * m),
    ]
}

const ROWS: [&str; 4] = ["kinematics", "rlse", "inversion", "control_law"];
/// Work of our step that Table 1 does not count: `c^e = -T^-1 A^e theta_c` and the fast gains
/// (3.8) from the estimate (the paper's inversion row is `(n+m)^3 + (n+m)`, the inversion of `E`
/// alone, and its control-law row has no room for an `m x m` solve).
const EXTRA_ROWS: [&str; 2] = ["c_e", "fast_gains"];

/// A state with a well-conditioned J_q for every test arm.
fn state(model: &Model) -> DVector<f64> {
    let (n, m) = (model.n(), model.m());
    DVector::from_fn(n + m, |i, _| {
        if i < n { 0.3 + 0.4 * (i as f64 + 1.0).sin() + if i == 1 { 0.6 } else { 0.0 } } else { 0.01 }
    })
}

fn model_for(n: usize, m: usize) -> Result<Model> {
    Ok(if (n, m) == (2, 1) {
        flexarm_model::sample::bodur_sezer_2link()
    } else {
        flexarm_model::generate::chain(n, m)?
    })
}

/// A well-conditioned synthetic `Theta` for dimension-only counting (the step's cost does not depend on values).
fn synthetic_theta(n: usize, m: usize) -> DMatrix<f64> {
    let N = n + m;
    DMatrix::from_fn(N, N + 1, |i, j| {
        if i == j {
            0.5 + 0.1 * i as f64
        } else if j == N {
            0.01
        } else {
            0.02 / (1.0 + (i + j) as f64)
        }
    })
}

/// Operation counts of the four parts of one adaptive step (after warm-up).
/// Counts of one step by part: the four rows of Table 1, then [`EXTRA_ROWS`].
fn count_parts(model: Option<&Model>, n: usize, m: usize, theta0: DMatrix<f64>) -> Result<[Ops; 6]> {
    count_parts_with(model, n, m, theta0, AdaptiveConfig::bodur_sezer_1993())
}

/// [`count_parts`] with the given settings (e.g. the literal pairing of (4.3)).
fn count_parts_with(
    model: Option<&Model>,
    n: usize,
    m: usize,
    theta0: DMatrix<f64>,
    config: AdaptiveConfig,
) -> Result<[Ops; 6]> {
    let ks = vec![400.0; m];
    let kd = vec![1.0; m];
    let (ks, kd) = match model {
        Some(md) => (md.stiffness().to_vec(), md.spring_damping().to_vec()),
        None => (ks, kd),
    };
    let mut core = AdaptiveCore::<Counted>::new(n, m, &ks, &kd, &config, 0.005, theta0.map(Counted))?;
    let c = |v: f64| Counted(v);
    let pd = DVector::from_fn(n, |i, _| c(0.5 + 0.01 * i as f64));
    let mut kin = Ops::default();
    let mut data = model.map(Data::<Counted>::new);
    let x = model.map(|md| state(md).map(Counted));
    let mut parts = [Ops::default(); 6];
    for k in 0..4 {
        let p = DVector::from_fn(n, |i, _| c(0.5 + 0.001 * (k * (i + 1)) as f64));
        let eps = DVector::from_fn(m, |j, _| c(0.01 * ((k + j) as f64).sin()));
        if let (Some(md), Some(d), Some(x)) = (model, data.as_mut(), x.as_ref()) {
            kin = measure(|| {
                dy::end_point(md, d, x);
            })
            .0;
        }
        let (rl, _) = measure(|| core.update_estimator(&p, &eps, &pd));
        let (inv, ok_inv) = measure(|| core.invert_estimate());
        let (ce, ok_ce) = measure(|| core.offset_estimate());
        let (fg, _) = measure(|| core.estimate_fast_gains(ok_inv && ok_ce));
        let (cl, _) = measure(|| core.apply_law(k, &p, &eps, &pd, &pd, &pd));
        parts = [kin, rl, inv, cl, ce, fg];
    }
    Ok(parts)
}

/// Least-squares fit of counts to `{1, n, m, n^2, nm, m^2, n^3, n^2 m, n m^2, m^3}`; returns the formula text.
fn fit(points: &[(usize, usize, f64)]) -> String {
    let basis = |n: f64, m: f64| [1.0, n, m, n * n, n * m, m * m, n.powi(3), n * n * m, n * m * m, m.powi(3)];
    let names = ["", "n", "m", "n^2", "nm", "m^2", "n^3", "n^2 m", "n m^2", "m^3"];
    let rows = points.len();
    let X = DMatrix::from_fn(rows, 10, |r, c| basis(points[r].0 as f64, points[r].1 as f64)[c]);
    let y = DVector::from_fn(rows, |r, _| points[r].2);
    let svd = X.clone().svd(true, true);
    let coef = match svd.solve(&y, 1e-9) {
        Ok(c) => c,
        Err(_) => return "fit failed".into(),
    };
    let resid = (&X * &coef - &y).abs().max();
    let mut s = String::new();
    for (i, &cf) in coef.iter().enumerate().rev() {
        let r = (cf * 2.0).round() / 2.0;
        if r.abs() < 0.25 {
            continue;
        }
        let term = if names[i].is_empty() {
            format!("{}", r.abs())
        } else if (r.abs() - 1.0).abs() < 1e-9 {
            names[i].to_string()
        } else {
            format!("{}{}", r.abs(), names[i])
        };
        if s.is_empty() {
            s = if r < 0.0 { format!("-{term}") } else { term };
        } else {
            let _ = write!(s, " {} {term}", if r < 0.0 { "-" } else { "+" });
        }
    }
    format!("{s} (max residual {resid:.1})")
}

fn time_ns(mut f: impl FnMut(), iters: usize) -> f64 {
    for _ in 0..iters / 10 {
        f();
    }
    let mut samples = Vec::new();
    for _ in 0..9 {
        let t0 = Instant::now();
        for _ in 0..iters {
            f();
        }
        samples.push(t0.elapsed().as_secs_f64() * 1e9 / iters as f64);
    }
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// Time of one adaptive step (kinematics + RLSE + inversion + control law) in scalar `T`.
/// Samples between restarts of the timed core (its fixed-state loop is open); it is also
/// restarted after a rejected sample.
const RESTART: usize = 40;

/// Also returns the fraction of the timed samples whose estimator update ran (a rejected sample
/// skips the RLS work, so a timing with rejections understates the step).
fn time_adaptive<T: flexarm_numeric::Real>(model: &Model) -> Result<(f64, f64)> {
    let (n, m) = (model.n(), model.m());
    let x = state(model);
    let theta0 = model_theta(model, &x, &DVector::zeros(n + m), 0.005)
        .ok_or_else(|| anyhow::anyhow!("singular model at the test state"))?;
    let mut core = AdaptiveCore::<T>::new(
        n,
        m,
        model.stiffness(),
        model.spring_damping(),
        &AdaptiveConfig::bodur_sezer_1993(),
        0.005,
        theta0.map(nalgebra::convert),
    )?;
    let mut data = Data::<T>::new(model);
    let xt: DVector<T> = x.map(nalgebra::convert);
    // The desired point is the measured one: an open loop far from it explodes within samples.
    let pd: DVector<T> = dy::end_point(model, &mut data, &xt).clone();
    let mut eps = DVector::<T>::zeros(m);
    let mut p = DVector::<T>::zeros(n);
    let theta0_t: DMatrix<T> = theta0.map(nalgebra::convert);
    let (mut k, mut steps) = (0usize, 0usize);
    let t = time_ns(
        || {
            // Restarted every RESTART samples, before the open loop drifts (see the report).
            if k == RESTART || core.report.estimator_rejected {
                core.restart(&theta0_t);
                k = 0;
            }
            p.copy_from(dy::end_point(model, &mut data, black_box(&xt)));
            for j in 0..m {
                eps[j] = xt[n + j];
            }
            black_box(core.step(k, &p, &eps, &pd, &pd, &pd));
            k += 1;
            steps += 1;
        },
        20_000,
    );
    Ok((t, core.rls.updates() as f64 / steps.max(1) as f64))
}

pub fn tables(report: &mut String, summary: &mut serde_json::Map<String, Value>) -> Result<()> {
    let mut rows_json = Vec::new();
    report.push_str("\n## Operation counts (Table 1) and CPU time (Table 2)\n\n");
    report.push_str("One adaptive control step, counted by running the generic code with the counting scalar `flexarm_opcount::Counted` (divisions counted with multiplications, as the paper's two columns require; square roots and transcendental calls listed apart). *paper formula*: Table 1 evaluated at (n, m); *paper printed*: Table 2 as printed. Models: the paper's arm for (2, 1); generated chains (`flexarm_model::generate`) otherwise: planar for n = 3, spatial for n = 5, 6.\n\n");
    report.push_str("| (n, m) | row | ours add | ours mul+div | ours sqrt / transc. | paper formula add / mul | paper printed add / mul |\n|---|---|---|---|---|---|---|\n");
    for &(n, m, printed, t386, t387) in PAPER_TABLE2 {
        let model = model_for(n, m)?;
        let x = state(&model);
        let theta0 = model_theta(&model, &x, &DVector::zeros(n + m), 0.005)
            .ok_or_else(|| anyhow::anyhow!("singular model for ({n}, {m})"))?;
        let parts = count_parts(Some(&model), n, m, theta0.clone())?;
        let literal = count_parts_with(
            Some(&model),
            n,
            m,
            theta0,
            AdaptiveConfig {
                pairing: flexarm_control::adaptive::Pairing::Literal,
                ..AdaptiveConfig::bodur_sezer_1993()
            },
        )?[1];
        let formulas = paper_formulas(n as f64, m as f64);
        let mut rows = serde_json::Map::new();
        let (mut ta, mut tm) = (0, 0);
        for (i, row) in ROWS.iter().enumerate() {
            let o = parts[i];
            ta += o.add;
            tm += o.mul_div();
            let _ = writeln!(
                report,
                "| ({n}, {m}) | {row} | {} | {} | {} / {} | {:.0} / {:.0} | {} / {} |",
                o.add,
                o.mul_div(),
                o.sqrt,
                o.transcendental,
                formulas[i].0,
                formulas[i].1,
                printed[2 * i],
                printed[2 * i + 1]
            );
            rows.insert((*row).into(), json!({"add": o.add, "mul": o.mul_div(), "sqrt": o.sqrt, "transcendental": o.transcendental,
                "paper_formula_add": formulas[i].0, "paper_formula_mul": formulas[i].1, "paper_printed_add": printed[2 * i], "paper_printed_mul": printed[2 * i + 1]}));
        }
        let _ = writeln!(
            report,
            "| ({n}, {m}) | rlse, the pairing of (4.3) read literally (not the default) | {} | {} | {} / {} | {:.0} / {:.0} | {} / {} |",
            literal.add,
            literal.mul_div(),
            literal.sqrt,
            literal.transcendental,
            formulas[1].0,
            formulas[1].1,
            printed[2],
            printed[3]
        );
        rows.insert(
            "rlse_literal_pairing".into(),
            json!({"add": literal.add, "mul": literal.mul_div(), "sqrt": literal.sqrt, "transcendental": literal.transcendental}),
        );
        // Inversion + control law together: the same work as the paper's two rows (`A^e` applied
        // to the law's vector), split differently (we never form `A^e`: its factors are solved
        // with in the law row, where the paper multiplies by the formed inverse).
        let (ia, im) = (parts[2].add + parts[3].add, parts[2].mul_div() + parts[3].mul_div());
        let _ = writeln!(
            report,
            "| ({n}, {m}) | inversion + control law (`A^e` applied by solves, not formed) | {ia} | {im} | | {:.0} / {:.0} | {} / {} |",
            formulas[2].0 + formulas[3].0,
            formulas[2].1 + formulas[3].1,
            printed[4] + printed[6],
            printed[5] + printed[7]
        );
        rows.insert(
            "inversion_and_control_law".into(),
            json!({"add": ia, "mul": im, "paper_printed_add": printed[4] + printed[6], "paper_printed_mul": printed[5] + printed[7]}),
        );
        let (la, lm) = (ta, tm);
        let _ = writeln!(
            report,
            "| ({n}, {m}) | total of the paper's rows | {la} | {lm} | | | {} / {} |",
            printed[8], printed[9]
        );
        for (j, row) in EXTRA_ROWS.iter().enumerate() {
            let o = parts[4 + j];
            ta += o.add;
            tm += o.mul_div();
            let _ = writeln!(
                report,
                "| ({n}, {m}) | {} (not in the paper's count) | {} | {} | {} / {} | - | - |",
                if *row == "c_e" { "c^e = -T^-1 A^e theta_c" } else { "fast gains (3.8)" },
                o.add,
                o.mul_div(),
                o.sqrt,
                o.transcendental
            );
            rows.insert(
                (*row).into(),
                json!({"add": o.add, "mul": o.mul_div(), "sqrt": o.sqrt, "transcendental": o.transcendental}),
            );
        }
        let _ = writeln!(
            report,
            "| ({n}, {m}) | **total** (the whole step) | **{ta}** | **{tm}** | | | {} / {} |",
            printed[8], printed[9]
        );
        let (t64, u64_frac) = time_adaptive::<f64>(&model)?;
        let (t32, _) = time_adaptive::<f32>(&model)?;
        rows_json.push(json!({"n": n, "m": m, "rows": Value::Object(rows), "total_add": ta, "total_mul": tm,
            "time_ns_f64": t64, "time_ns_f32": t32, "timing_update_fraction_f64": u64_frac, "paper_time_ms_80386": t386, "paper_time_ms_80386_87": t387,
            "paper_total_add": printed[8], "paper_total_mul": printed[9],
            "paper_rows_total_add": la, "paper_rows_total_mul": lm}));
    }
    report.push_str("\nWhere our step does different work than the paper counts: the kinematics row is our forward kinematics of the end point from the measured `q`, `delta` (3-D transforms with rotation matrices, also for the planar arm, where the paper writes planar trigonometry), including the task coordinates; the RLSE row is (4.6) on the regression (4.3) in our default centred pairing, which averages the two torques held around `t_(k-1)` and takes the deflection's centred difference: `n + m` additions more than the pairing read literally, whose row is given below it and equals the paper's additions at every (n, m), with fewer multiplications (the second differences are taken as differences of kept first differences, which the deflection's regressor shares; the prediction error's norm, a diagnostic, is formed only when asked for, not in the step); the inversion row factorises the `(n+m)` estimate `E` by LU and does not form `A^e = E^-1` (`(n+m)^3 / 3` multiplications, where Table 1's `(n+m)^3 + (n+m)` is a full inversion): `A^e` is applied by one solve in the control-law row (`A^e [T^-2 w; 0]`, `(n+m)^2` multiplications) and one in `c^e`; the control-law row is otherwise (4.7) + (4.8) with the excitation. The control-law row is at or below the paper's at (2, 1) and above it from (3, 3) on, for two reasons of different work: the solve with the factors costs `(n+m)^2` where a product with the first `n` columns of a formed `A^e` costs `n (n+m)` (the paper forms `A^e` in its inversion row), and the fast part `K1 (eps_k + tmp) + K2 (eps_(k-1) + tmp)` applies two `n x m` gains (`2nm` products) where Table 1's row has `nm` ((4.8) itself has both `K1 eps_(k-1)` and `K2 eps_(k-2)`). The two rows together, the same work (the inverse of `E^e` applied to the law's vector) split differently, are given as *inversion + control law*: below the paper's sum at every (n, m), additions and multiplications apart. Two parts of our step are not in Table 1 at all and are listed apart: `c^e = -T^-1 A^e theta_c` (the paper's inversion row is `E^-1` alone) and the fast gains (3.8) from the estimate's blocks, an `m x m` solve (one LU of `E_ep` when `m = n`). The small products are written out: nalgebra's generic kernels would multiply by their `alpha`/`beta` scalars, which the counting scalar counts.\n\n");
    // Fits.
    let mut pts: [Vec<(usize, usize, f64)>; 12] = Default::default();
    for n in 1..=6 {
        for m in 0..=n {
            let parts = count_parts(None, n, m, synthetic_theta(n, m))?;
            for r in 1..6 {
                pts[2 * r].push((n, m, parts[r].add as f64));
                pts[2 * r + 1].push((n, m, parts[r].mul_div() as f64));
            }
        }
    }
    for (n, m) in [
        (2, 0),
        (2, 1),
        (2, 2),
        (3, 0),
        (3, 1),
        (3, 2),
        (3, 3),
        (5, 0),
        (5, 1),
        (5, 2),
        (5, 3),
        (5, 4),
        (5, 5),
        (6, 0),
        (6, 1),
        (6, 2),
        (6, 3),
        (6, 4),
        (6, 5),
        (6, 6),
    ] {
        let model = flexarm_model::generate::chain(n, m)?;
        let mut data = Data::<Counted>::new(&model);
        let x = state(&model).map(Counted);
        let (o, _) = measure(|| {
            dy::end_point(&model, &mut data, &x);
        });
        pts[0].push((n, m, o.add as f64));
        pts[1].push((n, m, o.mul_div() as f64));
    }
    report.push_str("Our counts fitted to polynomials in n and m (least squares over n = 1..6, m = 0..n for the model-free rows; over the generated chains n = 2, 3, 5, 6 for kinematics, which mixes planar and spatial chains), beside Table 1:\n\n| row | ours: additions | ours: multiplications + divisions | paper (Table 1) additions | paper multiplications |\n|---|---|---|---|---|\n");
    let paper_txt = [
        ("n^2 + 30n + 31m + nm", "n^2 + 39n + 39m + nm"),
        ("3.5n^2 + 3.5m^2 + 7.5n + 8.5m + 7nm + 2", "4n^2 + 4m^2 + 11n + 12m + 8nm + 6"),
        ("n^3 + n^2 + m^3 + m^2 + 3n^2m + 3m^2n + 2nm", "n^3 + n + m^3 + m + 3n^2m + 3m^2n"),
        ("n^2 + 13n + 2m + nm", "n^2 + 6n + 4m + nm"),
    ];
    let mut fits = serde_json::Map::new();
    for r in 0..4 {
        let (fa, fm) = (fit(&pts[2 * r]), fit(&pts[2 * r + 1]));
        let _ = writeln!(report, "| {} | {fa} | {fm} | {} | {} |", ROWS[r], paper_txt[r].0, paper_txt[r].1);
        fits.insert(ROWS[r].into(), json!({"add": fa, "mul": fm}));
    }
    for (j, row) in EXTRA_ROWS.iter().enumerate() {
        let (fa, fm) = (fit(&pts[8 + 2 * j]), fit(&pts[9 + 2 * j]));
        let _ = writeln!(report, "| {row} (not in Table 1) | {fa} | {fm} | - | - |");
        fits.insert((*row).into(), json!({"add": fa, "mul": fm}));
    }
    // Table 2 times.
    report.push_str("\nTable 2 layout: time of one adaptive step (kinematics + RLSE + inversion + control law) on this machine (median of 9 batches of 20 000 steps, measured by `cargo xtask reproduce` at a fixed state: the deflections constant, the desired point equal to the measured one, the paper's excitation on), beside the paper's 80386 times (paper's values). At a fixed state the loop is open: the estimates drift until the estimator rejects every sample (which skips its work: before this was measured, with a desired point 0.5 m away, the timed loop ran the update on none of its samples), so the timed core is restarted from its prior every 40 samples and after a rejected sample, and the last column says how many of the timed samples ran the update (the first two after a restart have no regression yet). The criterion benchmark `adaptive_step_paper_arm` (docs/benchmarks.md) replays a recorded closed-loop run of the paper's arm instead, every sample's update included.\n\n| (n, m) | ours f64 (ns) | ours f32 (ns) | paper 80386, 32-bit integer (ms) | paper 80386-87, 64-bit float (ms) | speed-up vs 80386-87 (f64) | estimator updates run (f64 timing) |\n|---|---|---|---|---|---|---|\n");
    for r in &rows_json {
        let (t64, t387) =
            (r["time_ns_f64"].as_f64().unwrap_or(f64::NAN), r["paper_time_ms_80386_87"].as_f64().unwrap_or(f64::NAN));
        let _ = writeln!(
            report,
            "| ({}, {}) | {:.0} | {:.0} | {} | {} | {:.0}x | {:.0} % |",
            r["n"],
            r["m"],
            t64,
            r["time_ns_f32"].as_f64().unwrap_or(f64::NAN),
            r["paper_time_ms_80386"],
            t387,
            t387 * 1e6 / t64,
            100.0 * r["timing_update_fraction_f64"].as_f64().unwrap_or(f64::NAN)
        );
    }
    // Other kernels per sample, and Fu's Newton-Euler count.
    report.push_str("\nOther per-sample work on the paper's arm (counts with the counting scalar where the code is generic; times measured here):\n\n| kernel | add | mul+div | sqrt / transc. | time (ns) |\n|---|---|---|---|---|\n");
    let arm = flexarm_model::sample::bodur_sezer_2link();
    let xa = state(&arm);
    let va = DVector::from_element(3, 0.2);
    let ta = DVector::from_element(2, 5.0);
    let mut dc = Data::<Counted>::new(&arm);
    let (xc, vc, tc) = (xa.map(Counted), va.map(Counted), ta.map(Counted));
    let (fd_ops, _) = measure(|| {
        dy::forward_dynamics(&arm, &mut dc, &xc, &vc, &tc);
    });
    let (cm_ops, _) = measure(|| {
        let _ = dy::cartesian_model(&arm, &mut dc, &xc, &vc, 1e8);
    });
    let mut d64 = Data::<f64>::new(&arm);
    let t_fd = time_ns(
        || {
            black_box(dy::forward_dynamics(&arm, &mut d64, black_box(&xa), &va, &ta));
        },
        20_000,
    );
    let t_cm = time_ns(
        || {
            let _ = black_box(dy::cartesian_model(&arm, &mut d64, black_box(&xa), &va, 1e8).is_ok());
        },
        20_000,
    );
    let mut plant = flexarm_sim::Plant::new(&arm);
    plant.x.copy_from(&xa);
    let t_rk4 = time_ns(
        || {
            plant.rk4_step(black_box(&ta), 1e-6);
        },
        20_000,
    );
    let _ = writeln!(
        report,
        "| forward dynamics (CRBA + RNEA + Cholesky) | {} | {} | {} / {} | {t_fd:.0} |",
        fd_ops.add,
        fd_ops.mul_div(),
        fd_ops.sqrt,
        fd_ops.transcendental
    );
    let _ = writeln!(
        report,
        "| plant RK4 step (4 forward dynamics + vector updates) | ~{} | ~{} | {} / {} | {t_rk4:.0} |",
        4 * fd_ops.add + 16 * 3,
        4 * fd_ops.mul_div() + 16 * 3,
        4 * fd_ops.sqrt,
        4 * fd_ops.transcendental
    );
    let _ = writeln!(
        report,
        "| cartesian model (2.5)-(2.6) | {} | {} | {} / {} | {t_cm:.0} |",
        cm_ops.add,
        cm_ops.mul_div(),
        cm_ops.sqrt,
        cm_ops.transcendental
    );
    // The collocated step, counted with the generic controller in the counting scalar.
    let col_ops = {
        use flexarm_control::collocated::{Collocated, CollocatedConfig};
        let mut col = Collocated::<Counted>::new(&arm, &CollocatedConfig::bodur_sezer_1993(false), 0.005, &[0.0, 1.0]);
        let q = DVector::from_column_slice(&[Counted(-0.8), Counted(1.6)]);
        let d = DVector::from_element(1, Counted(0.0));
        let p0 = DVector::from_column_slice(&[Counted(0.7), Counted(0.0)]);
        let p1 = DVector::from_column_slice(&[Counted(0.7), Counted(0.001)]);
        col.step_with(&q, &d, &p1, &p0);
        measure(|| {
            col.step_with(&q, &d, &p1, &p0);
        })
        .0
    };
    let _ = write!(
        report,
        "| collocated step (5.3), with its IK solve for q^d | {} | {} | {} / {} ",
        col_ops.add,
        col_ops.mul_div(),
        col_ops.sqrt,
        col_ops.transcendental
    );
    // The composite step, parameters along the desired path, in the counting scalar.
    let comp_ops = {
        use flexarm_control::composite::{Composite, CompositeConfig};
        let mut comp = Composite::<Counted>::new(&arm, &CompositeConfig::bodur_sezer_1993(), 0.005, &[0.0, 1.0])?;
        let mut y = flexarm_control::Measurement::<Counted>::zeros(2, 1, 2);
        y.q.copy_from(&DVector::from_column_slice(&[Counted(-0.8), Counted(1.6)]));
        y.p.copy_from(&DVector::from_column_slice(&[Counted(0.7), Counted(0.0)]));
        let p0 = DVector::from_column_slice(&[Counted(0.7), Counted(0.0)]);
        let p1 = DVector::from_column_slice(&[Counted(0.7), Counted(0.001)]);
        comp.step_with(&y, &p1, &p0, &p0);
        measure(|| {
            comp.step_with(&y, &p1, &p0, &p0);
        })
        .0
    };
    let comp_row = format!(
        "| composite step (3.10)+(3.15), parameters along the desired path (IK and cartesian model iterated for the quasi-static deflection) | {} | {} | {} / {} ",
        comp_ops.add,
        comp_ops.mul_div(),
        comp_ops.sqrt,
        comp_ops.transcendental
    );
    for spec in ["collocated", "noncollocated"] {
        let (sc, model) =
            flexarm_sim::Scenario::load(crate::project_root().join(format!("models/scenarios/{spec}.ron")))?;
        let mut ctl = flexarm_sim::build_controller(&model, &sc)?;
        let mut y = flexarm_control::Measurement::zeros(2, 1, 2);
        y.q.copy_from(&DVector::from_column_slice(&[-0.8, 1.6]));
        y.p.copy_from(&DVector::from_column_slice(&[0.7, 0.0]));
        let (p0, p1) = (DVector::from_column_slice(&[0.7, 0.0]), DVector::from_column_slice(&[0.7, 0.001]));
        let d = flexarm_control::Desired::task(&p1, &p0, &p0);
        let mut k = 0;
        let t = time_ns(
            || {
                k += 1;
                black_box(ctl.step(k, &y, &d));
            },
            5_000,
        );
        if spec == "noncollocated" {
            report.push_str(&comp_row);
        }
        let _ = writeln!(report, "| {t:.0} |");
    }
    report.push_str("\nFu et al. Table 5.1, Newton-Euler inverse dynamics, against our RNEA on generated spatial chains (rigid, m = 0). Fu's formula counts a Denavit-Hartenberg recursion with precomputed link transforms; ours includes the joint rotations (sin, cos and a 3x3 product per joint) and works in 3-D body frames.\n\n| n | ours add | ours mul+div | ours transc. | Fu add (103n - 21) | Fu mul (117n - 24) |\n|---|---|---|---|---|---|\n");
    let mut fu = Vec::new();
    for n in 1..=6 {
        let model = flexarm_model::generate::spatial_chain(n, 0)?;
        let mut d = Data::<Counted>::new(&model);
        let x = DVector::from_fn(n, |i, _| Counted(0.1 * i as f64 + 0.2));
        let (o, _) = measure(|| {
            dy::rnea(&model, &mut d, &x, &x, &x);
        });
        let _ = writeln!(
            report,
            "| {n} | {} | {} | {} | {} | {} |",
            o.add,
            o.mul_div(),
            o.transcendental,
            103 * n - 21,
            117 * n - 24
        );
        fu.push(json!({"n": n, "add": o.add, "mul": o.mul_div(), "fu_add": 103 * n - 21, "fu_mul": 117 * n - 24}));
    }
    summary.insert(
        "tables".into(),
        json!({"table2": rows_json, "fits": Value::Object(fits), "rnea_vs_fu_table_5_1": fu,
            "other_kernels_ns": {"forward_dynamics": t_fd, "cartesian_model": t_cm, "rk4_step": t_rk4}}),
    );
    Ok(())
}
