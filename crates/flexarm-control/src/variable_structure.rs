//! Variable structure (sliding-mode) control, Fu, Gonzalez & Lee §5.5 (after Young 1978), on the
//! rigid design model.
//!
//! Switching surfaces `s_i = c_i e_i + v_i` (5.5-4) with `e = q - q^d` (5.5-2; the seed's `p` is
//! the joint position) and `v = q_dot` (the seed regulates, `v^d = 0`). The equivalent control of
//! (5.5-5)-(5.5-6) is `u_eq = h + c - D C v` (the `f` of (5.5-6) is the `f_2` of (5.4-5)); the
//! switching part (5.5-3) is written, as the seed leaves it open, with declared model-error bounds:
//! `u = u_eq - D K sat(s / phi)`, `K_i = rho_i + eta_i`, where `rho_i` bounds the design model's
//! error in joint acceleration and `eta_i` is the reaching margin, so that
//! `s_i s_dot_i <= -eta_i |s_i|` and the surface is reached within `|s_i(0)| / eta_i`. On the
//! surface, (5.5-7): `e_dot_i = -c_i e_i`. `phi = 0` is the pure sign (chattering); `phi > 0` a
//! boundary layer. Computed by one Newton-Euler pass with the accelerations
//! `-C v - K sat(s/phi)` (+ the model's joint damping).
//!
//! Tracking (`tracking: true`, an extension beyond the seed): `v = q_dot - q_dot^d` and the pass
//! adds `q_ddot^d`.

use crate::joint_target::{JointTarget, Rates, rnea_with_damping};
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision};
use crate::{Desired, Law, Measurement, StepReport};
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;
use flexarm_dynamics::Data;
use flexarm_model::Model;
use flexarm_numeric::{Real, lit};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// Settings of [`VariableStructure`]: per joint (n entries each).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariableStructureConfig {
    /// Surface slopes `c_i > 0` (1/s): the sliding-mode decay rate of (5.5-7).
    pub c: Vec<f64>,
    /// Declared bound `rho_i >= 0` on the design model's error in joint acceleration (rad/s^2).
    pub rho: Vec<f64>,
    /// Reaching margin `eta_i > 0` (rad/s^2).
    pub eta: Vec<f64>,
    /// Boundary-layer width `phi >= 0` of `sat(s/phi)` (rad/s); 0 is the sign function.
    #[serde(default)]
    pub phi: f64,
    /// Track the reference's rates (an extension) instead of regulating to its position.
    #[serde(default)]
    pub tracking: bool,
    /// Where `q_dot` comes from.
    #[serde(default, skip_serializing_if = "crate::is_default")]
    pub rates: Rates,
}

impl ControllerConfig for VariableStructureConfig {
    fn needs(&self) -> Needs {
        Needs { ik_seed: true, joint_reference: true, ..Needs::default() }
    }
    fn validate(&self, model: &Model, _: f64, _: &[f64]) -> Result<(), ControlError> {
        let n = model.n();
        spec::per_joint("controller.c", &self.c, n, |v| v > 0.0, "positive")?;
        spec::per_joint("controller.rho", &self.rho, n, |v| v >= 0.0, ">= 0")?;
        spec::per_joint("controller.eta", &self.eta, n, |v| v > 0.0, "positive")?;
        if !(self.phi >= 0.0 && self.phi.is_finite()) {
            return Err(spec::bad("controller.phi", format!("{} must be finite and >= 0", self.phi)));
        }
        Ok(())
    }
    fn build(&self, model: &Model, T: f64, seed: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| VariableStructure::<S>::new(model, self, T, seed)))
    }
}

/// Young's variable structure controller, generic over the scalar.
#[derive(Clone, Debug)]
pub struct VariableStructure<T: Real = f64> {
    model: Model,
    tracking: bool,
    data: Data<T>,
    target: JointTarget<T>,
    c: DVector<T>,
    k: DVector<T>,
    phi: T,
    damping: DVector<T>,
    report: StepReport,
    x: DVector<T>,
    v: DVector<T>,
    a: DVector<T>,
    s: Vec<f64>,
    tau: DVector<T>,
}

impl<T: Real> VariableStructure<T> {
    /// A controller for `model` at period `T`. Panics on `T <= 0` or wrong lengths (the registry
    /// checks them and names the field).
    #[track_caller]
    pub fn new(model: &Model, config: &VariableStructureConfig, T: f64, ik_seed: &[f64]) -> VariableStructure<T> {
        assert!(T > 0.0, "T must be positive");
        let (n, nv) = (model.n(), model.nv());
        for v in [&config.c, &config.rho, &config.eta] {
            assert_eq!(v.len(), n, "one entry per actual joint");
        }
        let vec = |v: &[f64]| DVector::from_iterator(n, v.iter().map(|&x| lit(x)));
        let k: Vec<f64> = config.rho.iter().zip(&config.eta).map(|(r, e)| r + e).collect();
        VariableStructure {
            model: model.clone(),
            tracking: config.tracking,
            data: Data::new(model),
            target: JointTarget::new(model, T, ik_seed, config.rates),
            c: vec(&config.c),
            k: vec(&k),
            phi: lit(config.phi),
            damping: vec(model.damping()),
            report: StepReport::default(),
            x: DVector::zeros(nv),
            v: DVector::zeros(nv),
            a: DVector::zeros(nv),
            s: alloc::vec![0.0; n],
            tau: DVector::zeros(n),
        }
    }
}

impl<T: Real> Law<T> for VariableStructure<T> {
    fn wants_joint_reference(&self) -> bool {
        true
    }
    fn reset(&mut self) {
        self.target.restart();
        self.report = StepReport::default();
        self.s.fill(0.0);
    }
    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        let n = self.model.n();
        self.report = StepReport::default();
        if !self.target.load_reporting(&self.model, &mut self.data, y, d, &mut self.report) {
            return &self.tau;
        }
        let t = &self.target;
        let one = T::one();
        for i in 0..n {
            let e = y.q[i] - t.q_d[i];
            let (ve, acc_d) = if self.tracking { (t.qd[i] - t.qd_d[i], t.qdd_d[i]) } else { (t.qd[i], T::zero()) };
            // (5.5-4)
            let s = self.c[i] * e + ve;
            self.s[i] = flexarm_numeric::to_f64(s);
            let sw = if self.phi > T::zero() {
                let r = s / self.phi;
                if r > one {
                    one
                } else if r < -one {
                    -one
                } else {
                    r
                }
            } else if s > T::zero() {
                one
            } else if s < T::zero() {
                -one
            } else {
                T::zero()
            };
            self.x[i] = y.q[i];
            self.v[i] = t.qd[i];
            // u = h + c - D (C v + K sat(s/phi)) (+ D q_ddot^d when tracking): (5.5-3), (5.5-6).
            self.a[i] = acc_d - self.c[i] * ve - self.k[i] * sw;
        }
        rnea_with_damping(&self.model, &mut self.data, &self.x, &self.v, &self.a, &self.damping, &mut self.tau);
        self.target.finish(y);
        &self.tau
    }
    fn report(&self) -> StepReport {
        self.report
    }
    fn diagnostic_names(&self) -> Vec<String> {
        (1..=self.model.n()).map(|i| format!("s_{i}")).collect()
    }
    /// The switching functions `s_i` of the last step (5.5-4).
    fn diagnostics(&self) -> &[f64] {
        &self.s
    }
}
