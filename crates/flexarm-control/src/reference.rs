//! The warm-started joint reference shared by the joint-space controllers: inverse kinematics of
//! the task path, sample by sample.

use crate::Real;
use flexarm_dynamics::{self as dy, Data, IkOptions, IkWorkspace};
use flexarm_model::Model;
use flexarm_numeric::lit;
use nalgebra::DVector;

/// The joint reference `q^d_(k-1)`, `q^d_k`, `q^d_(k+1)` from the end-point path by inverse
/// kinematics with the deflections held at a given value, each solve warm-started from the last
/// (the first from the seed, which chooses the branch). A failed solve extrapolates linearly and
/// says so. Allocation-free after construction.
#[derive(Clone, Debug)]
pub struct IkReference<T: Real> {
    n: usize,
    m: usize,
    ik: IkOptions,
    ws: IkWorkspace<T>,
    seed: DVector<T>,
    x_ik: DVector<T>,
    started: bool,
    /// `q^d_(k-1)`.
    pub prev: DVector<T>,
    /// `q^d_k`.
    pub now: DVector<T>,
    /// `q^d_(k+1)`.
    pub next: DVector<T>,
}

impl<T: Real> IkReference<T> {
    /// A reference for `model`, seeded by `seed` (n entries).
    pub fn new(model: &Model, seed: &[f64], ik: IkOptions) -> IkReference<T> {
        let (n, m) = (model.n(), model.m());
        assert_eq!(seed.len(), n, "the IK seed needs one entry per actual joint");
        IkReference {
            n,
            m,
            ik,
            ws: IkWorkspace::new(model),
            seed: DVector::from_iterator(n, seed.iter().map(|&v| lit(v))),
            x_ik: DVector::zeros(n + m),
            started: false,
            prev: DVector::zeros(n),
            now: DVector::zeros(n),
            next: DVector::zeros(n),
        }
    }

    /// Back to the state after construction (the next [`IkReference::advance`] starts from the seed).
    pub fn restart(&mut self) {
        self.started = false;
    }

    /// Whether the first sample has been resolved since construction or restart.
    pub fn started(&self) -> bool {
        self.started
    }

    fn solve(
        &mut self,
        model: &Model,
        data: &mut Data<T>,
        p: &DVector<T>,
        delta: &DVector<T>,
        from_seed: bool,
    ) -> bool {
        let n = self.n;
        if from_seed {
            self.x_ik.rows_mut(0, n).copy_from(&self.seed);
        } else {
            self.x_ik.rows_mut(0, n).copy_from(&self.now);
        }
        self.x_ik.rows_mut(n, self.m).copy_from(delta);
        dy::inverse_kinematics(model, data, &mut self.ws, p, &mut self.x_ik, &self.ik).is_ok()
    }

    /// Resolves `q^d_(k+1)` from `p^d_(k+1)` (and, at the first sample, `q^d_k = q^d_(k-1)` from
    /// `p^d_k`, or `fallback` if that fails). Returns false if a solve failed (the reference was
    /// extrapolated or fell back). Call [`IkReference::shift`] after the step has used it.
    pub fn advance(
        &mut self,
        model: &Model,
        data: &mut Data<T>,
        pd_next: &DVector<T>,
        pd_now: &DVector<T>,
        delta: &DVector<T>,
        fallback: &DVector<T>,
    ) -> bool {
        let n = self.n;
        let mut ok = true;
        if !self.started {
            if self.solve(model, data, pd_now, delta, true) {
                self.now.copy_from(&self.x_ik.rows(0, n));
            } else {
                self.now.copy_from(fallback);
                ok = false;
            }
            self.prev.copy_from(&self.now);
            self.started = true;
        }
        if self.solve(model, data, pd_next, delta, false) {
            self.next.copy_from(&self.x_ik.rows(0, n));
        } else {
            let two = T::one() + T::one();
            for i in 0..n {
                self.next[i] = two * self.now[i] - self.prev[i];
            }
            ok = false;
        }
        ok
    }

    /// Moves the history on by one sample.
    pub fn shift(&mut self) {
        self.prev.copy_from(&self.now);
        self.now.copy_from(&self.next);
    }
}
