//! The C ABI's contract, called from Rust as a C host calls it: the status codes and messages of
//! each kind of bad input, the held command on a non-finite sample, reset, and the sizes.
#![allow(unsafe_code)]

use flexarm_ffi::*;
use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};

fn path(name: &str) -> CString {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../models/scenarios/{name}.ron"));
    CString::new(p.to_str().unwrap()).unwrap()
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
        let mut u = [0.0; 2];
        assert_eq!(
            flexarm_controller_step(null_mut(), 0, null(), null(), null(), null(), null(), u.as_mut_ptr()),
            FLEXARM_ERR_NULL
        );
        flexarm_controller_free(null_mut());
        // Sizes, period, samples of the paper's arm; null arrays and a k beyond the reference.
        let h = load("noncollocated");
        let (mut n, mut m, mut dim) = (0, 0, 0);
        assert_eq!(flexarm_controller_sizes(h, &mut n, &mut m, &mut dim), FLEXARM_OK);
        assert_eq!((n, m, dim), (2, 1, 2));
        assert_eq!(flexarm_controller_period(h), 0.005);
        assert_eq!(flexarm_controller_samples(h), 1201);
        assert_eq!(flexarm_controller_commands_voltage(h), 0);
        let (q, d, p) = ([-0.745, 1.64], [-0.1], [0.7, 0.0]);
        assert_eq!(
            flexarm_controller_step(h, 0, q.as_ptr(), null(), p.as_ptr(), null(), null(), u.as_mut_ptr()),
            FLEXARM_ERR_NULL
        );
        assert!(last_error().contains("delta"), "{}", last_error());
        assert_eq!(
            flexarm_controller_step(h, 1201, q.as_ptr(), d.as_ptr(), p.as_ptr(), null(), null(), u.as_mut_ptr()),
            FLEXARM_ERR_RANGE
        );
        assert!(last_error().contains("1201"), "{}", last_error());
        // A good step, then a NaN: the law holds its command and the step says so.
        assert_eq!(
            flexarm_controller_step(h, 0, q.as_ptr(), d.as_ptr(), p.as_ptr(), null(), null(), u.as_mut_ptr()),
            FLEXARM_OK
        );
        let held = u;
        let nan = [f64::NAN, 1.64];
        let mut v = [0.0; 2];
        assert_eq!(
            flexarm_controller_step(h, 1, nan.as_ptr(), d.as_ptr(), p.as_ptr(), null(), null(), v.as_mut_ptr()),
            FLEXARM_ERR_NONFINITE
        );
        assert_eq!(v, held);
        let (mut dg, mut r, mut j) = (0, 0, 0);
        assert_eq!(flexarm_controller_report(h, &mut dg, &mut r, &mut j), FLEXARM_OK);
        assert_eq!(dg, 1);
        // Reset: the first step again gives the first command.
        assert_eq!(flexarm_controller_reset(h), FLEXARM_OK);
        assert_eq!(
            flexarm_controller_step(h, 0, q.as_ptr(), d.as_ptr(), p.as_ptr(), null(), null(), v.as_mut_ptr()),
            FLEXARM_OK
        );
        assert_eq!(v, held);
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
