//! The model-free core of the adaptive controller (`no_std`): the estimator, the sample history
//! and the laws (4.7) + (4.8) with the fast gains (3.8) from the estimate.

use super::{AdaptiveConfig, Excitation, Pairing, RegressionFilter};
use crate::StepReport;
use crate::poles::Pole;
use flexarm_estimation::{Rls, RlsStep};
use flexarm_numeric::{Lu, Real, lit};
use flexarm_timescale::{self as ts, FastWorkspace, TimescaleError};
use nalgebra::{DMatrix, DVector};

/// The model-free part of the adaptive controller: estimator, history and the laws (4.7)-(4.8),
/// generic over the scalar (f64, f32). Construction allocates; [`AdaptiveCore::step`] does not.
#[derive(Clone, Debug)]
pub struct AdaptiveCore<T: Real> {
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) T: T,
    pub(super) zf: (T, T),
    pub(super) pairing: Pairing,
    pub(super) excitation: Option<Excitation>,
    pub(super) K_s: DVector<T>,
    pub(super) K_d: DVector<T>,
    /// `T / 2`, `-T K_s` and `K_d / 2`: the regression's factors (4.3), taken once.
    pub(super) T_half: T,
    pub(super) neg_T_K_s: DVector<T>,
    pub(super) K_d_half: DVector<T>,
    /// Constants of the step, taken once: `1 / T`, `-1 / T`, `T^-2`, `T^-2 (Z1 + 2)`,
    /// `T^-2 (Z2 - 1)` and `1 / K_s`.
    pub(super) inv_T: T,
    pub(super) neg_inv_T: T,
    pub(super) T2: T,
    pub(super) law_e: T,
    pub(super) law_e_prev: T,
    pub(super) inv_K_s: DVector<T>,
    /// The excitation of joint `i` over one period ([`Excitation::period`]), from
    /// `excitation_at[i]`: the values of [`Excitation::value`], taken once.
    pub(super) excitation_table: DVector<T>,
    pub(super) excitation_at: alloc::vec::Vec<usize>,
    /// The estimator of `Theta = [E, -T E c]`.
    pub rls: Rls<T>,
    /// While set, the estimator is not updated ([`crate::Law::freeze_adaptation`]).
    pub(super) frozen: bool,
    pub(super) fast_ws: FastWorkspace<T>,
    pub(super) K1_hat: DMatrix<T>,
    /// Washout (`AdaptiveConfig::washout`): on, its gain `g`, and the residual `b`.
    washout_on: bool,
    washout_gain: T,
    bias: DVector<T>,
    pub(super) K2_hat: DMatrix<T>,
    pub(super) c_hat: DVector<T>,
    /// The factorisation of the last regular `E^e` (`A^e = (E^e)^-1` is applied by solves), and
    /// the one being tried this sample: a singular estimate keeps the last good parameters.
    pub(super) lu: Lu<T>,
    pub(super) lu_try: Lu<T>,
    pub(super) z: DVector<T>,
    // History: X = [p; eps] at k-1 and its first difference `D1 = X_(k-1) - X_(k-2)`; applied
    // torques over the last two periods; errors.
    pub(super) X1: DVector<T>,
    pub(super) D1: DVector<T>,
    pub(super) tau_app1: DVector<T>,
    pub(super) tau_app2: DVector<T>,
    pub(super) e_prev: DVector<T>,
    pub(super) samples: usize,
    pub(super) phi: DVector<T>,
    pub(super) y: DVector<T>,
    pub(super) tmp_m: DVector<T>,
    pub(super) tau: DVector<T>,
    /// The projection box's relative half-width ([`super::RobustEstimation::projection`]).
    pub(super) projection: Option<f64>,
    /// The regression filter's pole `a`, its sections' states for `y` and `phi` (column `s`: the
    /// output of section `s`), and whether they hold a sample yet.
    pub(super) filter_a: T,
    pub(super) yf: DMatrix<T>,
    pub(super) phif: DMatrix<T>,
    pub(super) filter_started: bool,
    /// Model-referenced estimation ([`super::RobustEstimation::model_reference`]): the model's `Theta_m`
    /// this sample, and `Theta_m +` the estimated correction, which the law uses.
    pub(super) referenced: bool,
    pub(super) theta_ref: DMatrix<T>,
    pub(super) theta_sum: DMatrix<T>,
    /// The projection box around the prior (written at each restart), when projection is on.
    pub(super) lo: DMatrix<T>,
    pub(super) hi: DMatrix<T>,
    /// What the last step did.
    pub report: StepReport,
    /// The last estimator step.
    pub last_rls: RlsStep,
}

impl<T: Real> AdaptiveCore<T> {
    /// A core for `n` actual and `m` fictitious joints with the given spring constants, sampling
    /// period `T` (s) and prior `Theta_0`.
    pub fn new(
        n: usize,
        m: usize,
        K_s: &[f64],
        K_d: &[f64],
        config: &AdaptiveConfig,
        T: f64,
        theta0: DMatrix<T>,
    ) -> Result<AdaptiveCore<T>, TimescaleError> {
        if m > n {
            return Err(TimescaleError::Underactuated { n, m });
        }
        let (zs, zf) = (config.slow.z(T), config.fast.z(T));
        ts::check_pole("slow", zs)?;
        ts::check_pole("fast", zf)?;
        let N = n + m;
        assert_eq!(theta0.shape(), (N, N + 1), "Theta_0 must be (n+m) x (n+m+1)");
        let pair = |p: Pole| {
            let (a, b) = p.double(T);
            (lit::<T>(a), lit::<T>(b))
        };
        let zs = pair(config.slow);
        let one = T::one();
        let T2 = one / (lit::<T>(T) * lit::<T>(T));
        let robust = config.robust;
        // The registry refuses a bad filter by its field first; here an unstable pole is the
        // design error it is for the other poles, and a bad order a programmer error.
        let (filter_a, order) = match &robust.filter {
            Some(f) => {
                assert!((1..=super::MAX_FILTER_ORDER).contains(&f.order), "the filter's order must be 1 to 4");
                let a = f
                    .pole_at(T)
                    .map_err(|_| TimescaleError::UnstablePole { which: "regression filter", z: f.pole.z(T) })?;
                (a, f.order)
            }
            None => (0.0, 0),
        };
        let mut rls = Rls::with_prior(theta0, config.rls());
        let noise_gain = RegressionFilter::second_difference_noise_gain(filter_a, order);
        rls.set_robust(flexarm_estimation::Robust {
            dead_zone: robust.dead_zone_width(N, T, noise_gain),
            max_trace: robust.max_trace,
        });
        let mut excitation_at = alloc::vec::Vec::with_capacity(n);
        let mut table = alloc::vec::Vec::new();
        if let Some(ex) = config.excitation() {
            for i in 0..n {
                excitation_at.push(table.len());
                table.extend((0..Excitation::period(i)).map(|k| lit::<T>(ex.value(i, k))));
            }
        }
        let mut core = AdaptiveCore {
            n,
            m,
            T: lit(T),
            zf: pair(config.fast),
            pairing: config.pairing,
            excitation: config.excitation(),
            K_s: DVector::from_iterator(m, K_s.iter().map(|&k| lit(k))),
            K_d: DVector::from_iterator(m, K_d.iter().map(|&k| lit(k))),
            T_half: lit::<T>(T) * lit::<T>(0.5),
            neg_T_K_s: DVector::from_iterator(m, K_s.iter().map(|&k| -lit::<T>(T) * lit::<T>(k))),
            K_d_half: DVector::from_iterator(m, K_d.iter().map(|&k| lit::<T>(k) * lit::<T>(0.5))),
            inv_T: one / lit::<T>(T),
            neg_inv_T: -one / lit::<T>(T),
            T2,
            law_e: T2 * (zs.0 + one + one),
            law_e_prev: T2 * (zs.1 - one),
            inv_K_s: DVector::from_iterator(m, K_s.iter().map(|&k| one / lit::<T>(k))),
            excitation_table: DVector::from_vec(table),
            excitation_at,
            rls,
            frozen: false,
            projection: robust.projection,
            filter_a: lit(filter_a),
            yf: DMatrix::zeros(N, order),
            phif: DMatrix::zeros(N, order),
            filter_started: false,
            referenced: robust.model_reference,
            theta_ref: DMatrix::zeros(N, if robust.model_reference { N + 1 } else { 0 }),
            theta_sum: DMatrix::zeros(N, if robust.model_reference { N + 1 } else { 0 }),
            lo: DMatrix::zeros(N, if robust.projection.is_some() { N + 1 } else { 0 }),
            hi: DMatrix::zeros(N, if robust.projection.is_some() { N + 1 } else { 0 }),
            fast_ws: FastWorkspace::new(n, m),
            K1_hat: DMatrix::zeros(n, m),
            washout_on: config.washout > 0.0,
            washout_gain: lit(config.washout * T / (1.0 + config.washout * T)),
            bias: DVector::zeros(m),
            K2_hat: DMatrix::zeros(n, m),
            c_hat: DVector::zeros(N),
            lu: Lu::new(N),
            lu_try: Lu::new(N),
            z: DVector::zeros(N),
            X1: DVector::zeros(N),
            D1: DVector::zeros(N),
            tau_app1: DVector::zeros(n),
            tau_app2: DVector::zeros(n),
            e_prev: DVector::zeros(n),
            samples: 0,
            phi: DVector::zeros(N),
            y: DVector::zeros(N),
            tmp_m: DVector::zeros(m),
            tau: DVector::zeros(n),
            report: StepReport::default(),
            last_rls: RlsStep::default(),
        };
        core.set_projection_box();
        Ok(core)
    }

    /// The projection box `Theta_0 +- r s_i` ([`RobustEstimation::projection`]) around the current
    /// estimate, taken as the prior. Allocation-free after the first call.
    fn set_projection_box(&mut self) {
        let Some(r) = self.projection else { return };
        let N = self.n + self.m;
        let r: T = lit(r);
        let theta = self.rls.theta();
        // The row scale from the model's Theta when the estimate is a correction to it.
        let scale_of = if self.referenced { &self.theta_ref } else { theta };
        for i in 0..N {
            let s = (0..N).fold(T::zero(), |s, j| s.max(scale_of[(i, j)].abs()));
            for j in 0..=N {
                self.lo[(i, j)] = theta[(i, j)] - r * s;
                self.hi[(i, j)] = theta[(i, j)] + r * s;
            }
        }
        let (lo, hi) = (core::mem::take(&mut self.lo), core::mem::take(&mut self.hi));
        self.rls.set_bounds(&lo, &hi);
        (self.lo, self.hi) = (lo, hi);
    }

    /// The model's `Theta_m` for this sample ([`super::RobustEstimation::model_reference`]), before
    /// [`AdaptiveCore::step`]; at the first sample after a restart it also sizes the projection
    /// box. Allocation-free. Ignored unless the core was built model-referenced.
    pub fn set_reference(&mut self, theta_m: &DMatrix<T>) {
        if !self.referenced {
            return;
        }
        self.theta_ref.copy_from(theta_m);
        if self.samples == 0 {
            self.set_projection_box();
        }
    }

    /// The `Theta` the law uses: the estimate, or the model's plus the estimated correction.
    pub fn theta(&self) -> &DMatrix<T> {
        law_theta(self.referenced, &self.theta_sum, &self.rls)
    }

    /// Back to the state after construction, with the prior `theta0`: history cleared, `P = P_0`. Allocation-free.
    pub fn restart(&mut self, theta0: &DMatrix<T>) {
        // The reset count restarts too: a diagnostic of the run, not of the controller's life.
        self.rls.restart(theta0);
        self.set_projection_box();
        self.filter_started = false;
        self.samples = 0;
        self.tau.fill(T::zero());
        self.tau_app1.fill(T::zero());
        self.tau_app2.fill(T::zero());
        self.report = StepReport::default();
    }

    /// The torque of the last [`AdaptiveCore::step`] or [`AdaptiveCore::apply_law`].
    pub fn torque(&self) -> &DVector<T> {
        &self.tau
    }

    /// The estimated `E` (first `n+m` columns of `Theta`).
    pub fn estimated_E(&self) -> nalgebra::DMatrixView<'_, T> {
        let N = self.n + self.m;
        self.theta().view((0, 0), (N, N))
    }

    /// Parameters `A^e = (E^e)^-1` (held as the factorisation of `E^e`), `c^e = -T^-1 A^e theta_c`
    /// (held as `c_hat`, so that it cannot be read as the eps-block `c_e`) from the estimate; false
    /// if `E^e` is singular.
    pub fn parameters(&mut self) -> bool {
        self.invert_estimate() && self.offset_estimate()
    }

    /// The paper's "inversion" row of Table 1: `E^e` factorised by LU, so that `A^e = (E^e)^-1`
    /// is applied by two solves (for `c^e` and in the law) instead of being formed
    /// (`(n+m)^3 / 3` multiplications against `(n+m)^3`). False if `E^e` is singular; the last
    /// regular factorisation is then kept.
    pub fn invert_estimate(&mut self) -> bool {
        let N = self.n + self.m;
        if self.referenced {
            for ((s, &m), &c) in
                self.theta_sum.as_mut_slice().iter_mut().zip(self.theta_ref.as_slice()).zip(self.rls.theta().as_slice())
            {
                *s = m + c;
            }
        }
        let theta = law_theta(self.referenced, &self.theta_sum, &self.rls);
        if !self.lu_try.factor(&theta.view((0, 0), (N, N))) {
            return false;
        }
        core::mem::swap(&mut self.lu, &mut self.lu_try);
        true
    }

    /// `c^e = -T^-1 A^e theta_c` from the last [`AdaptiveCore::invert_estimate`]; false if a
    /// parameter is not finite.
    pub fn offset_estimate(&mut self) -> bool {
        let N = self.n + self.m;
        // c^e = -T^-1 (E^e)^-1 theta_c by one solve.
        // Column N of Theta (column-major: a contiguous slice), by a slice copy (nalgebra's
        // `copy_from` walks a view element by element).
        let theta = law_theta(self.referenced, &self.theta_sum, &self.rls);
        self.z.as_mut_slice().copy_from_slice(&theta.as_slice()[N * N..N * N + N]);
        self.lu.solve_in_place(&mut self.z);
        for i in 0..N {
            self.c_hat[i] = self.neg_inv_T * self.z[i];
        }
        self.c_hat.iter().all(|v| v.is_finite())
    }

    /// One sample: estimator update with the newest data ([`AdaptiveCore::update_estimator`]), the
    /// parameters from the estimate ([`AdaptiveCore::parameters`]), then (4.7) + (4.8) + excitation
    /// ([`AdaptiveCore::control_law`]). `p`, `eps` are the measurements at sample `k`; `pd_*` the
    /// desired end points. Allocation-free.
    pub fn step(
        &mut self,
        k: usize,
        p: &DVector<T>,
        eps: &DVector<T>,
        pd_next: &DVector<T>,
        pd_now: &DVector<T>,
        pd_prev: &DVector<T>,
    ) -> &DVector<T> {
        self.report = StepReport::default();
        if p.iter().chain(eps.iter()).any(|v| !v.is_finite()) {
            self.report.degraded = true;
            self.report.estimator_rejected = true;
            return &self.tau;
        }
        self.update_estimator(p, eps, pd_now);
        let ok = self.parameters();
        self.control_law(k, ok, p, eps, pd_next, pd_now, pd_prev);
        &self.tau
    }

    /// Fast gains (3.8) from the estimate, the laws (4.7) + (4.8) and the excitation; shifts the history.
    /// `parameters_ok` is the result of [`AdaptiveCore::parameters`] this sample.
    pub fn control_law(
        &mut self,
        k: usize,
        parameters_ok: bool,
        p: &DVector<T>,
        eps: &DVector<T>,
        pd_next: &DVector<T>,
        pd_now: &DVector<T>,
        pd_prev: &DVector<T>,
    ) {
        self.estimate_fast_gains(parameters_ok);
        self.apply_law(k, p, eps, pd_next, pd_now, pd_prev);
    }

    /// The fast gains (3.8) from the estimate's blocks `E_ep`, `E_ee` (work the paper's Table 1
    /// does not count); on failure, or when `parameters_ok` is false, the last gains are kept and
    /// the step is flagged degraded.
    pub fn estimate_fast_gains(&mut self, parameters_ok: bool) {
        let (n, m, Tp) = (self.n, self.m, self.T);
        let ok = parameters_ok && {
            let E = law_theta(self.referenced, &self.theta_sum, &self.rls);
            let E_ep = E.view((n, 0), (m, n));
            let E_ee = E.view((n, n), (m, m));
            ts::fast_gains_from(
                &E_ep,
                &E_ee,
                &self.K_s,
                Tp,
                self.zf.0,
                self.zf.1,
                &mut self.fast_ws,
                &mut self.K1_hat,
                &mut self.K2_hat,
            )
            .is_ok()
        };
        if !ok {
            self.report.degraded = true;
        }
    }

    /// The laws (4.7) + (4.8) with the current parameters and gains, and the excitation; shifts
    /// the history (the paper's "control law" row of Table 1).
    pub fn apply_law(
        &mut self,
        k: usize,
        p: &DVector<T>,
        eps: &DVector<T>,
        pd_next: &DVector<T>,
        pd_now: &DVector<T>,
        pd_prev: &DVector<T>,
    ) {
        let (n, m) = (self.n, self.m);
        // z = [T^-2 w; 0] with w = D2p^d + (Z1 + 2) e_k + (Z2 - 1) e_(k-1) (the factors
        // T^-2 (Z1 + 2) and T^-2 (Z2 - 1) taken once, D2p^d as a difference of differences).
        for i in 0..n {
            let e = pd_now[i] - p[i];
            let d2 = (pd_next[i] - pd_now[i]) - (pd_now[i] - pd_prev[i]);
            self.z[i] = self.T2 * d2 + self.law_e * e + self.law_e_prev * self.e_prev[i];
            self.e_prev[i] = e;
        }
        for j in 0..m {
            self.z[n + j] = T::zero();
        }
        // z = A^e [T^-2 w; 0] by one solve with E^e, then (4.7) tau = c^e_q + z_q and (4.8)
        // tmp = K_s^-1 (c^e_eps + z_eps).
        self.lu.solve_in_place(&mut self.z);
        for i in 0..n {
            self.tau[i] = self.c_hat[i] + self.z[i];
        }
        for j in 0..m {
            self.tmp_m[j] = (self.c_hat[n + j] + self.z[n + j]) * self.inv_K_s[j];
        }
        if self.washout_on {
            // The residual eps - (quasi-static eps) = eps + tmp, its low frequencies joining the
            // target (washout; b starts at the first residual).
            for j in 0..m {
                let r = eps[j] + self.tmp_m[j];
                self.bias[j] =
                    if self.samples == 0 { r } else { self.bias[j] + self.washout_gain * (r - self.bias[j]) };
                self.tmp_m[j] -= self.bias[j];
            }
        }
        // Then K1 eps_k + K2 eps_(k-1) + (K1 + K2) tmp.
        for j in 0..m {
            let (a, b) = (eps[j] + self.tmp_m[j], self.X1[n + j] + self.tmp_m[j]);
            for i in 0..n {
                self.tau[i] += self.K1_hat[(i, j)] * a + self.K2_hat[(i, j)] * b;
            }
        }
        if self.excitation.is_some() && self.samples > 0 {
            for i in 0..n {
                self.tau[i] += self.excitation_table[self.excitation_at[i] + k % Excitation::period(i)];
            }
        }
        // History (the first difference `D1` is shifted by the regression).
        let X1 = self.X1.as_mut_slice();
        X1[..n].copy_from_slice(p.as_slice());
        X1[n..].copy_from_slice(eps.as_slice());
        self.tau_app2.as_mut_slice().copy_from_slice(self.tau_app1.as_slice());
        self.tau_app1.as_mut_slice().copy_from_slice(self.tau.as_slice());
        self.samples += 1;
    }
}

/// [`AdaptiveCore::theta`] from the fields it reads, so that a step can hold it beside a mutable
/// borrow of another field (the LU, the fast gains' workspace).
fn law_theta<'a, T: Real>(referenced: bool, theta_sum: &'a DMatrix<T>, rls: &'a Rls<T>) -> &'a DMatrix<T> {
    if referenced { theta_sum } else { rls.theta() }
}
