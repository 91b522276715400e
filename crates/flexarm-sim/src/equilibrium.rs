//! The default initial state: at rest in static equilibrium under the controller's first torque.
//!
//! Solves `g(x) + [0; K_s delta] = [tau_0(x); 0]` for `x = [q; delta]`, where `tau_0(x)` is the
//! torque the (freshly reset) controller commands when it measures the arm at rest at `x`, by
//! Newton's method with a finite-difference Jacobian, from the inverse kinematics of `p^d_0`.

use crate::actuator::DcMotor;
use crate::error::SimError;
use crate::reduced::DeltaMap;
use crate::scenario::Scenario;
use flexarm_control::{Controller, Desired, Measurement};
use flexarm_dynamics::{self as dy, Data, IkOptions, IkWorkspace};
use flexarm_model::Model;
use nalgebra::{DMatrix, DVector};

#[allow(clippy::too_many_arguments)]
fn residual(
    model: &Model,
    data: &mut Data<f64>,
    controller: &mut dyn Controller,
    d: &Desired<'_, f64>,
    x: &DVector<f64>,
    voltage_motors: Option<&[DcMotor]>,
    map: &DeltaMap,
    out: &mut DVector<f64>,
) {
    let (n, m) = (model.n(), model.m());
    let p = dy::end_point(model, data, x).clone_owned();
    let mut y = Measurement::zeros(n, map.groups.len(), p.len());
    y.q.copy_from(&x.rows(0, n));
    map.reduce(&x.as_slice()[n..n + m], y.delta.as_mut_slice());
    y.p.copy_from(&p);
    controller.reset();
    let mut tau = controller.step(0, &y, d).clone_owned();
    if let Some(motors) = voltage_motors {
        // A voltage-commanding servo: the motors' torque at rest.
        for (t, mo) in tau.iter_mut().zip(motors) {
            *t = mo.stall_torque(*t);
        }
    }
    out.copy_from(dy::gravity(model, data, x));
    for i in 0..n {
        out[i] -= tau[i];
    }
    for j in 0..m {
        out[n + j] += model.stiffness()[j] * x[n + j];
    }
}

/// The equilibrium state `x` (see the module docs). The controller is left reset.
pub fn static_equilibrium(
    model: &Model,
    scenario: &Scenario,
    controller: &mut dyn Controller,
    d: &Desired<'_, f64>,
) -> Result<DVector<f64>, SimError> {
    static_equilibrium_mapped(model, scenario, controller, d, &DeltaMap::identity(model.m()))
}

/// [`static_equilibrium`] of a plant whose deflections reach the controller through `map`
/// (a controller on a reduced model, [`crate::run_reduced`]).
pub(crate) fn static_equilibrium_mapped(
    model: &Model,
    scenario: &Scenario,
    controller: &mut dyn Controller,
    d: &Desired<'_, f64>,
    map: &DeltaMap,
) -> Result<DVector<f64>, SimError> {
    let pd_now = d.now;
    let voltage_motors = match (&scenario.actuator, controller.command()) {
        (crate::actuator::Actuator::DcMotors(m), flexarm_control::Command::Voltage) => Some(m.as_slice()),
        _ => None,
    };
    let (n, nv) = (model.n(), model.nv());
    let mut data = Data::<f64>::new(model);
    let mut x = DVector::zeros(nv);
    x.rows_mut(0, n).copy_from_slice(&scenario.seed(model));
    let mut ws = IkWorkspace::new(model);
    dy::inverse_kinematics(model, &mut data, &mut ws, pd_now, &mut x, &IkOptions::standard())
        .map_err(|e| SimError::Initial(format!("start of the trajectory: {e}")))?;
    let start = x.clone();
    // An equilibrium far from the start is not the one the scenario means: a controller whose first
    // command holds (almost) any pose leaves the residual flat, and Newton wanders.
    let near_start = |x: &DVector<f64>| (0..n).all(|i| (x[i] - start[i]).abs() <= 0.5);
    let wandered = || {
        SimError::Initial(
            "the controller's first torque does not pin a static equilibrium within 0.5 rad of the start (it holds almost any pose); give Initial::Given".into(),
        )
    };
    let mut r = DVector::zeros(nv);
    let mut rp = DVector::zeros(nv);
    let mut rm = DVector::zeros(nv);
    let mut Jm = DMatrix::zeros(nv, nv);
    let mut lu = flexarm_numeric::Lu::new(nv);
    residual(model, &mut data, controller, d, &x, voltage_motors, map, &mut r);
    let scale = 1.0 + r.abs().max();
    for _ in 0..50 {
        let rn = r.norm();
        if rn < 1e-10 * scale {
            controller.reset();
            return if near_start(&x) { Ok(x) } else { Err(wandered()) };
        }
        let hstep = 1e-6;
        for j in 0..nv {
            let mut xp = x.clone();
            xp[j] += hstep;
            residual(model, &mut data, controller, d, &xp, voltage_motors, map, &mut rp);
            xp[j] -= 2.0 * hstep;
            residual(model, &mut data, controller, d, &xp, voltage_motors, map, &mut rm);
            Jm.set_column(j, &((&rp - &rm) / (2.0 * hstep)));
        }
        if !lu.factor(&Jm) {
            break;
        }
        let mut dx = -r.clone();
        lu.solve_in_place(&mut dx);
        // Backtracking on the residual norm.
        let mut alpha = 1.0;
        loop {
            let xt = &x + &dx * alpha;
            residual(model, &mut data, controller, d, &xt, voltage_motors, map, &mut rp);
            if rp.norm() < rn || alpha < 1e-4 {
                x = xt;
                r.copy_from(&rp);
                break;
            }
            alpha *= 0.5;
        }
    }
    // A controller computing in single precision cannot reach 1e-10: accept the converged residual
    // when it is within 1e-6 of the torque scale, the larger of the first residual and the gravity
    // torque (a 1e-6 N m imbalance per N m moves the arm by nanometres).
    let torque_scale = scale.max(1.0 + dy::gravity(model, &mut data, &x).amax());
    if r.norm() < 1e-6 * torque_scale {
        controller.reset();
        return if near_start(&x) { Ok(x) } else { Err(wandered()) };
    }
    Err(SimError::Initial(format!(
        "no static equilibrium under the controller's first torque (residual {:e}); give Initial::Given",
        r.norm()
    )))
}
