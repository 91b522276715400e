//! Pole specifications for the second-order error recursions (3.9), (3.13), (5.5).
//!
//! A double pole `z0` per coordinate gives `e_k + Z1 e_(k-1) + Z2 e_(k-2) = 0` with
//! `Z1 = -2 z0 I`, `Z2 = z0^2 I`. Continuous poles map by `z = 1/(1 - sT)` (backward Euler),
//! the paper's `z = (1 + 20 T)^-1` for `s = -20`.

/// A pole, continuous or discrete.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub enum Pole {
    /// Continuous-time pole `s` (1/s), mapped with `z = 1/(1 - sT)`.
    Continuous(f64),
    /// Discrete-time pole `z`.
    Discrete(f64),
}

impl Pole {
    /// The discrete pole at sampling period `T`.
    pub fn z(self, T: f64) -> f64 {
        match self {
            Pole::Continuous(s) => 1.0 / (1.0 - s * T),
            Pole::Discrete(z) => z,
        }
    }
    /// `(Z1, Z2)` scalars of a double pole: `z^2 + Z1 z + Z2 = (z - z0)^2`.
    pub fn double(self, T: f64) -> (f64, f64) {
        let z = self.z(T);
        (-2.0 * z, z * z)
    }
    /// The paper's slow poles, §5.2-5.3: `s = -20` (its printed z = 0.8333 is `1/(1+20T)` at T = 0.01, not 0.005).
    pub fn bodur_sezer_slow() -> Pole {
        Pole::Continuous(-20.0)
    }
    /// The paper's fast poles, §5.3: `s = -60` (its printed z = 0.6250 is `1/(1+60T)` at T = 0.01).
    pub fn bodur_sezer_fast() -> Pole {
        Pole::Continuous(-60.0)
    }
    /// The z values as printed in the paper: 0.8333 (slow) and 0.6250 (fast).
    pub fn bodur_sezer_quoted() -> (Pole, Pole) {
        (Pole::Discrete(0.8333), Pole::Discrete(0.6250))
    }
}
