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
        let m = measurement(py, self.namespace.bind(py), y, d)?;
        let out = self.obj.bind(py).call_method1("step", (k, m))?;
        crate::read_into("the controller's step(k, measurement) return value", &out, &mut self.tau)
    }
}

/// The measurement a Python controller gets: `q`, `delta`, `p`, `qdot`, `wrench` (numpy; `None`
/// for an absent sensor), `desired` and `joint_desired`, as a `types.SimpleNamespace` (`namespace`).
pub(crate) fn measurement<'py>(
    py: Python<'py>,
    namespace: &Bound<'py, PyAny>,
    y: &Measurement<f64>,
    d: &Desired<'_, f64>,
) -> PyResult<Bound<'py, PyAny>> {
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
    namespace.call((), Some(&kw))
}

/// `Scenario.plant()`: the scenario's loop a sample at a time, for a user's own controller loop.
#[pyclass(name = "Plant", module = "flexarm._native", unsendable)]
pub(crate) struct PyPlant {
    pub(crate) scenario: flexarm_sim::Scenario,
    pub(crate) model: std::sync::Arc<flexarm_model::Model>,
    pub(crate) plant_model: Option<std::sync::Arc<flexarm_model::Model>>,
    st: flexarm_sim::Stepper,
    namespace: Py<PyAny>,
    tau: DVector<f64>,
    done: bool,
}

impl PyPlant {
    /// The plant of `scenario`, its initial state `x0`, `v0` when given (else the scenario's).
    pub(crate) fn new(
        py: Python<'_>,
        mut scenario: flexarm_sim::Scenario,
        model: std::sync::Arc<flexarm_model::Model>,
        plant_model: Option<std::sync::Arc<flexarm_model::Model>>,
        x0: Option<(Vec<f64>, Vec<f64>)>,
    ) -> PyResult<PyPlant> {
        if let Some((x, v)) = x0 {
            scenario.initial = flexarm_sim::Initial::Given { x, v };
        }
        let mut case =
            flexarm_sim::Case::new(scenario.clone(), (*model).clone(), plant_model.as_ref().map(|p| (**p).clone()))
                .map_err(crate::scenario_err)?;
        let mut st = case.stepper().map_err(crate::scenario_err)?;
        let tr = st.trace_mut();
        tr.controller = "user".into();
        tr.diag_names.clear();
        let done = !st.observe();
        let namespace = py.import("types")?.getattr("SimpleNamespace")?.unbind();
        let n = model.n();
        Ok(PyPlant { scenario, model, plant_model, st, namespace, tau: DVector::zeros(n), done })
    }

    fn now<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let m = measurement(py, self.namespace.bind(py), self.st.measurement(), &self.st.desired())?;
        m.setattr("k", self.st.k())?;
        Ok(m)
    }
}

#[pymethods]
impl PyPlant {
    /// Back to the start (the scenario's initial state, or `x0`, `v0` (zeros) when given; the
    /// sensor noise restarts from its seed); returns the measurement of sample 0.
    #[pyo3(signature = (x0 = None, v0 = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        x0: Option<Vec<f64>>,
        v0: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let nv = self.model.nv();
        let given = x0.map(|x| (x, v0.unwrap_or_else(|| vec![0.0; nv])));
        *self = PyPlant::new(py, self.scenario.clone(), self.model.clone(), self.plant_model.clone(), given)?;
        self.now(py)
    }
    /// The measurement of the current sample (what `reset` and `step` return).
    fn measurement<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.now(py)
    }
    /// Applies `tau` (n torques, or the armature voltages of a voltage law) over one period T
    /// (the scenario's torque limits, actuator stage, integrator and substeps) and returns the
    /// next sample's measurement. After the scenario's last sample, a divergence or a non-finite
    /// `tau`, `done` is true and a further `step` raises.
    fn step<'py>(&mut self, py: Python<'py>, tau: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        if self.done {
            return Err(crate::ScenarioError::new_err(match &self.st.trace().divergence {
                Some(d) => format!("the run has ended: {} at t = {} s", d.what, d.t),
                None => "the run has ended: the scenario's last sample was stepped".to_string(),
            }));
        }
        crate::read_into("tau", tau, &mut self.tau)?;
        let applied = self.st.apply(&self.tau, StepReport::default(), &[]);
        self.done = !applied || self.st.k() >= self.st.samples() || !self.st.observe();
        self.now(py)
    }
    /// The sample the next `step` applies its torque from.
    #[getter]
    fn k(&self) -> usize {
        self.st.k()
    }
    /// Its time (s).
    #[getter]
    fn t(&self) -> f64 {
        self.st.k() as f64 * self.scenario.T
    }
    /// The plant's state (x, v): coordinates [q; delta] and their rates, the truth (not measured).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> (crate::Arr1<'py>, crate::Arr1<'py>) {
        (crate::arr1(py, &self.st.plant().x), crate::arr1(py, &self.st.plant().v))
    }
    /// Whether the run has ended (its last sample, or a divergence).
    #[getter]
    fn done(&self) -> bool {
        self.done
    }
    /// The divergence that ended the run, if one did.
    #[getter]
    fn divergence(&self) -> Option<String> {
        self.st.trace().divergence.as_ref().map(|d| format!("t = {} s: {}", d.t, d.what))
    }
    /// The run so far, as `Scenario.run` records it.
    fn trace(&self) -> crate::PyTrace {
        crate::PyTrace {
            tr: self.st.trace().clone(),
            sc: self.scenario.clone(),
            model: self.model.clone(),
            controller_seconds: None,
        }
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
