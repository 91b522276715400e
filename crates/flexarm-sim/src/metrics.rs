//! Task-agnostic metrics of a run, the same for every controller and plant: the rows of the
//! comparison table (report.md, `summary.json` `comparison`).
//!
//! Windows: *path* is `t <= duration` of the trajectory; *after* is the 2 s that follow it (or
//! what the run has of them). Position errors are the Euclidean norm of the position part of
//! `e = p^d - p` (x, y for planar tasks; x, y, z otherwise); the orientation error is the norm of
//! the angle part (theta, or the yaw-pitch-roll differences). An empty window gives NaN.

use crate::Trace;
use crate::trajectory::{Path, Trajectory};
use flexarm_model::TaskSpace;

/// The metrics of one run (units in the field names).
#[derive(Clone, Debug, PartialEq)]
pub struct RunMetrics {
    /// Largest `|q^d_i - q_i|` over joints and the path (rad); NaN without a joint reference.
    pub max_joint_err_rad: f64,
    /// Largest position error over the path (m).
    pub max_pos_err_m: f64,
    /// Largest orientation error over the path (rad); NaN for a task without orientation.
    pub max_orient_err_rad: f64,
    /// `max_pos_err_m` in % of the path's size ([`path_size`]).
    pub max_pos_err_pct_of_path: f64,
    /// Residual vibration: the largest standard deviation of a deflection `delta_j` over the 2 s after the path (rad); 0 for a rigid arm.
    pub residual_vibration_rad: f64,
    /// Largest `|tau_i|` applied (N m).
    pub peak_abs_tau_nm: f64,
    /// RMS of the applied torques over joints and samples (N m).
    pub rms_tau_nm: f64,
    /// Mean wall-clock time of a controller step (µs), measured in this run; NaN where the run was
    /// not timed ([`RunMetrics::timed`]).
    pub us_per_step: f64,
    /// Samples at which a torque limit cut the command.
    pub saturated_steps: usize,
    /// Steps the controller reported as degraded.
    pub degraded_steps: usize,
    /// Whether the run stopped early.
    pub diverged: bool,
}

/// The size of a path, the base of the % errors: a circle's radius (the paper's convention), a
/// line's length, otherwise the largest distance of the desired position from its start over the
/// whole reference ([`Trace::path_extent`], also when the run stopped early).
pub fn path_size(trajectory: &Trajectory, trace: &Trace, task: TaskSpace) -> f64 {
    match &trajectory.path {
        Path::Circle { radius, .. } => *radius,
        Path::Line { from, to } => {
            let np = task_position_dims(task).min(from.len());
            (0..np).map(|i| (to[i] - from[i]).powi(2)).sum::<f64>().sqrt()
        }
        _ => trace.path_extent,
    }
}

/// How many leading task coordinates are positions.
pub fn task_position_dims(task: TaskSpace) -> usize {
    match task {
        TaskSpace::PlanarXY | TaskSpace::PlanarXYTheta => 2,
        TaskSpace::Position | TaskSpace::PositionYawPitchRoll | TaskSpace::PositionYawPitch => 3,
    }
}

impl RunMetrics {
    /// These metrics with the controller's mean step time: `controller_seconds` (the wall-clock
    /// time of the run's controller steps, [`crate::Case::run_timed`]) over the trace's samples,
    /// in microseconds.
    pub fn timed(mut self, trace: &Trace, controller_seconds: f64) -> RunMetrics {
        self.us_per_step = if trace.is_empty() { f64::NAN } else { controller_seconds / trace.len() as f64 * 1e6 };
        self
    }

    /// The metrics of `trace`, a run of `trajectory` on a model with task space `task`; the step
    /// time `us_per_step` is NaN (a trace holds no timing; see [`RunMetrics::timed`]).
    pub fn of(trace: &Trace, trajectory: &Trajectory, task: TaskSpace) -> RunMetrics {
        let (n, m, dim) = (trace.n, trace.m, trace.dim);
        let dur = trace.trajectory_duration;
        let path: Vec<usize> = (0..trace.len()).filter(|&k| trace.t[k] <= dur + 1e-9).collect();
        let after: Vec<usize> =
            (0..trace.len()).filter(|&k| trace.t[k] > dur + 1e-9 && trace.t[k] <= dur + 2.0 + 1e-9).collect();
        let np = task_position_dims(task);
        let maxof = |ks: &[usize], f: &dyn Fn(usize) -> f64| {
            if ks.is_empty() { f64::NAN } else { ks.iter().map(|&k| f(k)).fold(0.0, f64::max) }
        };
        let norm = |k: usize, r: std::ops::Range<usize>| r.map(|i| trace.error(k, i).powi(2)).sum::<f64>().sqrt();
        let max_pos = maxof(&path, &|k| norm(k, 0..np));
        let max_orient = if dim > np { maxof(&path, &|k| norm(k, np..dim)) } else { f64::NAN };
        let max_joint = if trace.qd.is_empty() {
            f64::NAN
        } else {
            maxof(&path, &|k| (0..n).map(|i| trace.joint_error(k, i).unwrap_or(f64::NAN).abs()).fold(0.0, f64::max))
        };
        let size = path_size(trajectory, trace, task);
        let residual = if after.is_empty() {
            f64::NAN
        } else {
            (0..m)
                .map(|j| {
                    let d: Vec<f64> = after.iter().map(|&k| trace.delta(k, j)).collect();
                    let mean = d.iter().sum::<f64>() / d.len() as f64;
                    (d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt()
                })
                .fold(0.0, f64::max)
        };
        let peak = trace.tau.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let rms = if trace.tau.is_empty() {
            f64::NAN
        } else {
            (trace.tau.iter().map(|v| v * v).sum::<f64>() / trace.tau.len() as f64).sqrt()
        };
        RunMetrics {
            max_joint_err_rad: max_joint,
            max_pos_err_m: max_pos,
            max_orient_err_rad: max_orient,
            max_pos_err_pct_of_path: if size > 0.0 { max_pos / size * 100.0 } else { f64::NAN },
            residual_vibration_rad: residual,
            peak_abs_tau_nm: peak,
            rms_tau_nm: rms,
            us_per_step: f64::NAN,
            saturated_steps: trace.saturated,
            degraded_steps: trace.degraded.iter().filter(|d| **d).count(),
            diverged: trace.divergence.is_some(),
        }
    }
}
