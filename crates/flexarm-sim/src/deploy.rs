//! A scenario's controller with its reference, for a host's own loop: the sample-`k` step of a
//! run without the simulator's plant (Python's `Scenario.controller()`, the C ABI of
//! `flexarm-ffi`, a real robot's real-time thread). The host writes the measurement of sample `k`
//! into [`Deployed::y`] and calls [`Deployed::step`]; the reference around `k` is the scenario's
//! (task path, and the joint path where the law reads one or the path is a joint move), the
//! same one [`crate::Case::run`] gives the law. Allocation-free after [`Deployed::new`].

use crate::{Reference, Scenario, SimError};
use flexarm_control::{Controller, Desired, JointDesired, Measurement};
use flexarm_model::Model;
use nalgebra::DVector;

/// The scenario's controller, its reference and the buffers of one step.
pub struct Deployed {
    ctl: Box<dyn Controller>,
    reference: Reference,
    /// The measurement the next [`Deployed::step`] reads (`wrench` has 6 entries where the
    /// scenario has a wrist sensor, else none).
    pub y: Measurement<f64>,
    pd: [DVector<f64>; 3],
    joint: JointDesired<f64>,
}

/// The number of samples of a scenario's reference: its path and hold, one per period, both ends.
pub fn reference_samples(sc: &Scenario) -> usize {
    ((sc.trajectory.duration + sc.hold_after) / sc.T).round() as usize + 1
}

/// The scenario's reference for a controller: with the joint path where the law reads one or the
/// path is a joint move, else the task path alone.
pub fn reference_for(model: &Model, sc: &Scenario, wants_joint: bool) -> Result<Reference, SimError> {
    let samples = reference_samples(sc);
    if wants_joint || sc.trajectory.is_joint_space() {
        Reference::resolve(model, &sc.trajectory, sc.T, samples, &sc.seed(model))
    } else {
        Ok(Reference::task_only(model, &sc.trajectory, sc.T, samples))
    }
}

/// The reference around sample `k` into `pd` (prev, now, next) and `joint`; whether it has a
/// joint part. `k` must be below `reference.samples()`.
pub fn desired_at(reference: &Reference, k: usize, pd: &mut [DVector<f64>; 3], joint: &mut JointDesired<f64>) -> bool {
    let ki = k as isize;
    pd[0].copy_from_slice(reference.pd(ki - 1));
    pd[1].copy_from_slice(reference.pd(ki));
    pd[2].copy_from_slice(reference.pd(ki + 1));
    reference.has_joint() && reference.joint_at(k, joint)
}

impl Deployed {
    /// The controller of `sc` built on `model` (the scenario's controller model), reset, with its
    /// reference.
    pub fn new(model: &Model, sc: &Scenario) -> Result<Deployed, SimError> {
        let mut ctl = crate::build_controller(model, sc)?;
        // The scenario's observer is part of the controller a host runs.
        if let Some(obs) = crate::observer::for_scenario(model, sc)? {
            ctl = Box::new(crate::observer::Observed::new(ctl, obs, &sc.torque_limits, sc.force_sensor.is_some()));
        }
        let reference = reference_for(model, sc, ctl.wants_joint_reference())?;
        let (n, m, dim) = (model.n(), model.m(), model.task_space().dim());
        let mut y = Measurement::zeros(n, m, dim);
        if sc.force_sensor.is_some() {
            y.wrench = DVector::zeros(6);
        }
        ctl.reset();
        Ok(Deployed {
            ctl,
            reference,
            y,
            pd: [DVector::zeros(dim), DVector::zeros(dim), DVector::zeros(dim)],
            joint: JointDesired::zeros(n),
        })
    }

    /// The parts: the controller and its reference.
    pub fn into_parts(self) -> (Box<dyn Controller>, Reference) {
        (self.ctl, self.reference)
    }

    /// The controller.
    pub fn controller(&self) -> &dyn Controller {
        self.ctl.as_ref()
    }

    /// The controller, mutable (to reset it).
    pub fn controller_mut(&mut self) -> &mut dyn Controller {
        self.ctl.as_mut()
    }

    /// Samples of the reference (`k = 0 .. samples`).
    pub fn samples(&self) -> usize {
        self.reference.samples()
    }

    /// The command of sample `k` from [`Deployed::y`] and the scenario's reference around `k`;
    /// `None` when `k` is beyond the reference. Allocation-free.
    pub fn step(&mut self, k: usize) -> Option<&DVector<f64>> {
        if k >= self.reference.samples() {
            return None;
        }
        let has_joint = desired_at(&self.reference, k, &mut self.pd, &mut self.joint);
        let d =
            Desired { next: &self.pd[2], now: &self.pd[1], prev: &self.pd[0], joint: has_joint.then_some(&self.joint) };
        Some(self.ctl.step(k, &self.y, &d))
    }
}
