//! How every controller runs in f64, f32 or the counting scalar through the same code: a control
//! law is written once against [`Law`] in its own scalar `T`; [`InScalar`] rounds the simulator's
//! f64 measurement and reference into `T` ([`Boundary`]) and widens the torque back.

use crate::{Desired, JointDesired, Law, Measurement, Real, StepReport};
use alloc::string::String;
use alloc::vec::Vec;
use flexarm_numeric::lit;
use nalgebra::DVector;

/// The simulator's f64 measurement and reference rounded to a controller's scalar `T`, and its
/// torque widened back: how every controller runs in f64, f32 or the counting scalar through the
/// same code. Allocation-free after construction.
#[derive(Clone, Debug)]
pub struct Boundary<T: Real> {
    /// The measurement in `T`.
    pub y: Measurement<T>,
    /// `p^d_(k+1)`, `p^d_k`, `p^d_(k-1)` in `T`.
    pub pd: [DVector<T>; 3],
    /// The joint reference in `T` (valid when [`Boundary::has_joint`]).
    pub joint: JointDesired<T>,
    /// Whether the last [`Boundary::load`] carried a joint reference.
    pub has_joint: bool,
    /// The torque in f64.
    pub tau: DVector<f64>,
}

fn copy_in<T: Real>(src: &DVector<f64>, dst: &mut DVector<T>) {
    // In f64 the rounding is a copy: one slice copy instead of a generic conversion per entry.
    if let Some(d64) = (dst as &mut dyn core::any::Any).downcast_mut::<DVector<f64>>() {
        let k = d64.len().min(src.len());
        d64.as_mut_slice()[..k].copy_from_slice(&src.as_slice()[..k]);
        return;
    }
    for (d, s) in dst.iter_mut().zip(src.iter()) {
        *d = lit(*s);
    }
}

impl<T: Real> Boundary<T> {
    /// Buffers for `n` actual and `m` fictitious joints and a task of dimension `dim`.
    pub fn new(n: usize, m: usize, dim: usize) -> Boundary<T> {
        let mut y = Measurement::zeros(n, m, dim);
        y.wrench = DVector::zeros(6);
        Boundary {
            y,
            pd: [DVector::zeros(dim), DVector::zeros(dim), DVector::zeros(dim)],
            joint: JointDesired::zeros(n),
            has_joint: false,
            tau: DVector::zeros(n),
        }
    }

    /// Whether `y` and `d` have the sizes these buffers were made for: `q`, `delta`, `p` and the
    /// three end points exactly; the rates `qdot` with `n` entries or none (a driver without
    /// tachometers); a joint reference, if any, with `n` entries in each part.
    pub fn fits(&self, y: &Measurement<f64>, d: &Desired<'_, f64>) -> bool {
        let n = self.y.q.len();
        let dim = self.y.p.len();
        let joint_ok = d.joint.is_none_or(|j| [&j.next, &j.now, &j.prev, &j.qd, &j.qdd].iter().all(|v| v.len() == n));
        y.q.len() == n
            && y.delta.len() == self.y.delta.len()
            && y.p.len() == dim
            && (y.qdot.len() == n || y.qdot.is_empty())
            && [d.next, d.now, d.prev].iter().all(|v| v.len() == dim)
            && joint_ok
    }

    /// Rounds `y` and `d` into `T`. Missing rates (an empty `qdot`) arrive as NaN, so that a law
    /// that reads them reports a degraded step and one that does not is unaffected.
    pub fn load(&mut self, y: &Measurement<f64>, d: &Desired<'_, f64>) {
        copy_in(&y.q, &mut self.y.q);
        copy_in(&y.delta, &mut self.y.delta);
        copy_in(&y.p, &mut self.y.p);
        if y.qdot.is_empty() {
            self.y.qdot.fill(lit(f64::NAN));
        } else {
            copy_in(&y.qdot, &mut self.y.qdot);
        }
        if y.wrench.len() == 6 {
            copy_in(&y.wrench, &mut self.y.wrench);
        } else {
            self.y.wrench.fill(T::zero());
        }
        copy_in(d.next, &mut self.pd[0]);
        copy_in(d.now, &mut self.pd[1]);
        copy_in(d.prev, &mut self.pd[2]);
        self.has_joint = d.joint.is_some();
        if let Some(j) = d.joint {
            copy_in(&j.next, &mut self.joint.next);
            copy_in(&j.now, &mut self.joint.now);
            copy_in(&j.prev, &mut self.joint.prev);
            copy_in(&j.qd, &mut self.joint.qd);
            copy_in(&j.qdd, &mut self.joint.qdd);
        }
    }

    /// The reference in `T`, as loaded.
    pub fn desired(&self) -> Desired<'_, T> {
        Desired {
            next: &self.pd[0],
            now: &self.pd[1],
            prev: &self.pd[2],
            joint: if self.has_joint { Some(&self.joint) } else { None },
        }
    }

    /// Widens a torque in `T` to f64 (a value that does not convert becomes NaN, which the simulator
    /// reports as divergence).
    pub fn store(&mut self, tau: &DVector<T>) -> &DVector<f64> {
        if let Some(t64) = (tau as &dyn core::any::Any).downcast_ref::<DVector<f64>>() {
            let k = self.tau.len().min(t64.len());
            self.tau.as_mut_slice()[..k].copy_from_slice(&t64.as_slice()[..k]);
            return &self.tau;
        }
        for (d, s) in self.tau.iter_mut().zip(tau.iter()) {
            *d = flexarm_numeric::to_f64(*s);
        }
        &self.tau
    }
}

/// A [`Law`] in scalar `T` behind the f64 [`crate::Controller`] interface.
#[derive(Clone, Debug)]
pub struct InScalar<T: Real, L> {
    law: L,
    io: Boundary<T>,
    refused: bool,
}

impl<T: Real, L: Law<T>> InScalar<T, L> {
    /// Wraps `law` for `n` actual and `m` fictitious joints and a task of dimension `dim`.
    pub fn new(law: L, n: usize, m: usize, dim: usize) -> InScalar<T, L> {
        InScalar { law, io: Boundary::new(n, m, dim), refused: false }
    }
    /// The law.
    pub fn law(&self) -> &L {
        &self.law
    }
    /// The law, mutably.
    pub fn law_mut(&mut self) -> &mut L {
        &mut self.law
    }
}

impl<T: Real, L: Law<T>> Law<f64> for InScalar<T, L> {
    fn command(&self) -> crate::Command {
        self.law.command()
    }
    fn needs_force_sensor(&self) -> bool {
        self.law.needs_force_sensor()
    }
    fn needs_environment(&self) -> bool {
        self.law.needs_environment()
    }
    fn reset(&mut self) {
        self.law.reset();
    }
    fn freeze_adaptation(&mut self, frozen: bool) {
        self.law.freeze_adaptation(frozen);
    }
    fn wants_joint_reference(&self) -> bool {
        self.law.wants_joint_reference()
    }
    /// A measurement or reference of the wrong size is refused: the last output is held and the
    /// step reported degraded (never a panic, never a silently truncated copy).
    fn step(&mut self, k: usize, y: &Measurement<f64>, d: &Desired<'_, f64>) -> &DVector<f64> {
        self.refused = !self.io.fits(y, d);
        if self.refused {
            return &self.io.tau;
        }
        // In f64 the boundary is the identity: the law reads the caller's measurement and reference
        // and its torque is returned as it is, without the copies (rates present; the wrench as
        // given, six values or none, as `Measurement::wrench` promises a law).
        if core::any::TypeId::of::<T>() == core::any::TypeId::of::<f64>()
            && y.qdot.len() == y.q.len()
            && (y.wrench.is_empty() || y.wrench.len() == 6)
        {
            let same = "T is f64";
            fn as_t<T: Real>(v: &DVector<f64>) -> &DVector<T> {
                (v as &dyn core::any::Any).downcast_ref().expect("T is f64")
            }
            let any = as_t::<T>;
            let joint = d.joint.map(|j| (j as &dyn core::any::Any).downcast_ref::<JointDesired<T>>().expect(same));
            let d_t = Desired { next: any(d.next), now: any(d.now), prev: any(d.prev), joint };
            let y_t: &Measurement<T> = (y as &dyn core::any::Any).downcast_ref().expect(same);
            let out = self.law.step(k, y_t, &d_t);
            return (out as &dyn core::any::Any).downcast_ref::<DVector<f64>>().expect(same);
        }
        self.io.load(y, d);
        let out = self.law.step(k, &self.io.y, &self.io.desired());
        self.io.store(out)
    }
    fn report(&self) -> StepReport {
        let mut r = self.law.report();
        r.degraded |= self.refused;
        r
    }
    fn diagnostic_names(&self) -> Vec<String> {
        self.law.diagnostic_names()
    }
    fn diagnostics(&self) -> &[f64] {
        self.law.diagnostics()
    }
}
