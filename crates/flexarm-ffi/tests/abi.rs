//! The C ABI's contract, called from Rust as a C host calls it: the status codes and messages of
//! each kind of bad input (null pointers, wrong lengths, non-finite values, a bad file or spec,
//! a sample beyond the reference, a missing reference), the held command on a non-finite sample,
//! reset, the sizes, a law built from a spec stepped with the host's desired points (the
//! scenario's torques bit for bit), and the diagnostics.
#![allow(unsafe_code)]

use flexarm_ffi::*;
use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn path(name: &str) -> CString {
    CString::new(root().join(format!("models/scenarios/{name}.ron")).to_str().unwrap()).unwrap()
}

fn last_error() -> String {
    // SAFETY: the library's NUL-terminated message.
    unsafe { CStr::from_ptr(flexarm_last_error()) }.to_string_lossy().into_owned()
}

fn load(name: &str) -> *mut FlexarmController {
    let mut h = null_mut();
    // SAFETY: a valid path and out pointer.
    assert_eq!(unsafe { flexarm_controller_load(path(name).as_ptr(), &mut h) }, FLEXARM_OK, "{}", last_error());
    h
}

fn meas(q: &[f64], d: &[f64], p: &[f64]) -> FlexarmMeasurement {
    FlexarmMeasurement {
        q: q.as_ptr(),
        q_len: q.len(),
        delta: d.as_ptr(),
        delta_len: d.len(),
        p: p.as_ptr(),
        p_len: p.len(),
        qdot: null(),
        qdot_len: 0,
        wrench: null(),
        wrench_len: 0,
    }
}

#[test]
fn bad_input_gets_its_code_and_a_message() {
    let mut h = null_mut();
    let missing = CString::new("/nonexistent/scenario.ron").unwrap();
    // SAFETY: valid pointers throughout; the null cases are the contract's refusals.
    unsafe {
        assert_eq!(flexarm_controller_load(missing.as_ptr(), &mut h), FLEXARM_ERR_LOAD);
        assert!(last_error().contains("/nonexistent/scenario.ron"), "{}", last_error());
        assert!(h.is_null());
        assert_eq!(flexarm_controller_load(null(), &mut h), FLEXARM_ERR_NULL);
        assert_eq!(flexarm_controller_load(path("noncollocated").as_ptr(), null_mut()), FLEXARM_ERR_NULL);
        // A scenario that does not check: T negative.
        let text =
            std::fs::read_to_string(path("noncollocated").to_str().unwrap()).unwrap().replace("T: 0.005", "T: -0.005");
        let bad = std::env::temp_dir().join("flexarm_ffi_bad_T.ron");
        std::fs::write(&bad, text).unwrap();
        let bad_c = CString::new(bad.to_str().unwrap()).unwrap();
        assert_eq!(flexarm_controller_load(bad_c.as_ptr(), &mut h), FLEXARM_ERR_LOAD);
        assert!(last_error().contains('T'), "{}", last_error());
        // Null handles.
        assert!(flexarm_controller_period(null()).is_nan());
        assert_eq!(flexarm_controller_samples(null()), 0);
        assert_eq!(flexarm_controller_commands_voltage(null()), -1);
        assert_eq!(flexarm_controller_reset(null_mut()), FLEXARM_ERR_NULL);
        assert_eq!(flexarm_controller_diagnostics_len(null()), 0);
        let mut u = [0.0; 2];
        let (q, d, p) = ([-0.745, 1.64], [-0.1], [0.7, 0.0]);
        let y = meas(&q, &d, &p);
        assert_eq!(flexarm_controller_step(null_mut(), 0, &y, u.as_mut_ptr(), 2), FLEXARM_ERR_NULL);
        flexarm_controller_free(null_mut());
        // Sizes, period, samples of the paper's arm.
        let h = load("noncollocated");
        let (mut n, mut m, mut dim) = (0, 0, 0);
        assert_eq!(flexarm_controller_sizes(h, &mut n, &mut m, &mut dim), FLEXARM_OK);
        assert_eq!((n, m, dim), (2, 1, 2));
        assert_eq!(flexarm_controller_period(h), 0.005);
        assert_eq!(flexarm_controller_samples(h), 1201);
        assert_eq!(flexarm_controller_commands_voltage(h), 0);
        // Null arrays, wrong lengths, a k beyond the reference.
        assert_eq!(flexarm_controller_step(h, 0, null(), u.as_mut_ptr(), 2), FLEXARM_ERR_NULL);
        assert_eq!(flexarm_controller_step(h, 0, &y, null_mut(), 2), FLEXARM_ERR_NULL);
        let no_delta = FlexarmMeasurement { delta: null(), ..meas(&q, &d, &p) };
        assert_eq!(flexarm_controller_step(h, 0, &no_delta, u.as_mut_ptr(), 2), FLEXARM_ERR_NULL);
        assert!(last_error().contains("delta"), "{}", last_error());
        let short_q = meas(&q[..1], &d, &p);
        assert_eq!(flexarm_controller_step(h, 0, &short_q, u.as_mut_ptr(), 2), FLEXARM_ERR_SIZE);
        assert!(last_error().contains("q: 1 values, the controller needs 2"), "{}", last_error());
        let long_p = [0.7, 0.0, 0.0];
        assert_eq!(flexarm_controller_step(h, 0, &meas(&q, &d, &long_p), u.as_mut_ptr(), 2), FLEXARM_ERR_SIZE);
        assert_eq!(flexarm_controller_step(h, 0, &y, u.as_mut_ptr(), 3), FLEXARM_ERR_SIZE);
        let w = [0.0; 6];
        let with_wrench = FlexarmMeasurement { wrench: w.as_ptr(), wrench_len: 6, ..meas(&q, &d, &p) };
        assert_eq!(flexarm_controller_step(h, 0, &with_wrench, u.as_mut_ptr(), 2), FLEXARM_ERR_SIZE);
        assert!(last_error().contains("wrist"), "{}", last_error());
        assert_eq!(flexarm_controller_step(h, 1201, &y, u.as_mut_ptr(), 2), FLEXARM_ERR_RANGE);
        assert!(last_error().contains("1201"), "{}", last_error());
        let pd = [0.7, 0.0];
        assert_eq!(
            flexarm_controller_step_desired(h, 0, &y, pd.as_ptr(), pd.as_ptr(), pd.as_ptr(), 3, u.as_mut_ptr(), 2),
            FLEXARM_ERR_SIZE
        );
        // A good step, then a NaN: the law holds its command and the step says so.
        assert_eq!(flexarm_controller_step(h, 0, &y, u.as_mut_ptr(), 2), FLEXARM_OK);
        let held = u;
        let nan = [f64::NAN, 1.64];
        let mut v = [0.0; 2];
        assert_eq!(flexarm_controller_step(h, 1, &meas(&nan, &d, &p), v.as_mut_ptr(), 2), FLEXARM_ERR_NONFINITE);
        assert_eq!(v, held);
        let (mut dg, mut r, mut j) = (0, 0, 0);
        assert_eq!(flexarm_controller_report(h, &mut dg, &mut r, &mut j), FLEXARM_OK);
        assert_eq!(dg, 1);
        // Reset: the first step again gives the first command.
        assert_eq!(flexarm_controller_reset(h), FLEXARM_OK);
        assert_eq!(flexarm_controller_step(h, 0, &y, v.as_mut_ptr(), 2), FLEXARM_OK);
        assert_eq!(v, held);
        flexarm_controller_free(h);
    }
}

/// A law built from a spec on a model file, stepped with the scenario's desired points by the
/// host, gives the scenario's run bit for bit; bad specs, models and seeds are refused; a
/// spec-built handle has no reference of its own.
#[test]
fn a_law_from_a_spec_steps_with_the_hosts_desired_points() {
    let mut case = flexarm_sim::Case::load(root().join("models/scenarios/collocated.ron")).unwrap();
    let tr = case.run().unwrap();
    let r = case.reference().unwrap();
    let spec = CString::new("Collocated(pole: Continuous(-20.0), static_compensation: false)").unwrap();
    let model = CString::new(root().join("models/bodur_sezer_2link.ron").to_str().unwrap()).unwrap();
    let seed = [0.0, 1.0];
    let mut h = null_mut();
    // SAFETY: valid strings, seed and out pointer; a live handle afterwards, freed once.
    unsafe {
        assert_eq!(
            flexarm_controller_from_spec(spec.as_ptr(), model.as_ptr(), 0.005, seed.as_ptr(), 2, &mut h),
            FLEXARM_OK,
            "{}",
            last_error()
        );
        assert_eq!(flexarm_controller_samples(h), 0);
        let (nv, dim) = (tr.n + tr.m, tr.dim);
        let mut u = [0.0; 2];
        let x = &tr.x[..nv];
        assert_eq!(
            flexarm_controller_step(h, 0, &meas(&x[..2], &x[2..], &tr.p_meas[..dim]), u.as_mut_ptr(), 2),
            FLEXARM_ERR_REFERENCE
        );
        for k in 0..tr.len() {
            let x = &tr.x[k * nv..(k + 1) * nv];
            let y = meas(&x[..2], &x[2..], &tr.p_meas[k * dim..(k + 1) * dim]);
            let ki = k as isize;
            let s = flexarm_controller_step_desired(
                h,
                k,
                &y,
                r.pd(ki - 1).as_ptr(),
                r.pd(ki).as_ptr(),
                r.pd(ki + 1).as_ptr(),
                dim,
                u.as_mut_ptr(),
                2,
            );
            assert_eq!(s, FLEXARM_OK, "{}", last_error());
            assert_eq!(u.as_slice(), &tr.tau[k * 2..(k + 1) * 2], "k = {k}");
        }
        flexarm_controller_free(h);
        let bad_spec = CString::new("Collocated(pole: Continuous(20.0), static_compensation: false)").unwrap();
        assert_eq!(
            flexarm_controller_from_spec(bad_spec.as_ptr(), model.as_ptr(), 0.005, null(), 0, &mut h),
            FLEXARM_ERR_LOAD
        );
        assert!(last_error().contains("pole"), "{}", last_error());
        let typo = CString::new("Colocated(pole: Continuous(-20.0))").unwrap();
        assert_eq!(
            flexarm_controller_from_spec(typo.as_ptr(), model.as_ptr(), 0.005, null(), 0, &mut h),
            FLEXARM_ERR_LOAD
        );
        let no_model = CString::new("/nonexistent/model.ron").unwrap();
        assert_eq!(
            flexarm_controller_from_spec(spec.as_ptr(), no_model.as_ptr(), 0.005, null(), 0, &mut h),
            FLEXARM_ERR_LOAD
        );
        assert!(last_error().contains("/nonexistent/model.ron"), "{}", last_error());
        assert_eq!(
            flexarm_controller_from_spec(spec.as_ptr(), model.as_ptr(), 0.0, null(), 0, &mut h),
            FLEXARM_ERR_LOAD
        );
        assert_eq!(
            flexarm_controller_from_spec(spec.as_ptr(), model.as_ptr(), 0.005, seed.as_ptr(), 1, &mut h),
            FLEXARM_ERR_SIZE
        );
        assert_eq!(
            flexarm_controller_from_spec(spec.as_ptr(), model.as_ptr(), 0.005, null(), 2, &mut h),
            FLEXARM_ERR_NULL
        );
    }
}

/// The diagnostics: the adaptive law's names and values after a step, equal to the Rust law's;
/// a wrong length is refused.
#[test]
fn the_diagnostics_are_the_laws() {
    let h = load("adaptive");
    let (sc, model, _) = flexarm_sim::Scenario::load_with_plant(root().join("models/scenarios/adaptive.ron")).unwrap();
    let mut d = flexarm_sim::Deployed::new(&model, &sc).unwrap();
    let (q, dl, p) = ([-0.745, 1.64], [-0.1], [0.7, 0.0]);
    d.y.q.as_mut_slice().copy_from_slice(&q);
    d.y.delta.as_mut_slice().copy_from_slice(&dl);
    d.y.p.as_mut_slice().copy_from_slice(&p);
    let _ = d.step(0);
    let want = d.controller().diagnostics().to_vec();
    let names = d.controller().diagnostic_names();
    assert!(!want.is_empty());
    // SAFETY: a live handle, arrays of its sizes, freed once.
    unsafe {
        let mut u = [0.0; 2];
        assert_eq!(flexarm_controller_step(h, 0, &meas(&q, &dl, &p), u.as_mut_ptr(), 2), FLEXARM_OK);
        let len = flexarm_controller_diagnostics_len(h);
        assert_eq!(len, want.len());
        for (i, name) in names.iter().enumerate() {
            assert_eq!(CStr::from_ptr(flexarm_controller_diagnostic_name(h, i)).to_str().unwrap(), name);
        }
        assert!(flexarm_controller_diagnostic_name(h, len).is_null());
        let mut got = vec![0.0; len];
        assert_eq!(flexarm_controller_diagnostics(h, got.as_mut_ptr(), len), FLEXARM_OK);
        assert_eq!(got, want);
        assert_eq!(flexarm_controller_diagnostics(h, got.as_mut_ptr(), len + 1), FLEXARM_ERR_SIZE);
        flexarm_controller_free(h);
    }
}

#[test]
fn fus_servo_commands_voltages() {
    let h = load("puma560_3j_pd_servo");
    // SAFETY: a live handle, freed once.
    unsafe {
        assert_eq!(flexarm_controller_commands_voltage(h), 1);
        flexarm_controller_free(h);
    }
}
