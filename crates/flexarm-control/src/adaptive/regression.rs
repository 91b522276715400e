//! The regression (4.1)-(4.4) of the adaptive controller with its pairing (module docs of
//! [`super`]): `y_k = T^-1 [Delta^2 p_k; Delta^2 eps_k] = Theta phi_k`, fed to the estimator.

use super::Pairing;
use super::core::AdaptiveCore;
use flexarm_numeric::Real;
use nalgebra::DVector;

impl<T: Real> AdaptiveCore<T> {
    /// The RLS update (4.6) on the regression (4.1)-(4.4) with the newest sample (from the third sample on).
    pub fn update_estimator(&mut self, p: &DVector<T>, eps: &DVector<T>, pd_now: &DVector<T>) {
        let (n, m, N, Tp) = (self.n, self.m, self.n + self.m, self.T);
        if self.samples == 0 {
            self.X1.rows_mut(0, n).copy_from(p);
            self.X1.rows_mut(n, m).copy_from(eps);
            self.X2.copy_from(&self.X1);
            for i in 0..n {
                self.e_prev[i] = pd_now[i] - p[i];
            }
        }
        if self.samples >= 2 {
            for i in 0..N {
                let x0 = if i < n { p[i] } else { eps[i - n] };
                self.y[i] = (x0 - (self.X1[i] + self.X1[i]) + self.X2[i]) / Tp;
            }
            // The factors T/2, -T K_s and K_d/2 were taken once at construction (halving is exact,
            // so these are the same numbers as `T ((a + b) / 2)` and `K_d (e0 - e2) / 2`).
            for i in 0..n {
                self.phi[i] = match self.pairing {
                    Pairing::Centred => self.T_half * (self.tau_app1[i] + self.tau_app2[i]),
                    Pairing::Literal => Tp * self.tau_app1[i],
                };
            }
            for j in 0..m {
                let (e0, e1, e2) = (eps[j], self.X1[n + j], self.X2[n + j]);
                self.phi[n + j] = match self.pairing {
                    Pairing::Centred => self.neg_T_K_s[j] * e1 - self.K_d_half[j] * (e0 - e2),
                    Pairing::Literal => self.neg_T_K_s[j] * e0 - self.K_d[j] * (e0 - e1),
                };
            }
            // phi_k = [T tau; -T K_s eps - K_d Delta eps; 1]: the constant one is the estimator's.
            self.last_rls = self.rls.update_affine(&self.phi, &self.y);
            self.report.estimator_reset = self.last_rls.reset;
            self.report.estimator_rejected = self.last_rls.rejected;
        }
    }
}
