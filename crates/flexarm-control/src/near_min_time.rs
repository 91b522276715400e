//! Near-minimum-time control, Fu, Gonzalez & Lee §5.4 (after Kahn & Roth 1971), on the rigid
//! design model.
//!
//! Linearised at the target `q_f` with `xi = q - q_f` (5.4-12): `D(q_f) xi_ddot = u - g(q_f)`
//! (velocity products and the gravity gradient dropped). With `v = u + c` (5.4-13) this is
//! `D(q_f) xi_ddot = v` only for `c = -g(q_f)`, and then the bounds (5.4-16),
//! `v_i^(+/-) = +/-u_max,i + c_i`, are those of `|u_i| <= u_max,i` (5.4-6): the seed's "c contains the
//! steady-state torques due to gravity" holds with that sign. The change of variables
//! `zeta = D(q_f) xi` decouples it into double integrators `zeta_ddot_i = v_i` (5.4-15), each driven
//! bang-bang to the origin on its switching curve.
//!
//! Sampled switching: the law holds `v` over a period `T`; in the period where the state would
//! cross the switching curve it applies the one value in `[v^-, v^+]` that lands it on the curve
//! (a closed-form root), so on the linear model the move takes `t* = sqrt(2 d (1/v^+ + 1/|v^-|))`
//! to within a sample. Terminal zone: once `|zeta_i| <= B_i T^2` and `|zeta_dot_i| <= B_i T`
//! (`B_i = min(v^+_i, |v^-_i|)`: less than one sample of braking left), coordinate `i` switches for
//! good to the linear law `v_i = -w^2 zeta_i - 2 w zeta_dot_i` with `w T = 0.4`, whose demand at
//! the zone's edge, `(0.16 + 0.8) B_i`, stays within the bound.

use crate::joint_target::Rates;
use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision};
use crate::{Desired, Law, Measurement, StepReport};
use alloc::vec::Vec;
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::Model;
use flexarm_numeric::{Real, lit};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Settings of [`NearMinTime`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NearMinTimeConfig {
    /// The target pose `q_f` (n).
    pub target: Vec<f64>,
    /// Torque bounds `u_max,i > 0` (n), with `|g_i(q_f)| < u_max,i`.
    pub u_max: Vec<f64>,
    /// Where `q_dot` comes from.
    #[serde(default, skip_serializing_if = "crate::is_default")]
    pub rates: Rates,
}

impl ControllerConfig for NearMinTimeConfig {
    fn needs(&self) -> Needs {
        Needs::default()
    }
    fn validate(&self, model: &Model, _: f64, _: &[f64]) -> Result<(), ControlError> {
        let n = model.n();
        spec::per_joint("controller.target", &self.target, n, |_| true, "finite")?;
        spec::per_joint("controller.u_max", &self.u_max, n, |v| v > 0.0, "positive")?;
        let (_, g) = NearMinTime::<f64>::linearisation(model, &self.target);
        if let Some(i) = (0..n).find(|&i| g[i].abs() >= self.u_max[i]) {
            return Err(spec::bad(
                "controller.u_max",
                alloc::format!(
                    "joint {i}: |c_i| = |g_i(q_f)| = {:.4} N m is not below u_max = {} N m: the arm cannot hold the target (5.4-16)",
                    g[i].abs(),
                    self.u_max[i]
                ),
            ));
        }
        Ok(())
    }
    fn build(&self, model: &Model, T: f64, _: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| NearMinTime::<S>::new(model, self, T)))
    }
}

/// `w T` of the terminal linear law.
pub const TERMINAL_WT: f64 = 0.4;

/// The bang-bang value for the double integrator `z_ddot = v`, `v in [vm, vp]` (`vm < 0 < vp`),
/// held over `T`: `vp` or `vm` off the switching curve, and in the period that would cross it the
/// value that lands the state on it. The curve: `z + z_dot |z_dot| / (2 B) = 0`, `B = |vm|` for
/// `z_dot >= 0`, `vp` for `z_dot < 0`.
pub fn bang_bang<T: Real>(z: T, zd: T, vp: T, vm: T, Tp: T) -> T {
    let sigma = |z: T, zd: T| {
        let b = if zd >= T::zero() { -vm } else { vp };
        z + zd * zd.abs() / (b + b)
    };
    let half = lit::<T>(0.5);
    // Mirror so that the push is positive: sigma < 0 means "accelerate with vp".
    let s0 = sigma(z, zd);
    let (z, zd, vp, vm, sign) =
        if s0 <= T::zero() { (z, zd, vp, vm, T::one()) } else { (-z, -zd, -vm, -vp, -T::one()) };
    let sigma_m = |z: T, zd: T| {
        let b = if zd >= T::zero() { -vm } else { vp };
        z + zd * zd.abs() / (b + b)
    };
    let (z1, zd1) = (z + zd * Tp + half * vp * Tp * Tp, zd + vp * Tp);
    if sigma_m(z1, zd1) <= T::zero() {
        return sign * vp;
    }
    // Crossing in this period: land on the braking branch (z_dot' = w >= 0, B = |vm|):
    // z + T (z_dot + w)/2 + w^2 / (2B) = 0, i.e. w^2 + B T w + B (2 z + T z_dot) = 0.
    let b = -vm;
    let disc = b * b * Tp * Tp - lit::<T>(4.0) * b * (z + z + Tp * zd);
    let v = if disc >= T::zero() {
        let w = half * (-b * Tp + disc.sqrt());
        (w - zd) / Tp
    } else {
        vm
    };
    let v = if v > vp {
        vp
    } else if v < vm {
        vm
    } else {
        v
    };
    sign * v
}

/// Kahn & Roth's near-minimum-time controller, generic over the scalar.
#[derive(Clone, Debug)]
pub struct NearMinTime<T: Real = f64> {
    model: Model,
    rates: Rates,
    started: bool,
    q_prev: DVector<T>,
    Tp: T,
    q_f: DVector<T>,
    D_f: DMatrix<T>,
    g_f: DVector<T>,
    v_plus: DVector<T>,
    v_minus: DVector<T>,
    latched: Vec<bool>,
    wt: T,
    report: StepReport,
    xi: DVector<T>,
    xid: DVector<T>,
    zeta: DVector<T>,
    zetad: DVector<T>,
    tau: DVector<T>,
    phase: Vec<f64>,
}

impl<T: Real> NearMinTime<T> {
    /// A controller for `model` at period `T`, linearised at `config.target`. Panics on `T <= 0`
    /// or wrong lengths (the registry checks them and `|g_i(q_f)| < u_max,i`, naming the field).
    #[track_caller]
    pub fn new(model: &Model, config: &NearMinTimeConfig, T: f64) -> NearMinTime<T> {
        assert!(T > 0.0, "T must be positive");
        let n = model.n();
        assert_eq!(config.target.len(), n);
        assert_eq!(config.u_max.len(), n);
        let (D, g) = Self::linearisation(model, &config.target);
        let vec = |v: &[f64]| DVector::from_iterator(n, v.iter().map(|&x| lit(x)));
        // (5.4-16) with c = -g(q_f).
        let vp: Vec<f64> = (0..n).map(|i| config.u_max[i] - g[i]).collect();
        let vm: Vec<f64> = (0..n).map(|i| -config.u_max[i] - g[i]).collect();
        NearMinTime {
            model: model.clone(),
            rates: config.rates,
            started: false,
            q_prev: DVector::zeros(n),
            Tp: lit(T),
            q_f: vec(&config.target),
            D_f: DMatrix::from_iterator(n, n, D.iter().map(|&x| lit(x))),
            g_f: vec(g.as_slice()),
            v_plus: vec(&vp),
            v_minus: vec(&vm),
            latched: alloc::vec![false; n],
            wt: lit(TERMINAL_WT / T),
            report: StepReport::default(),
            xi: DVector::zeros(n),
            xid: DVector::zeros(n),
            zeta: DVector::zeros(n),
            zetad: DVector::zeros(n),
            tau: DVector::zeros(n),
            phase: alloc::vec![0.0; n],
        }
    }

    /// `D(q_f)` (n x n, rigid, with armature) and `g(q_f)` of the design model.
    pub fn linearisation(model: &Model, q_f: &[f64]) -> (DMatrix<f64>, DVector<f64>) {
        let (n, nv) = (model.n(), model.nv());
        let mut data = Data::<f64>::new(model);
        let mut x = DVector::zeros(nv);
        x.rows_mut(0, n).copy_from_slice(q_f);
        let D = dy::inertia(model, &mut data, &x).view((0, 0), (n, n)).clone_owned();
        let g = dy::gravity(model, &mut data, &x).rows(0, n).clone_owned();
        (D, g)
    }

    /// The decoupled bounds `(v^+, v^-)` of (5.4-16).
    pub fn bounds(&self) -> (&DVector<T>, &DVector<T>) {
        (&self.v_plus, &self.v_minus)
    }
}

impl<T: Real> Law<T> for NearMinTime<T> {
    fn reset(&mut self) {
        self.started = false;
        self.latched.fill(false);
        self.phase.fill(0.0);
        self.report = StepReport::default();
    }
    fn step(&mut self, _k: usize, y: &Measurement<T>, _d: &Desired<'_, T>) -> &DVector<T> {
        let n = self.model.n();
        self.report = StepReport::default();
        // The law goes to q_f, not along the reference: only q and its rate are read.
        let rates_bad = self.rates == Rates::Tachometer && y.qdot.iter().any(|v| !v.is_finite());
        if y.q.iter().any(|v| !v.is_finite()) || rates_bad {
            self.report.degraded = true;
            return &self.tau;
        }
        if !self.started {
            self.q_prev.copy_from(&y.q);
            self.started = true;
        }
        for i in 0..n {
            self.xi[i] = y.q[i] - self.q_f[i];
            self.xid[i] = match self.rates {
                Rates::Tachometer => y.qdot[i],
                Rates::Difference => (y.q[i] - self.q_prev[i]) / self.Tp,
            };
        }
        // zeta = D(q_f) xi (5.4-14)-(5.4-15).
        self.zeta.gemv(T::one(), &self.D_f, &self.xi, T::zero());
        self.zetad.gemv(T::one(), &self.D_f, &self.xid, T::zero());
        let Tp = self.Tp;
        for i in 0..n {
            let (vp, vm) = (self.v_plus[i], self.v_minus[i]);
            let b = if vp < -vm { vp } else { -vm };
            let (z, zd) = (self.zeta[i], self.zetad[i]);
            if !self.latched[i] && z.abs() <= b * Tp * Tp && zd.abs() <= b * Tp {
                self.latched[i] = true;
            }
            let v = if self.latched[i] {
                let w = self.wt;
                let v = -w * w * z - (w + w) * zd;
                if v > vp {
                    vp
                } else if v < vm {
                    vm
                } else {
                    v
                }
            } else {
                bang_bang(z, zd, vp, vm, Tp)
            };
            self.phase[i] = if self.latched[i] { 0.0 } else { flexarm_numeric::to_f64(v) };
            // u = v - c = v + g(q_f).
            self.tau[i] = v + self.g_f[i];
        }
        self.q_prev.copy_from(&y.q);
        &self.tau
    }
    fn report(&self) -> StepReport {
        self.report
    }
    fn diagnostic_names(&self) -> Vec<alloc::string::String> {
        (1..=self.model.n()).map(|i| alloc::format!("v_bang_{i}")).collect()
    }
    /// The bang-bang value `v_i` of each coordinate, or 0 once it is in the terminal zone.
    fn diagnostics(&self) -> &[f64] {
        &self.phase
    }
}
