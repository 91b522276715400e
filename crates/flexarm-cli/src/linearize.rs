//! `flexarm linearize`: the linear model of a model at a pose, or of a scenario's plant and loop
//! at a time of its run; ss.json, Bode and pole-zero figures, and (scenarios) the loop's margins.

use crate::Failure;
use crate::commands::{figure, load, out_dir, simulate, write};
use flexarm_dynamics::linear::linearise_named;
use flexarm_dynamics::statics::rest_at;
use flexarm_model::Model;
use flexarm_report::loops;
use nalgebra::DVector;
use std::path::{Path, PathBuf};

fn is_model(path: &Path) -> Result<bool, Failure> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    Ok(text.contains("ModelDescription("))
}

/// `flexarm linearize`.
pub fn linearize(
    path: &Path,
    pose: Option<Vec<f64>>,
    at: Option<f64>,
    outputs: Option<Vec<String>>,
    out: Option<PathBuf>,
    sets: &[String],
) -> Result<(), Failure> {
    let outputs = outputs.unwrap_or_default();
    let names: Vec<&str> = outputs.iter().map(String::as_str).collect();
    if is_model(path)? {
        if at.is_some() || !sets.is_empty() {
            return Err(Failure::Input(format!(
                "{}: --at and --set are for scenarios; a model is linearised at --pose",
                path.display()
            )));
        }
        let model = Model::from_file(path).map_err(|e| e.to_string())?;
        let n = model.n();
        let q = pose.unwrap_or_else(|| vec![0.0; n]);
        if q.len() != n || q.iter().any(|v| !v.is_finite()) {
            return Err(Failure::Input(format!(
                "--pose has {} values{}; the model has n = {n} actual joints ({})",
                q.len(),
                if q.iter().any(|v| !v.is_finite()) { " (not all finite)" } else { "" },
                model.coordinate_names()[..n].join(", ")
            )));
        }
        let (x, v, tau) = rest_at(&model, &q);
        let lin = linearise_named(&model, &x, &v, &tau, &names).map_err(|e| format!("--outputs: {e}"))?;
        let dir = out_dir(out, model.name())?;
        write_open_loop(&dir, model.name(), &lin, &x, &v, &tau)?;
        eprintln!("wrote ss.json, bode.svg/png, pole_zero.svg/png to {}", dir.display());
        return Ok(());
    }
    if pose.is_some() {
        return Err(Failure::Input(format!(
            "{}: --pose is for models; a scenario is linearised at --at t of its run",
            path.display()
        )));
    }
    let mut l = load(path, sets)?;
    let t = at.unwrap_or(0.0);
    let T = l.sc().T;
    let total = l.sc().trajectory.duration + l.sc().hold_after;
    if !(t.is_finite() && t >= 0.0 && t <= total + 0.5 * T) {
        return Err(Failure::Input(format!("--at {t}: the run covers 0 to {total} s")));
    }
    let (tr, _) = simulate(&mut l)?;
    let k = (t / T).round() as usize;
    if k >= tr.len() {
        return Err(Failure::Input(format!(
            "--at {t}: the run diverged at t = {:.4} s, before it",
            tr.divergence.as_ref().map_or(f64::NAN, |d| d.t)
        )));
    }
    let n = l.model().n();
    let (lin, x, v, tau) = loops::plant_at(&l.case, &tr, k, &names).map_err(|e| format!("--{e}"))?;
    let name = l.sc().name.clone();
    let dir = out_dir(out, &format!("{name}_linear"))?;
    write_open_loop(&dir, &format!("{name}: plant at t = {t} s"), &lin, &x, &v, &tau)?;
    let la = loops::loop_at(&mut l.case, &tr, k).map_err(|e| format!("{}: {e}", path.display()))?;
    let title = format!("{name} ({})", tr.controller);
    let mut doc = loops::margins_json(&la);
    doc["scenario"] = name.clone().into();
    doc["controller_name"] = tr.controller.clone().into();
    write(&dir.join("margins.json"), serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())? + "\n")?;
    let md = loops::margins_markdown(&title, &la);
    write(&dir.join("margins.md"), &md)?;
    print!("{md}");
    let w = loops::grid(T);
    let curves: Vec<(String, Vec<_>)> = (0..n)
        .map(|i| {
            let L = la.lp.at_input(i);
            (format!("L at {}", la.margins[i].0), w.iter().map(|&x| L.response(x)[(0, 0)]).collect())
        })
        .collect();
    figure(
        &dir,
        "loop_bode",
        &loops::bode_figure(&format!("{title}: loop transfers at the plant inputs, t = {t} s"), &curves, &w),
    )?;
    figure(
        &dir,
        "closed_loop_poles",
        &loops::pole_zero_figure(&format!("{title}: closed loop at t = {t} s"), &la.poles, &[], true),
    )?;
    eprintln!(
        "wrote ss.json, bode.svg/png, pole_zero.svg/png, margins.json, margins.md, loop_bode.svg/png, closed_loop_poles.svg/png to {}",
        dir.display()
    );
    Ok(())
}

fn write_open_loop(
    dir: &Path,
    title: &str,
    lin: &flexarm_dynamics::linear::NamedLinearisation,
    x: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
) -> Result<(), Failure> {
    let doc = loops::state_space_json(lin, x, v, tau);
    write(&dir.join("ss.json"), serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())? + "\n")?;
    let sys = loops::continuous(lin);
    let w = loops::grid_for(&sys);
    let curves = loops::pair_responses(&sys, &lin.inputs, &lin.outputs, &w);
    figure(dir, "bode", &loops::bode_figure(&format!("{title}: open loop"), &curves, &w))?;
    let zeros = sys.zeros().unwrap_or_default();
    figure(dir, "pole_zero", &loops::pole_zero_figure(&format!("{title}: open loop"), &sys.poles(), &zeros, false))?;
    Ok(())
}
