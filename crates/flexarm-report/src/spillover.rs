//! Spillover: the composite law (3.10) + (3.15) designed on a reduced model (one spring per
//! flexible link), closed around a finer plant (a beam of N segments), linearised exactly.
//!
//! The plant is linearised about a state at rest (`flexarm_dynamics::linear`: dual numbers,
//! gravity's stiffness included) and discretised for the zero-order hold over `T`; the law reads
//! the plant's end point and each link's total bending (`flexarm_sim::reduced::DeltaMap`), with
//! its gains designed at the reduced model's state (`flexarm_timescale::analysis::design_at`).
//! The loop's eigenvalues say whether it is stable; the eigenvector of the largest one, projected
//! on the plant's flexible modes (joints free), says which mode goes unstable.

use flexarm_dynamics::{self as dy, Data, linear};
use flexarm_model::Model;
use flexarm_sim::reduced::DeltaMap;
use flexarm_timescale::analysis::{composite_feedback, design_at, output_feedback_loop};
use flexarm_timescale::eigenvalues;
use flexarm_timescale::modes::{Joints, modes};
use nalgebra::{Complex, DMatrix, DVector};

/// One eigenvalue of the loop, and the plant mode it lives in.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopMode {
    /// The eigenvalue `(re, im)`.
    pub z: (f64, f64),
    /// `|z|`.
    pub modulus: f64,
    /// Its frequency as the sampled loop shows it, `|arg z| / (2 pi T)` (Hz, at most `1/(2T)`).
    pub sampled_hz: f64,
    /// The plant's flexible mode (joints free, 0-based, ascending) holding most of the
    /// eigenvector's modal energy, and that mode's frequency (Hz).
    pub dominant_mode: usize,
    /// Frequency of `dominant_mode` (Hz).
    pub dominant_hz: f64,
    /// Share of the modal energy in `dominant_mode` (0..1).
    pub share: f64,
}

/// The closed loop of a reduced-model composite design on a plant.
#[derive(Clone, Debug, PartialEq)]
pub struct Spillover {
    /// Eigenvalues of the loop, by modulus.
    pub eigenvalues: Vec<(f64, f64)>,
    /// Largest modulus: `< 1` is a stable loop.
    pub spectral_radius: f64,
    /// The eigenvalue of largest modulus and the plant mode it lives in.
    pub worst: LoopMode,
    /// The plant's flexible modes at the state, joints free (Hz).
    pub plant_free_hz: Vec<f64>,
}

/// A null vector of `M - z I` by inverse iteration (complex).
fn eigenvector(M: &DMatrix<f64>, z: (f64, f64)) -> DVector<Complex<f64>> {
    let N = M.nrows();
    let shift = Complex::new(z.0, z.1) * (1.0 + 1e-10) + Complex::new(1e-12, 0.0);
    let A = DMatrix::<Complex<f64>>::from_fn(N, N, |i, j| {
        Complex::new(M[(i, j)], 0.0) - if i == j { shift } else { Complex::new(0.0, 0.0) }
    });
    let lu = A.lu();
    let mut w = DVector::<Complex<f64>>::from_fn(N, |i, _| Complex::new(1.0 + 0.1 * i as f64, 0.3));
    for _ in 0..6 {
        match lu.solve(&w) {
            Some(u) => {
                let norm = u.iter().map(|c| c.norm_sqr()).sum::<f64>().sqrt();
                w = u / Complex::new(norm.max(f64::MIN_POSITIVE), 0.0);
            }
            None => break,
        }
    }
    w
}

/// The design model's view of a plant state `x_plant`: the plant's `q` and each link's total
/// bending (`DeltaMap::link_sums`), with the map itself.
pub fn design_view(design: &Model, plant: &Model, x_plant: &DVector<f64>) -> Result<(DVector<f64>, DeltaMap), String> {
    let map = DeltaMap::link_sums(design, plant).map_err(|e| e.to_string())?;
    let n = design.n();
    let mut x = DVector::zeros(design.nv());
    x.rows_mut(0, n).copy_from(&x_plant.rows(0, n));
    map.reduce(&x_plant.as_slice()[n..], &mut x.as_mut_slice()[n..]);
    Ok((x, map))
}

/// The composite law with double poles `z_slow`, `z_fast`, period `T` and output weight `alpha`
/// (`CompositeConfig::output_weight`: the law reads `alpha p + (1 - alpha) f(q, 0)`, `f` the design
/// model's end point; 1 is the paper's law), designed on `design` at `x_design`, closed around
/// `plant` linearised at rest at `x_plant` (held by the torques that balance gravity there). `map`
/// gives the law's deflections from the plant's.
#[allow(clippy::too_many_arguments)]
pub fn composite_on_plant(
    design: &Model,
    x_design: &DVector<f64>,
    plant: &Model,
    x_plant: &DVector<f64>,
    map: &DeltaMap,
    T: f64,
    z_slow: f64,
    z_fast: f64,
    alpha: f64,
) -> Result<Spillover, String> {
    let (n, mc, nv) = (design.n(), design.m(), plant.nv());
    if plant.n() != n || map.groups.len() != mc || map.plant_m != plant.m() || design.task_space().dim() != n {
        return Err("the plant, the design model and the deflection map do not fit together".into());
    }
    let (dm, K1, K2, H1, H2) = design_at(design, x_design, &DVector::zeros(design.nv()), T, z_slow, z_fast)?;
    let (L1, L2) = composite_feedback(&dm, &K1, &K2, &H1, &H2).ok_or("singular A_pp")?;
    let mut data = Data::<f64>::new(plant);
    let g = dy::gravity(plant, &mut data, x_plant).clone();
    let tau = g.rows(0, n).into_owned();
    let lin = linear::linearise(plant, x_plant, &DVector::zeros(nv), &tau);
    let (Phi, Gamma) = linear::zero_order_hold(&lin.A, &lin.B, T);
    let mut C = DMatrix::zeros(n + mc, 2 * nv);
    C.view_mut((0, 0), (n, 2 * nv)).copy_from(&(&lin.C_p * alpha));
    if alpha != 1.0 {
        let mut dd = Data::<f64>::new(design);
        let mut xq = DVector::zeros(design.nv());
        xq.rows_mut(0, n).copy_from(&x_plant.rows(0, n));
        let Jq = dy::jacobian(design, &mut dd, &xq).view((0, 0), (n, n)).into_owned();
        let mut top = C.view_mut((0, 0), (n, n));
        top += Jq * (1.0 - alpha);
    }
    for (j, (g, w)) in map.groups.iter().zip(&map.weights).enumerate() {
        for (&i, &w) in g.iter().zip(w) {
            C[(n + j, n + i)] += w;
        }
    }
    let M = output_feedback_loop(&Phi, &Gamma, &C, &L1, &L2);
    let ev = eigenvalues(&M);
    let modulus = |z: &(f64, f64)| z.0.hypot(z.1);
    let spectral_radius = ev.iter().map(modulus).fold(0.0, f64::max);
    let z = ev.iter().copied().max_by(|a, b| modulus(a).total_cmp(&modulus(b))).ok_or("an empty loop")?;
    let md = modes(plant, x_plant, Joints::Free).ok_or("the plant's modes (no flexible coordinate?)")?;
    let w = eigenvector(&M, z);
    let Si = md.shapes.clone().try_inverse().ok_or("singular mode shapes")?;
    let m = plant.m();
    let to_c = |v: &DMatrix<f64>, off: usize| -> DVector<Complex<f64>> {
        let part = DVector::<Complex<f64>>::from_fn(m, |i, _| w[off + n + i]);
        v.map(|a| Complex::new(a, 0.0)) * part
    };
    let eta = to_c(&Si, 0);
    let eta_dot = to_c(&Si, nv);
    let energy: Vec<f64> = (0..m).map(|i| md.omega[i].powi(2) * eta[i].norm_sqr() + eta_dot[i].norm_sqr()).collect();
    let total: f64 = energy.iter().sum();
    let (dominant, e) = energy.iter().copied().enumerate().max_by(|a, b| a.1.total_cmp(&b.1)).ok_or("no mode")?;
    Ok(Spillover {
        eigenvalues: ev,
        spectral_radius,
        worst: LoopMode {
            z,
            modulus: modulus(&z),
            sampled_hz: z.1.atan2(z.0).abs() / (std::f64::consts::TAU * T),
            dominant_mode: dominant,
            dominant_hz: md.hz[dominant],
            share: if total > 0.0 { e / total } else { f64::NAN },
        },
        plant_free_hz: md.hz,
    })
}
