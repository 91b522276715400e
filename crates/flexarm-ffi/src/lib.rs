//! flexarm's C ABI: a scenario's controller, loaded from its file and stepped once per sample
//! from a C or C++ host (a robot's real-time thread, a ros2_control hardware loop). The header is
//! `include/flexarm.h` (cbindgen's output from this file; `tests/header.rs` regenerates it and
//! fails when the committed one is stale); `examples/c/replay.c` and `examples/cpp/` use it, and
//! docs/embedding.md says how to build and link.
//!
//! The controller is [`flexarm_sim::Deployed`]: the law the scenario names, built on its
//! controller model, with the scenario's reference (its task path, and its joint path where the
//! law reads one), exactly what `flexarm run` steps. The host gives the measurement of sample `k`
//! (`q`, `delta`, `p`, optionally `qdot` and a wrist wrench) and gets the command (torques, or
//! volts for a scenario with dc motors).
//!
//! Contract:
//! - Every function returns a status code (`FLEXARM_OK` = 0, else one of the `FLEXARM_ERR_*`),
//!   except the getters, which return a neutral value on a null handle. After an error,
//!   [`flexarm_last_error`] gives the message (per thread, valid until the next call on it).
//! - Arrays are `double` of the lengths [`flexarm_controller_sizes`] gives (`n`, `m`, `dim`; the
//!   wrench 6); a null pointer is refused, except `qdot` (null: zero rates, for laws that do not
//!   read them), `wrench` (null: none) and `delta` when `m = 0`.
//! - [`flexarm_controller_step`] allocates nothing and does not panic through the boundary (a
//!   panic is caught and reported as `FLEXARM_ERR_PANIC`); a non-finite measurement entry gives
//!   `FLEXARM_ERR_NONFINITE` with the law's held command written out.
//! - A handle is used from one thread at a time; distinct handles are independent.

// The C boundary is raw pointers; each use states what the caller guarantees.
#![allow(unsafe_code)]
#![allow(non_snake_case)] // T, the paper's sampling period

use flexarm_sim::{Deployed, Scenario};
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

/// A scenario's controller with its reference (opaque to C).
pub struct FlexarmController {
    d: Deployed,
    n: usize,
    m: usize,
    dim: usize,
    T: f64,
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
            Deployed::new(&model, &sc).map(|d| (d, model.n(), model.m(), model.task_space().dim(), sc.T))
        });
        match loaded {
            Ok((d, n, m, dim, T)) => {
                let h = Box::new(FlexarmController { d, n, m, dim, T });
                // SAFETY: `out` is non-null and writable by the caller's contract.
                unsafe { *out = Box::into_raw(h) };
                FLEXARM_OK
            }
            Err(e) => fail(FLEXARM_ERR_LOAD, format!("{path}: {e}")),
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

/// The number of samples of the scenario's reference (`k = 0 .. samples - 1`); 0 for a null handle.
///
/// # Safety
/// `c` is null or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_samples(c: *const FlexarmController) -> usize {
    // SAFETY: null or a live handle by the contract.
    unsafe { c.as_ref() }.map_or(0, |h| h.d.samples())
}

/// Whether the command is armature voltages (1: a scenario with dc motors) or torques (0); -1 for
/// a null handle.
///
/// # Safety
/// `c` is null or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_commands_voltage(c: *const FlexarmController) -> i32 {
    // SAFETY: null or a live handle by the contract.
    unsafe { c.as_ref() }
        .map_or(-1, |h| i32::from(matches!(h.d.controller().command(), flexarm_control::Command::Voltage)))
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
        h.d.controller_mut().reset();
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
    let r = h.d.controller().report();
    // SAFETY: non-null and writable by the contract.
    unsafe {
        *degraded = i32::from(r.degraded);
        *estimator_reset = i32::from(r.estimator_reset);
        *estimator_rejected = i32::from(r.estimator_rejected);
    }
    FLEXARM_OK
}

/// Copies `len` values from `src` into `dst`; false if any is not finite.
///
/// # Safety
/// `src` points to `dst.len()` readable doubles.
unsafe fn read(src: *const f64, dst: &mut [f64]) -> bool {
    // SAFETY: by the caller.
    let s = unsafe { std::slice::from_raw_parts(src, dst.len()) };
    dst.copy_from_slice(s);
    s.iter().all(|v| v.is_finite())
}

/// One control step at sample `k` (`0 <= k < samples`): the measurement `q` (n), `delta` (m),
/// `p` (dim), `qdot` (n; null: zero rates), `wrench` (6, for a scenario with a wrist sensor;
/// null: none) and the scenario's reference around `k`; writes the command (n) to `command`.
/// Allocation-free.
///
/// # Safety
/// `c` is null or a live handle; the non-null arrays have the lengths above; `command` is null or
/// has `n` writable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn flexarm_controller_step(
    c: *mut FlexarmController,
    k: usize,
    q: *const f64,
    delta: *const f64,
    p: *const f64,
    qdot: *const f64,
    wrench: *const f64,
    command: *mut f64,
) -> i32 {
    // SAFETY: null or a live handle by the contract.
    let Some(h) = (unsafe { c.as_mut() }) else {
        return fail(FLEXARM_ERR_NULL, "flexarm_controller_step: null handle".into());
    };
    if q.is_null() || p.is_null() || command.is_null() || (delta.is_null() && h.m > 0) {
        return fail(
            FLEXARM_ERR_NULL,
            "flexarm_controller_step: q, delta (when m > 0), p and command must not be null".into(),
        );
    }
    guarded("flexarm_controller_step", || {
        let y = &mut h.d.y;
        // SAFETY: the lengths are the handle's sizes, by the contract.
        let mut finite = unsafe { read(q, y.q.as_mut_slice()) & read(p, y.p.as_mut_slice()) };
        if h.m > 0 {
            // SAFETY: as above.
            finite &= unsafe { read(delta, y.delta.as_mut_slice()) };
        }
        if qdot.is_null() {
            y.qdot.fill(0.0);
        } else {
            // SAFETY: as above.
            finite &= unsafe { read(qdot, y.qdot.as_mut_slice()) };
        }
        if !wrench.is_null() && !y.wrench.is_empty() {
            // SAFETY: as above (6 values).
            finite &= unsafe { read(wrench, y.wrench.as_mut_slice()) };
        }
        let samples = h.d.samples();
        let Some(u) = h.d.step(k) else {
            return fail(
                FLEXARM_ERR_RANGE,
                format!("flexarm_controller_step: k = {k} is beyond the reference (0..{samples})"),
            );
        };
        // SAFETY: `command` has n writable doubles by the contract.
        unsafe { std::slice::from_raw_parts_mut(command, u.len()) }.copy_from_slice(u.as_slice());
        if finite {
            FLEXARM_OK
        } else {
            fail(
                FLEXARM_ERR_NONFINITE,
                format!("flexarm_controller_step: a measurement entry at k = {k} is not finite"),
            )
        }
    })
}
