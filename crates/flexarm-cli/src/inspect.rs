//! `flexarm inspect`: what the loader made of a model description.

use crate::Failure;
use flexarm_dynamics::statics::static_deflection;
use flexarm_model::{CoordIdx, CoordKind, Model};
use flexarm_timescale::modes::{Joints, modes};
use nalgebra::SymmetricEigen;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

pub fn inspect(path: &Path, json_out: bool, pose: Option<&[f64]>) -> Result<(), Failure> {
    let model = Model::from_file(path).map_err(|e| e.to_string())?;
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let desc = flexarm_model::parse_description(&text, &path.display().to_string()).map_err(|e| e.to_string())?;
    let (n, m) = (model.n(), model.m());
    let names = flexarm_report::coordinate_names(&model);
    let q: Vec<f64> = match pose {
        None => vec![0.0; n],
        Some(p) if p.len() == n && p.iter().all(|v| v.is_finite()) => p.to_vec(),
        Some(p) if p.len() != n => {
            return Err(Failure::Input(format!(
                "--pose has {} values; the model has n = {n} actual joints ({})",
                p.len(),
                names[..n].join(", ")
            )));
        }
        Some(_) => return Err(Failure::Input("--pose: every value must be finite".into())),
    };
    let st = static_deflection(&model, &q);
    let locked = modes(&model, &st.x, Joints::Locked);
    let free = modes(&model, &st.x, Joints::Free);
    // Per-body inertia checks (what the loader checked, and what the exemptions let through).
    let exempt: Vec<&String> = desc.unchecked_inertia_links.iter().chain(&desc.massless_links).collect();
    let bodies: Vec<Value> = model
        .bodies()
        .iter()
        .map(|b| {
            let e = SymmetricEigen::new(b.inertia_com).eigenvalues;
            let mut p = [e[0], e[1], e[2]];
            p.sort_by(f64::total_cmp);
            let tol = 1e-12 * p[2].abs().max(1e-300);
            let triangle = p[0] + p[1] >= p[2] - tol;
            let positive = p[0] > -tol;
            json!({"joint": b.joint, "link": b.link, "mass_kg": b.mass, "com_m": [b.com.x, b.com.y, b.com.z],
                "principal_moments_kgm2": p, "positive_semidefinite": positive, "triangle_inequality": triangle,
                "exempted": exempt.iter().any(|l| **l == b.link)})
        })
        .collect();
    let coords: Vec<Value> = (0..n + m)
        .map(|c| {
            let b = &model.bodies()[model.coords().body_of(CoordIdx(c)).0];
            let kind = model.coords().kind(CoordIdx(c));
            let mut v = json!({"index": c, "joint": b.joint, "link": b.link,
                "kind": if kind == CoordKind::Actual { "actual" } else { "fictitious" },
                "type": format!("{:?}", b.kind)});
            if kind == CoordKind::Actual {
                v["armature"] = json!(model.armature()[c]);
                v["damping"] = json!(model.damping()[c]);
            } else {
                v["K_s"] = json!(model.stiffness()[c - n]);
                v["K_d"] = json!(model.spring_damping()[c - n]);
            }
            v
        })
        .collect();
    let hz = |md: &Option<flexarm_timescale::modes::Modes>| md.as_ref().map_or(Vec::new(), |md| md.hz.clone());
    if json_out {
        let ep = model.end_point();
        let out = json!({
            "name": model.name(), "file": path.display().to_string(), "n": n, "m": m,
            "coordinates": coords, "bodies": bodies,
            "end_point": {"body": ep.body.0, "link": model.bodies()[ep.body.0].link, "offset_m": [ep.offset.x, ep.offset.y, ep.offset.z]},
            "task_space": format!("{:?}", model.task_space()),
            "gravity": [model.gravity().x, model.gravity().y, model.gravity().z],
            "total_mass_kg": model.total_mass(),
            "folded": model.folded().iter().map(|f| json!({"link": f.link, "onto": f.onto, "mass_kg": f.mass, "side_branch": f.side_branch, "behind_lock": f.behind_lock})).collect::<Vec<_>>(),
            "locked": model.locked().iter().map(|l| json!({"joint": l.joint, "position": l.position, "on_chain": l.on_chain})).collect::<Vec<_>>(),
            "beams": model.beams().iter().map(|b| json!({"link": b.link, "segments": b.segments, "length_m": b.length, "rho_A": b.rho_A, "EI": b.EI, "rule": format!("{:?}", b.rule), "k_root": b.k_root, "k_inner": b.k_inner})).collect::<Vec<_>>(),
            "unchecked_inertia_links": desc.unchecked_inertia_links, "massless_links": desc.massless_links,
            "pose_q": q,
            "static_deflection": {"delta": st.x.as_slice()[n..].to_vec(), "end_point_displacement_m": st.end_displacement,
                "newton_iterations": st.iterations, "residual": st.residual},
            "modes_hz": {"joints_locked": hz(&locked), "joints_free": hz(&free)},
            "summary": model.summary(),
        });
        println!("{}", serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?);
        return Ok(());
    }
    let mut s = model.summary();
    let _ = writeln!(s, "\ninertia checks (mass >= 0, tensor positive semi-definite, triangle inequality):");
    for b in &bodies {
        let ok = b["positive_semidefinite"].as_bool() == Some(true) && b["triangle_inequality"].as_bool() == Some(true);
        let p = &b["principal_moments_kgm2"];
        let _ = writeln!(
            s,
            "  {:<24} principal moments ({:.4e}, {:.4e}, {:.4e}) kg m^2: {}",
            b["link"].as_str().unwrap_or(""),
            p[0].as_f64().unwrap_or(f64::NAN),
            p[1].as_f64().unwrap_or(f64::NAN),
            p[2].as_f64().unwrap_or(f64::NAN),
            match (ok, b["exempted"].as_bool() == Some(true)) {
                (true, false) => "passed",
                (true, true) => "passed (exempted in the description all the same)",
                (false, _) => "FAILS, loaded because it is exempted (unchecked_inertia_links / massless_links)",
            }
        );
    }
    let _ = writeln!(s, "\nat q = {:?} (rad or m), actual joints held:", q);
    if m == 0 {
        let _ = writeln!(s, "  rigid arm: no fictitious joints, no static deflection, no flexible modes");
    } else {
        let _ = writeln!(
            s,
            "  static deflection under gravity (K_s delta + g_delta = 0, {} Newton steps, residual {:.1e}):",
            st.iterations, st.residual
        );
        for j in 0..m {
            let _ = writeln!(s, "    {:<24} delta = {:+.6e}", names[n + j], st.x[n + j]);
        }
        let _ = writeln!(s, "  end point moved {:.6e} m from the rigid arm's", st.end_displacement);
        let list = |v: &[f64]| v.iter().take(5).map(|f| format!("{f:.3}")).collect::<Vec<_>>().join(", ");
        match (&locked, &free) {
            (Some(l), Some(f)) => {
                let _ = writeln!(
                    s,
                    "  lowest flexible mode {:.3} Hz with the joints locked, {:.3} Hz free",
                    l.hz[0], f.hz[0]
                );
                let _ = writeln!(s, "  modes (Hz), joints locked: {}{}", list(&l.hz), if m > 5 { ", ..." } else { "" });
                let _ = writeln!(s, "  modes (Hz), joints free:   {}{}", list(&f.hz), if m > 5 { ", ..." } else { "" });
            }
            _ => {
                let _ = writeln!(s, "  modes: the mass matrix is not positive definite at this pose");
            }
        }
    }
    print!("{s}");
    Ok(())
}
