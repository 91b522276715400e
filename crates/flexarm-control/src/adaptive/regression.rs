//! The regression (4.1)-(4.4) of the adaptive controller with its pairing (module docs of
//! [`super`]): `y_k = T^-1 [Delta^2 p_k; Delta^2 eps_k] = Theta phi_k`, fed to the estimator.

use super::Pairing;
use super::core::AdaptiveCore;
use flexarm_numeric::Real;
use nalgebra::DVector;

impl<T: Real> AdaptiveCore<T> {
    /// The RLS update (4.6) on the regression (4.1)-(4.4) with the newest sample (from the third sample on).
    pub fn update_estimator(&mut self, p: &DVector<T>, eps: &DVector<T>, pd_now: &DVector<T>) {
        let (n, m, Tp) = (self.n, self.m, self.T);
        if self.samples == 0 {
            self.X1.rows_mut(0, n).copy_from(p);
            self.X1.rows_mut(n, m).copy_from(eps);
            self.D1.fill(T::zero());
            for i in 0..n {
                self.e_prev[i] = pd_now[i] - p[i];
            }
        }
        if self.samples == 1 {
            // The first difference X_1 - X_0, for the next sample's second difference.
            for i in 0..n {
                self.D1[i] = p[i] - self.X1[i];
            }
            for j in 0..m {
                self.D1[n + j] = eps[j] - self.X1[n + j];
            }
        }
        if self.samples >= 2 {
            // y = T^-1 Delta^2 X as a difference of first differences: d0 = X_k - X_(k-1), then
            // (d0 - D1) / T (by the factor 1 / T taken once); d0 becomes the next D1.
            for i in 0..n {
                let d0 = p[i] - self.X1[i];
                self.y[i] = (d0 - self.D1[i]) * self.inv_T;
                self.D1[i] = d0;
                self.phi[i] = match self.pairing {
                    Pairing::Centred => self.T_half * (self.tau_app1[i] + self.tau_app2[i]),
                    Pairing::Literal => Tp * self.tau_app1[i],
                };
            }
            // The factors T/2, -T K_s and K_d/2 were taken once at construction (halving is exact,
            // so these are the same numbers as `T ((a + b) / 2)` and `K_d (e0 - e2) / 2`). The
            // deflection's differences are the first differences: e0 - e1 = d0, e0 - e2 = d0 + D1.
            for j in 0..m {
                let (e0, e1) = (eps[j], self.X1[n + j]);
                let d0 = e0 - e1;
                let d1 = self.D1[n + j];
                self.y[n + j] = (d0 - d1) * self.inv_T;
                self.D1[n + j] = d0;
                self.phi[n + j] = match self.pairing {
                    Pairing::Centred => self.neg_T_K_s[j] * e1 - self.K_d_half[j] * (d0 + d1),
                    Pairing::Literal => self.neg_T_K_s[j] * e0 - self.K_d[j] * d0,
                };
            }
            self.subtract_reference();
            self.filter_regression();
            // phi_k = [T tau; -T K_s eps - K_d Delta eps; 1]: the constant one is the estimator's.
            if !self.frozen {
                self.last_rls = self.rls.update_affine(&self.phi, &self.y);
                self.report.estimator_reset = self.last_rls.reset;
                self.report.estimator_rejected = self.last_rls.rejected;
            }
        }
    }

    /// Model-referenced estimation ([`super::RobustEstimation::model_reference`]):
    /// `y <- y - Theta_m [phi; 1]`, so that the estimator fits the correction `Theta - Theta_m`.
    fn subtract_reference(&mut self) {
        if !self.referenced {
            return;
        }
        let N = self.n + self.m;
        for i in 0..N {
            let mut v = self.y[i] - self.theta_ref[(i, N)];
            for j in 0..N {
                v -= self.theta_ref[(i, j)] * self.phi[j];
            }
            self.y[i] = v;
        }
    }

    /// Filtered regression ([`super::RegressionFilter`]): `y` and `phi` in place through the same
    /// sections `x_s <- a x_s + (1 - a) x_(s-1)`, started at the first sample's values (so that a
    /// constant regression passes unchanged). Nothing without a filter.
    pub(super) fn filter_regression(&mut self) {
        let order = self.yf.ncols();
        if order == 0 {
            return;
        }
        let N = self.n + self.m;
        let (a, one) = (self.filter_a, T::one());
        let b = one - a;
        if !self.filter_started {
            for s in 0..order {
                self.yf.column_mut(s).copy_from(&self.y);
                self.phif.column_mut(s).copy_from(&self.phi);
            }
            self.filter_started = true;
            return;
        }
        for i in 0..N {
            let (mut yv, mut pv) = (self.y[i], self.phi[i]);
            for s in 0..order {
                yv = a * self.yf[(i, s)] + b * yv;
                pv = a * self.phif[(i, s)] + b * pv;
                self.yf[(i, s)] = yv;
                self.phif[(i, s)] = pv;
            }
            self.y[i] = yv;
            self.phi[i] = pv;
        }
    }
}
