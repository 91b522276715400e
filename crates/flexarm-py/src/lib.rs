//! The native part of the `flexarm` Python package (`flexarm._native`): models, dynamics on
//! flat float lists, scenarios, runs and sweeps. The Python layer (`python/flexarm/__init__.py`)
//! checks shapes, converts to and from numpy arrays and documents the API; errors carry the
//! Rust messages (`ModelError`, `ScenarioError`, subclasses of `FlexarmError`).

#![allow(non_snake_case, unreachable_pub)]

use flexarm_dynamics::{self as dy, Data};
use flexarm_model::{Model, Sources};
use flexarm_sim::sweep::{Factor, Samples};
use flexarm_sim::{Scenario, Trace, edit};
use nalgebra::DVector;
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use std::path::PathBuf;

mod py_law;
use std::sync::Arc;

create_exception!(flexarm, FlexarmError, PyException, "Base class of flexarm's errors.");
create_exception!(flexarm, ModelError, FlexarmError, "A model description (URDF + RON) was refused.");
create_exception!(flexarm, ScenarioError, FlexarmError, "A scenario was refused, or could not run.");

fn model_err(e: impl std::fmt::Display) -> PyErr {
    ModelError::new_err(e.to_string())
}

fn scenario_err(e: impl std::fmt::Display) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

/// An immutable model (Model of eq. (2.1): `n` actual joints, `m` fictitious joints).
#[pyclass(name = "Model", module = "flexarm._native", frozen)]
pub struct PyModel {
    inner: Arc<Model>,
}

#[pymethods]
impl PyModel {
    /// Loads a RON model description and the URDF it names.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<PyModel> {
        Ok(PyModel { inner: Arc::new(Model::from_file(&path).map_err(model_err)?) })
    }

    /// Builds a model from the URDF and RON texts.
    #[staticmethod]
    fn from_strings(urdf: &str, ron: &str) -> PyResult<PyModel> {
        let m =
            Model::from_strs(ron, urdf, Sources { ron: "<ron string>", urdf: "<urdf string>" }).map_err(model_err)?;
        Ok(PyModel { inner: Arc::new(m) })
    }

    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_string()
    }
    #[getter]
    fn n(&self) -> usize {
        self.inner.n()
    }
    #[getter]
    fn m(&self) -> usize {
        self.inner.m()
    }
    #[getter]
    fn nv(&self) -> usize {
        self.inner.nv()
    }
    #[getter]
    fn dim(&self) -> usize {
        self.inner.task_space().dim()
    }
    #[getter]
    fn task_space(&self) -> String {
        format!("{:?}", self.inner.task_space())
    }
    #[getter]
    fn coordinate_names(&self) -> Vec<String> {
        flexarm_report::coordinate_names(&self.inner)
    }
    #[getter]
    fn stiffness(&self) -> Vec<f64> {
        self.inner.stiffness().to_vec()
    }
    /// The diagonal of `B_qq` (n): the actuators' viscous damping, eq. (2.1) (N m s/rad).
    #[getter]
    fn damping(&self) -> Vec<f64> {
        self.inner.damping().to_vec()
    }
    #[getter]
    fn total_mass(&self) -> f64 {
        self.inner.total_mass()
    }
    /// The model summary (`Model::summary`), and the lowest flexible modes at `x` (default: all
    /// coordinates zero) with the joints locked and free (`flexarm_timescale::modes`).
    #[pyo3(signature = (x = None))]
    fn summary(&self, x: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
        use flexarm_timescale::modes::{Joints, modes};
        let mut s = self.inner.summary();
        if self.inner.m() == 0 {
            return Ok(s);
        }
        let mut at = DVector::zeros(self.inner.nv());
        if let Some(x) = x {
            read_into("x", x, &mut at)?;
        }
        let lowest = |j| modes(&self.inner, &at, j).and_then(|md| md.hz.first().copied());
        let f =
            |v: Option<f64>| v.map_or("none (mass matrix not positive definite)".to_string(), |h| format!("{h:.3} Hz"));
        if !s.ends_with('\n') {
            s.push('\n');
        }
        s.push_str(&format!(
            "lowest flexible mode at x = {:?}: {} with the joints locked, {} free\n",
            at.as_slice(),
            f(lowest(Joints::Locked)),
            f(lowest(Joints::Free))
        ));
        Ok(s)
    }
}

/// A dynamics workspace (`Data`) sized once for a model. Arguments: float64 numpy arrays (read in
/// place), or any sequence of real numbers; results: new numpy arrays.
#[pyclass(name = "Workspace", module = "flexarm._native", subclass)]
pub struct PyWorkspace {
    model: Arc<Model>,
    data: Data<f64>,
    x: DVector<f64>,
    v: DVector<f64>,
    a: DVector<f64>,
    tau: DVector<f64>,
}

/// Reads argument `name` (`len` real numbers) into `dst`: a 1-D float64 array without a copy
/// through Python, else any sequence of real numbers. Refuses other shapes, dtypes and non-finite
/// values, naming the argument.
#[allow(unsafe_code)] // the numpy view below: see its SAFETY note
fn read_into(name: &str, obj: &Bound<'_, PyAny>, dst: &mut DVector<f64>) -> PyResult<()> {
    use numpy::{PyArray1, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
    let len = dst.len();
    if let Ok(arr) = obj.cast::<PyArray1<f64>>() {
        // SAFETY: the values are copied at once, with the GIL held and no Python code running in
        // between, and no Rust code of this module keeps a mutable view of a numpy array. The
        // borrow tracking of `readonly()` (a shared borrow-flag table, looked up per call) is
        // skipped: it cost a third of a small kernel's call time. As with any C extension,
        // a thread that writes the same array with the GIL released races with this copy.
        if arr.len() != len {
            return Err(PyValueError::new_err(format!("{name}: expected shape ({len},), got ({},)", arr.len())));
        }
        match unsafe { arr.as_slice() } {
            Ok(s) => dst.copy_from_slice(s),
            Err(_) => {
                let view = unsafe { arr.as_array() };
                for (d, s) in dst.iter_mut().zip(view.iter()) {
                    *d = *s;
                }
            }
        }
    } else if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        let shape = arr.shape().to_vec();
        if shape.len() != 1 || shape[0] != len {
            return Err(PyValueError::new_err(format!("{name}: expected shape ({len},), got {shape:?}")));
        }
        let kind = arr.dtype().kind();
        if !matches!(kind, b'i' | b'u' | b'f') {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "{name}: expected {len} real numbers (float64), got an array of dtype kind '{}'",
                kind as char
            )));
        }
        let v: Vec<f64> = obj.extract().map_err(|e| pyo3::exceptions::PyTypeError::new_err(format!("{name}: {e}")))?;
        dst.copy_from_slice(&v);
    } else {
        let v: Vec<f64> = obj.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "{name}: expected {len} real numbers (float64), got {}",
                obj.get_type().name().map(|n| n.to_string()).unwrap_or_default()
            ))
        })?;
        if v.len() != len {
            return Err(PyValueError::new_err(format!("{name}: expected shape ({len},), got ({},)", v.len())));
        }
        dst.copy_from_slice(&v);
    }
    if let Some(i) = dst.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!("{name}[{i}] = {} is not finite", dst[i])));
    }
    Ok(())
}

type Arr1<'py> = Bound<'py, numpy::PyArray1<f64>>;
type Arr2<'py> = Bound<'py, numpy::PyArray2<f64>>;

fn arr1<'py>(py: Python<'py>, v: &DVector<f64>) -> Arr1<'py> {
    numpy::PyArray1::from_slice(py, v.as_slice())
}

/// A new C-order numpy array with the matrix's entries (one allocation, no intermediate buffer).
#[allow(unsafe_code)] // an uninitialised array filled before anyone sees it
fn arr2<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> PyResult<Arr2<'py>> {
    use numpy::PyArrayMethods;
    let (r, c) = (m.nrows(), m.ncols());
    // SAFETY: a fresh, C-contiguous, uninitialised array that nothing else sees yet; every entry
    // is written below before it is returned.
    let out = unsafe { numpy::PyArray2::<f64>::new(py, [r, c], false) };
    let dst = unsafe { out.as_slice_mut() }.map_err(|e| PyValueError::new_err(e.to_string()))?;
    write_c_order(m, dst);
    Ok(out)
}

/// The column-major `m` into the row-major `dst` (`rows * cols` entries), without index checks
/// in the loop: each column of `m` is a contiguous slice, spread with a stride of `cols`.
fn write_c_order(m: &nalgebra::DMatrix<f64>, dst: &mut [f64]) {
    let c = m.ncols();
    debug_assert_eq!(dst.len(), m.len());
    for (j, col) in m.as_slice().chunks_exact(m.nrows().max(1)).enumerate() {
        for (d, s) in dst[j..].iter_mut().step_by(c).zip(col) {
            *d = *s;
        }
    }
}

fn writable_err(name: &str) -> PyErr {
    PyValueError::new_err(format!("out: {name}"))
}

/// `v` into `out` (a writeable float64 array of shape (len,)) and `out` returned, or a new array.
#[allow(unsafe_code)] // the numpy view below: see its SAFETY note
fn out1<'py>(py: Python<'py>, v: &DVector<f64>, out: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyAny>> {
    use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
    let Some(o) = out else { return Ok(arr1(py, v).into_any()) };
    let arr = o.cast::<PyArray1<f64>>().map_err(|_| writable_err("expected a 1-D float64 numpy array"))?;
    if arr.len() != v.len() {
        return Err(writable_err(&format!("expected shape ({},), got ({},)", v.len(), arr.len())));
    }
    // SAFETY: reads the flags of a live array object.
    if unsafe { (*arr.as_array_ptr()).flags } & numpy::npyffi::NPY_ARRAY_WRITEABLE == 0 {
        return Err(writable_err("the array is read-only"));
    }
    // SAFETY: written at once with the GIL held, no Python code running in between, and no other
    // view of this module's outlives the call (as in `read_into`).
    let mut view = unsafe { arr.as_array_mut() };
    for (d, s) in view.iter_mut().zip(v.iter()) {
        *d = *s;
    }
    Ok(o.clone())
}

/// `m` into `out` (a writeable float64 array of shape (rows, cols), any memory order) and `out`
/// returned, or a new C-order array.
#[allow(unsafe_code)] // the numpy view below: see its SAFETY note
fn out2<'py>(
    py: Python<'py>,
    m: &nalgebra::DMatrix<f64>,
    out: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    use numpy::{PyArray2, PyArrayMethods, PyUntypedArrayMethods};
    let Some(o) = out else { return Ok(arr2(py, m)?.into_any()) };
    let arr = o.cast::<PyArray2<f64>>().map_err(|_| writable_err("expected a 2-D float64 numpy array"))?;
    let shape = arr.shape();
    if shape != [m.nrows(), m.ncols()] {
        return Err(writable_err(&format!("expected shape ({}, {}), got {shape:?}", m.nrows(), m.ncols())));
    }
    // SAFETY: reads the flags of a live array object.
    if unsafe { (*arr.as_array_ptr()).flags } & numpy::npyffi::NPY_ARRAY_WRITEABLE == 0 {
        return Err(writable_err("the array is read-only"));
    }
    // SAFETY: as in `out1`.
    let mut view = unsafe { arr.as_array_mut() };
    for ((i, j), d) in view.indexed_iter_mut() {
        *d = m[(i, j)];
    }
    Ok(o.clone())
}

#[pymethods]
impl PyWorkspace {
    #[new]
    fn new(model: &PyModel) -> PyWorkspace {
        let (n, nv) = (model.inner.n(), model.inner.nv());
        PyWorkspace {
            model: model.inner.clone(),
            data: Data::new(&model.inner),
            x: DVector::zeros(nv),
            v: DVector::zeros(nv),
            a: DVector::zeros(nv),
            tau: DVector::zeros(n),
        }
    }
    /// Inertia matrix `A(x)` of eq. (2.1) with armature (CRBA), (nv, nv).
    #[pyo3(signature = (x, *, out = None))]
    fn mass_matrix<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        read_into("x", x, &mut self.x)?;
        out2(py, dy::inertia(&self.model, &mut self.data, &self.x), out)
    }
    /// Bias `C(x, v)` of eq. (2.1) (Coriolis, centrifugal and gravity forces).
    #[pyo3(signature = (x, v, *, out = None))]
    fn bias<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        read_into("x", x, &mut self.x)?;
        read_into("v", v, &mut self.v)?;
        out1(py, dy::bias(&self.model, &mut self.data, &self.x, &self.v), out)
    }
    /// Gravity forces `g(x)`.
    #[pyo3(signature = (x, *, out = None))]
    fn gravity<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        read_into("x", x, &mut self.x)?;
        out1(py, dy::gravity(&self.model, &mut self.data, &self.x), out)
    }
    /// Coriolis matrix with `C(x, v) v` the velocity part of the bias, (nv, nv).
    #[pyo3(signature = (x, v, *, out = None))]
    fn coriolis_matrix<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        read_into("x", x, &mut self.x)?;
        read_into("v", v, &mut self.v)?;
        out2(py, dy::coriolis_matrix(&self.model, &mut self.data, &self.x, &self.v), out)
    }
    /// Recursive Newton-Euler `A(x) a + C(x, v)` (no armature, springs or damping).
    #[pyo3(signature = (x, v, a, *, out = None))]
    fn rnea<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        a: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        read_into("x", x, &mut self.x)?;
        read_into("v", v, &mut self.v)?;
        read_into("a", a, &mut self.a)?;
        out1(py, dy::rnea(&self.model, &mut self.data, &self.x, &self.v, &self.a), out)
    }
    /// Left side of (2.1)+(2.2): `A a + B v + C + [0; K_s delta + K_d delta_dot]`.
    #[pyo3(signature = (x, v, a, *, out = None))]
    fn inverse_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        a: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        read_into("x", x, &mut self.x)?;
        read_into("v", v, &mut self.v)?;
        read_into("a", a, &mut self.a)?;
        out1(py, dy::inverse_dynamics(&self.model, &mut self.data, &self.x, &self.v, &self.a), out)
    }
    /// Forward dynamics of (2.1)+(2.2) under the actuator torques `tau` (n values).
    #[pyo3(signature = (x, v, tau, *, out = None))]
    fn forward_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        read_into("x", x, &mut self.x)?;
        read_into("v", v, &mut self.v)?;
        read_into("tau", tau, &mut self.tau)?;
        out1(py, dy::forward_dynamics(&self.model, &mut self.data, &self.x, &self.v, &self.tau), out)
    }
    /// The end point's task coordinates `p(x)`.
    #[pyo3(signature = (x, *, out = None))]
    fn end_point<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        read_into("x", x, &mut self.x)?;
        out1(py, dy::end_point(&self.model, &mut self.data, &self.x), out)
    }
    /// The task Jacobian `dp/dx`, (dim, nv).
    #[pyo3(signature = (x, *, out = None))]
    fn jacobian<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        read_into("x", x, &mut self.x)?;
        out2(py, dy::jacobian(&self.model, &mut self.data, &self.x), out)
    }
    /// `J_dot(x, v) v`.
    #[pyo3(signature = (x, v, *, out = None))]
    fn jdot_v<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        read_into("x", x, &mut self.x)?;
        read_into("v", v, &mut self.v)?;
        out1(py, dy::jdot_v(&self.model, &mut self.data, &self.x, &self.v), out)
    }
    /// The continuous linear model about `(x, v, tau)`, exactly (dual numbers): `(A, B, C, D,
    /// states, inputs, outputs)` with `s = [x; v]`; outputs by name (a coordinate, `<name>_dot`,
    /// `end_point`, `end_point.x`), default the end point.
    #[pyo3(signature = (x, v, tau, outputs = None))]
    #[allow(clippy::type_complexity)]
    fn linearize<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        outputs: Option<Vec<String>>,
    ) -> PyResult<(Arr2<'py>, Arr2<'py>, Arr2<'py>, Arr2<'py>, Vec<String>, Vec<String>, Vec<String>)> {
        read_into("x", x, &mut self.x)?;
        read_into("v", v, &mut self.v)?;
        read_into("tau", tau, &mut self.tau)?;
        let names: Vec<String> = outputs.unwrap_or_default();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let lin = flexarm_dynamics::linear::linearise_named(&self.model, &self.x, &self.v, &self.tau, &refs)
            .map_err(|e| PyValueError::new_err(format!("outputs: {e}")))?;
        Ok((
            arr2(py, &lin.A)?,
            arr2(py, &lin.B)?,
            arr2(py, &lin.C)?,
            arr2(py, &lin.D)?,
            lin.states,
            lin.inputs,
            lin.outputs,
        ))
    }
    /// The flexible modes at `x`: (frequencies in Hz, mode shapes m x m as columns); joints locked or free.
    #[pyo3(signature = (x, free = false))]
    fn modes<'py>(&mut self, py: Python<'py>, x: &Bound<'py, PyAny>, free: bool) -> PyResult<(Arr1<'py>, Arr2<'py>)> {
        read_into("x", x, &mut self.x)?;
        let j = if free { flexarm_timescale::modes::Joints::Free } else { flexarm_timescale::modes::Joints::Locked };
        let md = flexarm_timescale::modes::modes(&self.model, &self.x, j).ok_or_else(|| {
            PyValueError::new_err(
                "no flexible modes: no fictitious joints, or the mass matrix is not positive definite",
            )
        })?;
        Ok((numpy::PyArray1::from_vec(py, md.hz), arr2(py, &md.shapes)?))
    }
}

/// A scenario: its RON text (edited in place by `set`) and the file it stands for.
#[pyclass(name = "Scenario", module = "flexarm._native")]
pub struct PyScenario {
    path: PathBuf,
    text: String,
    sc: Scenario,
    model: Arc<Model>,
    plant: Option<Arc<Model>>,
}

impl PyScenario {
    /// `Scenario.run(controller=obj)`: the Python controller on the scenario's loop, named by
    /// its class; it gets the joint reference when the scenario's own controller reads it.
    fn run_python(&self, py: Python<'_>, obj: Py<PyAny>) -> PyResult<PyTrace> {
        let case =
            flexarm_sim::Case::new(self.sc.clone(), (*self.model).clone(), self.plant.as_ref().map(|p| (**p).clone()))
                .map_err(scenario_err)?;
        let name: String = obj.bind(py).get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "python".into());
        let raised: py_law::Raised = Default::default();
        let wants_joint = case.controller().wants_joint_reference();
        let law = py_law::PyLaw::new(py, obj, self.model.n(), wants_joint, raised.clone())?;
        let mut built = flexarm_control::Built::new(law, name, self.sc.T);
        let result = case.run_with(&mut built);
        let raised = raised.borrow_mut().take();
        match (raised, result) {
            (Some(e), Ok(tr)) => {
                let trace = PyTrace { tr, sc: self.sc.clone(), model: self.model.clone(), controller_seconds: None };
                e.value(py).setattr("trace", Py::new(py, trace)?)?;
                Err(e)
            }
            (Some(e), Err(_)) => Err(e),
            (None, result) => {
                let tr = result.map_err(scenario_err)?;
                Ok(PyTrace { tr, sc: self.sc.clone(), model: self.model.clone(), controller_seconds: None })
            }
        }
    }

    fn from_text(path: PathBuf, text: String) -> PyResult<PyScenario> {
        let (sc, model, plant) = Scenario::load_with_plant_str(&text, &path).map_err(scenario_err)?;
        Ok(PyScenario { path, text, sc, model: Arc::new(model), plant: plant.map(Arc::new) })
    }
}

#[pymethods]
impl PyScenario {
    /// Reads a scenario file and its model(s), validated.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<PyScenario> {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| ScenarioError::new_err(format!("cannot read {}: {e}", path.display())))?;
        PyScenario::from_text(path, text)
    }
    /// A scenario from its RON text standing for the file `path` (model paths relative to it).
    #[staticmethod]
    fn from_ron(text: String, path: PathBuf) -> PyResult<PyScenario> {
        PyScenario::from_text(path, text)
    }
    /// The file the scenario stands for.
    #[getter]
    fn path(&self) -> String {
        self.path.display().to_string()
    }
    /// Sets a field by its RON path to the RON text `value` (`set("T", "0.004")`,
    /// `set("controller.forgetting", "0.95")`); validated like a file; on refusal nothing changes.
    fn set(&mut self, field: &str, value: &str) -> PyResult<()> {
        let text =
            edit::apply(&self.text, field, value).map_err(|e| ScenarioError::new_err(format!("{field}: {e}")))?;
        *self = PyScenario::from_text(self.path.clone(), text)?;
        Ok(())
    }
    /// The scenario's RON text (with the edits).
    fn to_ron(&self) -> String {
        self.text.clone()
    }
    #[getter]
    fn name(&self) -> String {
        self.sc.name.clone()
    }
    #[getter]
    fn T(&self) -> f64 {
        self.sc.T
    }
    #[getter]
    fn h(&self) -> f64 {
        self.sc.h
    }
    #[getter]
    fn duration(&self) -> f64 {
        self.sc.trajectory.duration
    }
    /// Per-joint torque limits (N m); empty: unlimited.
    #[getter]
    fn torque_limits(&self) -> Vec<f64> {
        self.sc.torque_limits.clone()
    }
    #[getter]
    fn model(&self) -> PyModel {
        PyModel { inner: self.model.clone() }
    }
    /// The scenario's loop linearised at time `t` of its run, as JSON text
    /// (`flexarm_report::loops::loop_json`): margins, closed-loop poles, the plant's and the
    /// controller's matrices and each loop-at-a-time transfer.
    fn linearize_json(&self, py: Python<'_>, t: f64) -> PyResult<String> {
        let (model, plant, sc) = (self.model.clone(), self.plant.clone(), self.sc.clone());
        py.detach(move || -> Result<String, String> {
            let mut case =
                flexarm_sim::Case::new(sc, (*model).clone(), plant.map(|p| (*p).clone())).map_err(|e| e.to_string())?;
            let T = case.scenario().T;
            if !(t.is_finite() && t >= 0.0) {
                return Err(format!("t = {t}: a time of the run (s, >= 0)"));
            }
            let tr = case.run().map_err(|e| e.to_string())?;
            let k = (t / T).round() as usize;
            let la = flexarm_report::loops::loop_at(&mut case, &tr, k)?;
            Ok(flexarm_report::loops::loop_json(&la).to_string())
        })
        .map_err(ScenarioError::new_err)
    }
    /// Runs the scenario (the GIL released): the recorded trace. With `controller`, a Python
    /// object with `step(k, measurement) -> tau` (and optionally `reset()`) runs in place of the
    /// scenario's controller, the GIL held; its first exception stops the run and is raised with
    /// the trace up to that sample as its `trace` attribute.
    #[pyo3(signature = (controller = None))]
    fn run(&self, py: Python<'_>, controller: Option<Py<PyAny>>) -> PyResult<PyTrace> {
        if let Some(obj) = controller {
            return self.run_python(py, obj);
        }
        let (model, plant, sc) = (self.model.clone(), self.plant.clone(), self.sc.clone());
        let (tr, seconds) = py
            .detach(move || {
                let mut case = flexarm_sim::Case::new(sc, (*model).clone(), plant.map(|p| (*p).clone()))?;
                case.run_timed()
            })
            .map_err(scenario_err)?;
        Ok(PyTrace { tr, sc: self.sc.clone(), model: self.model.clone(), controller_seconds: Some(seconds) })
    }
    /// The scenario's plant, sensors and actuator stage a sample at a time, for a user's own loop
    /// (`Plant.reset`, `Plant.step(tau)`); `x0`, `v0`: an initial state in place of the scenario's.
    #[pyo3(signature = (x0 = None, v0 = None))]
    fn plant(&self, py: Python<'_>, x0: Option<Vec<f64>>, v0: Option<Vec<f64>>) -> PyResult<py_law::PyPlant> {
        let nv = self.model.nv();
        let given = x0.map(|x| (x, v0.unwrap_or_else(|| vec![0.0; nv])));
        py_law::PyPlant::new(py, self.sc.clone(), self.model.clone(), self.plant.clone(), given)
    }
    /// The scenario's controller, built on its (controller) model at its `T`, with the scenario's
    /// reference, for a user's own loop.
    fn controller(&self) -> PyResult<PyController> {
        let (ctl, reference) = flexarm_sim::Deployed::new(&self.model, &self.sc).map_err(scenario_err)?.into_parts();
        let samples = reference.samples();
        Ok(PyController::new(ctl, &self.model, Some(reference), samples, self.sc.force_sensor.is_some()))
    }
    /// A seeded random sweep: `factors` as (name, lo, hi) with name one of stiffness_scale,
    /// tip_payload_kg, inertia_error, sensor_noise_std or a scenario field path; `workers`
    /// threads (None: all cores). One JSON row per sample, in index order.
    /// `shard = (start, end)`: only the samples with those indices.
    #[pyo3(signature = (factors, count, seed, workers = None, shard = None))]
    fn sweep(
        &self,
        py: Python<'_>,
        factors: Vec<(String, f64, f64)>,
        count: usize,
        seed: u64,
        workers: Option<usize>,
        shard: Option<(usize, usize)>,
    ) -> PyResult<Vec<String>> {
        let fs = factors
            .into_iter()
            .map(|(name, lo, hi)| {
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return Err(PyValueError::new_err(format!(
                        "factor {name}: range [{lo}, {hi}] must be finite, lo <= hi"
                    )));
                }
                Ok((Factor::by_name(&name), lo, hi))
            })
            .collect::<PyResult<Vec<_>>>()?;
        let names: Vec<String> = fs.iter().map(|(f, _, _)| f.name()).collect();
        let samples = Samples::Random { factors: fs, count, seed };
        let (model, plant, sc) = (self.model.clone(), self.plant.clone(), self.sc.clone());
        let pool = rayon_pool(workers)?;
        let range = shard.map_or(0..count, |(a, b)| a..b);
        let rows = py.detach(move || {
            pool.install(|| flexarm_sim::sweep::sweep_range(&model, plant.as_deref(), &sc, &samples, range))
        });
        Ok(rows.iter().map(|r| flexarm_report::sweep_row(&names, r).to_string()).collect())
    }
}

fn rayon_pool(workers: Option<usize>) -> PyResult<rayon_pool::Pool> {
    rayon_pool::Pool::new(workers).map_err(PyValueError::new_err)
}

mod rayon_pool {
    /// A rayon pool of the asked size (or the global one).
    pub struct Pool(Option<rayon::ThreadPool>);
    impl Pool {
        pub fn new(workers: Option<usize>) -> Result<Pool, String> {
            match workers {
                None => Ok(Pool(None)),
                Some(0) => Err("workers must be >= 1".into()),
                Some(w) => rayon::ThreadPoolBuilder::new()
                    .num_threads(w)
                    .build()
                    .map(|p| Pool(Some(p)))
                    .map_err(|e| e.to_string()),
            }
        }
        pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
            match &self.0 {
                Some(p) => p.install(f),
                None => f(),
            }
        }
    }
}

/// A controller driven from a user's loop: `step(k, q, delta, p, qdot, wrench, desired)`.
#[pyclass(name = "Controller", module = "flexarm._native", unsendable)]
pub struct PyController {
    ctl: Box<dyn flexarm_control::Controller>,
    /// The scenario's reference; None for a controller built from a spec on a model alone.
    reference: Option<flexarm_sim::Reference>,
    samples: usize,
    y: flexarm_control::Measurement<f64>,
    pd: [DVector<f64>; 3],
    joint: flexarm_control::JointDesired<f64>,
    n: usize,
    m: usize,
    dim: usize,
}

impl PyController {
    /// `ctl` (reset) with its measurement and reference buffers sized for `model`; `wrench`: the
    /// law reads a wrist wrench (6 values).
    fn new(
        mut ctl: Box<dyn flexarm_control::Controller>,
        model: &Model,
        reference: Option<flexarm_sim::Reference>,
        samples: usize,
        wrench: bool,
    ) -> PyController {
        let (n, m, dim) = (model.n(), model.m(), model.task_space().dim());
        let mut y = flexarm_control::Measurement::zeros(n, m, dim);
        if wrench {
            y.wrench = DVector::zeros(6);
        }
        ctl.reset();
        PyController {
            ctl,
            reference,
            samples,
            y,
            pd: [DVector::zeros(dim), DVector::zeros(dim), DVector::zeros(dim)],
            joint: flexarm_control::JointDesired::zeros(n),
            n,
            m,
            dim,
        }
    }
}

/// The scenario's reference, with `k` in its range (`samples` samples).
fn reference_at(
    reference: &Option<flexarm_sim::Reference>,
    samples: usize,
    k: usize,
) -> PyResult<&flexarm_sim::Reference> {
    let r = reference.as_ref().ok_or_else(no_reference)?;
    if k >= samples {
        return Err(PyValueError::new_err(format!("k = {k}: the scenario's reference has samples 0..{samples}")));
    }
    Ok(r)
}

type JointArgs<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>);

fn no_reference() -> PyErr {
    PyValueError::new_err(
        "desired: this controller was built from a spec on a model, without a scenario's reference: pass desired = (prev, now, next)",
    )
}

/// A controller spec from its text: JSON (`is_json`, what the Python layer makes of a dict) or
/// RON (as written in a scenario's `controller:` field).
fn parse_spec(text: &str, is_json: bool) -> PyResult<flexarm_control::ControllerSpec> {
    if is_json {
        serde_json::from_str(text).map_err(|e| ScenarioError::new_err(format!("controller spec: {e}")))
    } else {
        ron::from_str(text).map_err(|e| ScenarioError::new_err(format!("controller spec: {e}")))
    }
}

/// Builds `spec` on `model` at period `T` (s), with the IK seed `ik_seed` (n entries; default
/// zeros) for the laws that solve inverse kinematics: a controller with no reference of its own.
#[pyfunction]
#[pyo3(signature = (spec, is_json, model, T, ik_seed = None))]
fn build_controller(
    spec: &str,
    is_json: bool,
    model: &PyModel,
    T: f64,
    ik_seed: Option<Vec<f64>>,
) -> PyResult<PyController> {
    let spec = parse_spec(spec, is_json)?;
    let model = &model.inner;
    let n = model.n();
    let seed =
        ik_seed.unwrap_or_else(|| if spec.ik_seed().is_empty() { vec![0.0; n] } else { spec.ik_seed().to_vec() });
    if let Some(i) = seed.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!("ik_seed[{i}] = {} is not finite", seed[i])));
    }
    let ctl = spec.build(model, T, &seed).map_err(scenario_err)?;
    // A law that reads the wrist sensor (its declared needs) gets a wrench buffer.
    let wrench = spec.needs().force_sensor;
    Ok(PyController::new(ctl, model, None, 0, wrench))
}

/// The RON text of a controller spec given as JSON (for `Scenario.set("controller", ...)`).
#[pyfunction]
fn spec_to_ron(spec_json: &str) -> PyResult<String> {
    let spec = parse_spec(spec_json, true)?;
    ron::to_string(&spec).map_err(|e| ScenarioError::new_err(format!("controller spec: {e}")))
}

#[pymethods]
impl PyController {
    #[getter]
    fn name(&self) -> String {
        self.ctl.name().to_string()
    }
    /// The sampling period T (s).
    #[getter]
    fn period(&self) -> f64 {
        self.ctl.period()
    }
    /// "torque" or "voltage": what `step` returns.
    #[getter]
    fn command(&self) -> String {
        match self.ctl.command() {
            flexarm_control::Command::Voltage => "voltage".into(),
            _ => "torque".into(),
        }
    }
    /// Number of samples of the scenario's reference.
    #[getter]
    fn samples(&self) -> usize {
        self.samples
    }
    /// The scenario's reference at sample k: (p^d_(k-1), p^d_k, p^d_(k+1)).
    fn reference(&self, k: usize) -> PyResult<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        let r = reference_at(&self.reference, self.samples, k)?;
        let ki = k as isize;
        Ok((r.pd(ki - 1).to_vec(), r.pd(ki).to_vec(), r.pd(ki + 1).to_vec()))
    }
    /// The scenario's joint-space reference at sample k, (prev, now, next, qd, qdd), where it has
    /// one (joint moves, and task paths for the joint-space laws); else None.
    #[allow(clippy::type_complexity)]
    fn joint_reference(&self, k: usize) -> PyResult<Option<(Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>)>> {
        let r = reference_at(&self.reference, self.samples, k)?;
        let mut j = flexarm_control::JointDesired::zeros(self.n);
        if !(r.has_joint() && r.joint_at(k, &mut j)) {
            return Ok(None);
        }
        Ok(Some((
            j.prev.as_slice().to_vec(),
            j.now.as_slice().to_vec(),
            j.next.as_slice().to_vec(),
            j.qd.as_slice().to_vec(),
            j.qdd.as_slice().to_vec(),
        )))
    }
    /// Whether the law needs a joint-space reference (`joint_desired` in `step`).
    #[getter]
    fn wants_joint_reference(&self) -> bool {
        self.ctl.wants_joint_reference()
    }
    /// Back to the state after construction (estimates, covariance, integrators).
    fn reset(&mut self) {
        self.ctl.reset();
    }
    /// One control step at sample k from the measurement; `desired` = (prev, now, next) task
    /// points, or None for the scenario's reference; `joint_desired` = (prev, now, next, qd, qdd)
    /// joint references for the joint-space laws (None: the scenario's, where it has one).
    /// Returns the torque (or voltage) command.
    #[pyo3(signature = (k, q, delta, p, qdot = None, wrench = None, desired = None, joint_desired = None))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        k: usize,
        q: &Bound<'py, PyAny>,
        delta: &Bound<'py, PyAny>,
        p: &Bound<'py, PyAny>,
        qdot: Option<&Bound<'py, PyAny>>,
        wrench: Option<&Bound<'py, PyAny>>,
        desired: Option<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)>,
        joint_desired: Option<JointArgs<'py>>,
    ) -> PyResult<Arr1<'py>> {
        read_into("q", q, &mut self.y.q)?;
        read_into("delta", delta, &mut self.y.delta)?;
        read_into("p", p, &mut self.y.p)?;
        match qdot {
            Some(v) => read_into("qdot", v, &mut self.y.qdot)?,
            None => self.y.qdot.fill(0.0),
        }
        if let Some(w) = wrench {
            if self.y.wrench.is_empty() {
                return Err(PyValueError::new_err("wrench: the scenario has no force_sensor"));
            }
            read_into("wrench", w, &mut self.y.wrench)?;
        }
        let mut has_joint = false;
        match desired {
            Some((prev, now, next)) => {
                read_into("desired[0] (prev)", &prev, &mut self.pd[0])?;
                read_into("desired[1] (now)", &now, &mut self.pd[1])?;
                read_into("desired[2] (next)", &next, &mut self.pd[2])?;
            }
            None => {
                let r = reference_at(&self.reference, self.samples, k)?;
                let with_joint = flexarm_sim::deploy::desired_at(r, k, &mut self.pd, &mut self.joint);
                if joint_desired.is_none() {
                    has_joint = with_joint;
                }
            }
        }
        if let Some((prev, now, next, qd, qdd)) = joint_desired {
            read_into("joint_desired[0] (prev)", &prev, &mut self.joint.prev)?;
            read_into("joint_desired[1] (now)", &now, &mut self.joint.now)?;
            read_into("joint_desired[2] (next)", &next, &mut self.joint.next)?;
            read_into("joint_desired[3] (qd)", &qd, &mut self.joint.qd)?;
            read_into("joint_desired[4] (qdd)", &qdd, &mut self.joint.qdd)?;
            has_joint = true;
        } else if self.ctl.wants_joint_reference() && !has_joint && self.reference.is_none() {
            return Err(PyValueError::new_err(format!(
                "joint_desired: {} needs a joint-space reference (prev, now, next, qd, qdd), {} values each",
                self.ctl.name(),
                self.n
            )));
        }
        let d = flexarm_control::Desired {
            next: &self.pd[2],
            now: &self.pd[1],
            prev: &self.pd[0],
            joint: has_joint.then_some(&self.joint),
        };
        Ok(arr1(py, self.ctl.step(k, &self.y, &d)))
    }
    /// The last step's report: (degraded, estimator_reset, estimator_rejected).
    fn report(&self) -> (bool, bool, bool) {
        let r = self.ctl.report();
        (r.degraded, r.estimator_reset, r.estimator_rejected)
    }
    /// The controller's diagnostics after the last step, and their names.
    fn diagnostics(&self) -> (Vec<String>, Vec<f64>) {
        (self.ctl.diagnostic_names(), self.ctl.diagnostics().to_vec())
    }
    #[getter]
    fn sizes(&self) -> (usize, usize, usize) {
        (self.n, self.m, self.dim)
    }
}

/// A recorded run: flat buffers (the Python layer reshapes them) and the comparison metrics.
#[pyclass(name = "Trace", module = "flexarm._native", frozen)]
pub struct PyTrace {
    tr: Trace,
    sc: Scenario,
    model: Arc<Model>,
    /// The wall-clock time of the run's controller steps (s), where the run was timed.
    controller_seconds: Option<f64>,
}

#[pymethods]
impl PyTrace {
    #[getter]
    fn n(&self) -> usize {
        self.tr.n
    }
    #[getter]
    fn m(&self) -> usize {
        self.tr.m
    }
    #[getter]
    fn dim(&self) -> usize {
        self.tr.dim
    }
    #[getter]
    fn T(&self) -> f64 {
        self.tr.T
    }
    #[getter]
    fn controller(&self) -> String {
        self.tr.controller.clone()
    }
    #[getter]
    fn plant(&self) -> String {
        self.tr.plant.clone()
    }
    #[getter]
    fn trajectory_duration(&self) -> f64 {
        self.tr.trajectory_duration
    }
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Arr1<'py> {
        numpy::PyArray1::from_slice(py, &self.tr.t)
    }
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Arr1<'py> {
        numpy::PyArray1::from_slice(py, &self.tr.x)
    }
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> Arr1<'py> {
        numpy::PyArray1::from_slice(py, &self.tr.v)
    }
    #[getter]
    fn p<'py>(&self, py: Python<'py>) -> Arr1<'py> {
        numpy::PyArray1::from_slice(py, &self.tr.p)
    }
    #[getter]
    fn p_meas<'py>(&self, py: Python<'py>) -> Arr1<'py> {
        numpy::PyArray1::from_slice(py, &self.tr.p_meas)
    }
    #[getter]
    fn pd<'py>(&self, py: Python<'py>) -> Arr1<'py> {
        numpy::PyArray1::from_slice(py, &self.tr.pd)
    }
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Arr1<'py> {
        numpy::PyArray1::from_slice(py, &self.tr.tau)
    }
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> Arr1<'py> {
        numpy::PyArray1::from_slice(py, &self.tr.qd)
    }
    #[getter]
    fn degraded(&self) -> Vec<bool> {
        self.tr.degraded.clone()
    }
    #[getter]
    fn estimator_reset(&self) -> Vec<bool> {
        self.tr.estimator_reset.clone()
    }
    #[getter]
    fn diag_names(&self) -> Vec<String> {
        self.tr.diag_names.clone()
    }
    #[getter]
    fn diag<'py>(&self, py: Python<'py>) -> Arr1<'py> {
        numpy::PyArray1::from_slice(py, &self.tr.diag)
    }
    /// (t, sample, what) where the run stopped, or None.
    #[getter]
    fn divergence(&self) -> Option<(f64, usize, String)> {
        self.tr.divergence.as_ref().map(|d| (d.t, d.k, d.what.clone()))
    }
    /// The comparison-table metrics of report.md / summary.json `comparison`, as JSON (computed
    /// on the call: the joint error may resolve a joint reference).
    fn metrics_json(&self) -> String {
        flexarm_report::comparison_row(&self.sc, &self.model, &self.tr, self.controller_seconds).0.to_string()
    }
}

/// Wall time (s) of each of `reps` runs of the scenario file `path`, timed in Rust (load excluded):
/// the reference for the same run driven from Python.
#[pyfunction]
fn time_run_in_rust(py: Python<'_>, path: PathBuf, reps: usize) -> PyResult<Vec<f64>> {
    let (sc, model, plant) = Scenario::load_with_plant(&path).map_err(scenario_err)?;
    py.detach(move || {
        (0..reps)
            .map(|_| {
                let t0 = std::time::Instant::now();
                let tr = flexarm_sim::run_scenario_with(&model, plant.as_ref(), &sc).map_err(scenario_err)?;
                std::hint::black_box(&tr);
                Ok(t0.elapsed().as_secs_f64())
            })
            .collect()
    })
}

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()?;
    m.add_class::<PyWorkspace>()?;
    m.add_class::<PyScenario>()?;
    m.add_class::<py_law::PyPlant>()?;
    m.add_class::<PyTrace>()?;
    m.add_class::<PyController>()?;
    m.add_function(wrap_pyfunction!(time_run_in_rust, m)?)?;
    m.add_function(wrap_pyfunction!(build_controller, m)?)?;
    m.add_function(wrap_pyfunction!(spec_to_ron, m)?)?;
    m.add("FlexarmError", m.py().get_type::<FlexarmError>())?;
    m.add("ModelError", m.py().get_type::<ModelError>())?;
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    Ok(())
}
