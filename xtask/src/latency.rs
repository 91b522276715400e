//! `cargo xtask latency [--steps N]`: the tail of the step time, not its median. For each
//! controller on its scenario, the closed loop is run once, then its recorded measurements and
//! references are replayed into the controller (reset at each replay) until `N` steps (default
//! 10^6) have been timed one by one; the plant's period (RK4 substeps) likewise. Median, p99,
//! p99.9 and max in ns go into docs/benchmarks.md (the "Step latency" part of its hand-kept
//! section), with the machine. Timing is by `Instant` around each call (its own cost, about
//! 20-40 ns here, is included).

use crate::project_root;
use anyhow::{Context, Result};
use flexarm_control::{Desired, JointDesired, Measurement};
use flexarm_sim::{self as sim, Reference, Scenario};
use nalgebra::DVector;
use std::fmt::Write as _;
use std::hint::black_box;
use std::time::Instant;

const CASES: &[&str] =
    &["collocated", "computed_torque", "noncollocated", "adaptive", "adaptive_f32", "puma560_3j_computed_torque"];

fn quantiles(mut t: Vec<f64>) -> [f64; 5] {
    t.sort_by(|a, b| a.total_cmp(b));
    let q = |f: f64| t[((t.len() - 1) as f64 * f).round() as usize];
    [q(0.5), q(0.99), q(0.999), *t.last().unwrap(), t.len() as f64]
}

fn case(name: &str, steps: usize) -> Result<([f64; 5], [f64; 5], f64)> {
    let file = project_root().join("models/scenarios").join(format!("{name}.ron"));
    let (sc, model) = Scenario::load(&file).with_context(|| format!("loading {}", file.display()))?;
    let tr = sim::run_scenario(&model, &sc)?;
    let (n, m, nv, dim) = (model.n(), model.m(), model.nv(), model.task_space().dim());
    let mut c = sim::build_controller(&model, &sc)?;
    let r = if c.wants_joint_reference() || sc.trajectory.is_joint_space() {
        Reference::resolve(&model, &sc.trajectory, sc.T, tr.len(), &sc.seed(&model))?
    } else {
        Reference::task_only(&model, &sc.trajectory, sc.T, tr.len())
    };
    let mut y = Measurement::zeros(n, m, dim);
    let mut j = JointDesired::zeros(n);
    let (mut pp, mut p0, mut pn) = (DVector::zeros(dim), DVector::zeros(dim), DVector::zeros(dim));
    let mut times = Vec::with_capacity(steps);
    let mut first = f64::NAN;
    while times.len() < steps {
        c.reset();
        for k in 0..tr.len() {
            y.q.copy_from_slice(&tr.x[k * nv..k * nv + n]);
            y.delta.copy_from_slice(&tr.x[k * nv + n..(k + 1) * nv]);
            y.p.copy_from_slice(&tr.p_meas[k * dim..(k + 1) * dim]);
            y.qdot.copy_from_slice(&tr.v[k * nv..k * nv + n]);
            pp.copy_from_slice(r.pd(k as isize - 1));
            p0.copy_from_slice(r.pd(k as isize));
            pn.copy_from_slice(r.pd(k as isize + 1));
            let has_joint = r.joint_at(k, &mut j);
            let d = Desired { next: &pn, now: &p0, prev: &pp, joint: has_joint.then_some(&j) };
            let t0 = Instant::now();
            black_box(c.step(k, &y, &d));
            let dt = t0.elapsed().as_nanos() as f64;
            if k == 0 && first.is_nan() {
                first = dt;
            }
            times.push(dt);
            if times.len() == steps {
                break;
            }
        }
    }
    // The plant: one sampling period (T / h RK4 steps) from recorded states.
    let subs = sim::substeps(sc.T, sc.h)?;
    let mut plant = sim::Plant::new(&model);
    let tau = DVector::from_column_slice(&tr.tau[..n]);
    let plant_steps = (steps / 10).max(1000);
    let mut pt = Vec::with_capacity(plant_steps);
    for i in 0..plant_steps {
        let k = i % tr.len();
        plant.x.copy_from_slice(&tr.x[k * nv..(k + 1) * nv]);
        plant.v.copy_from_slice(&tr.v[k * nv..(k + 1) * nv]);
        let t0 = Instant::now();
        plant.hold(&tau, sc.h, subs);
        pt.push(t0.elapsed().as_nanos() as f64);
        black_box(plant.x[0]);
    }
    Ok((quantiles(times), quantiles(pt), first))
}

/// The same replay through the C ABI (`flexarm_controller_step` of `flexarm-ffi`, the handle
/// loaded from the scenario file as a C host loads it): median, p99, p99.9, max, count.
#[allow(unsafe_code)]
fn through_c_abi(name: &str, steps: usize) -> Result<[f64; 5]> {
    use flexarm_ffi::*;
    let file = project_root().join("models/scenarios").join(format!("{name}.ron"));
    let (sc, model) = Scenario::load(&file)?;
    let tr = sim::run_scenario(&model, &sc)?;
    let (n, nv, dim) = (model.n(), model.nv(), model.task_space().dim());
    let path = std::ffi::CString::new(file.to_str().context("a UTF-8 path")?)?;
    let mut h = std::ptr::null_mut();
    // SAFETY: a valid C string and out pointer.
    anyhow::ensure!(
        unsafe { flexarm_controller_load(path.as_ptr(), &mut h) } == FLEXARM_OK,
        "loading {name} through the C ABI"
    );
    let mut u = vec![0.0; n];
    let mut times = Vec::with_capacity(steps);
    while times.len() < steps {
        // SAFETY: the live handle.
        unsafe { flexarm_controller_reset(h) };
        for k in 0..tr.len() {
            let x = &tr.x[k * nv..(k + 1) * nv];
            let y = FlexarmMeasurement {
                q: x.as_ptr(),
                q_len: n,
                delta: x[n..].as_ptr(),
                delta_len: nv - n,
                p: tr.p_meas[k * dim..].as_ptr(),
                p_len: dim,
                qdot: tr.v[k * nv..].as_ptr(),
                qdot_len: n,
                wrench: std::ptr::null(),
                wrench_len: 0,
            };
            let t0 = Instant::now();
            // SAFETY: the live handle and arrays of its sizes.
            black_box(unsafe { flexarm_controller_step(h, k, &y, u.as_mut_ptr(), n) });
            times.push(t0.elapsed().as_nanos() as f64);
            if times.len() == steps {
                break;
            }
        }
    }
    // SAFETY: the live handle, freed once.
    unsafe { flexarm_controller_free(h) };
    Ok(quantiles(times))
}

pub fn run(steps: usize) -> Result<()> {
    let mut s = String::from("### Step latency (`cargo xtask latency`)\n\n");
    let _ = writeln!(
        s,
        "{} timed calls per controller, replaying its scenario's recorded closed loop (reset at each replay); plant: one period ({} calls). Machine: {}. ns.\n",
        steps,
        (steps / 10).max(1000),
        crate::bench_report::cpu_model()
    );
    s.push_str("| scenario | controller | median | p99 | p99.9 | max | p99.9 / median (goal <= 2) | first step after reset | plant period median / p99.9 / max |\n|---|---|---|---|---|---|---|---|---|\n");
    for name in CASES {
        eprint!("[latency] {name:<32}");
        let (c, p, first) = case(name, steps)?;
        eprintln!(" median {:.0} ns, p99.9 {:.0} ns", c[0], c[2]);
        let (sc, model) = Scenario::load(project_root().join("models/scenarios").join(format!("{name}.ron")))?;
        let ctl = sim::build_controller(&model, &sc)?;
        let _ = writeln!(
            s,
            "| {name} | {} | {:.0} | {:.0} | {:.0} | {:.0} | {:.2} ({}) | {:.0} | {:.0} / {:.0} / {:.0} |",
            ctl.name(),
            c[0],
            c[1],
            c[2],
            c[3],
            c[2] / c[0],
            if c[2] <= 2.0 * c[0] { "meets" } else { "misses" },
            first,
            p[0],
            p[2],
            p[3]
        );
    }
    s.push_str("\nThrough the C ABI (`flexarm_controller_step`, the handle loaded from the scenario file as a C host loads it; docs/embedding.md), the same replay:\n\n| scenario | median | p99 | p99.9 | max |\n|---|---|---|---|---|\n");
    for name in ["computed_torque", "adaptive", "noncollocated"] {
        let c = through_c_abi(name, steps)?;
        eprintln!("[latency] {name:<32} through the C ABI: median {:.0} ns, p99.9 {:.0} ns", c[0], c[2]);
        let _ = writeln!(s, "| {name} | {:.0} | {:.0} | {:.0} | {:.0} |", c[0], c[1], c[2], c[3]);
    }
    s.push_str("\nReading the tails. The plant period has no data-dependent branch, yet its p99.9 is several times its median: on this 2-core VM, interrupts and the other tenant put a floor of some tens of µs under the 0.1 % tail of anything that runs for microseconds, so a p99.9 / median above 2 for the µs-long steps (composite, plant) is the machine's before it is the code's. Code-caused outliers: the adaptive controller's first step after each reset computes its prior from the model (one step per replay of the run, 0.08 % of the calls, right at the p99.9 boundary); the collocated and composite steps solve inverse kinematics (the composite three times per sample), whose Newton iteration count varies along the path; the computed-torque step reads the simulator's joint reference and has no iteration, so its tail is the machine's alone. Isolated maxima: compare p99.9 across runs, not max.\n");
    crate::bench_report::replace_manual_subsection("### Step latency", &s)?;
    Ok(())
}
