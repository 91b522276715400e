#![doc = include_str!("../README.md")]
//!
//! ## In detail
//!
//! flexarm's C ABI: a scenario's controller, loaded from its file and stepped once per sample
//! from a C or C++ host (a robot's real-time thread, a ros2_control hardware loop). The header is
//! `include/flexarm.h` (cbindgen's output from this file; `tests/header.rs` regenerates it and
//! fails when the committed one is stale); `examples/c/replay.c` and `examples/cpp/` use it, and
//! docs/embedding.md says how to build and link.
//!
//! A handle is either a scenario's controller ([`flexarm_controller_load`]:
//! [`flexarm_sim::Deployed`], the law the scenario names, built on its controller model, with the
//! scenario's reference: its task path, and its joint path where the law reads one; exactly what
//! `flexarm run` steps), or a law built from a controller spec on a model file
//! ([`flexarm_controller_from_spec`]: no reference of its own; the host passes the desired points
//! to [`flexarm_controller_step_desired`]). The host gives the measurement of sample `k` as a
//! [`FlexarmMeasurement`] (`q`, `delta`, `p`, optionally `qdot` and a wrist wrench, each with its
//! length) and gets the command (torques, or volts for a scenario with dc motors).
//!
//! Contract:
//! - Every function returns a status code (`FLEXARM_OK` = 0, else one of the `FLEXARM_ERR_*`),
//!   except the getters, which return a neutral value on a null handle. After an error,
//!   [`flexarm_last_error`] gives the message (per thread, valid until the next call on it).
//! - Arrays are `double` with their lengths, which must be the handle's sizes
//!   ([`flexarm_controller_sizes`]: `n`, `m`, `dim`; the wrench 6): a wrong length is
//!   `FLEXARM_ERR_SIZE`, a null pointer with a non-zero length `FLEXARM_ERR_NULL`. `qdot` may be
//!   null with length 0 (zero rates, for laws that do not read them), `wrench` likewise (none).
//! - [`flexarm_controller_step`] allocates nothing and does not panic through the boundary (a
//!   panic is caught and reported as `FLEXARM_ERR_PANIC`); a non-finite measurement entry gives
//!   `FLEXARM_ERR_NONFINITE` with the law's held command written out.
//! - A handle is used from one thread at a time; distinct handles are independent.

// The C boundary is raw pointers; each use states what the caller guarantees.
#![allow(unsafe_code)]
#![allow(non_snake_case)] // T, the paper's sampling period

use flexarm_sim::{Deployed, Scenario};
use nalgebra::DVector;
use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Success.
pub const FLEXARM_OK: i32 = 0;
/// A required pointer is null.
pub const FLEXARM_ERR_NULL: i32 = 1;
/// The scenario could not be read, checked or its controller built (the message names the file
/// and field).
pub const FLEXARM_ERR_LOAD: i32 = 2;
/// The sample index is beyond the scenario's reference.
pub const FLEXARM_ERR_RANGE: i32 = 3;
/// A measurement entry is NaN or infinite: the command written is the one the law holds.
pub const FLEXARM_ERR_NONFINITE: i32 = 4;
/// An internal panic, caught at the boundary (a bug: please report it with the message).
pub const FLEXARM_ERR_PANIC: i32 = 5;
/// An array's length is not the handle's size.
pub const FLEXARM_ERR_SIZE: i32 = 6;
/// The step needs a reference the handle does not have (a law built from a spec: use
/// `flexarm_controller_step_desired`; a joint-space law built from a spec has none).
pub const FLEXARM_ERR_REFERENCE: i32 = 7;

/// The measurement of one sample: the host's arrays and their lengths.
#[repr(C)]
pub struct FlexarmMeasurement {
    /// Joint angles (n).
    pub q: *const f64,
    /// Length of `q`.
    pub q_len: usize,
    /// Deflections (m; may be null when m = 0).
    pub delta: *const f64,
    /// Length of `delta`.
    pub delta_len: usize,
    /// End point (dim).
    pub p: *const f64,
    /// Length of `p`.
    pub p_len: usize,
    /// Joint rates (n), or null with length 0: zero rates.
    pub qdot: *const f64,
    /// Length of `qdot`.
    pub qdot_len: usize,
    /// Wrist wrench (6) for a law with a force sensor, or null with length 0: none.
    pub wrench: *const f64,
    /// Length of `wrench`.
    pub wrench_len: usize,
}

/// A controller, with its scenario's reference or none (opaque to C).
pub struct FlexarmController {
    ctl: Box<dyn flexarm_control::Controller>,
    reference: Option<flexarm_sim::Reference>,
    y: flexarm_control::Measurement<f64>,
    pd: [DVector<f64>; 3],
    joint: flexarm_control::JointDesired<f64>,
    n: usize,
    m: usize,
    dim: usize,
    T: f64,
    names: Vec<CString>,
}

impl FlexarmController {
    fn new(
        mut ctl: Box<dyn flexarm_control::Controller>,
        reference: Option<flexarm_sim::Reference>,
        model: &flexarm_model::Model,
        wrench: bool,
        T: f64,
    ) -> FlexarmController {
        let (n, m, dim) = (model.n(), model.m(), model.task_space().dim());
        let mut y = flexarm_control::Measurement::zeros(n, m, dim);
        if wrench {
            y.wrench = DVector::zeros(6);
        }
        ctl.reset();
        let names = ctl
            .diagnostic_names()
            .into_iter()
            .map(|s| CString::new(s.replace('\0', " ")).unwrap_or_default())
            .collect();
        FlexarmController {
            ctl,
            reference,
            y,
            pd: [DVector::zeros(dim), DVector::zeros(dim), DVector::zeros(dim)],
            joint: flexarm_control::JointDesired::zeros(n),
            n,
            m,
            dim,
            T,
            names,
        }
    }
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn fail(code: i32, message: String) -> i32 {
    let c = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
    code
}

fn guarded(what: &str, f: impl FnOnce() -> i32) -> i32 {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(code) => code,
        Err(p) => {
            let msg = p.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| p.downcast_ref::<String>().cloned());
            fail(FLEXARM_ERR_PANIC, format!("{what}: internal panic: {}", msg.unwrap_or_default()))
        }
    }
}

/// The message of the last error on this thread (empty if none): a NUL-terminated string owned by
/// the library, valid until the next call of a `flexarm_*` function on this thread.
#[unsafe(no_mangle)]
pub extern "C" fn flexarm_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// Loads the scenario file `scenario_path` (UTF-8, NUL-terminated; its model paths relative to
/// it), checks it and builds its controller with its reference; on success writes a new handle to
/// `*out` (free it with [`flexarm_controller_free`]).
///
/// # Safety
/// `scenario_path` is null or a NUL-terminated string; `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_load(
    scenario_path: *const c_char,
    out: *mut *mut FlexarmController,
) -> i32 {
    guarded("flexarm_controller_load", || {
        if scenario_path.is_null() || out.is_null() {
            return fail(FLEXARM_ERR_NULL, "flexarm_controller_load: scenario_path and out must not be null".into());
        }
        // SAFETY: non-null and NUL-terminated by the caller's contract.
        let path = match unsafe { CStr::from_ptr(scenario_path) }.to_str() {
            Ok(p) => p.to_string(),
            Err(_) => return fail(FLEXARM_ERR_LOAD, "flexarm_controller_load: the path is not UTF-8".into()),
        };
        let loaded = Scenario::load_with_plant(&path).and_then(|(sc, model, _)| {
            let (ctl, reference) = Deployed::new(&model, &sc)?.into_parts();
            Ok(FlexarmController::new(ctl, Some(reference), &model, sc.force_sensor.is_some(), sc.T))
        });
        match loaded {
            Ok(c) => {
                let h = Box::new(c);
                // SAFETY: `out` is non-null and writable by the caller's contract.
                unsafe { *out = Box::into_raw(h) };
                FLEXARM_OK
            }
            Err(e) => fail(FLEXARM_ERR_LOAD, format!("{path}: {e}")),
        }
    })
}

/// Builds a law from a controller spec (`spec_ron`: the RON of a scenario's `controller:` field,
/// e.g. `Collocated(pole: Continuous(-20.0), static_compensation: false)`) on the model file
/// `model_path` (a RON model description and its URDF) at the period `T` (s), with the IK seed
/// `ik_seed` (`ik_seed_len` = n values; null with length 0: the spec's seed, else zeros). The
/// handle has no reference: step it with [`flexarm_controller_step_desired`].
///
/// # Safety
/// The strings are null or NUL-terminated; `ik_seed` is null or has `ik_seed_len` values; `out`
/// is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_from_spec(
    spec_ron: *const c_char,
    model_path: *const c_char,
    T: f64,
    ik_seed: *const f64,
    ik_seed_len: usize,
    out: *mut *mut FlexarmController,
) -> i32 {
    guarded("flexarm_controller_from_spec", || {
        if spec_ron.is_null() || model_path.is_null() || out.is_null() || (ik_seed.is_null() && ik_seed_len > 0) {
            return fail(FLEXARM_ERR_NULL, "flexarm_controller_from_spec: null spec, model path, seed or out".into());
        }
        // SAFETY: non-null and NUL-terminated by the contract.
        let (spec, path) =
            match (unsafe { CStr::from_ptr(spec_ron) }.to_str(), unsafe { CStr::from_ptr(model_path) }.to_str()) {
                (Ok(s), Ok(p)) => (s.to_string(), p.to_string()),
                _ => {
                    return fail(
                        FLEXARM_ERR_LOAD,
                        "flexarm_controller_from_spec: the spec or the path is not UTF-8".into(),
                    );
                }
            };
        let model = match flexarm_model::Model::from_file(&path) {
            Ok(m) => m,
            Err(e) => return fail(FLEXARM_ERR_LOAD, format!("{path}: {e}")),
        };
        let spec: flexarm_control::ControllerSpec = match ron::from_str(&spec) {
            Ok(s) => s,
            Err(e) => return fail(FLEXARM_ERR_LOAD, format!("controller spec: {e}")),
        };
        if !(T.is_finite() && T > 0.0) {
            return fail(FLEXARM_ERR_LOAD, format!("T = {T}: the period must be finite and positive"));
        }
        let n = model.n();
        let seed: Vec<f64> = if ik_seed_len > 0 {
            if ik_seed_len != n {
                return fail(FLEXARM_ERR_SIZE, format!("ik_seed: {ik_seed_len} values for {n} joints"));
            }
            // SAFETY: `ik_seed_len` readable values by the contract.
            unsafe { std::slice::from_raw_parts(ik_seed, n) }.to_vec()
        } else if spec.ik_seed().is_empty() {
            vec![0.0; n]
        } else {
            spec.ik_seed().to_vec()
        };
        match spec.build(&model, T, &seed) {
            Ok(ctl) => {
                let h = Box::new(FlexarmController::new(ctl, None, &model, spec.needs().force_sensor, T));
                // SAFETY: `out` is non-null and writable by the contract.
                unsafe { *out = Box::into_raw(h) };
                FLEXARM_OK
            }
            Err(e) => fail(FLEXARM_ERR_LOAD, format!("controller spec: {e}")),
        }
    })
}

/// Frees a handle of [`flexarm_controller_load`] (null: nothing).
///
/// # Safety
/// `c` is null or a handle not yet freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_free(c: *mut FlexarmController) {
    if !c.is_null() {
        // SAFETY: a live handle made by Box::into_raw in flexarm_controller_load.
        drop(unsafe { Box::from_raw(c) });
    }
}

/// Writes the sizes: `n` actuated joints (the command's length, and `q`'s, `qdot`'s), `m`
/// fictitious joints (`delta`'s length), `dim` task coordinates (`p`'s length).
///
/// # Safety
/// `c` is null or a live handle; the outputs are null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_sizes(
    c: *const FlexarmController,
    n: *mut usize,
    m: *mut usize,
    dim: *mut usize,
) -> i32 {
    // SAFETY: null or a live handle by the contract.
    let Some(h) = (unsafe { c.as_ref() }) else {
        return fail(FLEXARM_ERR_NULL, "flexarm_controller_sizes: null handle".into());
    };
    if n.is_null() || m.is_null() || dim.is_null() {
        return fail(FLEXARM_ERR_NULL, "flexarm_controller_sizes: null output".into());
    }
    // SAFETY: non-null and writable by the contract.
    unsafe {
        *n = h.n;
        *m = h.m;
        *dim = h.dim;
    }
    FLEXARM_OK
}

/// The sampling period T (s); NaN for a null handle.
///
/// # Safety
/// `c` is null or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_period(c: *const FlexarmController) -> f64 {
    // SAFETY: null or a live handle by the contract.
    unsafe { c.as_ref() }.map_or(f64::NAN, |h| h.T)
}

/// The number of samples of the scenario's reference (`k = 0 .. samples - 1`); 0 for a null
/// handle or one built from a spec.
///
/// # Safety
/// `c` is null or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_samples(c: *const FlexarmController) -> usize {
    // SAFETY: null or a live handle by the contract.
    unsafe { c.as_ref() }.and_then(|h| h.reference.as_ref()).map_or(0, |r| r.samples())
}

/// Whether the command is armature voltages (1: a scenario with dc motors) or torques (0); -1 for
/// a null handle.
///
/// # Safety
/// `c` is null or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_commands_voltage(c: *const FlexarmController) -> i32 {
    // SAFETY: null or a live handle by the contract.
    unsafe { c.as_ref() }.map_or(-1, |h| i32::from(matches!(h.ctl.command(), flexarm_control::Command::Voltage)))
}

/// Back to the state after loading (estimates, covariance, history, integrators).
///
/// # Safety
/// `c` is null or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_reset(c: *mut FlexarmController) -> i32 {
    // SAFETY: null or a live handle by the contract.
    let Some(h) = (unsafe { c.as_mut() }) else {
        return fail(FLEXARM_ERR_NULL, "flexarm_controller_reset: null handle".into());
    };
    guarded("flexarm_controller_reset", || {
        h.ctl.reset();
        FLEXARM_OK
    })
}

/// The last step's report: `degraded` (the law kept a previous value: a bad sample, a failed
/// solve), `estimator_reset` (the adaptive law reset its covariance), `estimator_rejected` (the
/// estimator skipped the sample); each 0 or 1.
///
/// # Safety
/// `c` is null or a live handle; the outputs are null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_report(
    c: *const FlexarmController,
    degraded: *mut i32,
    estimator_reset: *mut i32,
    estimator_rejected: *mut i32,
) -> i32 {
    // SAFETY: null or a live handle by the contract.
    let Some(h) = (unsafe { c.as_ref() }) else {
        return fail(FLEXARM_ERR_NULL, "flexarm_controller_report: null handle".into());
    };
    if degraded.is_null() || estimator_reset.is_null() || estimator_rejected.is_null() {
        return fail(FLEXARM_ERR_NULL, "flexarm_controller_report: null output".into());
    }
    let r = h.ctl.report();
    // SAFETY: non-null and writable by the contract.
    unsafe {
        *degraded = i32::from(r.degraded);
        *estimator_reset = i32::from(r.estimator_reset);
        *estimator_rejected = i32::from(r.estimator_rejected);
    }
    FLEXARM_OK
}

/// Copies the measurement into `y`: `Err((code, message))` for a null pointer or a wrong length,
/// `Ok(false)` when an entry is not finite.
///
/// # Safety
/// Each non-null pointer of `meas` has its length of readable doubles.
unsafe fn read_measurement(
    meas: &FlexarmMeasurement,
    y: &mut flexarm_control::Measurement<f64>,
) -> Result<bool, (i32, String)> {
    // SAFETY (of the closure's calls): as the function's.
    let read =
        |name: &str, ptr: *const f64, len: usize, dst: &mut [f64], optional: bool| -> Result<bool, (i32, String)> {
            if optional && len == 0 {
                dst.fill(0.0);
                return Ok(true);
            }
            if len != dst.len() {
                return Err((FLEXARM_ERR_SIZE, format!("{name}: {len} values, the controller needs {}", dst.len())));
            }
            if len == 0 {
                return Ok(true);
            }
            if ptr.is_null() {
                return Err((FLEXARM_ERR_NULL, format!("{name}: null with length {len}")));
            }
            // SAFETY: non-null with `len` readable values by the contract.
            let s = unsafe { std::slice::from_raw_parts(ptr, len) };
            dst.copy_from_slice(s);
            Ok(s.iter().all(|v| v.is_finite()))
        };
    let mut finite = read("q", meas.q, meas.q_len, y.q.as_mut_slice(), false)?;
    finite &= read("delta", meas.delta, meas.delta_len, y.delta.as_mut_slice(), false)?;
    finite &= read("p", meas.p, meas.p_len, y.p.as_mut_slice(), false)?;
    finite &= read("qdot", meas.qdot, meas.qdot_len, y.qdot.as_mut_slice(), true)?;
    if meas.wrench_len > 0 && y.wrench.is_empty() {
        return Err((FLEXARM_ERR_SIZE, "wrench: this controller reads no wrist sensor".into()));
    }
    finite &= read("wrench", meas.wrench, meas.wrench_len, y.wrench.as_mut_slice(), true)?;
    Ok(finite)
}

/// The shared body of the two steps: the measurement, then `desired` (None: the handle's
/// reference at `k`), the law, the command.
///
/// # Safety
/// As [`flexarm_controller_step_desired`]'s.
unsafe fn step_impl(
    what: &str,
    c: *mut FlexarmController,
    k: usize,
    meas: *const FlexarmMeasurement,
    desired: Option<(*const f64, *const f64, *const f64, usize)>,
    command: *mut f64,
    command_len: usize,
) -> i32 {
    // SAFETY: null or a live handle / measurement by the contract.
    let (Some(h), Some(meas)) = (unsafe { c.as_mut() }, unsafe { meas.as_ref() }) else {
        return fail(FLEXARM_ERR_NULL, format!("{what}: null handle or measurement"));
    };
    if command.is_null() {
        return fail(FLEXARM_ERR_NULL, format!("{what}: null command"));
    }
    if command_len != h.n {
        return fail(
            FLEXARM_ERR_SIZE,
            format!("{what}: command has {command_len} values, the controller writes {}", h.n),
        );
    }
    guarded(what, || {
        // SAFETY: the lengths are checked against the handle's sizes inside.
        let finite = match unsafe { read_measurement(meas, &mut h.y) } {
            Ok(f) => f,
            Err((code, msg)) => return fail(code, format!("{what}: {msg}")),
        };
        let mut has_joint = false;
        match desired {
            Some((prev, now, next, len)) => {
                if len != h.dim {
                    return fail(
                        FLEXARM_ERR_SIZE,
                        format!("{what}: desired points of {len} values, the task has {}", h.dim),
                    );
                }
                if prev.is_null() || now.is_null() || next.is_null() {
                    return fail(FLEXARM_ERR_NULL, format!("{what}: null desired point"));
                }
                for (dst, src) in h.pd.iter_mut().zip([prev, now, next]) {
                    // SAFETY: non-null with `dim` readable values by the contract.
                    dst.as_mut_slice().copy_from_slice(unsafe { std::slice::from_raw_parts(src, len) });
                }
                if h.ctl.wants_joint_reference() {
                    match &h.reference {
                        Some(r) if k < r.samples() => has_joint = r.joint_at(k, &mut h.joint),
                        _ => {
                            return fail(
                                FLEXARM_ERR_REFERENCE,
                                format!(
                                    "{what}: {} is a joint-space law and this handle has no joint reference at k = {k}",
                                    h.ctl.name()
                                ),
                            );
                        }
                    }
                }
            }
            None => {
                let Some(r) = &h.reference else {
                    return fail(
                        FLEXARM_ERR_REFERENCE,
                        format!(
                            "{what}: a controller built from a spec has no reference: use flexarm_controller_step_desired"
                        ),
                    );
                };
                if k >= r.samples() {
                    return fail(
                        FLEXARM_ERR_RANGE,
                        format!("{what}: k = {k} is beyond the reference (0..{})", r.samples()),
                    );
                }
                has_joint = flexarm_sim::deploy::desired_at(r, k, &mut h.pd, &mut h.joint);
            }
        }
        let d = flexarm_control::Desired {
            next: &h.pd[2],
            now: &h.pd[1],
            prev: &h.pd[0],
            joint: has_joint.then_some(&h.joint),
        };
        let u = h.ctl.step(k, &h.y, &d);
        // SAFETY: `command` has n writable doubles (checked above).
        unsafe { std::slice::from_raw_parts_mut(command, u.len()) }.copy_from_slice(u.as_slice());
        if finite {
            FLEXARM_OK
        } else {
            fail(FLEXARM_ERR_NONFINITE, format!("{what}: a measurement entry at k = {k} is not finite"))
        }
    })
}

/// One control step at sample `k` (`0 <= k < samples`) from the measurement `meas` and the
/// scenario's reference around `k`; writes the command (`command_len` = n values). Allocation-free
/// when it succeeds.
///
/// # Safety
/// `c` is null or a live handle; `meas` is null or a measurement whose non-null arrays have their
/// lengths of readable doubles; `command` is null or has `command_len` writable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_step(
    c: *mut FlexarmController,
    k: usize,
    meas: *const FlexarmMeasurement,
    command: *mut f64,
    command_len: usize,
) -> i32 {
    // SAFETY: the caller's contract is the function's.
    unsafe { step_impl("flexarm_controller_step", c, k, meas, None, command, command_len) }
}

/// One control step at sample `k` with the desired end points given by the host: `pd_prev`,
/// `pd_now`, `pd_next` (p^d at k-1, k, k+1; `pd_len` = dim values each). For handles built from a
/// spec, and for a scenario's handle driven along another path. A joint-space law takes its joint
/// reference from the scenario (a spec-built one has none: `FLEXARM_ERR_REFERENCE`).
/// Allocation-free when it succeeds.
///
/// # Safety
/// As [`flexarm_controller_step`]'s, and each desired point null or `pd_len` readable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_step_desired(
    c: *mut FlexarmController,
    k: usize,
    meas: *const FlexarmMeasurement,
    pd_prev: *const f64,
    pd_now: *const f64,
    pd_next: *const f64,
    pd_len: usize,
    command: *mut f64,
    command_len: usize,
) -> i32 {
    // SAFETY: the caller's contract is the function's.
    unsafe {
        step_impl(
            "flexarm_controller_step_desired",
            c,
            k,
            meas,
            Some((pd_prev, pd_now, pd_next, pd_len)),
            command,
            command_len,
        )
    }
}

/// The number of diagnostic values the controller reports after each step (0 for a null handle).
///
/// # Safety
/// `c` is null or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_diagnostics_len(c: *const FlexarmController) -> usize {
    // SAFETY: null or a live handle by the contract.
    unsafe { c.as_ref() }.map_or(0, |h| h.names.len())
}

/// The name of diagnostic `i` (owned by the handle, valid until it is freed); null when `i` is out
/// of range or the handle null.
///
/// # Safety
/// `c` is null or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_diagnostic_name(c: *const FlexarmController, i: usize) -> *const c_char {
    // SAFETY: null or a live handle by the contract.
    unsafe { c.as_ref() }.and_then(|h| h.names.get(i)).map_or(std::ptr::null(), |s| s.as_ptr())
}

/// Writes the diagnostics of the last step (`len` = [`flexarm_controller_diagnostics_len`] values).
///
/// # Safety
/// `c` is null or a live handle; `out` is null or has `len` writable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_diagnostics(c: *const FlexarmController, out: *mut f64, len: usize) -> i32 {
    // SAFETY: null or a live handle by the contract.
    let Some(h) = (unsafe { c.as_ref() }) else {
        return fail(FLEXARM_ERR_NULL, "flexarm_controller_diagnostics: null handle".into());
    };
    let v = h.ctl.diagnostics();
    if len != v.len() {
        return fail(
            FLEXARM_ERR_SIZE,
            format!("flexarm_controller_diagnostics: {len} values, the controller has {}", v.len()),
        );
    }
    if len == 0 {
        return FLEXARM_OK;
    }
    if out.is_null() {
        return fail(FLEXARM_ERR_NULL, "flexarm_controller_diagnostics: null output".into());
    }
    // SAFETY: `len` writable doubles by the contract.
    unsafe { std::slice::from_raw_parts_mut(out, len) }.copy_from_slice(v);
    FLEXARM_OK
}
