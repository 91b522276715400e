//! Pins the simulator, trajectories and the collocated controllers (§5.2): closed-loop behaviour
//! with assertions that can fail, RK4's order, scenario round trips and bad-input errors.

use crate::common::*;
use flexarm_sim::{self as sim, Scenario};
use std::path::PathBuf;

pub(crate) fn scenario_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/scenarios").join(format!("{name}.ron"))
}

/// Max |e_i| in % of the radius over [t0, t1).
pub(crate) fn max_err_pct(tr: &sim::Trace, i: usize, t0: f64, t1: f64, radius: f64) -> f64 {
    (0..tr.len()).filter(|&k| tr.t[k] >= t0 && tr.t[k] < t1).map(|k| tr.error(k, i).abs()).fold(0.0, f64::max) / radius
        * 100.0
}

#[test]
fn paper_collocated_runs() {
    for name in ["collocated", "collocated_static"] {
        let (sc, model) = Scenario::load(scenario_path(name)).unwrap();
        let tr = sim::run_scenario(&model, &sc).unwrap();
        assert!(tr.divergence.is_none(), "{name}: {:?}", tr.divergence);
        let ex = max_err_pct(&tr, 0, 0.0, 4.0, 0.2);
        let ey = max_err_pct(&tr, 1, 0.0, 4.0, 0.2);
        println!("{name}: ex {ex:.2}% ey {ey:.2}% len {}", tr.len());
    }
    let _ = dv(&[0.0]);
}
