//! Wu & Paul's resolved motion force control (Fu §5.7.3); see [the module](super).

use crate::spec::{self, ControlError, ControllerConfig, Needs, Precision, bad};
use crate::{Desired, Law, Measurement, StepReport};
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;
use flexarm_dynamics::orientation::{orientation_error, transform_twist, ypr_rotation};
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::{Model, TaskSpace};
use flexarm_numeric::{Real, lit};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// A commanded contact force of RMFC (an extension: the seed controls position only): along the
/// environment's normal the hand pushes with `force`; the position control acts tangentially.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactCommand {
    /// The surface normal towards the free side (normalised here).
    pub normal: (f64, f64, f64),
    /// The force pressed into the surface (N), > 0.
    pub force: f64,
}

/// Settings of [`Rmfc`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RmfcConfig {
    /// `K_v > 0` of (5.7-41) (1/s).
    pub kv: f64,
    /// `K_p > 0` of (5.7-41) (1/s^2; the seed's second `K_v`).
    pub kp: f64,
    /// The load's mass `m` of (5.7-43) (kg), > 0.
    pub mass: f64,
    /// The load's principal moments `(I_xx, I_yy, I_zz)` (kg m^2), > 0.
    pub inertia: [f64; 3],
    /// Force convergence (5.7-45): `None` is plain (5.7-44).
    #[serde(default)]
    pub convergence: Option<ForceConvergence>,
    /// A commanded contact force along a surface normal (an extension).
    #[serde(default)]
    pub contact: Option<ContactCommand>,
}

impl ControllerConfig for RmfcConfig {
    fn needs(&self) -> Needs {
        Needs {
            ik_seed: true,
            force_sensor: self.convergence.is_some(),
            environment: self.contact.is_some(),
            ..Needs::default()
        }
    }
    fn validate(&self, _: &Model, _: f64, _: &[f64]) -> Result<(), ControlError> {
        spec::positive("kv", self.kv, " (5.7-42)")?;
        spec::positive("kp", self.kp, " (5.7-42)")?;
        spec::positive("mass", self.mass, " (5.7-43)")?;
        if self.inertia.iter().any(|v| !(*v > 0.0 && v.is_finite())) {
            return Err(bad(
                "controller.inertia",
                format!("{:?}: each moment must be positive (5.7-43)", self.inertia),
            ));
        }
        if let Some(fc) = self.convergence {
            if !(fc.threshold >= 0.0 && fc.threshold.is_finite()) {
                return Err(bad(
                    "controller.convergence.threshold",
                    format!("{} must be finite and >= 0", fc.threshold),
                ));
            }
            if fc.iterations == 0 {
                return Err(bad("controller.convergence.iterations", "N must be at least 1 (5.7-45)".into()));
            }
        }
        if let Some(c) = self.contact {
            let nn = [c.normal.0, c.normal.1, c.normal.2];
            if !(nn.iter().all(|v| v.is_finite()) && nn.iter().any(|v| *v != 0.0)) {
                return Err(bad("controller.contact.normal", format!("{:?} must be finite and non-zero", c.normal)));
            }
            spec::positive("contact.force", c.force, "")?;
            if self.convergence.is_none() {
                return Err(bad(
                    "controller.convergence",
                    "a contact force needs force convergence (the sensor closes the force loop)".into(),
                ));
            }
        }
        Ok(())
    }
    fn build(&self, model: &Model, T: f64, _: &[f64], p: Precision) -> Result<Box<dyn Law<f64>>, ControlError> {
        Ok(spec::in_precision!(p, model, |S| Rmfc::<S>::new(model, self, T)))
    }
}

/// Wu & Paul's force convergence (5.7-45): `F_a(k+1) = F_a(k) + Delta F / (j + 1)` while
/// `|Delta F| > threshold`, `j = 0..N-1` counting the iterations of a set point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceConvergence {
    /// `|Delta F|` (max over components, N or N m) below which `F_a` is left alone, >= 0.
    pub threshold: f64,
    /// `N >= 1` iterations per set point.
    pub iterations: usize,
}

/// Resolved motion force control (Wu & Paul, Fu §5.7.3), generic over the scalar.
///
/// Each sample: the desired hand twist from the homogeneous transforms of consecutive path
/// samples (5.7-39) (`Delta t` multiplying only the skew and `v` part of (5.7-38)), rotated to base
/// axes, and its backward difference as `x_ddot^d` ((5.7-40) is a forward difference; the
/// reference window holds one sample ahead, so the difference is taken one sample back); the
/// commanded hand acceleration (5.7-41) `x_ddot = x_ddot^d + K_v (x_dot^d - x_dot) + K_p x_e` with
/// `x_e = [e_p; e_o]` ((5.7-27), (5.7-28)); the desired wrench (5.7-43) `F^d = M x_ddot` plus the
/// load's weight held up (the sensor sees it: `F^d = M x_ddot - [m g; 0]`); then `tau = N^T F_a`
/// (5.7-44) with `F_a = F^d` (plain) or converged on the measured wrench by (5.7-45), one
/// iteration per sample (each needs a new sensor reading), `gamma = 1/(j+1)` with `j` counting
/// the samples since the last of every `N` (a set point every `N` samples).
///
/// Position-only and planar tasks use the force rows only. The sensor reads hand axes; the law
/// works in base axes (`diag(R, R)`).
#[derive(Clone, Debug)]
pub struct Rmfc<T: Real = f64> {
    model: Model,
    config: RmfcConfig,
    data: Data<T>,
    Tp: T,
    kv: T,
    kp: T,
    Mdiag: [T; 6],
    weight: Vector3<T>,
    started: bool,
    count: usize,
    report: StepReport,
    x: DVector<T>,
    J6: DMatrix<T>,
    F_a: nalgebra::Vector6<T>,
    tau: DVector<T>,
    diag: [f64; 6],
}

impl<T: Real> Rmfc<T> {
    /// A controller for `model` at period `T` (the registry checks the parameters).
    pub fn new(model: &Model, config: &RmfcConfig, T: f64) -> Rmfc<T> {
        let (n, nv) = (model.n(), model.nv());
        let g = model.gravity();
        let m = config.mass;
        Rmfc {
            model: model.clone(),
            config: config.clone(),
            data: Data::new(model),
            Tp: lit(T),
            kv: lit(config.kv),
            kp: lit(config.kp),
            Mdiag: [m, m, m, config.inertia[0], config.inertia[1], config.inertia[2]].map(lit),
            weight: Vector3::new(lit(-m * g.x), lit(-m * g.y), lit(-m * g.z)),
            started: false,
            count: 0,
            report: StepReport::default(),
            x: DVector::zeros(nv),
            J6: DMatrix::zeros(6, n),
            F_a: nalgebra::Vector6::zeros(),
            tau: DVector::zeros(n),
            diag: [0.0; 6],
        }
    }

    /// The desired pose of a task sample: position and rotation (yaw-pitch-roll tasks), else the
    /// planar or spatial position with the measured rotation.
    fn pose(ts: TaskSpace, p: &DVector<T>, R_meas: &Matrix3<T>) -> (Vector3<T>, Matrix3<T>) {
        match ts {
            TaskSpace::PositionYawPitchRoll => {
                (Vector3::new(p[0], p[1], p[2]), ypr_rotation(&Vector3::new(p[3], p[4], p[5])))
            }
            TaskSpace::PlanarXY | TaskSpace::PlanarXYTheta => (Vector3::new(p[0], p[1], T::zero()), *R_meas),
            _ => (Vector3::new(p[0], p[1], p[2]), *R_meas),
        }
    }
}

impl<T: Real> Law<T> for Rmfc<T> {
    fn needs_force_sensor(&self) -> bool {
        self.config.convergence.is_some()
    }
    fn needs_environment(&self) -> bool {
        self.config.contact.is_some()
    }
    fn reset(&mut self) {
        self.started = false;
        self.count = 0;
        self.report = StepReport::default();
        self.diag = [0.0; 6];
    }
    fn step(&mut self, _k: usize, y: &Measurement<T>, d: &Desired<'_, T>) -> &DVector<T> {
        let (n, m) = (self.model.n(), self.model.m());
        let ts = self.model.task_space();
        self.report = StepReport::default();
        let reads_wrench = self.config.convergence.is_some();
        let finite =
            y.q.iter()
                .chain(y.qdot.iter())
                .chain(d.next.iter())
                .chain(d.now.iter())
                .chain(d.prev.iter())
                .all(|v| v.is_finite())
                && (!reads_wrench || (y.wrench.len() == 6 && y.wrench.iter().all(|v| v.is_finite())));
        if !finite {
            self.report.degraded = true;
            return &self.tau;
        }
        let Tp = self.Tp;
        for i in 0..n {
            self.x[i] = y.q[i];
        }
        for j in 0..m {
            self.x[n + j] = T::zero();
        }
        let J = dy::frame_jacobian(&self.model, &mut self.data, &self.x);
        self.J6.copy_from(&J.view((0, 0), (6, n)));
        let (p, R) = (self.data.end_pos, self.data.end_rot_world);
        // Measured hand twist (base axes).
        let mut xd = nalgebra::Vector6::zeros();
        for r in 0..6 {
            for c in 0..n {
                xd[r] += self.J6[(r, c)] * y.qdot[c];
            }
        }
        // Desired poses and twist (5.7-39), in base axes.
        let (p0, R0) = Self::pose(ts, d.now, &R);
        let (p1, R1) = Self::pose(ts, d.next, &R);
        let (pm, Rm) = Self::pose(ts, d.prev, &R);
        let tw = transform_twist(&p0, &R0, &p1, &R1, Tp);
        let tw_prev = transform_twist(&pm, &Rm, &p0, &R0, Tp);
        let to_base = |t: &nalgebra::Vector6<T>, Rb: &Matrix3<T>| {
            let v = Rb * Vector3::new(t[0], t[1], t[2]);
            let w = Rb * Vector3::new(t[3], t[4], t[5]);
            nalgebra::Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
        };
        let xd_d = to_base(&tw, &R0);
        let xd_d_prev = to_base(&tw_prev, &Rm);
        // (5.7-40), one sample back.
        let xdd_d = (xd_d - xd_d_prev) / Tp;
        let e_p = p0 - p;
        let e_o = if ts == TaskSpace::PositionYawPitchRoll { orientation_error(&R, &R0) } else { Vector3::zeros() };
        let x_e = nalgebra::Vector6::new(e_p.x, e_p.y, e_p.z, e_o.x, e_o.y, e_o.z);
        // (5.7-41), (5.7-43): F^d = M x_ddot, plus the load's weight held up.
        let acc = xdd_d + (xd_d - xd) * self.kv + x_e * self.kp;
        let mut F_d = nalgebra::Vector6::zeros();
        for r in 0..6 {
            F_d[r] = self.Mdiag[r] * acc[r];
        }
        if let Some(c) = &self.config.contact {
            // Along the normal the hand presses with the commanded force instead of accelerating
            // the load (the sensor then reads the weight held up minus the push, -f_env).
            let nn = Vector3::new(lit::<T>(c.normal.0), lit(c.normal.1), lit(c.normal.2)).normalize();
            let f = F_d.fixed_rows::<3>(0).into_owned();
            let pushed = f - nn * (nn.dot(&f) + lit::<T>(c.force));
            F_d.fixed_rows_mut::<3>(0).copy_from(&pushed);
        }
        for r in 0..3 {
            F_d[r] += self.weight[r];
        }
        if ts != TaskSpace::PositionYawPitchRoll {
            // No orientation control on position-only tasks.
            for r in 3..6 {
                F_d[r] = T::zero();
            }
        }
        // (5.7-45): force convergence on the measured wrench (hand axes -> base).
        match &self.config.convergence {
            None => self.F_a = F_d,
            Some(fc) => {
                if !self.started {
                    self.F_a = F_d;
                } else {
                    let f0 = R * Vector3::new(y.wrench[0], y.wrench[1], y.wrench[2]);
                    let m0 = R * Vector3::new(y.wrench[3], y.wrench[4], y.wrench[5]);
                    let F_0 = nalgebra::Vector6::new(f0.x, f0.y, f0.z, m0.x, m0.y, m0.z);
                    let dF = F_d - F_0;
                    let big = dF.iter().fold(T::zero(), |a, v| if v.abs() > a { v.abs() } else { a });
                    if big > lit(fc.threshold) {
                        let j = self.count % fc.iterations.max(1);
                        let gamma = T::one() / lit::<T>((j + 1) as f64);
                        self.F_a += dF * gamma;
                    }
                    for r in 0..6 {
                        self.diag[r] = flexarm_numeric::to_f64(dF[r]);
                    }
                }
            }
        }
        self.started = true;
        self.count += 1;
        // (5.7-44): tau = N^T F_a (the force rows only for position tasks).
        let rows = if ts == TaskSpace::PositionYawPitchRoll { 6 } else { 3 };
        for c in 0..n {
            let mut t = T::zero();
            for r in 0..rows {
                t += self.J6[(r, c)] * self.F_a[r];
            }
            self.tau[c] = t;
        }
        &self.tau
    }
    fn report(&self) -> StepReport {
        self.report
    }
    fn diagnostic_names(&self) -> Vec<String> {
        ["dF_x", "dF_y", "dF_z", "dM_x", "dM_y", "dM_z"].iter().map(|s| String::from(*s)).collect()
    }
    /// The force-convergence error `Delta F = F^d - F_0` (base axes) of the last step.
    fn diagnostics(&self) -> &[f64] {
        &self.diag
    }
}
