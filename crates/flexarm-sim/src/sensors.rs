//! Sensors: the measurement `(q, delta, p, q_dot)` with optional seeded Gaussian noise and
//! quantisation (or an encoder's resolution), and each channel at its own rate and latency (a
//! camera or laser tracker on the end point: `every`, `latency`). The tachometer channel `q_dot`
//! (Fu §5.3.2) draws its noise after the other three, so adding it leaves their noise sequences
//! unchanged. A channel can carry a calibration error (`gain`) and an offset (`bias`), and the
//! deflection channel can read the plant through strain gauges ([`StrainGauges`]). A channel at the control rate with no latency (the default) draws its noise every
//! period, as before these options existed; a slower channel draws only when it samples.

use flexarm_control::Measurement;
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// Noise standard deviation and quantisation step of one signal (0 = off), its resolution as an
/// encoder's counts, and its rate and latency in control periods.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Channel {
    /// Standard deviation of additive Gaussian noise.
    #[serde(default)]
    pub noise_std: f64,
    /// Quantisation step (rounding to the nearest multiple).
    #[serde(default)]
    pub quantum: f64,
    /// An encoder's counts per revolution of the joint (after the gear: motor counts times the
    /// gear ratio); the quantum is then `2 pi / counts_per_rev` rad. 0 = off. Exclusive with
    /// `quantum`. There is no default resolution: e.g. a 2048-line incremental encoder read in
    /// quadrature (8192 counts per motor turn) behind a 100:1 gear gives 819200.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub counts_per_rev: f64,
    /// The channel samples every `every` control periods (k = 0, every, 2 every, ...) and holds its
    /// last value in between: a sensor slower than the loop (e.g. a 100-Hz camera at T = 5 ms is
    /// `every: 2`). Default 1.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub every: usize,
    /// Latency in control periods: the value delivered at sample k is the one taken at k - latency
    /// (before the first one arrives, the first sample is delivered). Default 0.
    #[serde(default, skip_serializing_if = "is_zero_usize")]
    pub latency: usize,
    /// A calibration (scale) error: the reading is `gain * truth + bias + noise`, then quantised.
    /// Default 1 (calibrated). E.g. a strain-gauge bridge calibrated to 2 % is `gain: 1.02`.
    #[serde(default = "one_f64", skip_serializing_if = "is_one_f64")]
    pub gain: f64,
    /// A constant offset (the channel's units), e.g. a strain gauge's zero drift. Default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub bias: f64,
}

fn one_f64() -> f64 {
    1.0
}
fn is_one_f64(v: &f64) -> bool {
    *v == 1.0
}

fn one() -> usize {
    1
}
fn is_one(v: &usize) -> bool {
    *v == 1
}
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}
fn is_zero_usize(v: &usize) -> bool {
    *v == 0
}

/// The longest latency accepted (control periods).
pub const MAX_LATENCY: usize = 10_000;

impl Channel {
    /// A perfect channel.
    pub fn ideal() -> Channel {
        Channel { noise_std: 0.0, quantum: 0.0, counts_per_rev: 0.0, every: 1, latency: 0, gain: 1.0, bias: 0.0 }
    }

    /// The rounding step in use: `quantum`, or `2 pi / counts_per_rev` for an encoder.
    pub fn step(&self) -> f64 {
        if self.counts_per_rev > 0.0 { std::f64::consts::TAU / self.counts_per_rev } else { self.quantum }
    }

    /// Whether the channel delivers each period's own sample (no slower rate, no latency).
    pub fn is_immediate(&self) -> bool {
        self.every == 1 && self.latency == 0
    }
}

/// Sensor settings for the three measured signals.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Joint encoders.
    pub q: Channel,
    /// Deflection sensors (strain gauges).
    pub delta: Channel,
    /// End-point sensor.
    pub p: Channel,
    /// Seed of the noise generator.
    pub seed: u64,
    /// Joint tachometers (measured joint rates); ideal if absent.
    #[serde(default = "Channel::ideal")]
    pub qdot: Channel,
    /// The deflection channel read through strain gauges ([`StrainGauges`]); absent: the
    /// controller's coordinates themselves (or, on a finer plant, `crate::reduced`'s rule).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain_gauges: Option<StrainGauges>,
}

/// Strain gauges on the flexible links (`crate::reduced::DeltaMap::strain_gauges`): the gauge of
/// each of the controller's deflections at a station along its link, reading the bending moment
/// there, calibrated by a static tip load. The `delta` channel's `gain`, `bias` and noise apply to
/// the calibrated reading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrainGauges {
    /// For each fictitious joint of the controller's model, its gauge's station as a fraction of
    /// the link's length from its root, in `[0, 1)`.
    pub stations: Vec<f64>,
}

impl SensorConfig {
    /// Noise-free, unquantised sensors (the paper's simulations).
    pub fn ideal() -> SensorConfig {
        SensorConfig {
            q: Channel::ideal(),
            delta: Channel::ideal(),
            p: Channel::ideal(),
            seed: 0,
            qdot: Channel::ideal(),
            strain_gauges: None,
        }
    }

    /// Checks every channel: noise and quantum finite and non-negative; the message names the channel.
    pub fn validate(&self) -> Result<(), String> {
        for (name, ch) in [("q", &self.q), ("delta", &self.delta), ("p", &self.p), ("qdot", &self.qdot)] {
            if !(ch.noise_std >= 0.0 && ch.noise_std.is_finite()) {
                return Err(format!("{name}.noise_std = {} must be finite and >= 0", ch.noise_std));
            }
            if !(ch.quantum >= 0.0 && ch.quantum.is_finite()) {
                return Err(format!("{name}.quantum = {} must be finite and >= 0", ch.quantum));
            }
            if !(ch.counts_per_rev >= 0.0 && ch.counts_per_rev.is_finite()) {
                return Err(format!("{name}.counts_per_rev = {} must be finite and >= 0", ch.counts_per_rev));
            }
            if ch.counts_per_rev > 0.0 && ch.quantum > 0.0 {
                return Err(format!("{name}: give quantum or counts_per_rev, not both"));
            }
            if ch.every == 0 {
                return Err(format!("{name}.every = 0: a channel samples every 1 or more periods"));
            }
            if !(ch.gain.is_finite() && ch.gain > 0.0) {
                return Err(format!("{name}.gain = {} must be finite and > 0", ch.gain));
            }
            if !ch.bias.is_finite() {
                return Err(format!("{name}.bias = {} must be finite", ch.bias));
            }
            if ch.latency > MAX_LATENCY {
                return Err(format!("{name}.latency = {} periods is beyond {MAX_LATENCY}", ch.latency));
            }
        }
        Ok(())
    }
}

/// A seeded Gaussian generator (xorshift64*, `flexarm_numeric::rng`, and Box-Muller), allocation-free.
#[derive(Clone, Debug)]
pub struct Rng {
    stream: flexarm_numeric::rng::XorShift64Star,
    spare: Option<f64>,
}

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Rng {
        Rng { stream: flexarm_numeric::rng::XorShift64Star::new(seed), spare: None }
    }
    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.stream.uniform()
    }
    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

fn apply(ch: &Channel, rng: &mut Rng, truth: &[f64], out: &mut [f64]) {
    let step = ch.step();
    // Off (gain 1, bias 0), the reading is the truth bit for bit, as before these options.
    let scaled = ch.gain != 1.0 || ch.bias != 0.0;
    for (o, &t) in out.iter_mut().zip(truth) {
        let mut v = if scaled { ch.gain * t + ch.bias } else { t };
        if ch.noise_std > 0.0 {
            v += ch.noise_std * rng.normal();
        }
        if step > 0.0 {
            v = (v / step).round() * step;
        }
        *o = v;
    }
}

/// The delay lines of the channels with a slower rate or a latency: the last `latency + 1`
/// samples of each, allocated once at the start of a run.
#[derive(Clone, Debug)]
pub struct SensorState {
    lines: [Option<DelayLine>; 4],
}

#[derive(Clone, Debug)]
struct DelayLine {
    /// Ring of the last `latency + 1` samples taken, each `len` values.
    ring: Vec<f64>,
    len: usize,
    /// Samples taken so far.
    taken: usize,
}

impl DelayLine {
    fn new(len: usize, latency: usize) -> DelayLine {
        DelayLine { ring: vec![0.0; len * (latency + 1)], len, taken: 0 }
    }
    fn slot(&mut self, i: usize) -> &mut [f64] {
        let slots = self.ring.len() / self.len.max(1);
        let j = i % slots.max(1);
        &mut self.ring[j * self.len..(j + 1) * self.len]
    }
}

impl SensorState {
    /// Delay lines for `config`'s slow or late channels, sized for `n` joints, `m` deflections and
    /// a task of dimension `dim`.
    pub fn new(config: &SensorConfig, n: usize, m: usize, dim: usize) -> SensorState {
        let line = |ch: &Channel, len: usize| (!ch.is_immediate()).then(|| DelayLine::new(len, ch.latency));
        SensorState { lines: [line(&config.q, n), line(&config.delta, m), line(&config.p, dim), line(&config.qdot, n)] }
    }
}

/// One channel at sample `k`: immediate, or through its delay line (a new sample taken when
/// `k` is a multiple of `every`; delivered `latency` periods later; held in between).
fn channel(ch: &Channel, line: &mut Option<DelayLine>, k: usize, rng: &mut Rng, truth: &[f64], out: &mut DVector<f64>) {
    let Some(line) = line.as_mut() else {
        apply(ch, rng, truth, out.as_mut_slice());
        return;
    };
    if k.is_multiple_of(ch.every) {
        let i = line.taken;
        apply(ch, rng, truth, line.slot(i));
        line.taken += 1;
    }
    // The sample delivered now is the last one taken at or before k - latency.
    let due = k.saturating_sub(ch.latency) / ch.every;
    let i = due.min(line.taken.saturating_sub(1));
    out.as_mut_slice().copy_from_slice(line.slot(i));
}

/// Writes the measurement at sample `k` of the true `(q, delta, p)` and joint rates `v[..n]`
/// into `y`. Allocation-free; `state` holds the delay lines of slow or late channels.
#[allow(clippy::too_many_arguments)]
pub fn measure(
    config: &SensorConfig,
    rng: &mut Rng,
    state: &mut SensorState,
    k: usize,
    n: usize,
    x: &DVector<f64>,
    v: &DVector<f64>,
    p: &DVector<f64>,
    y: &mut Measurement<f64>,
) {
    let [lq, ld, lp, lv] = &mut state.lines;
    channel(&config.q, lq, k, rng, &x.as_slice()[..n], &mut y.q);
    channel(&config.delta, ld, k, rng, &x.as_slice()[n..], &mut y.delta);
    channel(&config.p, lp, k, rng, p.as_slice(), &mut y.p);
    channel(&config.qdot, lv, k, rng, &v.as_slice()[..n], &mut y.qdot);
}
