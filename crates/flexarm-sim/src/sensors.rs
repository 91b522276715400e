//! Sensors: the measurement `(q, delta, p, q_dot)` with optional seeded Gaussian noise and quantisation.
//! The tachometer channel `q_dot` (Fu §5.3.2) draws its noise after the other three, so adding it
//! leaves their noise sequences unchanged.

use flexarm_control::Measurement;
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// Noise standard deviation and quantisation step of one signal (0 = off).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Channel {
    /// Standard deviation of additive Gaussian noise.
    #[serde(default)]
    pub noise_std: f64,
    /// Quantisation step (rounding to the nearest multiple).
    #[serde(default)]
    pub quantum: f64,
}

impl Channel {
    /// A perfect channel.
    pub fn ideal() -> Channel {
        Channel { noise_std: 0.0, quantum: 0.0 }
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

fn apply(ch: &Channel, rng: &mut Rng, truth: &[f64], out: &mut DVector<f64>) {
    for (o, &t) in out.iter_mut().zip(truth) {
        let mut v = t;
        if ch.noise_std > 0.0 {
            v += ch.noise_std * rng.normal();
        }
        if ch.quantum > 0.0 {
            v = (v / ch.quantum).round() * ch.quantum;
        }
        *o = v;
    }
}

/// Writes the measurement of the true `(q, delta, p)` and joint rates `v[..n]` into `y`.
pub fn measure(
    config: &SensorConfig,
    rng: &mut Rng,
    n: usize,
    x: &DVector<f64>,
    v: &DVector<f64>,
    p: &DVector<f64>,
    y: &mut Measurement<f64>,
) {
    apply(&config.q, rng, &x.as_slice()[..n], &mut y.q);
    apply(&config.delta, rng, &x.as_slice()[n..], &mut y.delta);
    apply(&config.p, rng, p.as_slice(), &mut y.p);
    apply(&config.qdot, rng, &v.as_slice()[..n], &mut y.qdot);
}
