//! The plant: the full model (2.1)+(2.2) integrated by classical RK4 with the torque held, or
//! with dc motors ([`crate::actuator`]) whose armature currents are integrated with the arm under
//! a held voltage; or, for the stiff springs of finely discretised beams, by a linearly implicit
//! step ([`Integrator::ImplicitSprings`]).

use crate::actuator::DcMotor;
use crate::contact::{Environment, Load};
use flexarm_dynamics::{self as dy, Data};
use flexarm_model::Model;
use nalgebra::DVector;

/// What drives the joints over a step: held torques, or dc motors under held voltages.
#[derive(Clone, Copy)]
enum Drive<'a> {
    Torque(&'a DVector<f64>),
    Motors(&'a [DcMotor], &'a DVector<f64>),
}

/// How the plant integrates a step of length `h`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Integrator {
    /// Classical RK4 (4th order; stable for `h` below about 2.8 / the highest mode's rad/s).
    #[default]
    Rk4,
    /// Second order, torque drive only: the springs and dampers (linear, diagonal) by the
    /// trapezoidal rule, the rest (inertia, Coriolis, gravity, contact) at an explicit midpoint
    /// ([`dy::forward_dynamics_implicit`], twice per step). Stable at any `h` in the springs: `h` is
    /// set by the motion and the modes one wants resolved, not by the stiffest segment. Modes
    /// above about `1 / h` rad/s keep their energy but not their frequency.
    ImplicitSprings,
}

impl Integrator {
    /// The default (not written to a scenario file).
    pub fn is_rk4(&self) -> bool {
        *self == Integrator::Rk4
    }
}

/// The simulated arm ("truth"). Its state is `x = [q; delta]`, `v = x_dot`.
#[derive(Clone, Debug)]
pub struct Plant {
    model: Model,
    data: Data<f64>,
    /// Generalised coordinates `[q; delta]`.
    pub x: DVector<f64>,
    /// Their rates.
    pub v: DVector<f64>,
    /// Armature currents of the dc motors (n; zero with ideal actuators) (A).
    pub current: DVector<f64>,
    ki: [DVector<f64>; 4],
    it: DVector<f64>,
    tau_m: DVector<f64>,
    k1x: DVector<f64>,
    k1v: DVector<f64>,
    k2x: DVector<f64>,
    k2v: DVector<f64>,
    k3x: DVector<f64>,
    k3v: DVector<f64>,
    k4v: DVector<f64>,
    xt: DVector<f64>,
    vt: DVector<f64>,
    /// A plane the end point can touch (none: free space).
    pub environment: Option<Environment>,
    tau_env: DVector<f64>,
    qdd: DVector<f64>,
    /// The integrator of [`Plant::hold`] (RK4 unless set).
    pub integrator: Integrator,
}

impl Plant {
    /// A plant at `x = 0`, `v = 0`.
    pub fn new(model: &Model) -> Plant {
        let nv = model.nv();
        let z = || DVector::zeros(nv);
        Plant {
            model: model.clone(),
            data: Data::new(model),
            x: z(),
            v: z(),
            current: DVector::zeros(model.n()),
            ki: [0, 1, 2, 3].map(|_| DVector::zeros(model.n())),
            it: DVector::zeros(model.n()),
            tau_m: DVector::zeros(model.n()),
            k1x: z(),
            k1v: z(),
            k2x: z(),
            k2v: z(),
            k3x: z(),
            k3v: z(),
            k4v: z(),
            xt: z(),
            vt: z(),
            environment: None,
            tau_env: z(),
            qdd: z(),
            integrator: Integrator::Rk4,
        }
    }

    /// The model simulated.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The dynamics workspace (for reading end points after a step).
    pub fn data_mut(&mut self) -> &mut Data<f64> {
        &mut self.data
    }

    #[allow(clippy::too_many_arguments)]
    fn accel(
        model: &Model,
        data: &mut Data<f64>,
        env: Option<&Environment>,
        tau_env: &mut DVector<f64>,
        x: &DVector<f64>,
        v: &DVector<f64>,
        tau: &DVector<f64>,
        out: &mut DVector<f64>,
    ) {
        match env {
            None => out.copy_from(dy::forward_dynamics_with(model, data, x, v, tau, dy::ForwardAlgorithm::Auto)),
            Some(e) => {
                Self::contact_torque(model, data, e, x, v, tau_env);
                out.copy_from(dy::forward_dynamics_ext(model, data, x, v, tau, tau_env));
            }
        }
    }

    /// `J^T f_env` over all coordinates into `out`, and the contact force.
    fn contact_torque(
        model: &Model,
        data: &mut Data<f64>,
        e: &Environment,
        x: &DVector<f64>,
        v: &DVector<f64>,
        out: &mut DVector<f64>,
    ) -> nalgebra::Vector3<f64> {
        let J = dy::frame_jacobian(model, data, x);
        let mut pv = nalgebra::Vector3::zeros();
        for c in 0..J.ncols() {
            for r in 0..3 {
                pv[r] += J[(r, c)] * v[c];
            }
        }
        let f = e.force(&data.end_pos, &pv);
        let J = &data.J6;
        for c in 0..J.ncols() {
            out[c] = J[(0, c)] * f.x + J[(1, c)] * f.y + J[(2, c)] * f.z;
        }
        f
    }

    /// The contact force on the end point in the current state (zero without an environment).
    pub fn contact_force(&mut self) -> nalgebra::Vector3<f64> {
        match &self.environment {
            None => nalgebra::Vector3::zeros(),
            Some(e) => Self::contact_torque(&self.model, &mut self.data, e, &self.x, &self.v, &mut self.tau_env),
        }
    }

    /// The wrist sensor's reading (hand axes, `[F; M]`) in the current state under the joint
    /// torques `tau` (n) now applied: see [`crate::contact`]. Allocation-free.
    pub fn wrench(&mut self, tau: &DVector<f64>, load: &Load, out: &mut [f64; 6]) {
        let f_env = self.contact_force();
        // x_ddot of the whole state under tau and the contact.
        if self.environment.is_none() {
            self.tau_env.fill(0.0);
        }
        self.qdd.copy_from(dy::forward_dynamics_ext(&self.model, &mut self.data, &self.x, &self.v, tau, &self.tau_env));
        let jdv = dy::frame_jdot_v(&self.model, &mut self.data, &self.x, &self.v);
        let J = dy::frame_jacobian(&self.model, &mut self.data, &self.x);
        let (mut a, mut al, mut w) =
            (nalgebra::Vector3::zeros(), nalgebra::Vector3::zeros(), nalgebra::Vector3::zeros());
        for c in 0..J.ncols() {
            for r in 0..3 {
                a[r] += J[(r, c)] * self.qdd[c];
                al[r] += J[(r + 3, c)] * self.qdd[c];
                w[r] += J[(r + 3, c)] * self.v[c];
            }
        }
        a += jdv.fixed_rows::<3>(0);
        al += jdv.fixed_rows::<3>(3);
        let R = self.data.end_rot_world;
        let r = R * load.com;
        let a_c = a + al.cross(&r) + w.cross(&w.cross(&r));
        let g = self.model.gravity();
        let F = (a_c - g) * load.mass - f_env;
        let I = R * load.inertia * R.transpose();
        let M = I * al + w.cross(&(I * w)) + r.cross(&((a_c - g) * load.mass));
        let (Fh, Mh) = (R.transpose() * F, R.transpose() * M);
        out[..3].copy_from_slice(Fh.as_slice());
        out[3..].copy_from_slice(Mh.as_slice());
    }

    /// One classical RK4 step of length `h` with `tau_q` constant. Allocation-free.
    pub fn rk4_step(&mut self, tau_q: &DVector<f64>, h: f64) {
        self.rk4(Drive::Torque(tau_q), h);
    }

    /// Holds `tau_q` over one sampling period: `substeps` steps of `h` of [`Plant::integrator`].
    /// Allocation-free.
    pub fn hold(&mut self, tau_q: &DVector<f64>, h: f64, substeps: usize) {
        for _ in 0..substeps {
            match self.integrator {
                Integrator::Rk4 => self.rk4_step(tau_q, h),
                Integrator::ImplicitSprings => self.implicit_step(tau_q, h),
            }
        }
    }

    /// One step of [`Integrator::ImplicitSprings`] with `tau_q` held: a trapezoidal half step to the
    /// midpoint, then the full step with the nonlinear terms at the midpoint and the springs and
    /// dampers trapezoidal from the start. Allocation-free.
    pub fn implicit_step(&mut self, tau_q: &DVector<f64>, h: f64) {
        let (m, d) = (&self.model, &mut self.data);
        let env = self.environment.as_ref();
        // The generalised force at (x, v): [tau_q; 0] + J^T f of the contact.
        let force = |d: &mut Data<f64>, x: &DVector<f64>, v: &DVector<f64>, out: &mut DVector<f64>| {
            match env {
                Some(e) => {
                    Self::contact_torque(m, d, e, x, v, out);
                }
                None => out.fill(0.0),
            }
            for i in 0..tau_q.len() {
                out[i] += tau_q[i];
            }
        };
        force(d, &self.x, &self.v, &mut self.k1v);
        let a0 = dy::forward_dynamics_implicit(m, d, &self.x, &self.v, (&self.x, &self.v), &self.k1v, 0.5 * h);
        self.xt.copy_from(&self.x);
        self.xt.axpy(0.5 * h, &self.v, 1.0);
        self.xt.axpy(0.125 * h * h, a0, 1.0);
        self.vt.copy_from(&self.v);
        self.vt.axpy(0.5 * h, a0, 1.0);
        force(d, &self.xt, &self.vt, &mut self.k1v);
        let a = dy::forward_dynamics_implicit(m, d, &self.xt, &self.vt, (&self.x, &self.v), &self.k1v, h);
        self.x.axpy(h, &self.v, 1.0);
        self.x.axpy(0.5 * h * h, a, 1.0);
        self.v.axpy(h, a, 1.0);
    }

    /// One RK4 step of length `h` of the arm and the armature currents, the voltages held. Allocation-free.
    pub fn rk4_step_motors(&mut self, motors: &[DcMotor], volts: &DVector<f64>, h: f64) {
        self.rk4(Drive::Motors(motors, volts), h);
        for (j, mo) in motors.iter().enumerate() {
            if mo.L_a == 0.0 {
                self.current[j] = mo.static_current(volts[j], self.v[j]);
            }
        }
    }

    /// Holds the voltages `volts` over one sampling period: `substeps` RK4 steps of `h`. Allocation-free.
    pub fn hold_voltage(&mut self, motors: &[DcMotor], volts: &DVector<f64>, h: f64, substeps: usize) {
        for _ in 0..substeps {
            self.rk4_step_motors(motors, volts, h);
        }
    }

    /// The joint torque of the drive at rates `v` and currents `i` into `tau`, the current rates into
    /// `di` (motors only; zero where `L_a = 0`: the current is then algebraic).
    fn torque(drive: Drive<'_>, v: &DVector<f64>, i: &DVector<f64>, tau: &mut DVector<f64>, di: &mut DVector<f64>) {
        match drive {
            Drive::Torque(t) => tau.copy_from(t),
            Drive::Motors(motors, volts) => {
                for (j, m) in motors.iter().enumerate() {
                    if m.L_a > 0.0 {
                        tau[j] = m.joint_torque(i[j]);
                        di[j] = m.di_dt(volts[j], i[j], v[j]);
                    } else {
                        tau[j] = m.joint_torque(m.static_current(volts[j], v[j]));
                        di[j] = 0.0;
                    }
                }
            }
        }
    }

    /// Classical RK4 of the arm (and, with motors, of the armature currents). Allocation-free.
    fn rk4(&mut self, drive: Drive<'_>, h: f64) {
        let motors = matches!(drive, Drive::Motors(..));
        let (m, d) = (&self.model, &mut self.data);
        let env = self.environment.as_ref();
        let h2 = 0.5 * h;
        let [ki1, ki2, ki3, ki4] = &mut self.ki;
        // k1
        self.k1x.copy_from(&self.v);
        Self::torque(drive, &self.v, &self.current, &mut self.tau_m, ki1);
        Self::accel(m, d, env, &mut self.tau_env, &self.x, &self.v, &self.tau_m, &mut self.k1v);
        // k2
        self.xt.copy_from(&self.x);
        self.xt.axpy(h2, &self.k1x, 1.0);
        self.vt.copy_from(&self.v);
        self.vt.axpy(h2, &self.k1v, 1.0);
        self.it.copy_from(&self.current);
        if motors {
            self.it.axpy(h2, ki1, 1.0);
        }
        self.k2x.copy_from(&self.vt);
        Self::torque(drive, &self.vt, &self.it, &mut self.tau_m, ki2);
        Self::accel(m, d, env, &mut self.tau_env, &self.xt, &self.vt, &self.tau_m, &mut self.k2v);
        // k3
        self.xt.copy_from(&self.x);
        self.xt.axpy(h2, &self.k2x, 1.0);
        self.vt.copy_from(&self.v);
        self.vt.axpy(h2, &self.k2v, 1.0);
        self.it.copy_from(&self.current);
        if motors {
            self.it.axpy(h2, ki2, 1.0);
        }
        self.k3x.copy_from(&self.vt);
        Self::torque(drive, &self.vt, &self.it, &mut self.tau_m, ki3);
        Self::accel(m, d, env, &mut self.tau_env, &self.xt, &self.vt, &self.tau_m, &mut self.k3v);
        // k4 (k4x = vt)
        self.xt.copy_from(&self.x);
        self.xt.axpy(h, &self.k3x, 1.0);
        self.vt.copy_from(&self.v);
        self.vt.axpy(h, &self.k3v, 1.0);
        self.it.copy_from(&self.current);
        if motors {
            self.it.axpy(h, ki3, 1.0);
        }
        Self::torque(drive, &self.vt, &self.it, &mut self.tau_m, ki4);
        Self::accel(m, d, env, &mut self.tau_env, &self.xt, &self.vt, &self.tau_m, &mut self.k4v);
        let h6 = h / 6.0;
        self.x.axpy(h6, &self.k1x, 1.0);
        self.x.axpy(2.0 * h6, &self.k2x, 1.0);
        self.x.axpy(2.0 * h6, &self.k3x, 1.0);
        self.x.axpy(h6, &self.vt, 1.0);
        self.v.axpy(h6, &self.k1v, 1.0);
        self.v.axpy(2.0 * h6, &self.k2v, 1.0);
        self.v.axpy(2.0 * h6, &self.k3v, 1.0);
        self.v.axpy(h6, &self.k4v, 1.0);
        if motors {
            self.current.axpy(h6, ki1, 1.0);
            self.current.axpy(2.0 * h6, ki2, 1.0);
            self.current.axpy(2.0 * h6, ki3, 1.0);
            self.current.axpy(h6, ki4, 1.0);
        }
    }
    /// Task-space end point of the current state.
    pub fn end_point(&mut self) -> &DVector<f64> {
        dy::end_point(&self.model, &mut self.data, &self.x)
    }
}
