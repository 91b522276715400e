//! The robustness study the paper does not have: the paper's three laws over seeded samples of
//! plant errors (spring stiffness, a tip payload, sensor noise), and a payload picked up mid-path.

use crate::figures::{E_ENTRIES, estimated_entry, model_theta_along, write_figure};
use anyhow::{Context, Result};
use flexarm_model::Model;
use flexarm_report::plot::{Panel, Style};
use flexarm_sim::sweep::{Factor, Row, Samples, quantile, sweep};
use flexarm_sim::{ModelVariation, Payload, PlantChange, Scenario, Trace};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

/// The laws compared: collocated with static compensation, composite on calculated parameters, adaptive.
const CASES: [(&str, &str); 3] =
    [("collocated_static", "#2e8b57"), ("noncollocated", "#b22222"), ("adaptive", "#1f4e9c")];
/// Samples per law.
pub const SAMPLES: usize = 1000;
const SEED: u64 = 1993;
/// Our choice of ranges: K_s within +-30 %, a tip payload up to 0.5 kg, sensor noise (q, delta, p)
/// up to 2e-4 (about two counts of a 16-bit encoder), or none.
fn samples(noise_max: f64) -> Samples {
    Samples::Random {
        factors: vec![
            (Factor::StiffnessScale, 0.7, 1.3),
            (Factor::TipPayload, 0.0, 0.5),
            (Factor::SensorNoise, 0.0, noise_max),
        ],
        count: SAMPLES,
        seed: SEED,
    }
}

/// The noise levels of the noise-only study, and the seeds per level.
const NOISE_LEVELS: [f64; 8] = [0.0, 1e-6, 3e-6, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4];
const NOISE_SEEDS: usize = 20;

fn err_of(r: &Row) -> Option<f64> {
    r.metrics.as_ref().filter(|m| !m.diverged).map(|m| m.max_pos_err_pct_of_path)
}

fn vib_of(r: &Row) -> Option<f64> {
    r.metrics.as_ref().filter(|m| !m.diverged).map(|m| m.residual_vibration_rad)
}

fn q4(v: &[f64]) -> Value {
    json!({"median": quantile(v, 0.5), "p90": quantile(v, 0.9), "p99": quantile(v, 0.99), "max": quantile(v, 1.0)})
}

/// One set of samples for the three laws: the table, the verdict, the bands, the figure.
fn sample_set(
    root: &Path,
    out: &Path,
    title: &str,
    stem: &str,
    noise_max: f64,
    csv: &mut String,
) -> Result<(String, Value, Vec<(&'static str, Vec<Row>)>)> {
    let mut s = format!(
        "\n### {title}\n\n| law | diverged | max error median (%) | p90 | p99 | max | residual vibration median (rad) | p90 | max |\n|---|---|---|---|---|---|---|---|---|\n"
    );
    let mut laws = Vec::new();
    let mut all_rows = Vec::new();
    let (mut cdf, mut by_ks, mut by_mass) = (
        Panel::new("(a) distribution of the max end-point error", "max error (% of radius)", "fraction of the runs"),
        Panel::new("(b) max error against the K_s scale", "K_s / nominal K_s", "max error (% of radius)"),
        Panel::new("(c) max error against the tip payload", "payload (kg)", "max error (% of radius)"),
    );
    let t0 = std::time::Instant::now();
    for (name, color) in CASES {
        let (sc, model) = Scenario::load(root.join(format!("models/scenarios/{name}.ron")))?;
        let rows = sweep(&model, None, &sc, &samples(noise_max));
        let refused: Vec<&String> = rows.iter().filter_map(|r| r.error.as_ref()).collect();
        anyhow::ensure!(refused.is_empty(), "{name}: {} samples refused: {:?}", refused.len(), refused.first());
        let diverged = rows.iter().filter(|r| r.metrics.as_ref().is_some_and(|m| m.diverged)).count();
        let errs: Vec<f64> = rows.iter().filter_map(err_of).collect();
        let vibs: Vec<f64> = rows.iter().filter_map(vib_of).collect();
        let _ = writeln!(
            s,
            "| {name} | {diverged} of {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2e} | {:.2e} | {:.2e} |",
            rows.len(),
            quantile(&errs, 0.5),
            quantile(&errs, 0.9),
            quantile(&errs, 0.99),
            quantile(&errs, 1.0),
            quantile(&vibs, 0.5),
            quantile(&vibs, 0.9),
            quantile(&vibs, 1.0)
        );
        for r in &rows {
            let m = r.metrics.as_ref().expect("no refused samples");
            let _ = writeln!(
                csv,
                "{stem},{name},{},{:.6},{:.6},{:.6e},{},{:.6e},{:.6e}",
                r.index,
                r.values[0],
                r.values[1],
                r.values[2],
                m.diverged,
                m.max_pos_err_pct_of_path,
                m.residual_vibration_rad
            );
        }
        let mut sorted = errs.clone();
        sorted.sort_by(f64::total_cmp);
        let frac: Vec<f64> = (0..sorted.len()).map(|i| (i + 1) as f64 / rows.len() as f64).collect();
        cdf = cdf.line(name, &sorted, &frac, Style::Solid, color);
        for r in &rows {
            if let Some(e) = err_of(r) {
                by_ks.dots.push((r.values[0], e, 1.2, color));
                by_mass.dots.push((r.values[1], e, 1.2, color));
            }
        }
        laws.push(json!({"scenario": name, "samples": rows.len(), "diverged": diverged,
            "divergence_rate": diverged as f64 / rows.len() as f64, "max_pos_err_pct": q4(&errs), "residual_vibration_rad": q4(&vibs)}));
        all_rows.push((name, rows));
    }
    let secs = t0.elapsed().as_secs_f64();
    // The scatter panels need a series for their axes' ranges: an invisible one over the dots.
    for p in [&mut by_ks, &mut by_mass] {
        let xs: Vec<f64> = p.dots.iter().map(|d| d.0).collect();
        let ys: Vec<f64> = p.dots.iter().map(|d| d.1).collect();
        *p = std::mem::replace(p, Panel::new("", "", "")).line("", &xs, &ys, Style::Dotted, "none");
    }
    write_figure(out, stem, title, &[cdf, by_ks, by_mass], 760.0, 300.0)?;
    // Paired: adaptive against the calculated-parameter law on the same plants.
    let get = |n: &str| &all_rows.iter().find(|(m, _)| *m == n).expect("run above").1;
    let (comp, adap) = (get("noncollocated"), get("adaptive"));
    let pairs: Vec<(f64, f64)> = comp.iter().zip(adap).filter_map(|(c, a)| Some((err_of(c)?, err_of(a)?))).collect();
    let better = pairs.iter().filter(|(c, a)| a < c).count();
    let ratios: Vec<f64> = pairs.iter().map(|(c, a)| a / c).collect();
    let (c_div, a_div) =
        (comp.iter().filter(|r| err_of(r).is_none()).count(), adap.iter().filter(|r| err_of(r).is_none()).count());
    let verdict = if a_div <= c_div && better * 2 > pairs.len() {
        "yes"
    } else if a_div > c_div && better * 2 <= pairs.len() {
        "no"
    } else if a_div > c_div {
        "no: it diverges more often, though it is more accurate where it runs"
    } else {
        "no: it diverges as rarely but is less accurate"
    };
    let _ = writeln!(
        s,
        "\nDoes adaptive control beat the calculated-parameter law here? **{verdict}**. On the {} plants where neither diverged, the adaptive law's max error is lower on {better} ({:.1} %); the median ratio adaptive / composite is {:.3} (p10 {:.3}, p90 {:.3}); divergences: composite {c_div}, adaptive {a_div} of {SAMPLES}. Wall time of the {} runs: {secs:.1} s on this machine (rayon, all cores). Figure {stem}.",
        pairs.len(),
        100.0 * better as f64 / pairs.len().max(1) as f64,
        quantile(&ratios, 0.5),
        quantile(&ratios, 0.1),
        quantile(&ratios, 0.9),
        3 * SAMPLES
    );
    // Where the errors come from: the median error of each law by K_s-scale band.
    s.push_str("\nMedian max error (% of radius) by K_s band:\n\n| law | K_s scale < 0.85 | 0.85-1.15 | > 1.15 |\n|---|---|---|---|\n");
    let mut bands = Vec::new();
    for (name, rows) in &all_rows {
        let band = |lo: f64, hi: f64| {
            let v: Vec<f64> =
                rows.iter().filter(|r| r.values[0] >= lo && r.values[0] < hi).filter_map(err_of).collect();
            quantile(&v, 0.5)
        };
        let b = [band(0.0, 0.85), band(0.85, 1.15), band(1.15, 10.0)];
        let _ = writeln!(s, "| {name} | {:.2} | {:.2} | {:.2} |", b[0], b[1], b[2]);
        bands.push(json!({"scenario": name, "median_err_pct_by_ks_band": b}));
    }
    Ok((
        s,
        json!({"noise_max": noise_max, "laws": laws, "bands": bands,
            "adaptive_vs_composite": {"pairs": pairs.len(), "adaptive_lower": better, "median_ratio": quantile(&ratios, 0.5),
                "p10_ratio": quantile(&ratios, 0.1), "p90_ratio": quantile(&ratios, 0.9), "composite_diverged": c_div,
                "adaptive_diverged": a_div, "verdict": verdict},
            "wall_seconds": secs}),
        all_rows,
    ))
}

/// The divergence rate of each law against the sensor-noise level (nominal plant).
/// One level of a noise-only grid: sigma, the runs that diverged, the median max error of the others.
struct Level {
    sigma: f64,
    diverged: usize,
    median_err_pct: f64,
}

impl Level {
    fn json(&self) -> Value {
        json!({"sigma": self.sigma, "diverged": self.diverged, "median_err_pct": self.median_err_pct})
    }
}

/// The nominal plant at each noise level, `NOISE_SEEDS` seeds per level.
fn noise_grid(model: &Model, sc: &Scenario, levels: &[f64]) -> Vec<Level> {
    let grid = Samples::Grid(vec![(Factor::SensorNoise, levels.to_vec()), (Factor::Replicate, vec![0.0; NOISE_SEEDS])]);
    let rows = sweep(model, None, sc, &grid);
    levels
        .iter()
        .enumerate()
        .map(|(li, &sigma)| {
            let at = &rows[li * NOISE_SEEDS..(li + 1) * NOISE_SEEDS];
            let errs: Vec<f64> = at.iter().filter_map(err_of).collect();
            Level { sigma, diverged: at.len() - errs.len(), median_err_pct: quantile(&errs, 0.5) }
        })
        .collect()
}

/// The x of a divergence-against-noise plot: log10 sigma, sigma = 0 drawn at -6.5.
fn log_sigma(levels: &[Level]) -> Vec<f64> {
    levels.iter().map(|l| if l.sigma > 0.0 { l.sigma.log10() } else { -6.5 }).collect()
}

fn diverged_fraction(levels: &[Level]) -> Vec<f64> {
    levels.iter().map(|l| l.diverged as f64 / NOISE_SEEDS as f64).collect()
}

/// The noise-only grid of the paper's laws; also returns the adaptive law's levels.
fn noise_only(root: &Path, out: &Path) -> Result<(String, Value, Vec<Level>)> {
    let mut s = format!(
        "\n### Sensor noise alone\n\nThe nominal plant, noise of std sigma on the joint, deflection and end-point sensors, {NOISE_SEEDS} seeds per level: runs that diverged, and the median max error of the others (% of radius).\n\n| law |"
    );
    for sg in NOISE_LEVELS {
        if sg == 0.0 {
            s.push_str(" sigma = 0 |");
        } else {
            let _ = write!(s, " sigma = {sg:.0e} |");
        }
    }
    s.push_str("\n|---|");
    for _ in NOISE_LEVELS {
        s.push_str("---|");
    }
    s.push('\n');
    let mut panel = Panel::new(
        "fraction of diverged runs against the sensor noise",
        "log10 sigma (sigma = 0 drawn at -6.5)",
        "diverged fraction",
    );
    let mut laws = Vec::new();
    let mut adaptive_levels = Vec::new();
    for (name, color) in CASES {
        let (sc, model) = Scenario::load(root.join(format!("models/scenarios/{name}.ron")))?;
        let levels = noise_grid(&model, &sc, &NOISE_LEVELS);
        let cells: Vec<String> = levels
            .iter()
            .map(|l| format!("{}/{NOISE_SEEDS}, {}", l.diverged, flexarm_report::num(l.median_err_pct, 2)))
            .collect();
        let _ = writeln!(s, "| {name} | {} |", cells.join(" | "));
        panel = panel.line(name, &log_sigma(&levels), &diverged_fraction(&levels), Style::Solid, color);
        laws.push(json!({"scenario": name, "levels": levels.iter().map(Level::json).collect::<Vec<_>>()}));
        if name == "adaptive" {
            adaptive_levels = levels;
        }
    }
    write_figure(out, "robustness_noise", "Divergence against sensor noise, nominal plant", &[panel], 760.0, 320.0)?;
    Ok((s, json!({"seeds_per_level": NOISE_SEEDS, "laws": laws}), adaptive_levels))
}

pub fn study(root: &Path, out: &Path, json_out: &mut serde_json::Map<String, Value>) -> Result<String> {
    let mut s = format!(
        "\n## Robustness: the paper's laws under plant errors (not in the paper)\n\nEach law of §5 (`collocated_static`, `noncollocated`: composite on calculated parameters, `adaptive`), its controller on the nominal model, runs on {SAMPLES} plants drawn with seed {SEED} (`flexarm_sim::sweep`, the same draws for every law): K_s scaled uniformly in [0.7, 1.3] and a point payload uniform in [0, 0.5] kg at the end point; in the first set also noise of std uniform in [0, 2e-4] (rad, rad, m; about two counts of a 16-bit encoder) on the joint, deflection and end-point sensors, in the second no noise. Max error: the largest end-point error over the path in % of the radius; residual vibration: the largest std of delta over the 2 s after it; both over the runs that did not diverge. All runs in robustness.csv.\n"
    );
    let mut csv = String::from(
        "set,scenario,index,stiffness_scale,tip_payload_kg,sensor_noise_std,diverged,max_pos_err_pct_of_path,residual_vibration_rad\n",
    );
    let (a, ja, noisy_rows) = sample_set(root, out, "Plant errors and sensor noise", "robustness", 2e-4, &mut csv)?;
    let (b, jb, quiet_rows) =
        sample_set(root, out, "Plant errors alone (no sensor noise)", "robustness_model", 0.0, &mut csv)?;
    let (c, jc, paper_levels) = noise_only(root, out)?;
    s.push_str(&a);
    s.push_str(&b);
    s.push_str(&c);
    let (v, jv) = variants(root, out, &noisy_rows, &quiet_rows, &paper_levels)?;
    s.push_str(&v);
    std::fs::write(out.join("robustness.csv"), &csv)?;
    let (mismatch_text, mismatch_json) = mismatch(root, out)?;
    s.push_str(&mismatch_text);
    json_out.insert(
        "robustness".into(),
        json!({"samples": SAMPLES, "seed": SEED,
            "factors": [{"name": "stiffness_scale", "lo": 0.7, "hi": 1.3}, {"name": "tip_payload_kg", "lo": 0.0, "hi": 0.5}, {"name": "sensor_noise_std", "lo": 0.0, "hi": "noise_max"}],
            "with_noise": ja, "without_noise": jb, "noise_only": jc, "mismatch": mismatch_json, "variants": jv}),
    );
    Ok(s)
}

/// The noise levels of the variants' noise-only grid: the paper's laws' levels and three above.
const VARIANT_NOISE_LEVELS: [f64; 11] = [0.0, 1e-6, 3e-6, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3];

/// The robust variants: every shipped scenario named `*_robust` (one home: the files), sorted.
fn variant_names(root: &Path) -> Result<Vec<String>> {
    let mut names: Vec<String> = std::fs::read_dir(root.join("models/scenarios"))?
        .filter_map(|e| e.ok()?.path().file_stem()?.to_str().map(String::from))
        .filter(|n| n.ends_with("_robust"))
        .collect();
    names.sort();
    Ok(names)
}

/// The largest level of a noise-only grid up to which (inclusive) no run diverged.
fn max_sigma_never_diverged(levels: &[Level]) -> f64 {
    levels.iter().take_while(|l| l.diverged == 0).last().map_or(0.0, |l| l.sigma)
}

/// The robust variants beside the paper's laws: the same 1000 plants with and without noise
/// (lower than the composite law's max error, plant by plant), and a noise-only grid that goes
/// beyond the paper's laws' (to 2e-3).
fn variants<'a>(
    root: &Path,
    out: &Path,
    noisy: &'a [(&str, Vec<Row>)],
    quiet: &'a [(&str, Vec<Row>)],
    paper_levels: &[Level],
) -> Result<(String, Value)> {
    let names = variant_names(root)?;
    let mut s = String::from(
        "\n### Robust variants (not in the paper)\n\nThe scenarios `models/scenarios/*_robust.ron`: the paper's laws with the robust estimator options (`controller.robust`) and/or a state observer between the sensors and the law (`observer`, an extended Kalman filter; docs/models.md), on the same plants and draws as the rows above (seed 1993) and on the noise-only grid extended to sigma = 2e-3. Their settings were chosen on sweep seeds 7 and 11, then run here once. Lower than composite: plants on which the variant's max error is below the composite law's (`noncollocated`), a diverged composite run counting for the variant. Max sigma never diverged: the largest grid level up to which no run of the 20 seeds per level diverged.\n\n| law | noisy plants: diverged | lower than composite | max error median (%) | p90 | max | noise-free plants: diverged | lower than composite | median (%) | max sigma never diverged |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let get = |set: &'a [(&str, Vec<Row>)], n: &str| {
        set.iter().find(|(m, _)| *m == n).map(|(_, r)| r.as_slice()).with_context(|| format!("{n}'s rows"))
    };
    let (comp_noisy, comp_quiet) = (get(noisy, "noncollocated")?, get(quiet, "noncollocated")?);
    let lower = |rows: &[Row], comp: &[Row]| {
        rows.iter()
            .zip(comp)
            .filter(|(r, c)| match (err_of(r), err_of(c)) {
                (Some(e), Some(ec)) => e < ec,
                (Some(_), None) => true,
                _ => false,
            })
            .count()
    };
    let diverged = |rows: &[Row]| rows.iter().filter(|r| err_of(r).is_none()).count();
    let mut table_row = |name: &str, noisy_rows: &[Row], quiet_rows: &[Row], max_sigma: f64| {
        let errs: Vec<f64> = noisy_rows.iter().filter_map(err_of).collect();
        let qerrs: Vec<f64> = quiet_rows.iter().filter_map(err_of).collect();
        let _ = writeln!(
            s,
            "| {name} | {} of {} | {} | {:.2} | {:.2} | {:.2} | {} of {} | {} | {:.2} | {max_sigma:.0e} |",
            diverged(noisy_rows),
            noisy_rows.len(),
            lower(noisy_rows, comp_noisy),
            quantile(&errs, 0.5),
            quantile(&errs, 0.9),
            quantile(&errs, 1.0),
            diverged(quiet_rows),
            quiet_rows.len(),
            lower(quiet_rows, comp_quiet),
            quantile(&qerrs, 0.5),
        );
        errs
    };
    let (paper_noisy, paper_quiet) = (get(noisy, "adaptive")?, get(quiet, "adaptive")?);
    let paper_errs =
        table_row("adaptive (the paper's)", paper_noisy, paper_quiet, max_sigma_never_diverged(paper_levels));
    let comp_errs: Vec<f64> = comp_noisy.iter().filter_map(err_of).collect();
    let mut cdf = Panel::new(
        "(a) max end-point error over the 1000 noisy plants",
        "max error (% of radius)",
        "fraction of the runs",
    );
    let mut div_panel = Panel::new(
        "(b) diverged fraction against the sensor noise, nominal plant",
        "log10 sigma (sigma = 0 drawn at -6.5)",
        "diverged fraction",
    );
    let colors = ["#6a3d9a", "#ff7f00", "#33a02c"];
    let cdf_line = |p: Panel, name: &str, errs: &[f64], style: Style, color: &'static str| {
        let mut sorted = errs.to_vec();
        sorted.sort_by(f64::total_cmp);
        let frac: Vec<f64> = (0..sorted.len()).map(|i| (i + 1) as f64 / SAMPLES as f64).collect();
        p.line(name, &sorted, &frac, style, color)
    };
    cdf = cdf_line(cdf, "adaptive (paper)", &paper_errs, Style::Dotted, "#1f4e9c");
    cdf = cdf_line(cdf, "noncollocated (composite)", &comp_errs, Style::Dotted, "#b22222");
    div_panel = div_panel.line(
        "adaptive (paper)",
        &log_sigma(paper_levels),
        &diverged_fraction(paper_levels),
        Style::Dotted,
        "#1f4e9c",
    );
    let mut jv = Vec::new();
    let (mut quoted, mut quoted_readme) = (Vec::new(), Vec::new());
    for (vi, name) in names.iter().enumerate() {
        let color = colors[vi % colors.len()];
        let (sc, model) = Scenario::load(root.join(format!("models/scenarios/{name}.ron")))?;
        let noisy_rows = sweep(&model, None, &sc, &samples(2e-4));
        let quiet_rows = sweep(&model, None, &sc, &samples(0.0));
        for rows in [&noisy_rows, &quiet_rows] {
            let refused: Vec<&String> = rows.iter().filter_map(|r| r.error.as_ref()).collect();
            anyhow::ensure!(refused.is_empty(), "{name}: {} samples refused: {:?}", refused.len(), refused.first());
        }
        let levels = noise_grid(&model, &sc, &VARIANT_NOISE_LEVELS);
        let max_sigma = max_sigma_never_diverged(&levels);
        let errs = table_row(name, &noisy_rows, &quiet_rows, max_sigma);
        cdf = cdf_line(cdf, name, &errs, Style::Solid, color);
        div_panel = div_panel.line(name, &log_sigma(&levels), &diverged_fraction(&levels), Style::Solid, color);
        let qerrs: Vec<f64> = quiet_rows.iter().filter_map(err_of).collect();
        if name == "adaptive_robust" {
            // The sentences of docs/reproduction.md that quote this run, as the run writes them.
            let at = |sg: f64| levels.iter().find(|l| l.sigma == sg).map_or(f64::NAN, |l| l.median_err_pct);
            quoted_readme = vec![format!(
                "diverges on {} of the 1000 noisy plants where the paper's law diverges on {}, though it beats the composite law's error on only {} of them",
                if diverged(&noisy_rows) == 0 { "none".to_string() } else { diverged(&noisy_rows).to_string() },
                diverged(paper_noisy),
                lower(&noisy_rows, comp_noisy)
            )];
            quoted = vec![
                format!(
                    "the variant diverges on {} of the 1000 noisy plants (the paper's law: {})",
                    diverged(&noisy_rows),
                    diverged(paper_noisy)
                ),
                format!(
                    "its max error has median {:.2} %, p90 {:.2} %, max {:.2} % of the radius",
                    quantile(&errs, 0.5),
                    quantile(&errs, 0.9),
                    quantile(&errs, 1.0)
                ),
                format!(
                    "is below the composite law's on {} of 1000 (the paper's law: {})",
                    lower(&noisy_rows, comp_noisy),
                    lower(paper_noisy, comp_noisy)
                ),
                format!(
                    "is below the composite law's on {} (the paper's law: {})",
                    lower(&quiet_rows, comp_quiet),
                    lower(paper_quiet, comp_quiet)
                ),
                format!(
                    "never diverges up to sigma = {max_sigma:.0e}, the largest level (the paper's law: {:.0e})",
                    max_sigma_never_diverged(paper_levels)
                ),
                format!(
                    "growing from {:.2} % (sigma = 0) to {:.2} % at 2e-4 and {:.2} % at 2e-3",
                    at(0.0),
                    at(2e-4),
                    at(2e-3)
                ),
            ];
        }
        jv.push(json!({"scenario": name, "samples": noisy_rows.len(), "diverged": diverged(&noisy_rows),
            "lower_than_composite": lower(&noisy_rows, comp_noisy), "max_sigma_never_diverged": max_sigma,
            "max_pos_err_pct": q4(&errs),
            "without_noise": {"diverged": diverged(&quiet_rows), "lower_than_composite": lower(&quiet_rows, comp_quiet),
                "max_pos_err_pct": q4(&qerrs)},
            "noise_only": {"seeds_per_level": NOISE_SEEDS, "levels": levels.iter().map(Level::json).collect::<Vec<_>>()}}));
    }
    write_figure(
        out,
        "robustness_variants",
        "Robust variants beside the paper's laws",
        &[cdf, div_panel],
        760.0,
        320.0,
    )?;
    let _ = writeln!(
        s,
        "\nFigure robustness_variants: (a) the distribution of the max error on the noisy plants (dotted: the paper's adaptive and composite laws), (b) divergence against the noise level."
    );
    s.push_str(&quoted_in(root, "docs/reproduction.md", &quoted)?);
    s.push_str(&quoted_in(root, "README.md", &quoted_readme)?);
    Ok((s, Value::Array(jv)))
}

/// Whether the document `file` quotes this run: each sentence the run writes is looked for in it.
/// A missing one is listed in the report and on stderr (the document is then stale or the run moved).
fn quoted_in(root: &Path, file: &str, sentences: &[String]) -> Result<String> {
    // As the markdown renders (the numbers quoted from summary.json keep their values).
    let text = crate::quotes::rendered(&std::fs::read_to_string(root.join(file))?);
    let missing: Vec<&String> = sentences.iter().filter(|q| !text.contains(q.as_str())).collect();
    if missing.is_empty() {
        return Ok(format!(
            "\n{file} quotes this run ({} sentence(s) on the robust variant checked).\n",
            sentences.len()
        ));
    }
    let mut s = format!("\n**{file} does not quote this run.** This run writes:\n\n");
    for q in missing {
        eprintln!("[robustness] {file} does not quote this run: \"{q}\"");
        let _ = writeln!(s, "- \"{q}\"");
    }
    Ok(s)
}

fn err_norm_pct(tr: &Trace, radius: f64) -> Vec<f64> {
    (0..tr.len()).map(|k| (tr.error(k, 0).powi(2) + tr.error(k, 1).powi(2)).sqrt() / radius * 100.0).collect()
}

/// A 0.5-kg payload picked up at the end point at t = 2 s (mid-path), the controllers not told.
fn mismatch(root: &Path, out: &Path) -> Result<(String, Value)> {
    let (at, mass, radius) = (2.0, 0.5, 0.2);
    let change = PlantChange {
        at,
        plant: ModelVariation {
            payload: Some(Payload { mass, com: (0.0, 0.0, 0.0), inertia: (0.0, 0.0, 0.0) }),
            ..Default::default()
        },
    };
    let mut s = format!(
        "\n### A payload picked up mid-path\n\nThe plant gains a {mass} kg point mass at the end point at t = {at} s (`plant_change`); the controllers keep the nominal model. Max end-point error after the change, in % of the radius, and (adaptive) the estimates of E against the plant's E (figure robustness_mismatch):\n\n| law | without the payload | with it from t = {at} s |\n|---|---|---|\n"
    );
    let mut pa = Panel::new(
        "(a) end-point error, without (dotted) and with (solid) the payload from t = 2 s",
        "t (s)",
        "|e| (% of radius)",
    );
    let mut rows = Vec::new();
    let mut adaptive_runs = None;
    for (name, color) in [("noncollocated", "#b22222"), ("adaptive", "#1f4e9c")] {
        let (sc, model) = Scenario::load(root.join(format!("models/scenarios/{name}.ron")))?;
        let base = flexarm_sim::run_scenario(&model, &sc)?;
        let mut sc2 = sc.clone();
        sc2.plant_change = Some(change.clone());
        let changed = flexarm_sim::run_scenario(&model, &sc2)?;
        let after = |tr: &Trace| {
            let e = err_norm_pct(tr, radius);
            (0..tr.len())
                .filter(|&k| tr.t[k] >= at && tr.t[k] <= tr.trajectory_duration)
                .map(|k| e[k])
                .fold(0.0, f64::max)
        };
        let (e0, e1) = (after(&base), after(&changed));
        let _ = writeln!(
            s,
            "| {name} | {e0:.3} | {e1:.3}{} |",
            changed.divergence.as_ref().map_or(String::new(), |d| format!(" (diverged at t = {:.2} s)", d.t))
        );
        pa = pa
            .line(
                &format!("{name}, payload from 2 s"),
                &changed.t,
                &err_norm_pct(&changed, radius),
                Style::Solid,
                color,
            )
            .line("", &base.t, &err_norm_pct(&base, radius), Style::Dotted, color);
        rows.push(
            json!({"scenario": name, "max_err_pct_after_change_without": e0, "max_err_pct_after_change_with": e1,
            "diverged": changed.divergence.is_some()}),
        );
        if name == "adaptive" {
            adaptive_runs = Some((model, changed));
        }
    }
    pa.vlines.push(at);
    let (model, tr) = adaptive_runs.context("the adaptive run")?;
    let loaded = model.with_payload(mass, nalgebra::Vector3::zeros(), nalgebra::Matrix3::zeros())?;
    let (pb, worst) = estimates_panel(&model, &loaded, &tr, at);
    write_figure(out, "robustness_mismatch", "A 0.5-kg payload picked up at t = 2 s", &[pa, pb], 760.0, 320.0)?;
    let _ = writeln!(
        s,
        "\nThe adaptive law's estimates of E follow the plant: over the last second of the path their largest distance from the loaded plant's E is {:.1} % of each entry's range, against {:.1} % from the nominal model's E (the entries E_11, E_22, E_33, E_31, E_32).",
        worst.0 * 100.0,
        worst.1 * 100.0
    );
    Ok((
        s,
        json!({"at_s": at, "payload_kg": mass, "laws": rows,
        "adaptive_estimates_last_second": {"max_rel_dist_loaded": worst.0, "max_rel_dist_nominal": worst.1}}),
    ))
}

/// The adaptive run's estimates of E (solid) against the plant's E along the motion (dotted: the
/// nominal model's before `at`, the loaded model's after), and the last second's largest relative
/// distance from the loaded and from the nominal E.
fn estimates_panel(nominal: &Model, loaded: &Model, tr: &Trace, at: f64) -> (Panel, (f64, f64)) {
    let mut p = Panel::new("(b) adaptive: estimated E (solid) and the plant's E (dotted)", "t (s)", "entry of E");
    let (mut worst_loaded, mut worst_nominal) = (0.0f64, 0.0f64);
    let truth_l = model_theta_along(loaded, tr);
    let truth_n = model_theta_along(nominal, tr);
    let end = tr.trajectory_duration;
    for &(r, c, col) in &E_ENTRIES {
        let est = estimated_entry(tr, r, c);
        let plant: Vec<f64> = (0..tr.len())
            .map(|k| if tr.t[k] < at { &truth_n[k] } else { &truth_l[k] }.as_ref().map_or(f64::NAN, |t| t[(r, c)]))
            .collect();
        let scale = plant.iter().map(|v| v.abs()).filter(|v| v.is_finite()).fold(0.0, f64::max).max(1e-9);
        for k in (0..tr.len()).filter(|&k| tr.t[k] > end - 1.0 && tr.t[k] <= end) {
            let d = |t: &Option<nalgebra::DMatrix<f64>>| {
                t.as_ref().map_or(f64::NAN, |t| (est[k] - t[(r, c)]).abs() / scale)
            };
            worst_loaded = worst_loaded.max(d(&truth_l[k]));
            worst_nominal = worst_nominal.max(d(&truth_n[k]));
        }
        p = p.line(&format!("E_{}{}", r + 1, c + 1), &tr.t, &est, Style::Solid, col).line(
            "",
            &tr.t,
            &plant,
            Style::Dotted,
            col,
        );
    }
    p.vlines.push(at);
    (p, (worst_loaded, worst_nominal))
}
