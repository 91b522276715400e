//! Linearisation of the arm (2.1)+(2.2) about any state and input, exactly, by forward-mode dual
//! numbers through [`forward_dynamics`] and [`end_point`] (no step size).
//!
//! State `s = [x; x_dot] = [q; delta; q_dot; delta_dot]` (`2 (n + m)`), input the joint torques
//! `tau_q` (`n`): `s_dot = f(s, tau_q) ~ f(s0, tau0) + A (s - s0) + B (tau_q - tau0)`, and the end
//! point `p = f(q, delta)` of (2.3), `p ~ p0 + C_p (s - s0)`. Gravity's geometric stiffness, the
//! velocity-product terms and the springs' and dampers' forces are all in `A`.

use crate::{Data, end_point, forward_dynamics};
use flexarm_model::Model;
use flexarm_opcount::Dual;
use nalgebra::{DMatrix, DVector};

/// The continuous linear model `s_dot = A s + B tau_q`, `p = C_p s` about one point (deviations).
#[derive(Clone, Debug, PartialEq)]
pub struct Linearisation {
    /// `d f / d s` (`2nv x 2nv`, `nv = n + m`).
    pub A: DMatrix<f64>,
    /// `d f / d tau_q` (`2nv x n`).
    pub B: DMatrix<f64>,
    /// `d p / d s` (task dimension x `2nv`): the end point's rows; zero on the rates.
    pub C_p: DMatrix<f64>,
}

/// `A`, `B` and `C_p` at `x = [q; delta]`, `v = x_dot`, `tau_q` (see the module docs): one dual
/// forward-dynamics pass per state and input direction (`2nv + n`), one dual end-point pass per
/// coordinate. Panics on vectors of the wrong length.
pub fn linearise(model: &Model, x: &DVector<f64>, v: &DVector<f64>, tau_q: &DVector<f64>) -> Linearisation {
    let (n, nv) = (model.n(), model.nv());
    assert!(x.len() == nv && v.len() == nv && tau_q.len() == n, "x and v need n + m entries, tau_q n");
    let mut data = Data::<Dual>::new(model);
    let ns = 2 * nv;
    let mut A = DMatrix::zeros(ns, ns);
    let mut B = DMatrix::zeros(ns, n);
    let seed = |dir: usize, at: usize, val: f64| if dir == at { Dual::variable(val) } else { Dual::constant(val) };
    for dir in 0..ns + n {
        let xd = DVector::from_fn(nv, |i, _| seed(dir, i, x[i]));
        let vd = DVector::from_fn(nv, |i, _| seed(dir, nv + i, v[i]));
        let td = DVector::from_fn(n, |i, _| seed(dir, ns + i, tau_q[i]));
        let a = forward_dynamics(model, &mut data, &xd, &vd, &td);
        let mut col = if dir < ns { A.column_mut(dir) } else { B.column_mut(dir - ns) };
        for i in 0..nv {
            col[i] = vd[i].du;
            col[nv + i] = a[i].du;
        }
    }
    let dims = model.task_space().dim();
    let mut C_p = DMatrix::zeros(dims, ns);
    for dir in 0..nv {
        let xd = DVector::from_fn(nv, |i, _| seed(dir, i, x[i]));
        let p = end_point(model, &mut data, &xd);
        for r in 0..dims {
            C_p[(r, dir)] = p[r].du;
        }
    }
    Linearisation { A, B, C_p }
}

/// The exact zero-order-hold discretisation over `T`: `s_(k+1) = Phi s_k + Gamma u_k` with
/// `Phi = e^(A T)`, `Gamma = int_0^T e^(A t) dt B`, both from one exponential of the augmented
/// matrix `[[A, B], [0, 0]] T`.
pub fn zero_order_hold(A: &DMatrix<f64>, B: &DMatrix<f64>, T: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (ns, nu) = (A.nrows(), B.ncols());
    let mut Aug = DMatrix::<f64>::zeros(ns + nu, ns + nu);
    Aug.view_mut((0, 0), (ns, ns)).copy_from(A);
    Aug.view_mut((0, ns), (ns, nu)).copy_from(B);
    let E = (Aug * T).exp();
    (E.view((0, 0), (ns, ns)).into_owned(), E.view((0, ns), (ns, nu)).into_owned())
}

/// A linear model with named states, inputs and outputs: `s_dot = A s + B tau_q`, `y = C s + D tau_q`
/// (deviations from the point of linearisation).
#[derive(Clone, Debug, PartialEq)]
pub struct NamedLinearisation {
    /// State names: each coordinate's name, then the same with `_dot`.
    pub states: Vec<String>,
    /// Input names: `tau_<joint>` for each actuated joint.
    pub inputs: Vec<String>,
    /// Output names, one per row of `C`.
    pub outputs: Vec<String>,
    /// `2nv x 2nv`.
    pub A: DMatrix<f64>,
    /// `2nv x n`.
    pub B: DMatrix<f64>,
    /// `outputs x 2nv`.
    pub C: DMatrix<f64>,
    /// `outputs x n`: zero (no output reads the torque directly).
    pub D: DMatrix<f64>,
}

/// An output name that names nothing in the model.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "unknown output `{name}`; outputs are a coordinate's name ({known}), with `_dot` for its rate, `end_point` or `end_point.<{task}>`"
)]
pub struct UnknownOutput {
    /// The name asked for.
    pub name: String,
    /// The coordinates' names, comma-separated.
    pub known: String,
    /// The task coordinates' names.
    pub task: String,
}

/// Each coordinate's names in `x = [q; delta]` order: its URDF joint name, and the canonical
/// `q<i>` (actuated, from 1) or `delta<j>` (fictitious, from 1).
fn coordinate_aliases(model: &Model) -> Vec<(String, String)> {
    let n = model.n();
    let canonical = |c: usize| if c < n { format!("q{}", c + 1) } else { format!("delta{}", c - n + 1) };
    model.coordinate_names().into_iter().enumerate().map(|(c, j)| (j, canonical(c))).collect()
}

/// The rows of `C` for one output name (see [`UnknownOutput`]), with their names.
fn output_rows(model: &Model, C_p: &DMatrix<f64>, name: &str) -> Result<Vec<(String, Vec<f64>)>, UnknownOutput> {
    let nv = model.nv();
    let names = coordinate_aliases(model);
    let labels = model.task_space().labels();
    let row = |c: usize, rate: bool| {
        let mut r = vec![0.0; 2 * nv];
        r[c + if rate { nv } else { 0 }] = 1.0;
        r
    };
    let (base, rate) = match name.strip_suffix("_dot") {
        Some(b) => (b, true),
        None => (name, false),
    };
    if let Some(c) = names.iter().position(|(j, _)| j == base).or_else(|| names.iter().position(|(_, k)| k == base)) {
        return Ok(vec![(name.to_string(), row(c, rate))]);
    }
    // The bending moment at a fictitious joint, K_s delta: what a strain-gauge bridge at that
    // station reads, up to its calibration (strain = M c / (E I)).
    if let Some(j) = name.strip_prefix("moment.") {
        let n = model.n();
        if let Some(c) = names.iter().position(|(a, b)| a == j || b == j).filter(|&c| c >= n) {
            let mut r = vec![0.0; 2 * nv];
            r[c] = model.stiffness()[c - n];
            return Ok(vec![(name.to_string(), r)]);
        }
    }
    if name == "end_point" {
        return Ok(labels
            .iter()
            .enumerate()
            .map(|(i, l)| (format!("end_point.{l}"), C_p.row(i).iter().copied().collect()))
            .collect());
    }
    if let Some(l) = name.strip_prefix("end_point.")
        && let Some(i) = labels.iter().position(|x| *x == l)
    {
        return Ok(vec![(name.to_string(), C_p.row(i).iter().copied().collect())]);
    }
    Err(UnknownOutput {
        name: name.to_string(),
        known: names
            .iter()
            .map(|(j, k)| if j == k { j.clone() } else { format!("{j} ({k})") })
            .collect::<Vec<_>>()
            .join(", "),
        task: labels.join("|"),
    })
}

/// [`linearise`] with the outputs named in `outputs` (see [`UnknownOutput`]); an empty list
/// gives the end point.
pub fn linearise_named(
    model: &Model,
    x: &DVector<f64>,
    v: &DVector<f64>,
    tau_q: &DVector<f64>,
    outputs: &[&str],
) -> Result<NamedLinearisation, UnknownOutput> {
    let lin = linearise(model, x, v, tau_q);
    let wanted: Vec<&str> = if outputs.is_empty() { vec!["end_point"] } else { outputs.to_vec() };
    let mut rows = Vec::new();
    for o in wanted {
        rows.extend(output_rows(model, &lin.C_p, o)?);
    }
    let ns = 2 * model.nv();
    let C = DMatrix::from_fn(rows.len(), ns, |i, j| rows[i].1[j]);
    let names = coordinate_aliases(model);
    let mut states: Vec<String> = names.iter().map(|(j, _)| j.clone()).collect();
    states.extend(names.iter().map(|(j, _)| format!("{j}_dot")));
    let inputs = names.iter().take(model.n()).map(|(j, _)| format!("tau_{j}")).collect();
    Ok(NamedLinearisation {
        states,
        inputs,
        outputs: rows.into_iter().map(|r| r.0).collect(),
        D: DMatrix::zeros(C.nrows(), model.n()),
        C,
        A: lin.A,
        B: lin.B,
    })
}
