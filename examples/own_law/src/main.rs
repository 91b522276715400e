//! A control law written outside flexarm's crates and run through flexarm's simulator, with no
//! edit to any flexarm crate: a joint PD with gravity feedforward,
//! `tau = g(q) + K_p (q^d - q) + K_v (q_dot^d - q_dot)`, on a shipped scenario's plant, sensors
//! and reference.
//!
//! What it takes (docs/ARCHITECTURE.md, "A law outside flexarm"): implement
//! [`flexarm_control::Law`] for the law in its own scalar, put it behind the f64 interface with
//! [`InScalar`] (the rounding of measurements into the scalar and of the torque back), give it a
//! name and the scenario's period with [`Built`], and run it with [`flexarm_sim::run`].
//!
//! `cargo run -p flexarm-example-own-law` prints the run's metrics; `cargo test` checks them.

#![allow(clippy::print_stdout)] // An example prints its result.

use flexarm_control::scalar::InScalar;
use flexarm_control::{Built, Desired, Law, Measurement, StepReport};
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::Model;
use flexarm_numeric::{Real, lit};
use flexarm_sim::{Case, RunMetrics, Scenario, SimError, Trace};
use nalgebra::DVector;

/// Joint PD with gravity feedforward, generic over the scalar.
struct PdGravity<T: Real> {
    model: Model,
    data: Data<T>,
    kp: T,
    kv: T,
    x: DVector<T>,
    tau: DVector<T>,
    report: StepReport,
}

impl<T: Real> PdGravity<T> {
    fn new(model: &Model, kp: f64, kv: f64) -> PdGravity<T> {
        PdGravity {
            model: model.clone(),
            data: Data::new(model),
            kp: lit(kp),
            kv: lit(kv),
            x: DVector::zeros(model.nv()),
            tau: DVector::zeros(model.n()),
            report: StepReport::default(),
        }
    }
}

impl<T: Real> Law<T> for PdGravity<T> {
    fn reset(&mut self) {
        self.report = StepReport::default();
    }
    /// The simulator resolves the joint reference of the task path at load for a law that reads it.
    fn wants_joint_reference(&self) -> bool {
        true
    }
    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        let n = self.model.n();
        let Some(j) = d.joint else {
            self.report.degraded = true;
            return &self.tau;
        };
        self.x.rows_mut(0, n).copy_from(&y.q);
        let g = dy::gravity(&self.model, &mut self.data, &self.x);
        for i in 0..n {
            self.tau[i] = g[i] + self.kp * (j.now[i] - y.q[i]) + self.kv * (j.qd[i] - y.qdot[i]);
        }
        &self.tau
    }
    fn report(&self) -> StepReport {
        self.report
    }
}

/// A shipped scenario (its plant, sensors and reference; its own controller is not used).
fn scenario(name: &str) -> Result<(Scenario, Model), SimError> {
    let path = format!("{}/../../models/scenarios/{name}.ron", env!("CARGO_MANIFEST_DIR"));
    let (sc, model, _) = Case::load(path)?.into_parts();
    Ok((sc, model))
}

/// Runs the law with gains `kp`, `kv` in the scalar `T` on the scenario's plant.
fn run<T: Real + 'static>(sc: &Scenario, model: &Model, kp: f64, kv: f64) -> Result<Trace, SimError> {
    let law = InScalar::<T, _>::new(PdGravity::<T>::new(model, kp, kv), model.n(), model.m(), model.task_space().dim());
    let mut controller = Built::new(law, "pd_gravity", sc.T);
    flexarm_sim::run(model, sc, &mut controller)
}

fn main() -> Result<(), SimError> {
    let (sc, model) = scenario("puma560_3j_computed_torque")?;
    for (label, kp, kv) in [("pd_gravity", 400.0, 40.0), ("gravity only", 0.0, 0.0)] {
        let tr = run::<f64>(&sc, &model, kp, kv)?;
        let m = RunMetrics::of(&tr, &sc.trajectory, model.task_space());
        println!(
            "{label:>12} on {}: max joint error {:.3e} rad, max end-point error {:.3e} m, diverged: {}",
            sc.name, m.max_joint_err_rad, m.max_pos_err_m, m.diverged
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_law_tracks_and_its_gains_matter() {
        let (sc, model) = scenario("puma560_3j_computed_torque").unwrap();
        let tr = run::<f64>(&sc, &model, 400.0, 40.0).unwrap();
        assert_eq!(tr.controller, "pd_gravity");
        assert_eq!(tr.len(), sc.samples(), "the run goes to the end");
        let pd = RunMetrics::of(&tr, &sc.trajectory, model.task_space());
        assert!(!pd.diverged);
        // Without the feedback the arm does not follow the move (gravity is held, the move is not).
        let open = RunMetrics::of(&run::<f64>(&sc, &model, 0.0, 0.0).unwrap(), &sc.trajectory, model.task_space());
        assert!(
            pd.max_joint_err_rad < 0.1 * open.max_joint_err_rad,
            "{} vs {}",
            pd.max_joint_err_rad,
            open.max_joint_err_rad
        );
        // The same law in f32 follows the f64 run to f32 rounding.
        let t32 = run::<f32>(&sc, &model, 400.0, 40.0).unwrap();
        let d = tr.x.iter().zip(&t32.x).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(d < 1e-3, "f32 departs by {d}");
    }

    /// On both rigid PUMA plants PD with gravity feedforward settles on the final pose.
    #[test]
    fn the_law_settles_on_every_rigid_plant() {
        for name in ["puma560_3j_computed_torque", "puma560_computed_torque"] {
            let (sc, model) = scenario(name).unwrap();
            let tr = run::<f64>(&sc, &model, 400.0, 40.0).unwrap();
            let last = tr.len() - 1;
            let e = (0..model.n()).map(|i| tr.joint_error(last, i).unwrap().abs()).fold(0.0, f64::max);
            assert!(e < 5e-3, "{name}: PD + gravity settles on the final pose, error {e} rad");
        }
    }
}
