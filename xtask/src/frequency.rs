//! The frequency-domain readings of `cargo xtask reproduce` (issue 32): the margins of the
//! paper's three laws along the path, the composite law's loop on the beam plants of the
//! reduced-model study, and the pole-zero map of the paper's arm.

use anyhow::{Context, Result};
use flexarm_dynamics::linear::linearise_named;
use flexarm_dynamics::statics::rest_at;
use flexarm_report::loops::{self, LoopAnalysis};
use flexarm_sim::Case;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

/// The paper's three laws, by their scenarios.
const LAWS: [&str; 3] = ["collocated", "noncollocated", "adaptive"];
/// Times along the path (s).
const ALONG: [f64; 5] = [0.0, 1.0, 2.0, 3.0, 4.0];

fn cell(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.prec$}"))
}

/// `GM dB / PM deg / DM ms` of each input, and the loop's row as JSON.
fn row(la: &LoopAnalysis) -> (String, Value) {
    let mut cells = Vec::new();
    let mut per = Vec::new();
    for (name, m) in &la.margins {
        cells.push(format!(
            "{} / {} / {}",
            cell(m.gain_margin_db, 1),
            cell(m.phase_margin_deg, 1),
            cell(m.delay_margin.map(|d| d * 1e3), 1)
        ));
        per.push(json!({"input": name, "gain_margin_db": m.gain_margin_db, "phase_margin_deg": m.phase_margin_deg,
            "delay_margin_s": m.delay_margin, "sensitivity_peak": m.sensitivity_peak,
            "gain_crossover_hz": m.gain_crossover.map(|w| w / std::f64::consts::TAU)}));
    }
    let text = format!(
        "{:.4} | {} | {:.2} | {}{}",
        la.spectral_radius,
        cells.join(" | "),
        la.input_sensitivity_peak.0,
        la.form.taps.len(),
        if la.form.truncated { format!(" (realised, {} states)", la.lp.controller.nx()) } else { String::new() }
    );
    let j = json!({"t": la.t, "spectral_radius": la.spectral_radius, "inputs": per,
        "input_sensitivity_peak": la.input_sensitivity_peak.0, "controller_taps": la.form.taps.len(),
        "controller_truncated": la.form.truncated, "replay_residual": la.form.replay_residual});
    (text, j)
}

pub fn study(root: &Path, out: &Path, json_out: &mut serde_json::Map<String, Value>) -> Result<String> {
    let mut s = String::from(
        "\n## Frequency-domain analysis: margins and zeros\n\nEach loop is linearised at a sample of its run (`flexarm_report::loops::loop_at`): the plant exactly, by dual numbers through the dynamics at the run's state and torque there (gravity's stiffness and the velocity terms included), discretised for the zero-order hold over T; the controller's linear form read from the law's own step: the law replayed on the run's states up to that sample (so that its internal state is the run's; the replayed torques equal the run's to the column *replay*), its adaptation frozen there (the adaptive law keeps its current estimate: certainty equivalence), then the measurement of each channel moved by +-1e-6 for one step (central differences over the next 48 steps; a response that has not died out, as an integrator's, is realised from them by Ho-Kalman's method); at t = 0 the law, which has no past yet, first rests 4 steps at the start. Margins are loop-at-a-time at each plant input (the other input closed), `L = -K G`: gain margin (dB) at the phase crossover nearest 0 dB (negative: a gain *decrease* destabilises), phase margin (deg) and delay margin (ms) at the gain crossover; the sensitivity peak with both inputs broken at once is `max sigma((I + L)^-1)`. Frequency grid: 400 points from 1e-3 of the Nyquist frequency to just below it. `cargo xtask test` checks the margins against python-control 0.10's (dense frequency-response data) and the composite loop's poles against the eigen-analysis above.\n\n### The paper's laws along the path\n\n| law | t (s) | closed-loop radius | tau_q1: GM / PM / DM | tau_q2: GM / PM / DM | input sensitivity peak | controller taps | replay (N m) |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut laws = Vec::new();
    for name in LAWS {
        let mut case = Case::load(root.join(format!("models/scenarios/{name}.ron")))?;
        let tr = case.run()?;
        let mut rows = Vec::new();
        for t in ALONG {
            let k = ((t / tr.T).round() as usize).min(tr.len() - 1);
            match loops::loop_at(&mut case, &tr, k) {
                Ok(la) => {
                    let (text, j) = row(&la);
                    let _ = writeln!(s, "| {name} | {t:.1} | {text} | {:.1e} |", la.form.replay_residual);
                    rows.push(j);
                }
                Err(e) => {
                    let _ = writeln!(s, "| {name} | {t:.1} | refused: {e} | | | | | |");
                    rows.push(json!({"t": t, "error": e}));
                }
            }
        }
        laws.push(json!({"scenario": name, "points": rows}));
    }

    // The beam plants: the paper's composite law (and the fine variant) designed on one segment,
    // linearised at the start of the path on N segments; the start state as the spillover study
    // takes it (the static equilibrium of a shortened run).
    use flexarm_model::generate::two_link_beam_arm;
    let design = two_link_beam_arm(1, 100.0, None, 0.0)?;
    let fine_name = "two_link_beam_arm_composite_redefined";
    let _ = write!(
        s,
        "\n### The composite law on the beam plants\n\nDesigned on the one-segment link, run on link 1 in N segments (`Case` with the plant model; the start of the path, from a run shortened to 0.5 s). *Radius* here is read from the law's own step; the spillover table above gets it from the design's formula (`composite_feedback`, last column). The formula freezes the coefficients at the plant's state and takes the law's gravity and velocity terms as constant; the law evaluates its coefficients along the desired path (`DesiredTrajectory`) and recomputes its gravity compensation from the measurement. On the paper's arm without gravity, with the parameters at the measured state, the two agree to 1e-10 (`tests/it/frequency.rs`); here they differ by the last column's amount and give the same verdict (stable or not) on every plant. `{fine_name}`: that scenario's design.\n\n| plant | law | closed-loop radius | tau_q1: GM / PM / DM | tau_q2: GM / PM / DM | input sensitivity peak | controller taps | radius by the formula, difference |\n|---|---|---|---|---|---|---|---|\n"
    );
    let mut beams = Vec::new();
    let mut worst_diff: f64 = 0.0;
    for N in [1usize, 2, 4, 8, 16] {
        let plant = two_link_beam_arm(N, 100.0, None, 0.0)?;
        for scen in ["noncollocated", fine_name] {
            let (mut sc, _) = flexarm_sim::Scenario::load(root.join(format!("models/scenarios/{scen}.ron")))?;
            sc.hold_after = 0.0;
            sc.trajectory.duration = 0.5;
            sc.integrator = flexarm_sim::Integrator::ImplicitSprings;
            sc.plant_model = None;
            let mut case = Case::new(sc.clone(), design.clone(), Some(plant.clone()))?;
            let tr = case.run()?;
            let la = loops::loop_at(&mut case, &tr, 0).map_err(anyhow::Error::msg)?;
            // The same loop by the design's formula (flexarm_report::spillover).
            let xp = nalgebra::DVector::from_column_slice(&tr.x[0..plant.nv()]);
            let (xd, map) = flexarm_report::spillover::design_view(&design, &plant, &xp).map_err(anyhow::Error::msg)?;
            let (zs, zf, alpha) = match &sc.controller.law {
                flexarm_control::spec::LawConfig::Composite(c) => (c.slow.z(sc.T), c.fast.z(sc.T), c.output_weight),
                other => anyhow::bail!("{scen} is not composite: {other:?}"),
            };
            let formula =
                flexarm_report::spillover::composite_on_plant(&design, &xd, &plant, &xp, &map, sc.T, zs, zf, alpha)
                    .map_err(anyhow::Error::msg)?;
            let diff = (formula.spectral_radius - la.spectral_radius).abs();
            worst_diff = worst_diff.max(diff);
            let (text, mut j) = row(&la);
            let _ = writeln!(
                s,
                "| link 1 in {N} segments | {scen} | {text} | {:.4}, {diff:.1e} |",
                formula.spectral_radius
            );
            j["N"] = N.into();
            j["scenario"] = scen.into();
            j["formula_radius"] = formula.spectral_radius.into();
            beams.push(j);
        }
    }
    let _ = writeln!(
        s,
        "\nLargest difference between the radius read from the law's step and the formula's: {worst_diff:.1e}."
    );

    // The paper's arm, open loop at the start of the path: torque to end point.
    let mut case = Case::load(root.join("models/scenarios/noncollocated.ron"))?;
    let tr = case.run()?;
    let model = case.model().clone();
    let q0: Vec<f64> = tr.x[0..model.n()].to_vec();
    let (x, v, tau) = rest_at(&model, &q0);
    let lin = linearise_named(&model, &x, &v, &tau, &["end_point"]).map_err(anyhow::Error::msg)?;
    let sys = loops::continuous(&lin);
    let poles = sys.poles();
    let zeros = sys.zeros().context("zeros of the paper's arm")?;
    let rhp = zeros.iter().filter(|z| z.0 > 0.0).count();
    let fmt = |v: &[(f64, f64)]| v.iter().map(|z| format!("{:.3}{:+.3}j", z.0, z.1)).collect::<Vec<_>>().join(", ");
    let svg = loops::pole_zero_figure(
        "The paper's arm at the start of the path: tau to end point, open loop",
        &poles,
        &zeros,
        false,
    );
    std::fs::write(out.join("pole_zero_paper_arm.svg"), &svg)?;
    std::fs::write(out.join("pole_zero_paper_arm.png"), flexarm_report::plot::png(&svg)?)?;
    let _ = write!(
        s,
        "\n### The paper's arm, open loop\n\nAt rest at the start of the path (q = [{:.4}, {:.4}], the deflection at its static equilibrium, gravity held by its static torque), joint torques to the end point (x, y): poles (rad/s) {}; transmission zeros {} ({rhp} in the right half plane: the tip is a non-minimum-phase output, as for any flexible link actuated at its root). Figure: `pole_zero_paper_arm.svg`.\n",
        q0[0],
        q0[1],
        fmt(&poles),
        fmt(&zeros),
    );
    json_out.insert(
        "frequency".into(),
        json!({
            "paper_laws": laws,
            "beam_plants": beams,
            "beam_max_radius_difference": worst_diff,
            "paper_arm_open_loop": {"q": q0, "poles": poles, "zeros": zeros, "rhp_zeros": rhp},
        }),
    );
    Ok(s)
}

/// One row of the table of every shipped scenario's loop at the start of its path: the text and
/// the JSON, or why it has no linear loop.
pub fn start_row(name: &str, case: &mut Case, tr: &flexarm_sim::Trace) -> (String, Value) {
    match loops::loop_at(case, tr, 0) {
        Ok(la) => {
            let worst = |f: &dyn Fn(&flexarm_timescale::lti::Margins) -> Option<f64>| {
                la.margins.iter().filter_map(|(_, m)| f(m)).min_by(|a, b| a.abs().total_cmp(&b.abs()))
            };
            let (gm, pm) = (worst(&|m| m.gain_margin_db), worst(&|m| m.phase_margin_deg));
            let dm = la.margins.iter().filter_map(|(_, m)| m.delay_margin).min_by(|a, b| a.total_cmp(b));
            let text = format!(
                "| {name} | {} | {:.4} | {} | {} | {} | {:.2} | {}{} |",
                tr.controller,
                la.spectral_radius,
                cell(gm, 1),
                cell(pm, 1),
                cell(dm.map(|d| d * 1e3), 2),
                la.input_sensitivity_peak.0,
                la.form.taps.len(),
                if la.form.truncated {
                    format!(" (realised, {} states)", la.lp.controller.nx())
                } else {
                    String::new()
                }
            );
            let (_, mut j) = row(&la);
            j["scenario"] = name.into();
            (text, j)
        }
        Err(e) => (
            format!("| {name} | {} | no linear loop: {e} | | | | | |", tr.controller),
            json!({"scenario": name, "error": e}),
        ),
    }
}

/// The table of [`start_row`]s.
pub fn shipped_table(rows: Vec<(String, Value)>, json_out: &mut serde_json::Map<String, Value>) -> String {
    let mut s = String::from(
        "
### Every shipped scenario at the start of its path

The loop of each scenario of the comparison table at t = 0 (its plant model, its controller read from its step). Margins: over the plant inputs, the gain and phase margins nearest 0 (dB, deg) and the smallest delay margin (ms). The paper's own cases are in the tables above. With dc motors the plant inputs are the armature voltages (`docs/linearisation.md`). The switching laws (near-minimum-time, variable structure) are linearised on one side of their switching surface, which says little about them; at t = 0 an adaptive law's estimate is its prior (the AR self-tuning law's frozen loop is unstable there, though its run converges as it identifies).\n\n| scenario | controller | closed-loop radius | GM (dB) | PM (deg) | DM (ms) | input sensitivity peak | controller taps |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut js = Vec::new();
    for (t, j) in rows {
        s.push_str(&t);
        s.push('\n');
        js.push(j);
    }
    if let Some(Value::Object(f)) = json_out.get_mut("frequency") {
        f.insert("shipped_at_start".into(), Value::Array(js));
    }
    s
}
