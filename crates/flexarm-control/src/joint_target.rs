//! The joint-space quantities Fu's laws (§§5.3-5.6) share: the reference `q^d_k`, `q_dot^d_k`,
//! `q_ddot^d_k` and the measured rates `q_dot_k`.
//!
//! The reference is the driver's [`Desired::joint`] when it has one (its rates are then the
//! trajectory's analytic ones, or Fu's resolved (5.7-11), (5.7-14) for a task path), else `q^d` by
//! the shared warm-started inverse kinematics ([`IkReference`]) with central-difference rates.
//! The measured rate is the tachometer channel or the backward difference of `q` ([`Rates`]).

use crate::reference::IkReference;
use crate::{Desired, Measurement};
use flexarm_dynamics::{Data, IkOptions};
use flexarm_model::Model;
use flexarm_numeric::{Real, lit};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// Where a joint-space law's `q_dot` comes from (Fu §5.3.2: "measured by a tachometer or
/// approximated from the position data between two consecutive sampling periods").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Rates {
    /// The measured joint rates (the tachometer channel).
    #[default]
    Tachometer,
    /// `(q_k - q_(k-1)) / T`.
    Difference,
}

/// How [`JointTarget::load`] went.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Load {
    /// Everything as designed.
    Ok,
    /// Filled, but an IK solve failed and the reference was extrapolated: report a degraded step.
    Extrapolated,
    /// A non-finite `q` or rate: nothing was filled; hold the last output and report degraded.
    Refused,
}

/// The reference and rates of a sample, allocation-free after construction.
#[derive(Clone, Debug)]
pub struct JointTarget<T: Real> {
    reference: IkReference<T>,
    rates: Rates,
    Tp: T,
    started: bool,
    from_ik: bool,
    q_prev: DVector<T>,
    zeros_m: DVector<T>,
    /// `q^d_k`.
    pub q_d: DVector<T>,
    /// `q_dot^d_k`.
    pub qd_d: DVector<T>,
    /// `q_ddot^d_k`.
    pub qdd_d: DVector<T>,
    /// `q_dot_k`, measured or differenced.
    pub qd: DVector<T>,
}

impl<T: Real> JointTarget<T> {
    /// For `model` at period `T`; `ik_seed` chooses the branch when `q^d` is resolved here.
    pub fn new(model: &Model, T: f64, ik_seed: &[f64], rates: Rates) -> JointTarget<T> {
        let n = model.n();
        JointTarget {
            reference: IkReference::new(model, ik_seed, IkOptions::standard()),
            rates,
            Tp: lit(T),
            started: false,
            from_ik: false,
            q_prev: DVector::zeros(n),
            zeros_m: DVector::zeros(model.m()),
            q_d: DVector::zeros(n),
            qd_d: DVector::zeros(n),
            qdd_d: DVector::zeros(n),
            qd: DVector::zeros(n),
        }
    }

    /// Back to the state after construction.
    pub fn restart(&mut self) {
        self.started = false;
        self.reference.restart();
    }

    /// Fills the reference and the rates for this sample (see [`Load`]). Call
    /// [`JointTarget::finish`] after the law has used them.
    pub fn load(&mut self, model: &Model, data: &mut Data<T>, y: &Measurement<T>, d: &Desired<'_, T>) -> Load {
        let n = y.q.len();
        if y.q.iter().any(|v| !v.is_finite()) {
            return Load::Refused;
        }
        if self.rates == Rates::Tachometer && y.qdot.iter().any(|v| !v.is_finite()) {
            return Load::Refused;
        }
        if let Some(j) = d.joint
            && [&j.now, &j.qd, &j.qdd].iter().any(|v| v.iter().any(|x| !x.is_finite()))
        {
            return Load::Refused;
        }
        if !self.started {
            self.q_prev.copy_from(&y.q);
            self.started = true;
        }
        match self.rates {
            Rates::Tachometer => self.qd.copy_from(&y.qdot),
            Rates::Difference => {
                for i in 0..n {
                    self.qd[i] = (y.q[i] - self.q_prev[i]) / self.Tp;
                }
            }
        }
        let mut ok = true;
        self.from_ik = d.joint.is_none();
        match d.joint {
            Some(j) => {
                self.q_d.copy_from(&j.now);
                self.qd_d.copy_from(&j.qd);
                self.qdd_d.copy_from(&j.qdd);
            }
            None => {
                ok = self.reference.advance(model, data, d.next, d.now, &self.zeros_m, &y.q);
                let r = &self.reference;
                let (Tp, two) = (self.Tp, T::one() + T::one());
                for i in 0..n {
                    self.q_d[i] = r.now[i];
                    self.qd_d[i] = (r.next[i] - r.prev[i]) / (Tp + Tp);
                    self.qdd_d[i] = (r.next[i] - two * r.now[i] + r.prev[i]) / (Tp * Tp);
                }
            }
        }
        if ok { Load::Ok } else { Load::Extrapolated }
    }

    /// [`JointTarget::load`], with the outcome written into `report`: false when refused (the
    /// caller holds its last output).
    pub fn load_reporting(
        &mut self,
        model: &Model,
        data: &mut Data<T>,
        y: &Measurement<T>,
        d: &Desired<'_, T>,
        report: &mut crate::StepReport,
    ) -> bool {
        match self.load(model, data, y, d) {
            Load::Ok => true,
            Load::Extrapolated => {
                report.degraded = true;
                true
            }
            Load::Refused => {
                report.degraded = true;
                false
            }
        }
    }

    /// Moves the history on by one sample (after the law has used this sample's values).
    pub fn finish(&mut self, y: &Measurement<T>) {
        if self.from_ik {
            self.reference.shift();
        }
        self.q_prev.copy_from(&y.q);
    }
}

/// One Newton-Euler pass of the rigid design model at `(x, v)` with the accelerations `a`, plus
/// the model's joint damping `B q_dot`, into `tau` (n): the torque of every law written as
/// "accelerations into N-E" (5.3-69, 5.5-6, 5.6-20, 5.7-36). Allocation-free.
pub fn rnea_with_damping<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    x: &DVector<T>,
    v: &DVector<T>,
    a: &DVector<T>,
    damping: &DVector<T>,
    tau: &mut DVector<T>,
) {
    let t = flexarm_dynamics::rnea(model, data, x, v, a);
    for i in 0..tau.len() {
        tau[i] = t[i] + damping[i] * v[i];
    }
}
