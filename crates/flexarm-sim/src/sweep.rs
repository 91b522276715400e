//! Parameter sweeps and robustness studies: one scenario run over a grid or over seeded random
//! samples of plant and controller parameters, in parallel (rayon), one row of metrics per run.
//!
//! Deterministic: a sample's values and its sensor-noise seed depend only on the sweep's seed and
//! the sample's index, and the rows come back in index order, so the same sweep gives bitwise-equal
//! rows at any thread count. Run time is not in a row.

use crate::{Divergence, Payload, RunMetrics, Scenario, SimError, edit};
use flexarm_model::Model;
use rayon::prelude::*;

/// What a sweep varies.
#[derive(Clone, Debug, PartialEq)]
pub enum Factor {
    /// The plant's `K_s` scaled by the value (`plant.stiffness_scale`).
    StiffnessScale,
    /// A point mass of the value (kg) at the plant's end point (`plant.payload`).
    TipPayload,
    /// The plant's seeded inertia error of the value (`plant.inertia_error.fraction`; the seed is the sample's).
    InertiaError,
    /// The noise std of the joint, deflection and end-point sensors (rad, rad, m) (`sensors.*.noise_std`).
    SensorNoise,
    /// A replicate: changes nothing but the sample's seed (repeat each point of a grid with new
    /// noise, e.g. `(Replicate, vec![0.0; 20])`).
    Replicate,
    /// Any scenario field by its RON path, set to the value written into `template` at `{}`
    /// (`"{}"` for a number; `"Continuous({})"` for a pole).
    Field {
        /// The RON path: `T`, `controller.forgetting`, `controller.slow`, ...
        path: String,
        /// The RON text of the field with `{}` for the value.
        template: String,
    },
}

impl Factor {
    /// The factor a user names (command line, Python): `stiffness_scale`, `tip_payload_kg`,
    /// `inertia_error`, `sensor_noise_std`, else a scenario field by its RON path (`{}` template).
    pub fn by_name(name: &str) -> Factor {
        match name {
            "stiffness_scale" => Factor::StiffnessScale,
            "tip_payload_kg" => Factor::TipPayload,
            "inertia_error" => Factor::InertiaError,
            "sensor_noise_std" => Factor::SensorNoise,
            path => Factor::Field { path: path.to_string(), template: "{}".into() },
        }
    }

    /// A short name for tables.
    pub fn name(&self) -> String {
        match self {
            Factor::StiffnessScale => "stiffness_scale".into(),
            Factor::TipPayload => "tip_payload_kg".into(),
            Factor::InertiaError => "inertia_error".into(),
            Factor::SensorNoise => "sensor_noise_std".into(),
            Factor::Replicate => "replicate".into(),
            Factor::Field { path, .. } => path.clone(),
        }
    }
}

/// The samples of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub enum Samples {
    /// The full grid of the values of each factor (the last factor varies fastest).
    Grid(Vec<(Factor, Vec<f64>)>),
    /// `count` samples, each factor uniform in `[lo, hi]`, from `seed`.
    Random {
        /// Each factor with its range `[lo, hi]`.
        factors: Vec<(Factor, f64, f64)>,
        /// Number of samples.
        count: usize,
        /// Seed of the draw.
        seed: u64,
    },
}

impl Samples {
    /// The factors, in column order.
    pub fn factors(&self) -> Vec<&Factor> {
        match self {
            Samples::Grid(g) => g.iter().map(|(f, _)| f).collect(),
            Samples::Random { factors, .. } => factors.iter().map(|(f, _, _)| f).collect(),
        }
    }

    /// The number of samples.
    pub fn len(&self) -> usize {
        match self {
            Samples::Grid(g) => g.iter().map(|(_, v)| v.len()).product(),
            Samples::Random { count, .. } => *count,
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values of sample `i` and its seed.
    pub fn sample(&self, i: usize) -> (Vec<f64>, u64) {
        match self {
            Samples::Grid(g) => {
                let mut rest = i;
                let mut v = vec![0.0; g.len()];
                for (j, (_, vals)) in g.iter().enumerate().rev() {
                    v[j] = vals[rest % vals.len()];
                    rest /= vals.len();
                }
                (v, splitmix(i as u64))
            }
            Samples::Random { factors, seed, .. } => {
                let mut s = splitmix(seed ^ splitmix(i as u64));
                let v = factors
                    .iter()
                    .map(|(_, lo, hi)| {
                        s = splitmix(s);
                        lo + (hi - lo) * ((s >> 11) as f64 / (1u64 << 53) as f64)
                    })
                    .collect();
                (v, splitmix(s))
            }
        }
    }
}

/// SplitMix64: a seed-to-seed mixing function (Steele, Lea & Flood 2014; `flexarm_numeric::rng`).
fn splitmix(x: u64) -> u64 {
    flexarm_numeric::rng::splitmix64(x)
}

/// One run of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Sample index.
    pub index: usize,
    /// The factors' values, in [`Samples::factors`] order.
    pub values: Vec<f64>,
    /// The sample's seed (sensor noise, inertia error).
    pub seed: u64,
    /// The run's metrics (`us_per_step` is NaN: timing is not part of a row); None if refused.
    pub metrics: Option<RunMetrics>,
    /// Where the run diverged.
    pub divergence: Option<Divergence>,
    /// Why the sample was refused (its scenario did not validate).
    pub error: Option<String>,
}

/// The scenario of one sample: `base` with the factors set to `values` and the sensor seed `seed`.
pub fn sample_scenario(base: &Scenario, factors: &[&Factor], values: &[f64], seed: u64) -> Result<Scenario, SimError> {
    let mut sc = base.clone();
    sc.sensors.seed = seed;
    for (f, &v) in factors.iter().zip(values) {
        match f {
            Factor::StiffnessScale => sc.plant.stiffness_scale = Some(v),
            Factor::TipPayload => {
                sc.plant.payload =
                    (v != 0.0).then_some(Payload { mass: v, com: (0.0, 0.0, 0.0), inertia: (0.0, 0.0, 0.0) })
            }
            Factor::InertiaError => sc.plant.inertia_error = Some(crate::InertiaError { fraction: v, seed }),
            Factor::SensorNoise => {
                sc.sensors.q.noise_std = v;
                sc.sensors.delta.noise_std = v;
                sc.sensors.p.noise_std = v;
            }
            Factor::Replicate => {}
            Factor::Field { path, template } => {
                let text = edit::apply(&sc.to_ron(), path, &template.replace("{}", &format!("{v:?}")))
                    .map_err(|reason| SimError::BadField { field: path.clone(), reason })?;
                sc = Scenario::from_ron(&text, &format!("sweep sample ({path} = {v})"))?;
            }
        }
    }
    Ok(sc)
}

/// Runs `base` (on `plant` when given, else on `model`) at every sample, in parallel on rayon's
/// current pool; the rows in index order.
///
/// ```
/// use flexarm_sim::sweep::{Factor, Samples, sweep};
/// use flexarm_sim::{Scenario, SimError};
///
/// let base = Scenario::from_ron(r#"Scenario(name: "hold", model: "bodur_sezer_2link.ron",
///   trajectory: Trajectory(path: Line(from: [0.7, 0.2], to: [0.7, 0.25]), duration: 0.5, profile: Quintic),
///   controller: Collocated(pole: Continuous(-20.0), static_compensation: false, ik_seed: [0.0, 1.0]),
///   T: 0.005, h: 0.001, hold_after: 0.2,
///   sensors: SensorConfig(q: Channel(noise_std: 0.0, quantum: 0.0), delta: Channel(noise_std: 0.0, quantum: 0.0),
///     p: Channel(noise_std: 0.0, quantum: 0.0), seed: 1),
///   initial: StaticEquilibrium, divergence: DivergenceBounds(max_abs_delta: 1.0, max_abs_p: 5.0))"#, "hold.ron")?;
/// let model = flexarm_model::sample::bodur_sezer_2link();
/// // The plant's K_s at 0.8, 1.0 and 1.2 of the model's, crossed with two tip payloads.
/// let samples = Samples::Grid(vec![(Factor::StiffnessScale, vec![0.8, 1.0, 1.2]), (Factor::TipPayload, vec![0.0, 0.5])]);
/// let rows = sweep(&model, None, &base, &samples);
/// assert_eq!(rows.len(), 6);
/// assert_eq!(rows[1].values, [0.8, 0.5]); // the last factor varies fastest
/// for row in &rows {
///     let metrics = row.metrics.as_ref().expect("every run completes");
///     assert!(metrics.max_pos_err_m.is_finite() && row.divergence.is_none());
/// }
/// # Ok::<(), SimError>(())
/// ```
pub fn sweep(model: &Model, plant: Option<&Model>, base: &Scenario, samples: &Samples) -> Vec<Row> {
    sweep_range(model, plant, base, samples, 0..samples.len())
}

/// [`sweep`] of the samples with indices in `range` only (a shard: the rows of the shards of a
/// sweep, concatenated in order, are the sweep's rows).
pub fn sweep_range(
    model: &Model,
    plant: Option<&Model>,
    base: &Scenario,
    samples: &Samples,
    range: std::ops::Range<usize>,
) -> Vec<Row> {
    let factors = samples.factors();
    let range = range.start.min(samples.len())..range.end.min(samples.len());
    range
        .into_par_iter()
        .map(|i| {
            let (values, seed) = samples.sample(i);
            let run = sample_scenario(base, &factors, &values, seed)
                .and_then(|sc| crate::run_scenario_with(model, plant, &sc).map(|tr| (sc, tr)));
            match run {
                Ok((sc, tr)) => {
                    let mut m = RunMetrics::of(&tr, &sc.trajectory, model.task_space());
                    m.us_per_step = f64::NAN;
                    Row { index: i, values, seed, metrics: Some(m), divergence: tr.divergence.clone(), error: None }
                }
                Err(e) => Row { index: i, values, seed, metrics: None, divergence: None, error: Some(e.to_string()) },
            }
        })
        .collect()
}

/// The `q`-quantile (0..1) of `v` (NaNs dropped; linear interpolation); NaN for no values.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| !x.is_nan()).collect();
    if s.is_empty() {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (s.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos - pos.floor());
    if i + 1 < s.len() { s[i] + f * (s[i + 1] - s[i]) } else { s[i] }
}
