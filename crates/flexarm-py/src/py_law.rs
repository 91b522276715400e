//! A Python object's `step(k, measurement) -> tau` as a law in flexarm's closed loop
//! (`Scenario.run(controller=obj)`): the scenario's plant, sensors, actuator stage, torque limits
//! and divergence checks, the same sample timing and measurement as a built-in law.

use flexarm_control::{Desired, Law, Measurement, StepReport};
use nalgebra::DVector;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::cell::RefCell;
use std::rc::Rc;

/// The first Python exception of a run (the run stops at its sample: the law then returns NaN).
pub(crate) type Raised = Rc<RefCell<Option<PyErr>>>;

/// The Python controller: `obj.step(k, measurement)` each sample, `obj.reset()` (if it has one)
/// before the run.
pub(crate) struct PyLaw {
    obj: Py<PyAny>,
    namespace: Py<PyAny>,
    tau: DVector<f64>,
    wants_joint: bool,
    raised: Raised,
}

impl PyLaw {
    /// `obj` driving `n` joints; `wants_joint`: the run resolves the joint reference for it (as
    /// for the scenario's own controller).
    pub(crate) fn new(py: Python<'_>, obj: Py<PyAny>, n: usize, wants_joint: bool, raised: Raised) -> PyResult<PyLaw> {
        let namespace = py.import("types")?.getattr("SimpleNamespace")?.unbind();
        Ok(PyLaw { obj, namespace, tau: DVector::zeros(n), wants_joint, raised })
    }

    fn call(&mut self, py: Python<'_>, k: usize, y: &Measurement<f64>, d: &Desired<'_, f64>) -> PyResult<()> {
        let a = |v: &DVector<f64>| crate::arr1(py, v);
        let opt = |v: &DVector<f64>| if v.is_empty() { None } else { Some(crate::arr1(py, v)) };
        let kw = PyDict::new(py);
        kw.set_item("q", a(&y.q))?;
        kw.set_item("delta", a(&y.delta))?;
        kw.set_item("p", a(&y.p))?;
        kw.set_item("qdot", opt(&y.qdot))?;
        kw.set_item("wrench", opt(&y.wrench))?;
        kw.set_item("desired", (a(d.prev), a(d.now), a(d.next)))?;
        match d.joint {
            Some(j) => kw.set_item("joint_desired", (a(&j.prev), a(&j.now), a(&j.next), a(&j.qd), a(&j.qdd)))?,
            None => kw.set_item("joint_desired", py.None())?,
        }
        let m = self.namespace.bind(py).call((), Some(&kw))?;
        let out = self.obj.bind(py).call_method1("step", (k, m))?;
        crate::read_into("the controller's step(k, measurement) return value", &out, &mut self.tau)
    }
}

impl Law<f64> for PyLaw {
    fn wants_joint_reference(&self) -> bool {
        self.wants_joint
    }
    fn reset(&mut self) {
        if self.raised.borrow().is_some() {
            return;
        }
        let r = Python::attach(|py| -> PyResult<()> {
            let obj = self.obj.bind(py);
            if obj.hasattr("reset")? {
                obj.call_method0("reset")?;
            }
            Ok(())
        });
        if let Err(e) = r {
            *self.raised.borrow_mut() = Some(e);
        }
    }
    fn step(&mut self, k: usize, y: &Measurement<f64>, d: &Desired<'_, f64>) -> &DVector<f64> {
        if self.raised.borrow().is_none()
            && let Err(e) = Python::attach(|py| self.call(py, k, y, d))
        {
            *self.raised.borrow_mut() = Some(e);
        }
        if self.raised.borrow().is_some() {
            // The run stops here: a non-finite torque is divergence, recorded at this sample.
            self.tau.fill(f64::NAN);
        }
        &self.tau
    }
    fn report(&self) -> StepReport {
        StepReport::default()
    }
}
