//! `cargo xtask reproduce`: the paper's simulations (§5), figures, CSVs, report and summary.

use crate::figures::{estimates_figure, fig2, fig3, response_figure};
use crate::project_root;
use anyhow::{Context, Result};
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

/// The comparison table's rows after the paper's cases, in the order summary.json has always had
/// them (Fu's baselines on the PUMA plants, then the groups of `fu.rs` and `beam.rs`); every other
/// shipped scenario follows in name order ([`comparison_names`]), so no file is left out.
const COMPARISON_ONLY: &[&str] = &[
    "puma560_3j_computed_torque",
    "puma560_3j_computed_torque_simplified",
    "puma560_3j_computed_torque_dc_motor",
    "puma560_3j_collocated",
    "puma560_3j_line_computed_torque",
    "puma560_computed_torque",
    "puma560_flex_computed_torque",
    // The robust variant of the adaptive law, with its noisy sensors (robustness study).
    "adaptive_robust",
];

/// Every shipped scenario that is not one of the paper's cases, in table order: the listed groups
/// first (their order is summary.json's), then the rest of `models/scenarios/` by name.
pub fn comparison_names(root: &Path) -> Result<Vec<String>> {
    let mut names: Vec<String> = COMPARISON_ONLY
        .iter()
        .map(|s| s.to_string())
        .chain(crate::fu::scenario_names())
        .chain(crate::beam::COMPARISON.iter().map(|s| s.to_string()))
        .collect();
    let mut rest = Vec::new();
    for e in fs::read_dir(root.join("models/scenarios"))? {
        let p = e?.path();
        let Some(stem) = p.file_stem().and_then(|s| s.to_str()) else { continue };
        if p.extension().is_some_and(|x| x == "ron")
            && !names.iter().any(|n| n == stem)
            && !CASES.iter().any(|c| c.name == stem)
        {
            rest.push(stem.to_string());
        }
    }
    rest.sort();
    names.extend(rest);
    Ok(names)
}

/// One row of the comparison table (the shared writer of `flexarm-report`).
/// `controller_seconds`: the run's controller time (`Case::run_timed`), for `us_per_step`.
fn comparison_row(
    sc: &Scenario,
    model: &Model,
    tr: &Trace,
    controller_seconds: Option<f64>,
    rows: &mut Vec<Value>,
    table: &mut String,
) {
    let (row, line) = flexarm_report::comparison_row(sc, model, tr, controller_seconds);
    rows.push(row);
    table.push_str(&line);
}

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

fn csv(tr: &Trace, size: f64) -> String {
    flexarm_report::csv(tr, size, "`cargo xtask reproduce`")
}

/// A percentage with two decimals, or "-" for an empty window.
fn f2(v: f64) -> String {
    if v.is_finite() { format!("{v:.2} %") } else { "-".into() }
}

pub fn run(out: &Path, quotes: crate::quotes::Mode) -> Result<()> {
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
    let mut comparison = Vec::new();
    let mut comparison_table = String::from(
        "\n## Comparison of controllers and plants\n\nThe same task-agnostic metrics for every run (summary.json `comparison`). Joint error against the joint reference `q^d` (\"-\": the run has none); position error the norm of the position part of `p^d - p`, over the path; *% of path*: of the circle's radius, a line's length, or the largest distance of `p^d` from its start; residual vibration: the largest std of a deflection over the 2 s after the path; torques as applied; µs per step: the controller's mean step time in this run (timing, machine-dependent).\n\n",
    );
    comparison_table.push_str(flexarm_report::COMPARISON_HEADER);
    for (i, case) in CASES.iter().enumerate() {
        let file = root.join("models/scenarios").join(format!("{}.ron", case.name));
        eprint!("[{}/{}] {:<28}", i + 1, CASES.len(), case.name);
        let t0 = Instant::now();
        let mut loaded = sim::Case::load(&file).with_context(|| format!("loading {}", file.display()))?;
        let (tr, controller_seconds) = loaded.run_timed().with_context(|| format!("running {}", case.name))?;
        let (sc, model, _) = loaded.into_parts();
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
        comparison_row(&sc, &model, &tr, Some(controller_seconds), &mut comparison, &mut comparison_table);
        if case.name == "collocated_static" {
            drawing = Some((model, sc, tr));
        } else if case.name == "noncollocated" {
            composite_run = Some((model, sc, tr));
        }
    }
    let fu_names = crate::fu::scenario_names();
    let names = comparison_names(&root)?;
    let mut fu_runs = std::collections::BTreeMap::new();
    let mut beam_runs = std::collections::BTreeMap::new();
    let mut shipped_loops = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let file = root.join("models/scenarios").join(format!("{name}.ron"));
        eprint!("[comparison {}/{}] {:<40}", i + 1, names.len(), name);
        let t0 = Instant::now();
        let mut case = sim::Case::load(&file).with_context(|| format!("loading {}", file.display()))?;
        let (tr, controller_seconds) = case.run_timed().with_context(|| format!("running {name}"))?;
        shipped_loops.push(crate::frequency::start_row(name, &mut case, &tr));
        let (sc, model, plant) = case.into_parts();
        let secs = t0.elapsed().as_secs_f64();
        eprintln!(" {} samples in {:.1} ms", tr.len(), secs * 1e3);
        let size = sim::metrics::path_size(&sc.trajectory, &tr, model.task_space());
        fs::write(out.join(format!("{name}.csv")), csv(&tr, size))?;
        comparison_row(&sc, &model, &tr, Some(controller_seconds), &mut comparison, &mut comparison_table);
        if fu_names.contains(name) {
            fu_runs.insert(name.clone(), (sc, model, tr));
        } else if crate::beam::COMPARISON.contains(&name.as_str()) {
            beam_runs.insert(name.clone(), (sc, model, plant, tr, secs));
        }
    }
    report.push_str(&comparison_table);
    eprintln!("[fu] figures and readings of the joint-space controllers");
    crate::fu::figures(out, &fu_runs)?;
    crate::fu::resolved_figures(&root, out, &fu_runs)?;
    let mut fu_json = serde_json::Map::new();
    let fu_section = crate::fu::readings(&root, &mut fu_json)?;
    eprintln!("[fu] adaptive perturbation: Tables 5.1 and 5.2");
    let mut ap_json = serde_json::Map::new();
    let ap_section = crate::fu_perturbation::readings(&root, out, &mut ap_json)?;
    eprintln!("[beam] flexible links from beam properties");
    let mut beam_json = serde_json::Map::new();
    let mut beam_section = crate::beam::readings(&root, out, &mut beam_json)?;
    eprintln!("[beam] controllers on reduced models, fine plants");
    let mut reduced_json = serde_json::Map::new();
    beam_section.push_str(&crate::beam::reduced_study(&root, &mut reduced_json)?);
    eprintln!("[beam] spillover: the composite law's loop on the fine plants");
    beam_section.push_str(&crate::beam::spillover_study(&root, &mut reduced_json)?);
    eprintln!("[beam] spillover-safe variants: two-segment chord designs with a washout");
    beam_section.push_str(&crate::beam::spillover_safe_study(&root, out, &mut reduced_json)?);
    eprintln!("[beam] strain gauges instead of the chord map");
    beam_section.push_str(&crate::beam::strain_gauge_study(&root, &mut reduced_json)?);
    beam_section.push_str(&crate::beam::tube_study(&beam_runs, &mut reduced_json)?);
    eprintln!("[robustness] the paper's laws over {} plants with errors each", crate::robustness::SAMPLES);
    let mut robustness_json = serde_json::Map::new();
    let robustness_section = crate::robustness::study(&root, out, &mut robustness_json)?;
    eprintln!("[frequency] margins of the paper's laws, the beam plants, the arm's zeros");
    let mut frequency_json = serde_json::Map::new();
    let mut frequency_section = crate::frequency::study(&root, out, &mut frequency_json)?;
    frequency_section.push_str(&crate::frequency::shipped_table(shipped_loops, &mut frequency_json));
    if let Some(Value::Object(b)) = beam_json.get_mut("beam") {
        b.extend(reduced_json);
    }
    if let Some((model, sc, tr)) = &drawing {
        fig2(out, model, sc, tr)?;
        fig3(out, sc, sc.T)?;
    }
    if !notes.is_empty() {
        report.push('\n');
        report.push_str(&notes);
    }
    report.push_str(&fu_section);
    report.push_str(&ap_section);
    report.push_str(&beam_section);
    report.push_str(&robustness_section);
    report.push_str(&frequency_section);
    let mut eigen = serde_json::Map::new();
    if let Some((model, _, tr)) = &composite_run {
        report.push_str(&eigen_table(model, tr, &mut eigen)?);
    }
    eprintln!("[tables] operation counts and timing");
    let mut extra = serde_json::Map::new();
    crate::tables::tables(&mut report, &mut extra)?;
    report.push_str("\nPaper values are read from the text of §5 (the figures give no tabulated numbers).\n");
    report.push_str("Errors are `e = p^d - p` of the true end point. The arm starts at rest in static equilibrium under the controller's first torque, so the initial error is the static deflection the controller leaves (column *initial*).\n");
    let mut tables_json = extra.remove("tables").unwrap_or(Value::Null);
    if let Value::Object(t) = &mut tables_json {
        t.extend(ap_json);
    }
    let summary = json!({
        "generated_by": "cargo xtask reproduce",
        "cases": Value::Object(cases_json),
        "comparison": Value::Array(comparison),
        "eigen_analysis": eigen.remove("eigen_analysis").unwrap_or(Value::Null),
        "tables": tables_json,
        "fu_joint_space": Value::Object(fu_json),
        "beam": beam_json.remove("beam").unwrap_or(Value::Null),
        "robustness": robustness_json.remove("robustness").unwrap_or(Value::Null),
        "frequency": frequency_json.remove("frequency").unwrap_or(Value::Null),
    });
    fs::write(out.join("summary.json"), serde_json::to_string_pretty(&summary)? + "\n")?;
    // The numbers the docs quote from the run, against it (written before a `--check` failure,
    // so the run's outputs are there to look at).
    let checked = crate::quotes::check(&root, &summary, quotes);
    report.push_str(&match &checked {
        Ok(note) => note.clone(),
        Err(e) => format!("\n**{e}**\n"),
    });
    fs::write(out.join("report.md"), &report)?;
    checked?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

/// The closed-loop eigen-analysis of §3's decomposition along the composite run, for both pole readings.
fn eigen_table(model: &Model, tr: &Trace, cases: &mut serde_json::Map<String, Value>) -> Result<String> {
    let T = tr.T;
    let readings = [
        ("formula z = 1/(1 - sT): 0.9091 / 0.7692", 1.0 / (1.0 + 20.0 * T), 1.0 / (1.0 + 60.0 * T)),
        ("printed z: 0.8333 / 0.6250", 0.8333, 0.6250),
    ];
    let mut s = String::from(
        "\n## Time-scale separation (§3, Appendix)\n\nClosed-loop eigenvalues of the composite control at points of the `noncollocated` run, coefficients frozen there. *(2.7)*: the full discrete model (2.7) under (3.10)+(3.15); *sampled*: the continuous arm (2.5) with the same coefficients, exact zero-order hold over T. Ratio: slowest fast-group decay rate over fastest slow-group rate (`-ln|z|`).\n\n",
    );
    s.push_str("| poles | t (s) | spectral radius (2.7) | spectral radius (sampled) | decay-rate ratio | max dist. slow / fast from placed | verdict |\n|---|---|---|---|---|---|---|\n");
    let mut rows = Vec::new();
    for (label, zs, zf) in readings {
        for point in flexarm_report::eigen_along(model, tr, &[0.0, 1.0, 2.0, 3.0, 4.0], zs, zf) {
            let t = point.t;
            match point.analysis {
                Ok(a) => {
                    let _ = writeln!(s, "| {label} | {t:.1} | {} |", flexarm_report::eigen_cells(&a));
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

#[cfg(test)]
mod tests {
    use super::{CASES, comparison_names};

    /// The paper's cases and the comparison rows together are every shipped scenario, each once:
    /// a new scenario file is in the table without being listed anywhere.
    #[test]
    fn every_shipped_scenario_is_in_the_report_once() {
        let root = crate::project_root();
        let mut all: Vec<String> = CASES.iter().map(|c| c.name.to_string()).collect();
        all.extend(comparison_names(&root).unwrap());
        let n = all.len();
        all.sort();
        all.dedup();
        assert_eq!(all.len(), n, "a scenario listed twice");
        let mut files: Vec<String> = std::fs::read_dir(root.join("models/scenarios"))
            .unwrap()
            .filter_map(|e| {
                let p = e.ok()?.path();
                (p.extension()? == "ron").then(|| p.file_stem()?.to_str().map(String::from))?
            })
            .collect();
        files.sort();
        assert_eq!(all, files);
    }

    /// The toy controller (test-only feature; one file and one registry line) gets its row of the
    /// comparison table through the same writer as every shipped scenario.
    #[test]
    fn the_toy_controller_gets_a_comparison_row() {
        let file = crate::project_root().join("tests/fixtures/scenarios/toy_pd.ron");
        let (sc, model, plant) = flexarm_sim::Scenario::load_with_plant(&file).unwrap();
        let tr = flexarm_sim::run_scenario_with(&model, plant.as_ref(), &sc).unwrap();
        let (mut rows, mut table) = (Vec::new(), String::new());
        super::comparison_row(&sc, &model, &tr, None, &mut rows, &mut table);
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0]["scenario"], "toy_pd", "{}", rows[0]);
        assert!(table.contains("toy"), "{table}");
        assert!(tr.divergence.is_none());
    }
}
