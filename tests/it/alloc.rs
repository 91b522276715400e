//! A counting global allocator: proves that control steps, estimator updates and plant steps
//! allocate nothing after construction. The counter is thread-local and const-initialised, so
//! counting never allocates and tests running in parallel do not interfere.

#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

pub(crate) struct Counting;

thread_local! {
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards every call to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Number of allocations made by this thread while running `f`.
pub(crate) fn allocations<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = COUNT.with(|c| c.get());
    let r = f();
    let after = COUNT.with(|c| c.get());
    (after - before, r)
}

#[test]
fn the_counter_counts() {
    let (n, v) = allocations(|| vec![1u8; 100]);
    assert_eq!(n, 1);
    drop(v);
    let (n, _) = allocations(|| 1 + 1);
    assert_eq!(n, 0);
}

/// The C ABI's step allocates nothing after the first sample (which, for the adaptive law, builds
/// the prior from the measured start, as `every_branch_of_every_step_allocates_nothing` allows),
/// on scenarios of the paper's arm: the handle made once, then the run's measurements stepped
/// through `flexarm_controller_step` as a C host does, each command the run's.
#[test]
#[allow(unsafe_code)]
fn the_c_abi_step_allocates_nothing() {
    use flexarm_ffi::*;
    for name in ["noncollocated", "adaptive", "collocated", "collocated_static", "computed_torque"] {
        let path = crate::sim::scenario_path(name);
        let mut case = flexarm_sim::Case::load(&path).unwrap();
        let tr = case.run().unwrap();
        let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
        let mut h = std::ptr::null_mut();
        // SAFETY: a valid path and out pointer.
        assert_eq!(unsafe { flexarm_controller_load(c.as_ptr(), &mut h) }, FLEXARM_OK);
        let (n, nv, dim) = (tr.n, tr.n + tr.m, tr.dim);
        let mut u = vec![0.0; n];
        let step = |k: usize, u: &mut [f64]| {
            let x = &tr.x[k * nv..(k + 1) * nv];
            // SAFETY: a live handle and arrays of its sizes.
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
            let s = unsafe { flexarm_controller_step(h, k, &y, u.as_mut_ptr(), n) };
            s == FLEXARM_OK && u == &tr.tau[k * n..(k + 1) * n]
        };
        assert!(step(0, &mut u), "{name}: the first command");
        let (count, ok) = allocations(|| {
            let mut ok = true;
            for k in 1..tr.len() {
                ok &= step(k, &mut u);
            }
            ok
        });
        assert!(ok, "{name}: the C ABI's commands are the run's");
        assert_eq!(count, 0, "{name}: {count} allocations in {} steps", tr.len());
        // SAFETY: the live handle, freed once.
        unsafe { flexarm_controller_free(h) };
    }
}
