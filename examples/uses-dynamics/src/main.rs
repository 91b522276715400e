//! A flexible two-link arm built in code, its mass matrix, and one second of free motion under
//! gravity by RK4 on `flexarm_dynamics::forward_dynamics`, with the energy it should conserve
//! (no damping anywhere) checked: a user's first program on `flexarm-dynamics` alone.

use flexarm_dynamics::flexarm_model::{JointKind, ModelBuilder, TaskSpace, builder::Inertial};
use flexarm_dynamics::nalgebra::{DVector, Matrix3, Vector3};
use flexarm_dynamics::{Data, end_point, forward_dynamics, inertia, kinetic_energy, potential_energy};
use std::process::ExitCode;

/// A uniform slender rod of `mass` (kg) and `length` (m) along x from its joint.
fn rod(mass: f64, length: f64) -> Inertial {
    let i = mass * length * length / 12.0;
    Inertial { mass, com: Vector3::new(length / 2.0, 0.0, 0.0), inertia_com: Matrix3::from_diagonal(&Vector3::new(0.0, i, i)) }
}

fn main() -> ExitCode {
    // Bodur & Sezer's layout (§5.1): motor, a 0.5 m link split by a spring joint, motor, 0.5 m link.
    let built = ModelBuilder::new("my_flexible_arm")
        .actual("q1", JointKind::Revolute, Vector3::zeros(), Vector3::z(), rod(2.0, 0.25))
        .fictitious("delta1", Vector3::new(0.25, 0.0, 0.0), Vector3::z(), rod(8.0, 0.25), 400.0, 0.0)
        .actual("q2", JointKind::Revolute, Vector3::new(0.25, 0.0, 0.0), Vector3::z(), rod(10.0, 0.5))
        .end_point(Vector3::new(0.5, 0.0, 0.0))
        .task_space(TaskSpace::PlanarXY)
        .gravity(Vector3::new(0.0, -9.81, 0.0))
        .build();
    let model = match built {
        Ok(model) => model,
        Err(e) => {
            eprintln!("the arm is refused: {e}");
            return ExitCode::from(2);
        }
    };
    println!("{}: n = {} actual, m = {} fictitious joints {:?}", model.name(), model.n(), model.m(), model.coordinate_names());

    let mut data = Data::<f64>::new(&model);
    let mut x = DVector::from_vec(vec![0.2, 0.5, 0.0]); // [q1, q2, delta1]
    let mut v = DVector::zeros(3);
    println!("A(x) at x = {:?}:{}", x.as_slice(), inertia(&model, &mut data, &x));
    println!("end point p = {:?}", end_point(&model, &mut data, &x).as_slice());

    // Free motion (no torque): RK4 at h = 0.1 ms for 1 s.
    let tau = DVector::zeros(model.n());
    let energy = |d: &mut Data<f64>, x: &DVector<f64>, v: &DVector<f64>| {
        kinetic_energy(&model, d, x, v) + potential_energy(&model, d, x)
    };
    let e0 = energy(&mut data, &x, &v);
    let h = 1e-4;
    let mut acc = |d: &mut Data<f64>, x: &DVector<f64>, v: &DVector<f64>| forward_dynamics(&model, d, x, v, &tau).clone();
    for _ in 0..10_000 {
        let a1 = acc(&mut data, &x, &v);
        let (x2, v2) = (&x + &v * (h / 2.0), &v + &a1 * (h / 2.0));
        let a2 = acc(&mut data, &x2, &v2);
        let (x3, v3) = (&x + &v2 * (h / 2.0), &v + &a2 * (h / 2.0));
        let a3 = acc(&mut data, &x3, &v3);
        let (x4, v4) = (&x + &v3 * h, &v + &a3 * h);
        let a4 = acc(&mut data, &x4, &v4);
        x += (&v + &v2 * 2.0 + &v3 * 2.0 + &v4) * (h / 6.0);
        v += (&a1 + &a2 * 2.0 + &a3 * 2.0 + &a4) * (h / 6.0);
    }
    let e1 = energy(&mut data, &x, &v);
    let drift = (e1 - e0).abs() / e0.abs().max(1.0);
    println!("after 1 s: x = {:?}, energy {e0:.9} J -> {e1:.9} J (relative drift {drift:.1e})", x.as_slice());
    // RK4's error at h = 0.1 ms is far below this; a wrong model or kernel is not.
    if drift > 1e-8 || !x.iter().all(|s| s.is_finite()) {
        eprintln!("energy not conserved: the dynamics are wrong");
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
