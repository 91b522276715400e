//! Linear time-invariant analysis of a linearised arm and of its sampled-data loops: poles,
//! transmission (invariant) zeros, frequency responses, and the margins of a loop broken at one
//! plant input (gain, phase and delay margins, the peak of the sensitivity).
//!
//! A [`StateSpace`] is continuous (`s x = A x + B u`) or discrete with period `T`
//! (`x_(k+1) = A x_k + B u_k`); `y = C x + D u` in both. Frequencies are in rad/s; a discrete
//! model is evaluated at `z = e^(j w T)` up to the Nyquist frequency `pi / T`.
//!
//! Sign convention of loops: a controller is a discrete state space from the measurement to the
//! plant input, `u = K(z) y` (positive feedback, as the laws are written: `tau = L1 X + ...`).
//! The loop transfer at the plant input is `L(z) = -K(z) G(z)`, so that `1 + L` is the return
//! difference and the classical margins read as for a negative-feedback loop.

use crate::eigenvalues;
use nalgebra::{Complex, DMatrix};

/// A complex number in f64.
pub type C64 = Complex<f64>;

/// Why an LTI computation is refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LtiError {
    /// Matrices of inconsistent sizes.
    #[error("state space: {0}")]
    Shape(String),
    /// Zeros are computed for square systems (as many outputs as inputs) only.
    #[error("transmission zeros need a square system; this one has {outputs} outputs and {inputs} inputs")]
    NotSquare {
        /// Outputs.
        outputs: usize,
        /// Inputs.
        inputs: usize,
    },
    /// The QZ iteration did not converge.
    #[error("the generalised eigenvalue problem of the system pencil did not converge")]
    NoConvergence,
    /// Two discrete systems of different periods, or a continuous one where a discrete one is needed.
    #[error("sampling periods differ: {0}")]
    Period(String),
}

/// A linear time-invariant model `(A, B, C, D)`, continuous (`T = None`) or discrete.
#[derive(Clone, Debug, PartialEq)]
pub struct StateSpace {
    /// State matrix.
    pub A: DMatrix<f64>,
    /// Input matrix.
    pub B: DMatrix<f64>,
    /// Output matrix.
    pub C: DMatrix<f64>,
    /// Feedthrough.
    pub D: DMatrix<f64>,
    /// The sampling period (s) of a discrete model; `None` for a continuous one.
    pub T: Option<f64>,
}

impl StateSpace {
    /// Checks the sizes: `A` square (`nx`), `B` `nx x nu`, `C` `ny x nx`, `D` `ny x nu`.
    pub fn new(
        A: DMatrix<f64>,
        B: DMatrix<f64>,
        C: DMatrix<f64>,
        D: DMatrix<f64>,
        T: Option<f64>,
    ) -> Result<StateSpace, LtiError> {
        let nx = A.nrows();
        let ok =
            A.ncols() == nx && B.nrows() == nx && C.ncols() == nx && D.nrows() == C.nrows() && D.ncols() == B.ncols();
        if !ok {
            return Err(LtiError::Shape(format!(
                "A {}x{}, B {}x{}, C {}x{}, D {}x{}",
                A.nrows(),
                A.ncols(),
                B.nrows(),
                B.ncols(),
                C.nrows(),
                C.ncols(),
                D.nrows(),
                D.ncols()
            )));
        }
        if let Some(t) = T
            && !(t.is_finite() && t > 0.0)
        {
            return Err(LtiError::Shape(format!("sampling period {t} is not positive")));
        }
        Ok(StateSpace { A, B, C, D, T })
    }

    /// States.
    pub fn nx(&self) -> usize {
        self.A.nrows()
    }
    /// Inputs.
    pub fn nu(&self) -> usize {
        self.B.ncols()
    }
    /// Outputs.
    pub fn ny(&self) -> usize {
        self.C.nrows()
    }

    /// The poles: eigenvalues of `A` (rad/s for a continuous model, `z` for a discrete one), by modulus.
    pub fn poles(&self) -> Vec<(f64, f64)> {
        eigenvalues(&self.A)
    }

    /// Whether every pole is in the stability region (open left half plane, or open unit disc).
    pub fn is_stable(&self) -> bool {
        self.poles().iter().all(|&(re, im)| match self.T {
            None => re < 0.0,
            Some(_) => re.hypot(im) < 1.0,
        })
    }

    /// The transmission (invariant) zeros of a square system: the finite generalised eigenvalues
    /// of the system pencil `[[A, B], [C, D]] - lambda [[I, 0], [0, 0]]` (Rosenbrock), by faer's QZ.
    /// An eigenvalue counts as finite when `|lambda| < 1e8 ||[[A, B], [C, D]]||_F` (the infinite
    /// ones come out near `||.|| / eps`). Sorted by modulus, then imaginary part.
    pub fn zeros(&self) -> Result<Vec<(f64, f64)>, LtiError> {
        let (nx, nu, ny) = (self.nx(), self.nu(), self.ny());
        if nu != ny {
            return Err(LtiError::NotSquare { outputs: ny, inputs: nu });
        }
        let n = nx + nu;
        let mut M = faer::Mat::<f64>::zeros(n, n);
        let mut N = faer::Mat::<f64>::zeros(n, n);
        let mut norm2 = 0.0;
        for i in 0..n {
            for j in 0..n {
                let v = match (i < nx, j < nx) {
                    (true, true) => self.A[(i, j)],
                    (true, false) => self.B[(i, j - nx)],
                    (false, true) => self.C[(i - nx, j)],
                    (false, false) => self.D[(i - nx, j - nx)],
                };
                M[(i, j)] = v;
                norm2 += v * v;
            }
            if i < nx {
                N[(i, i)] = 1.0;
            }
        }
        let limit = 1e8 * norm2.sqrt().max(1.0);
        let g = M.generalized_eigen(&N).map_err(|_| LtiError::NoConvergence)?;
        let (sa, sb) = (g.S_a(), g.S_b());
        let mut z: Vec<(f64, f64)> = Vec::new();
        for k in 0..n {
            let (a, b) = (sa[k], sb[k]);
            let bn = b.re.hypot(b.im);
            if bn == 0.0 {
                continue;
            }
            let lam = Complex::new(a.re, a.im) / Complex::new(b.re, b.im);
            if lam.norm() < limit && lam.re.is_finite() && lam.im.is_finite() {
                z.push((lam.re, lam.im));
            }
        }
        z.sort_by(|a, b| (a.0.hypot(a.1)).total_cmp(&b.0.hypot(b.1)).then(a.1.total_cmp(&b.1)));
        Ok(z)
    }

    /// The point of evaluation of frequency `w` (rad/s): `j w`, or `e^(j w T)`.
    pub fn point(&self, w: f64) -> C64 {
        match self.T {
            None => Complex::new(0.0, w),
            Some(t) => Complex::new((w * t).cos(), (w * t).sin()),
        }
    }

    /// The transfer matrix at the complex point `s` (or `z`): `C (s I - A)^-1 B + D`. Non-finite
    /// entries at a pole.
    pub fn transfer_at(&self, s: C64) -> DMatrix<C64> {
        let nx = self.nx();
        if nx == 0 {
            return self.D.map(|v| Complex::new(v, 0.0));
        }
        let mut M = DMatrix::<C64>::from_fn(nx, nx, |i, j| Complex::new(-self.A[(i, j)], 0.0));
        for i in 0..nx {
            M[(i, i)] += s;
        }
        let Bc = self.B.map(|v| Complex::new(v, 0.0));
        let X = M.lu().solve(&Bc).unwrap_or_else(|| DMatrix::from_element(nx, self.nu(), Complex::new(f64::NAN, 0.0)));
        self.C.map(|v| Complex::new(v, 0.0)) * X + self.D.map(|v| Complex::new(v, 0.0))
    }

    /// The frequency response at `w` (rad/s).
    pub fn response(&self, w: f64) -> DMatrix<C64> {
        self.transfer_at(self.point(w))
    }

    /// Inputs `inputs` to outputs `outputs` only.
    pub fn select(&self, outputs: &[usize], inputs: &[usize]) -> StateSpace {
        StateSpace {
            A: self.A.clone(),
            B: self.B.select_columns(inputs),
            C: self.C.select_rows(outputs),
            D: self.D.select_rows(outputs).select_columns(inputs),
            T: self.T,
        }
    }
}

/// The exact zero-order-hold discretisation of a continuous model over `T` (`C`, `D` kept).
pub fn discretise(sys: &StateSpace, T: f64) -> Result<StateSpace, LtiError> {
    if sys.T.is_some() {
        return Err(LtiError::Period("the model is already discrete".into()));
    }
    let (Phi, Gamma) = flexarm_dynamics::linear::zero_order_hold(&sys.A, &sys.B, T);
    StateSpace::new(Phi, Gamma, sys.C.clone(), sys.D.clone(), Some(T))
}

/// A sampled-data loop: the discrete plant `G` (`D = 0`, as a zero-order-held plant is) and a
/// controller `K` reading all of `G`'s outputs and driving all of its inputs, `u = K y`.
#[derive(Clone, Debug, PartialEq)]
pub struct Loop {
    /// The plant, discrete.
    pub plant: StateSpace,
    /// The controller, discrete with the same period.
    pub controller: StateSpace,
}

impl Loop {
    /// Checks that the sizes and periods fit and that the plant has no feedthrough.
    pub fn new(plant: StateSpace, controller: StateSpace) -> Result<Loop, LtiError> {
        let (Some(tp), Some(tc)) = (plant.T, controller.T) else {
            return Err(LtiError::Period("a loop needs a discrete plant and a discrete controller".into()));
        };
        if (tp - tc).abs() > 1e-12 * tp {
            return Err(LtiError::Period(format!("plant {tp} s, controller {tc} s")));
        }
        if controller.nu() != plant.ny() || controller.ny() != plant.nu() {
            return Err(LtiError::Shape(format!(
                "the controller maps {} measurements to {} inputs; the plant has {} outputs and {} inputs",
                controller.nu(),
                controller.ny(),
                plant.ny(),
                plant.nu()
            )));
        }
        if plant.D.iter().any(|v| *v != 0.0) {
            return Err(LtiError::Shape("the plant has a feedthrough (an algebraic loop)".into()));
        }
        Ok(Loop { plant, controller })
    }

    /// The loop with input channels `open` broken: an extra input `d` enters the plant at each
    /// broken channel in place of the controller's command, and the outputs are the controller's
    /// commands. With `open` empty it is the closed loop (`u = K y + d`).
    fn with_open(&self, open: &[usize]) -> StateSpace {
        let (g, k) = (&self.plant, &self.controller);
        let (nx, nc, nu) = (g.nx(), k.nx(), g.nu());
        let mut P = DMatrix::<f64>::identity(nu, nu);
        for &i in open {
            P[(i, i)] = 0.0;
        }
        let GP = &g.B * &P;
        let mut A = DMatrix::<f64>::zeros(nx + nc, nx + nc);
        A.view_mut((0, 0), (nx, nx)).copy_from(&(&g.A + &GP * &k.D * &g.C));
        A.view_mut((0, nx), (nx, nc)).copy_from(&(&GP * &k.C));
        A.view_mut((nx, 0), (nc, nx)).copy_from(&(&k.B * &g.C));
        A.view_mut((nx, nx), (nc, nc)).copy_from(&k.A);
        let ins: Vec<usize> = if open.is_empty() { (0..nu).collect() } else { open.to_vec() };
        let mut B = DMatrix::<f64>::zeros(nx + nc, ins.len());
        for (c, &i) in ins.iter().enumerate() {
            B.view_mut((0, c), (nx, 1)).copy_from(&g.B.column(i));
        }
        let mut C = DMatrix::<f64>::zeros(nu, nx + nc);
        C.view_mut((0, 0), (nu, nx)).copy_from(&(&k.D * &g.C));
        C.view_mut((0, nx), (nu, nc)).copy_from(&k.C);
        StateSpace { A, B, C, D: DMatrix::zeros(nu, ins.len()), T: g.T }
    }

    /// The closed loop `u = K y + d`, from `d` to the controller's command `K y`.
    pub fn closed(&self) -> StateSpace {
        self.with_open(&[])
    }

    /// The closed loop's poles (`z`), by modulus.
    pub fn poles(&self) -> Vec<(f64, f64)> {
        self.closed().poles()
    }

    /// The loop-at-a-time transfer at plant input `i`: the loop broken at that channel only, the
    /// other channels closed, `L_i = -(K y)_i / d_i` (SISO).
    pub fn at_input(&self, i: usize) -> StateSpace {
        let mut s = self.with_open(&[i]);
        s.C = -s.C.select_rows(&[i]);
        s.D = DMatrix::zeros(1, 1);
        s
    }

    /// `sigma_max((I + L(e^(jwT)))^-1)` with `L = -K G` broken at all inputs at once: the input
    /// sensitivity's gain at `w`.
    pub fn input_sensitivity(&self, w: f64) -> f64 {
        let z = self.plant.point(w);
        let G = self.plant.transfer_at(z);
        let K = self.controller.transfer_at(z);
        let nu = self.plant.nu();
        let R = DMatrix::<C64>::identity(nu, nu) - K * G;
        match R.try_inverse() {
            Some(S) => S.singular_values().max(),
            None => f64::INFINITY,
        }
    }
}

/// The classical margins of a SISO loop transfer `L`, read off a frequency grid and refined by
/// bisection. Gain margin: at each phase crossover (`L` real and negative), `1 / |L|`; the one
/// reported is the nearest to 1 in decibels (the smallest change of loop gain that reaches `-1`).
/// Phase margin: at each gain crossover (`|L| = 1`), `180 deg + arg L` in (-180, 180]; the
/// smallest in magnitude is reported, with its delay margin `PM / w_c` (s; `None` where the margin
/// is negative). Sensitivity peak: `max |1 / (1 + L)|` over the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Margins {
    /// The gain margin (dB), `None` without a phase crossover.
    pub gain_margin_db: Option<f64>,
    /// Its frequency (rad/s).
    pub phase_crossover: Option<f64>,
    /// The phase margin (deg), `None` without a gain crossover.
    pub phase_margin_deg: Option<f64>,
    /// Its frequency (rad/s).
    pub gain_crossover: Option<f64>,
    /// The delay margin (s): the smallest `PM / w_c` over the gain crossovers with `PM > 0`.
    pub delay_margin: Option<f64>,
    /// `max_w |1 / (1 + L)|` over the grid.
    pub sensitivity_peak: f64,
    /// Where it is reached (rad/s).
    pub sensitivity_peak_at: f64,
    /// Every phase crossover `(w, gain margin dB)`.
    pub phase_crossovers: Vec<(f64, f64)>,
    /// Every gain crossover `(w, phase margin deg)`.
    pub gain_crossovers: Vec<(f64, f64)>,
}

/// A logarithmic grid of `n` frequencies (rad/s) from `lo` to `hi`.
pub fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let (a, b) = (lo.ln(), hi.ln());
    (0..n).map(|i| (a + (b - a) * i as f64 / (n.max(2) - 1) as f64).exp()).collect()
}

fn bisect(f: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let mut flo = f(lo);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        let fm = f(mid);
        if (fm < 0.0) == (flo < 0.0) {
            lo = mid;
            flo = fm;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The margins (see [`Margins`]) of the SISO `L` on the grid `w` (rad/s, increasing).
pub fn margins(L: &StateSpace, w: &[f64]) -> Margins {
    assert!(L.nu() == 1 && L.ny() == 1, "margins are of a SISO loop transfer");
    let at = |x: f64| L.response(x)[(0, 0)];
    let mag = |x: f64| at(x).norm() - 1.0;
    let imag = |x: f64| at(x).im;
    let vals: Vec<C64> = w.iter().map(|&x| at(x)).collect();
    let (mut pcs, mut gcs) = (Vec::new(), Vec::new());
    let (mut peak, mut peak_at) = (0.0f64, w.first().copied().unwrap_or(0.0));
    for (i, v) in vals.iter().enumerate() {
        let s = 1.0 / (Complex::new(1.0, 0.0) + v).norm();
        if s > peak || !s.is_finite() {
            peak = s;
            peak_at = w[i];
        }
        if i == 0 {
            continue;
        }
        let u = vals[i - 1];
        if !(u.re.is_finite() && v.re.is_finite()) {
            continue;
        }
        if (u.norm() - 1.0) * (v.norm() - 1.0) <= 0.0 && u.norm() != v.norm() {
            let wc = bisect(&mag, w[i - 1], w[i]);
            let l = at(wc);
            let mut pm = 180.0 + l.im.atan2(l.re).to_degrees();
            if pm > 180.0 {
                pm -= 360.0;
            }
            gcs.push((wc, pm));
        }
        if u.im * v.im <= 0.0 && u.im != v.im {
            let wp = bisect(&imag, w[i - 1], w[i]);
            let l = at(wp);
            if l.re < 0.0 {
                pcs.push((wp, -20.0 * l.norm().log10()));
            }
        }
    }
    let gm = pcs.iter().copied().min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
    let pm = gcs.iter().copied().min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
    let delay = gcs.iter().filter(|g| g.1 > 0.0).map(|g| g.1.to_radians() / g.0).min_by(|a, b| a.total_cmp(b));
    Margins {
        gain_margin_db: gm.map(|g| g.1),
        phase_crossover: gm.map(|g| g.0),
        phase_margin_deg: pm.map(|g| g.1),
        gain_crossover: pm.map(|g| g.0),
        delay_margin: delay,
        sensitivity_peak: peak,
        sensitivity_peak_at: peak_at,
        phase_crossovers: pcs,
        gain_crossovers: gcs,
    }
}
