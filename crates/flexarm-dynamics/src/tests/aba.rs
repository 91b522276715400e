//! The articulated-body algorithm against CRBA + Cholesky on every shipped model, generated
//! spatial chains with fictitious joints, a chain with a prismatic joint, beams of up to 64 segments and the ROS-style tree,
//! (its allocation-freedom is checked in the integration crate, which has the counting allocator).

use crate::{self as dy, Data};
use flexarm_model::fixtures::*;
use flexarm_model::{Model, beam::BeamRule, generate, sample};
use nalgebra::DVector;

/// The largest relative difference, and the condition number of the mass matrix at the last state.
fn agree(name: &str, model: &Model, states: u64) -> (f64, f64) {
    let (n, nv) = (model.n(), model.nv());
    let mut d = Data::<f64>::new(model);
    let mut worst: f64 = 0.0;
    let mut cond: f64 = 1.0;
    // Deflections of a few degrees per fictitious joint (a beam curled by 1 rad per segment is
    // no state of a beam; its mass matrix is then ill-conditioned and both algorithms lose digits).
    let scale = DVector::from_fn(nv, |i, _| if i < n { 1.0 } else { 0.05 });
    for seed in 0..states {
        let x = pseudo_random(seed, nv, 1.0).component_mul(&scale);
        let v = pseudo_random(seed + 40, nv, 1.5);
        let u = pseudo_random(seed + 80, n, 20.0);
        let crba = dy::forward_dynamics(model, &mut d, &x, &v, &u).clone();
        let sv = d.A.clone().singular_values();
        cond = cond.max(sv.max() / sv.min());
        let aba = dy::aba(model, &mut d, &x, &v, &u).clone();
        worst = worst.max((&aba - &crba).amax() / (1.0 + crba.amax()));
    }
    println!("{name}: nv = {nv}, cond(M) {cond:.1e}, ABA vs CRBA + Cholesky max rel. diff {worst:.1e}");
    (worst, cond)
}

#[test]
fn aba_equals_crba_and_cholesky_everywhere() {
    let mut models: Vec<(String, Model)> = ["bodur_sezer_2link", "planar_3r", "puma560", "puma560_3j", "puma560_flex"]
        .iter()
        .map(|n| {
            let (ron, urdf) = sample::shipped_text(n).unwrap();
            (
                n.to_string(),
                Model::from_strs(ron, urdf, flexarm_model::Sources { ron: "s.ron", urdf: "s.urdf" }).unwrap(),
            )
        })
        .collect();
    for (n, m) in [(2, 1), (3, 3), (6, 6), (6, 0)] {
        models.push((format!("spatial_chain({n}, {m})"), generate::spatial_chain(n, m).unwrap()));
    }
    // Revolute, prismatic and fictitious joints with tilted axes and rotated inertial frames.
    models.push(("spatial_rpr".into(), spatial_rpr()));
    for N in [4usize, 16, 64] {
        models.push((
            format!("beam_on_hub({N})"),
            generate::beam_on_hub(N, BeamRule::Hencky, 2.0, 3.0, 1.5, 0.1, 0.0).unwrap(),
        ));
    }
    for (name, m) in &models {
        // Two backward-stable solutions of M xdd = f differ by up to about cond(M) eps.
        let (w, cond) = agree(name, m, 6);
        assert!(w < 1e-12 || w < 10.0 * cond * f64::EPSILON, "{name}: {w:e} (cond {cond:e})");
    }
}
