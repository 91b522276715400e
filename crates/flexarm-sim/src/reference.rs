//! The reference of a run, resolved once at load: `p^d_k` for every sample (and one before and
//! after), and the joint reference `q^d_k`, `q_dot^d_k`, `q_ddot^d_k`.
//!
//! From a task path (square task, `dim = n`): `q^d_k` by inverse kinematics with the deflections at
//! zero, each solve warm-started from the last (the first from the scenario's seed), then
//! `q_dot^d = J_q^-1 p_dot^d` (Fu 5.7-11) and `q_ddot^d = J_q^-1 (p_ddot^d - J_dot q_dot^d)` (Fu 5.7-14).
//! A path with a point out of reach or through a singularity has no joint reference (the run still
//! goes; a controller that needs one resolves or degrades on its own).
//! From a joint move: `q^d` and its rates are the move's, and `p^d = f(q^d, 0)`.

use crate::error::SimError;
use crate::trajectory::Trajectory;
use flexarm_control::JointDesired;
use flexarm_dynamics::{self as dy, Data, IkOptions, IkWorkspace};
use flexarm_model::Model;
use flexarm_numeric::Lu;
use nalgebra::DVector;

/// The resolved reference, samples `k = -1 ..= len` in flat row-major buffers.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    n: usize,
    dim: usize,
    /// `p^d_k`, row `k + 1`.
    pd: Vec<f64>,
    /// `q^d_k`, `q_dot^d_k`, `q_ddot^d_k`, rows `k + 1`; empty without a joint reference.
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

impl Reference {
    /// The task reference alone, `p^d_k` for `k = -1 ..= samples` (no inverse kinematics).
    pub fn task_only(model: &Model, trajectory: &Trajectory, T: f64, samples: usize) -> Reference {
        let (n, dim) = (model.n(), model.task_space().dim());
        let rows = samples + 2;
        let mut pd = vec![0.0; rows * dim];
        for r in 0..rows {
            trajectory.at((r as f64 - 1.0) * T, &mut pd[r * dim..(r + 1) * dim]);
        }
        Reference { n, dim, pd, q: Vec::new(), qd: Vec::new(), qdd: Vec::new() }
    }

    /// Resolves the reference of `trajectory` on `model` for samples `0 .. samples` at period `T`.
    pub fn resolve(
        model: &Model,
        trajectory: &Trajectory,
        T: f64,
        samples: usize,
        seed: &[f64],
    ) -> Result<Reference, SimError> {
        let (n, m, nv, dim) = (model.n(), model.m(), model.nv(), model.task_space().dim());
        let rows = samples + 2;
        let t_of = |r: usize| (r as f64 - 1.0) * T;
        let mut data = Data::<f64>::new(model);
        let mut x = DVector::zeros(nv);
        let mut v = DVector::zeros(nv);
        if trajectory.is_joint_space() {
            if trajectory.dim() != n {
                return Err(SimError::BadField {
                    field: "trajectory.path".into(),
                    reason: format!("a joint move needs {n} entries (one per actual joint), has {}", trajectory.dim()),
                });
            }
            let z = vec![0.0; rows * n];
            let mut reference = Reference { n, dim, pd: vec![0.0; rows * dim], q: z.clone(), qd: z.clone(), qdd: z };
            for r in 0..rows {
                let s = r * n..(r + 1) * n;
                let (q, rest) = (&mut reference.q[s.clone()], (&mut reference.qd[s.clone()], &mut reference.qdd[s]));
                trajectory.rates(t_of(r), q, rest.0, rest.1);
                x.rows_mut(0, n).copy_from_slice(q);
                x.rows_mut(n, m).fill(0.0);
                let p = dy::end_point(model, &mut data, &x);
                reference.pd[r * dim..(r + 1) * dim].copy_from_slice(p.as_slice());
            }
            return Ok(reference);
        }
        let mut reference = Reference::task_only(model, trajectory, T, samples);
        if dim != n {
            // A redundant (or deficient) task: no square inverse kinematics, no joint reference.
            return Ok(reference);
        }
        let mut ws = IkWorkspace::new(model);
        let opts = IkOptions::standard();
        let mut q = vec![0.0; rows * n];
        // Row 1 (k = 0) from the seed, then forwards; row 0 (k = -1) from k = 0.
        let order = std::iter::once(1).chain(2..rows).chain(std::iter::once(0));
        let mut prev = seed.to_vec();
        for r in order {
            if r == 0 {
                prev.copy_from_slice(&q[n..2 * n]);
            }
            x.rows_mut(0, n).copy_from_slice(&prev);
            x.rows_mut(n, m).fill(0.0);
            let target = DVector::from_column_slice(&reference.pd[r * dim..(r + 1) * dim]);
            if dy::inverse_kinematics(model, &mut data, &mut ws, &target, &mut x, &opts).is_err() {
                return Ok(reference);
            }
            q[r * n..(r + 1) * n].copy_from_slice(x.rows(0, n).as_slice());
            prev.copy_from_slice(x.rows(0, n).as_slice());
        }
        // Rates by (5.7-11) and (5.7-14).
        let mut qd = vec![0.0; rows * n];
        let mut qdd = vec![0.0; rows * n];
        let (mut pos, mut vel, mut acc) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
        let mut lu = Lu::<f64>::new(n);
        for r in 0..rows {
            trajectory.rates(t_of(r), &mut pos, &mut vel, &mut acc);
            x.rows_mut(0, n).copy_from_slice(&q[r * n..(r + 1) * n]);
            x.rows_mut(n, m).fill(0.0);
            dy::jacobian(model, &mut data, &x);
            if !lu.factor(&data.J.columns(0, n)) {
                return Ok(reference);
            }
            let mut w = DVector::from_column_slice(&vel);
            lu.solve_in_place(&mut w);
            qd[r * n..(r + 1) * n].copy_from_slice(w.as_slice());
            v.fill(0.0);
            v.rows_mut(0, n).copy_from(&w);
            let jdv = dy::jdot_v(model, &mut data, &x, &v);
            let mut a = DVector::from_column_slice(&acc);
            a -= jdv;
            lu.solve_in_place(&mut a);
            qdd[r * n..(r + 1) * n].copy_from_slice(a.as_slice());
        }
        reference.q = q;
        reference.qd = qd;
        reference.qdd = qdd;
        Ok(reference)
    }

    /// Largest distance of the first `np` coordinates of `p^d` from their start, over the reference.
    pub fn extent(&self, np: usize) -> f64 {
        let rows = self.pd.len() / self.dim.max(1);
        let np = np.min(self.dim);
        (0..rows)
            .map(|r| (0..np).map(|i| (self.pd[r * self.dim + i] - self.pd[self.dim + i]).powi(2)).sum::<f64>().sqrt())
            .fold(0.0, f64::max)
    }

    /// The number of samples it covers (`k = 0 .. samples`, with `k = -1` and `k = samples` beside).
    pub fn samples(&self) -> usize {
        (self.pd.len() / self.dim.max(1)).saturating_sub(2)
    }

    /// Whether the run has a joint reference.
    pub fn has_joint(&self) -> bool {
        !self.q.is_empty()
    }

    /// `p^d_k` for `k >= -1`.
    pub fn pd(&self, k: isize) -> &[f64] {
        let r = (k + 1) as usize;
        &self.pd[r * self.dim..(r + 1) * self.dim]
    }

    /// `q^d_k` for `k >= -1` (empty without a joint reference).
    pub fn q(&self, k: isize) -> &[f64] {
        if self.q.is_empty() {
            return &[];
        }
        let r = (k + 1) as usize;
        &self.q[r * self.n..(r + 1) * self.n]
    }

    /// Writes the joint reference around sample `k` into `out`; false without one. Allocation-free.
    pub fn joint_at(&self, k: usize, out: &mut JointDesired<f64>) -> bool {
        if self.q.is_empty() {
            return false;
        }
        let n = self.n;
        let r = k + 1;
        out.prev.copy_from_slice(&self.q[(r - 1) * n..r * n]);
        out.now.copy_from_slice(&self.q[r * n..(r + 1) * n]);
        out.next.copy_from_slice(&self.q[(r + 1) * n..(r + 2) * n]);
        out.qd.copy_from_slice(&self.qd[r * n..(r + 1) * n]);
        out.qdd.copy_from_slice(&self.qdd[r * n..(r + 1) * n]);
        true
    }
}
