//! `flexarm run`, `analyze`, `compare` and `animate`.

use crate::Failure;
use flexarm_model::Model;
use flexarm_report::{self as report, animation::Animation, plot};
use flexarm_sim::edit as set;
use flexarm_sim::{Case, Scenario, Trace};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A scenario as loaded (with the `--set` edits), its model and its plant model if finer.
pub struct Loaded {
    pub path: PathBuf,
    /// The scenario, its models and its controller, checked and built once.
    pub case: Case,
    pub overrides: Vec<String>,
}

impl Loaded {
    /// The scenario (as edited by `--set`).
    pub fn sc(&self) -> &Scenario {
        self.case.scenario()
    }
    /// The scenario's (design) model.
    pub fn model(&self) -> &Model {
        self.case.model()
    }
    /// The plant model the scenario names, if any.
    pub fn plant(&self) -> Option<&Model> {
        self.case.plant()
    }
}

/// Reads the scenario, applies `--set` edits to its text, and loads it as a file would be.
pub fn load(path: &Path, sets: &[String]) -> Result<Loaded, Failure> {
    let mut text =
        std::fs::read_to_string(path).map_err(|e| format!("cannot read the scenario {}: {e}", path.display()))?;
    for a in sets {
        let (field, value) = set::parse(a)?;
        text = set::apply(&text, field, value).map_err(|e| format!("--set {a}: {e}"))?;
    }
    let case = Case::load_str(&text, path).map_err(|e| {
        let mut msg = e.to_string();
        if !msg.contains(&path.display().to_string()) {
            msg = format!("{}: {msg}", path.display());
        }
        if !sets.is_empty() {
            msg.push_str(&format!(
                " (the scenario as edited by {})",
                sets.iter().map(|s| format!("--set {s}")).collect::<Vec<_>>().join(" ")
            ));
        }
        msg
    })?;
    Ok(Loaded { path: path.to_path_buf(), case, overrides: sets.to_vec() })
}

/// Runs a loaded scenario (on its plant model when it names one), with a spinner on a terminal:
/// the trace and the wall-clock time of the controller's steps (s).
pub fn simulate(l: &mut Loaded) -> Result<(Trace, f64), Failure> {
    let bar = ProgressBar::new_spinner();
    bar.set_style(ProgressStyle::with_template("{spinner} {msg} {elapsed}").expect("a valid template"));
    bar.set_message(format!(
        "running `{}`: {:.2} s simulated, T = {} s, h = {} s",
        l.sc().name,
        l.sc().trajectory.duration + l.sc().hold_after,
        l.sc().T,
        l.sc().h
    ));
    bar.enable_steady_tick(Duration::from_millis(120));
    let tr = l.case.run_timed().map_err(|e| format!("{}: {e}", l.path.display()));
    bar.finish_and_clear();
    Ok(tr?)
}

pub fn out_dir(out: Option<PathBuf>, name: &str) -> Result<PathBuf, Failure> {
    let dir = out.unwrap_or_else(|| PathBuf::from("flexarm-out").join(name));
    std::fs::create_dir_all(&dir).map_err(|e| format!("--out {}: cannot create the directory: {e}", dir.display()))?;
    Ok(dir)
}

pub fn write(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), Failure> {
    std::fs::write(path, bytes).map_err(|e| Failure::Input(format!("cannot write {}: {e}", path.display())))
}

/// Writes `stem.svg` and `stem.png`.
pub fn figure(dir: &Path, stem: &str, svg: &str) -> Result<(), Failure> {
    write(&dir.join(format!("{stem}.svg")), svg)?;
    write(&dir.join(format!("{stem}.png")), plot::png(svg).map_err(|e| e.to_string())?)
}

fn divergence_json(tr: &Trace) -> Value {
    tr.divergence.as_ref().map_or(Value::Null, |d| json!({"t": d.t, "k": d.k, "what": d.what}))
}

/// `flexarm run`.
pub fn run(path: &Path, out: Option<PathBuf>, sets: &[String]) -> Result<(), Failure> {
    let mut l = load(path, sets)?;
    let (tr, seconds) = simulate(&mut l)?;
    let dir = out_dir(out, &l.sc().name)?;
    let size = report::size_of(l.sc(), l.model(), &tr);
    write(&dir.join("trace.csv"), report::csv(&tr, size, "`flexarm run`"))?;
    let names = report::coordinate_names(l.model());
    let caption = format!("{}: {} on {}", l.sc().name, tr.controller, tr.plant);
    figure(&dir, "tracking", &report::tracking_figure(&caption, &tr, &report::task_names(l.model()), size))?;
    figure(&dir, "deflection", &report::deflection_figure(&caption, &tr, &names[tr.n..], &names[..tr.n]))?;
    let (row, line) = report::comparison_row(l.sc(), l.model(), &tr, Some(seconds));
    let summary = json!({
        "scenario": l.sc().name,
        "scenario_file": l.path.display().to_string(),
        "overrides": l.overrides,
        "samples": tr.len(),
        "path_size": size,
        "divergence": divergence_json(&tr),
        "comparison": row,
    });
    write(&dir.join("summary.json"), serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())? + "\n")?;
    write(&dir.join("comparison.md"), format!("{}{line}", report::COMPARISON_HEADER))?;
    print!("{}{line}", report::COMPARISON_HEADER);
    eprintln!(
        "wrote trace.csv, tracking.svg/png, deflection.svg/png, summary.json, comparison.md to {}",
        dir.display()
    );
    match &tr.divergence {
        Some(d) => Err(Failure::Diverged(format!(
            "the run diverged at t = {:.4} s (sample {}): {}; outputs up to the divergence are in {}",
            d.t,
            d.k,
            d.what,
            dir.display()
        ))),
        None => Ok(()),
    }
}

/// The placed slow and fast poles of a composite or adaptive scenario, as `z`.
fn placed_poles(sc: &Scenario) -> Result<(f64, f64), Failure> {
    match sc.controller.law.slow_fast_poles() {
        Some((slow, fast)) => Ok((slow.z(sc.T), fast.z(sc.T))),
        None => Err(Failure::Input(format!(
            "scenario `{}`: field controller: analyze needs the composite law (3.10)+(3.15) (controller Composite or Adaptive); this scenario's controller is {}",
            sc.name,
            sc.controller.kind()
        ))),
    }
}

/// `flexarm analyze`.
pub fn analyze(
    path: &Path,
    at: Option<Vec<f64>>,
    json_out: bool,
    out: Option<PathBuf>,
    sets: &[String],
) -> Result<(), Failure> {
    let mut l = load(path, sets)?;
    let (zs, zf) = placed_poles(l.sc())?;
    if l.plant().is_some() {
        return Err(Failure::Input(format!(
            "{}: field plant_model: analyze freezes the controller's model along the path; run it on the scenario without plant_model",
            path.display()
        )));
    }
    let dur = l.sc().trajectory.duration;
    let at = at.unwrap_or_else(|| (0..9).map(|i| dur * i as f64 / 8.0).collect());
    if let Some(bad) = at.iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
        return Err(Failure::Input(format!("--at {bad}: times must be finite and >= 0")));
    }
    let (tr, _) = simulate(&mut l)?;
    let points = report::eigen_along(l.model(), &tr, &at, zs, zf);
    let rows: Vec<Value> = points
        .iter()
        .map(|p| match &p.analysis {
            Ok(a) => json!({"t": p.t, "sample": p.k, "spectral_radius_discrete": a.spectral_radius,
                "spectral_radius_sampled": a.sampled_spectral_radius, "separation_ratio": a.separation_ratio,
                "slow_deviation": a.slow_deviation, "fast_deviation": a.fast_deviation,
                "eigenvalues_discrete": a.eigenvalues, "eigenvalues_sampled": a.sampled_eigenvalues, "verdict": a.verdict}),
            Err(e) => json!({"t": p.t, "sample": p.k, "error": e}),
        })
        .collect();
    let doc = json!({"scenario": l.sc().name, "z_slow": zs, "z_fast": zf, "T": l.sc().T,
        "divergence": divergence_json(&tr), "points": rows});
    let mut table = format!(
        "closed-loop eigenvalues of the composite law at points of `{}` (placed z: slow {zs:.4}, fast {zf:.4}); (2.7): the discrete model; sampled: the continuous arm, exact zero-order hold\n\n| t (s) | spectral radius (2.7) | spectral radius (sampled) | decay-rate ratio | max dist. slow / fast from placed | verdict |\n|---|---|---|---|---|---|\n",
        l.sc().name
    );
    for p in &points {
        match &p.analysis {
            Ok(a) => table.push_str(&format!("| {:.3} | {} |\n", p.t, report::eigen_cells(a))),
            Err(e) => table.push_str(&format!("| {:.3} | - | - | - | - | analysis failed: {e} |\n", p.t)),
        }
    }
    if json_out {
        println!("{}", serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?);
    } else {
        print!("{table}");
    }
    if let Some(dir) = out {
        let dir = out_dir(Some(dir), &l.sc().name)?;
        write(&dir.join("analysis.json"), serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())? + "\n")?;
        write(&dir.join("analysis.md"), &table)?;
        let ok: Vec<(f64, &flexarm_timescale::analysis::Analysis)> =
            points.iter().filter_map(|p| p.analysis.as_ref().ok().map(|a| (p.t, a))).collect();
        let ts: Vec<f64> = ok.iter().map(|p| p.0).collect();
        let a = plot::Panel::new("(a) spectral radius of the frozen closed loop", "t (s)", "max |z|")
            .line(
                "(2.7)",
                &ts,
                &ok.iter().map(|p| p.1.spectral_radius).collect::<Vec<_>>(),
                plot::Style::Solid,
                "#1f4e9c",
            )
            .line(
                "sampled",
                &ts,
                &ok.iter().map(|p| p.1.sampled_spectral_radius).collect::<Vec<_>>(),
                plot::Style::Dashed,
                "#b22222",
            )
            .line("1", &ts, &vec![1.0; ts.len()], plot::Style::Dotted, "black");
        let b = plot::Panel::new("(b) decay-rate ratio fast / slow", "t (s)", "ratio").line(
            "ratio",
            &ts,
            &ok.iter().map(|p| p.1.separation_ratio).collect::<Vec<_>>(),
            plot::Style::Solid,
            "black",
        );
        figure(
            &dir,
            "analysis",
            &plot::svg(&format!("{}: eigen-analysis along the path", l.sc().name), &[a, b], 760.0, 300.0),
        )?;
        eprintln!("wrote analysis.json, analysis.md, analysis.svg/png to {}", dir.display());
    }
    match &tr.divergence {
        Some(d) => Err(Failure::Diverged(format!(
            "the run diverged at t = {:.4} s: {}; points after it use its last state",
            d.t, d.what
        ))),
        None => Ok(()),
    }
}

/// `flexarm compare`.
pub fn compare(paths: &[PathBuf], out: Option<PathBuf>, sets: &[String]) -> Result<(), Failure> {
    // Load everything first: a bad file is reported before any run.
    let mut loaded: Vec<Loaded> = paths.iter().map(|p| load(p, sets)).collect::<Result<_, _>>()?;
    let dir = out_dir(out, "compare")?;
    let bar = ProgressBar::new(loaded.len() as u64);
    bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}").expect("a valid template"));
    let mut rows = Vec::new();
    let mut table = String::from(report::COMPARISON_HEADER);
    let mut csv = String::from(
        "scenario,controller,plant,max_joint_err_rad,max_pos_err_m,max_orient_err_rad,max_pos_err_pct_of_path,residual_vibration_rad,peak_abs_tau_nm,rms_tau_nm,us_per_step,saturated_steps,degraded_steps,diverged\n",
    );
    let (mut err_panel, mut def_panel) = (
        plot::Panel::new("(a) position error", "t (s)", "|p^d - p| (% of path size)"),
        plot::Panel::new("(b) largest fictitious-joint deflection", "t (s)", "max_j |delta_j|"),
    );
    let mut diverged = Vec::new();
    let mut used = std::collections::BTreeMap::<String, usize>::new();
    for (i, l) in loaded.iter_mut().enumerate() {
        bar.set_message(l.sc().name.clone());
        let (tr, seconds) = simulate(l)?;
        bar.inc(1);
        let count = used.entry(l.sc().name.clone()).or_insert(0);
        *count += 1;
        let stem = if *count == 1 { l.sc().name.clone() } else { format!("{}_{}", l.sc().name, count) };
        let size = report::size_of(l.sc(), l.model(), &tr);
        write(&dir.join(format!("{stem}.csv")), report::csv(&tr, size, "`flexarm compare`"))?;
        let (row, line) = report::comparison_row(l.sc(), l.model(), &tr, Some(seconds));
        table.push_str(&line);
        let f = |k: &str| row[k].as_f64().map_or(String::new(), |v| format!("{v:e}"));
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            stem,
            tr.controller.replace(',', ";"),
            tr.plant.replace(',', ";"),
            f("max_joint_err_rad"),
            f("max_pos_err_m"),
            f("max_orient_err_rad"),
            f("max_pos_err_pct_of_path"),
            f("residual_vibration_rad"),
            f("peak_abs_tau_nm"),
            f("rms_tau_nm"),
            f("us_per_step"),
            row["saturated_steps"],
            row["degraded_steps"],
            row["diverged"]
        ));
        rows.push(row);
        let np = flexarm_sim::metrics::task_position_dims(l.model().task_space()).min(tr.dim);
        let e: Vec<f64> =
            (0..tr.len()).map(|k| (0..np).map(|d| tr.error(k, d).powi(2)).sum::<f64>().sqrt() / size * 100.0).collect();
        let (color, style) = (report::PALETTE[i % report::PALETTE.len()], report::STYLES[i % report::STYLES.len()]);
        err_panel = err_panel.line(&stem, &tr.t, &e, style, color);
        if tr.m > 0 {
            let d: Vec<f64> =
                (0..tr.len()).map(|k| (0..tr.m).map(|j| tr.delta(k, j).abs()).fold(0.0, f64::max)).collect();
            def_panel = def_panel.line(&stem, &tr.t, &d, style, color);
        }
        if let Some(d) = &tr.divergence {
            diverged.push(format!("`{stem}` at t = {:.4} s: {}", d.t, d.what));
        }
    }
    bar.finish_and_clear();
    write(&dir.join("comparison.md"), &table)?;
    write(&dir.join("comparison.csv"), &csv)?;
    write(
        &dir.join("comparison.json"),
        serde_json::to_string_pretty(&Value::Array(rows)).map_err(|e| e.to_string())? + "\n",
    )?;
    figure(
        &dir,
        "errors",
        &plot::svg("position error and deflection of the compared runs", &[err_panel, def_panel], 760.0, 320.0),
    )?;
    print!("{table}");
    eprintln!("wrote comparison.md/.csv/.json, errors.svg/png and one CSV per run to {}", dir.display());
    if diverged.is_empty() {
        Ok(())
    } else {
        Err(Failure::Diverged(format!("{} run(s) diverged: {}", diverged.len(), diverged.join("; "))))
    }
}

/// `flexarm animate`.
#[allow(clippy::too_many_arguments)]
pub fn animate(
    path: &Path,
    exaggerate: Option<f64>,
    fps: f64,
    view: Option<&str>,
    gif: bool,
    frames: bool,
    out: Option<PathBuf>,
    sets: &[String],
) -> Result<(), Failure> {
    if let Some(k) = exaggerate
        && !(k.is_finite() && k > 0.0)
    {
        return Err(Failure::Input(format!("--exaggerate {k}: must be finite and > 0")));
    }
    if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
        return Err(Failure::Input(format!("--fps {fps}: must be in (0, 1000]")));
    }
    let axes = match view {
        None => None,
        Some("xy") => Some([0, 1]),
        Some("xz") => Some([0, 2]),
        Some("yz") => Some([1, 2]),
        Some(v) => return Err(Failure::Input(format!("--view {v}: expected xy, xz or yz"))),
    };
    let mut l = load(path, sets)?;
    if let Some(p) = l.plant() {
        return Err(Failure::Input(format!(
            "{}: field plant_model: the animation draws the controller's model `{}`; the finer plant `{}` is not drawn yet",
            path.display(),
            l.model().name(),
            p.name()
        )));
    }
    let (tr, _) = simulate(&mut l)?;
    let dir = out_dir(out, &l.sc().name)?;
    let size = report::size_of(l.sc(), l.model(), &tr);
    write(&dir.join("trace.csv"), report::csv(&tr, size, "`flexarm animate`"))?;
    let anim = Animation::new(l.model(), &tr, fps, exaggerate, axes);
    write(&dir.join("animation.svg"), anim.animated_svg())?;
    if frames {
        let fdir = dir.join("frames");
        std::fs::create_dir_all(&fdir).map_err(|e| format!("cannot create {}: {e}", fdir.display()))?;
        for i in 0..anim.frames.len() {
            write(&fdir.join(format!("frame_{i:04}.svg")), anim.frame_svg(i))?;
        }
    }
    if gif {
        let bar = ProgressBar::new(anim.frames.len() as u64);
        bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} GIF frames").expect("a valid template"));
        let file =
            std::fs::File::create(dir.join("animation.gif")).map_err(|e| format!("cannot write animation.gif: {e}"))?;
        let (w, h) = (anim.size.0 as u16, anim.size.1 as u16);
        let mut enc = ::gif::Encoder::new(std::io::BufWriter::new(file), w, h, &[]).map_err(|e| format!("GIF: {e}"))?;
        enc.set_repeat(::gif::Repeat::Infinite).map_err(|e| format!("GIF: {e}"))?;
        let delay = (100.0 / fps).round().max(1.0) as u16;
        for i in 0..anim.frames.len() {
            let (fw, fh, mut px) = plot::rgba(&anim.frame_svg(i), 1.0).map_err(|e| e.to_string())?;
            let mut frame = ::gif::Frame::from_rgba_speed(fw as u16, fh as u16, &mut px, 20);
            frame.delay = delay;
            enc.write_frame(&frame).map_err(|e| format!("GIF: {e}"))?;
            bar.inc(1);
        }
        bar.finish_and_clear();
    }
    eprintln!(
        "wrote animation.svg{}{} and trace.csv to {} ({} frames, deflections x{})",
        if gif { ", animation.gif" } else { "" },
        if frames { ", frames/" } else { "" },
        dir.display(),
        anim.frames.len(),
        anim.exaggerate
    );
    match &tr.divergence {
        Some(d) => Err(Failure::Diverged(format!(
            "the run diverged at t = {:.4} s: {}; the animation stops there ({})",
            d.t,
            d.what,
            dir.display()
        ))),
        None => Ok(()),
    }
}

/// `flexarm sweep`.
pub fn sweep(
    path: &Path,
    factors: &[String],
    samples: usize,
    seed: u64,
    out: Option<PathBuf>,
    sets: &[String],
) -> Result<(), Failure> {
    use flexarm_sim::sweep::{Factor, Samples};
    if samples == 0 || samples > 1_000_000 {
        return Err(Failure::Input(format!("--samples {samples}: must be in 1..=1000000")));
    }
    let mut fs = Vec::new();
    for f in factors {
        let bad = || format!("--factor {f}: expected NAME=LO:HI, e.g. stiffness_scale=0.7:1.3");
        let (name, range) = f.split_once('=').ok_or_else(bad)?;
        let (lo, hi) = range.split_once(':').ok_or_else(bad)?;
        let (lo, hi): (f64, f64) = (lo.trim().parse().map_err(|_| bad())?, hi.trim().parse().map_err(|_| bad())?);
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err(Failure::Input(format!("--factor {f}: LO and HI must be finite with LO <= HI")));
        }
        fs.push((Factor::by_name(name.trim()), lo, hi));
    }
    let l = load(path, sets)?;
    let design = Samples::Random { factors: fs, count: samples, seed };
    // Refuse a factor that no sample can take before running them all.
    let (v0, s0) = design.sample(0);
    flexarm_sim::sweep::sample_scenario(l.sc(), &design.factors(), &v0, s0)
        .and_then(|sc| sc.validate(l.model()).map(|_| sc))
        .map_err(|e| format!("--factor: the first sample is refused: {e}"))?;
    let dir = out_dir(out, &format!("{}_sweep", l.sc().name))?;
    let bar = ProgressBar::new_spinner();
    bar.set_message(format!("sweeping `{}` over {samples} samples", l.sc().name));
    bar.enable_steady_tick(Duration::from_millis(120));
    let rows = flexarm_sim::sweep::sweep(l.model(), l.plant(), l.sc(), &design);
    bar.finish_and_clear();
    let names: Vec<String> = design.factors().iter().map(|f| f.name()).collect();
    let mut csv = format!(
        "index,seed,{},diverged,max_pos_err_m,max_pos_err_pct_of_path,max_joint_err_rad,residual_vibration_rad,peak_abs_tau_nm,rms_tau_nm,error\n",
        names.join(",")
    );
    let mut json_rows = Vec::new();
    let (mut diverged, mut refused) = (0usize, 0usize);
    for r in &rows {
        let vals: Vec<String> = r.values.iter().map(|v| format!("{v:e}")).collect();
        let m = r.metrics.as_ref();
        let g = |f: fn(&flexarm_sim::RunMetrics) -> f64| m.map_or(String::new(), |m| format!("{:e}", f(m)));
        diverged += usize::from(m.is_some_and(|m| m.diverged));
        refused += usize::from(r.error.is_some());
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},\"{}\"\n",
            r.index,
            r.seed,
            vals.join(","),
            m.map_or(String::new(), |m| m.diverged.to_string()),
            g(|m| m.max_pos_err_m),
            g(|m| m.max_pos_err_pct_of_path),
            g(|m| m.max_joint_err_rad),
            g(|m| m.residual_vibration_rad),
            g(|m| m.peak_abs_tau_nm),
            g(|m| m.rms_tau_nm),
            r.error.as_deref().unwrap_or("").replace('"', "'")
        ));
        json_rows.push(report::sweep_row(&names, r));
    }
    write(&dir.join("sweep.csv"), &csv)?;
    let errs: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.metrics.as_ref().filter(|m| !m.diverged).map(|m| m.max_pos_err_pct_of_path))
        .collect();
    let q = |p: f64| flexarm_sim::sweep::quantile(&errs, p);
    let summary = json!({"scenario": l.sc().name, "samples": samples, "seed": seed, "factors": names,
        "diverged": diverged, "refused": refused,
        "max_pos_err_pct_of_path": {"median": q(0.5), "p90": q(0.9), "max": q(1.0)}, "rows": json_rows});
    write(&dir.join("sweep.json"), serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())? + "\n")?;
    println!(
        "{}: {samples} samples, {diverged} diverged, {refused} refused; max pos err (% of path) median {}, p90 {}, max {}",
        l.sc().name,
        report::num(q(0.5), 3),
        report::num(q(0.9), 3),
        report::num(q(1.0), 3)
    );
    eprintln!("wrote sweep.csv and sweep.json to {}", dir.display());
    Ok(())
}
