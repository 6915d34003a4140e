//! What every part of a simulation shares: its configuration (robot, law, criteria,
//! disturbances), the batch of rollouts, and a rollout's outcome with the metrics derived from
//! what it accumulated. The closed loop itself (SPEC §7) runs in [`crate::kernel`]; the
//! dispatcher on top is [`crate::engine`].

use crate::control::{Gains, Law};
use crate::error::{all_finite, invalid, Result};
use crate::robot::Robot;

/// What counts as converged and as diverged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Criteria {
    /// A sample is within tolerance when `hypot(e1, e2) ≤ position_tol` [m] ...
    pub position_tol: f64,
    /// ... and `|e3| ≤ heading_tol` [rad].
    pub heading_tol: f64,
    /// A rollout has converged when every sample of the last `window` seconds is within tolerance.
    pub window: f64,
    /// A rollout has diverged when its position error exceeds this [m] or stops being finite
    /// (with its square and the ISE so far).
    pub divergence_bound: f64,
}

impl Criteria {
    /// How many steps back the convergence window reaches: the samples `k` with
    /// `t_N − t_k ≤ window` (1e-9 absorbs the rounding of `window / ts` when the window is a
    /// whole number of steps). Shared by every kernel.
    pub fn window_steps(&self, ts: f64, n: usize) -> usize {
        ((self.window / ts + 1e-9).floor() as usize).min(n)
    }
}

impl Default for Criteria {
    fn default() -> Self {
        Self {
            position_tol: 0.02,
            heading_tol: 0.05,
            window: 1.0,
            divergence_bound: 10.0,
        }
    }
}

/// Optional disturbances, all off by default. Random ones are drawn per step from the rollout's
/// own stream (see [`crate::scenario`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Noise {
    /// Standard deviation of the measurement noise added to the pose the controller sees (x, y, θ).
    pub pose_std: [f64; 3],
    /// Standard deviation of the relative wheel slip: each wheel drives at `(1 + slip_std·n)` times
    /// its speed, `n` standard normal, drawn per wheel and step.
    pub slip_std: f64,
    /// Time constant [s] of a first-order wheel response (the low-level PID loop): each step the
    /// wheel speed moves by `1 − exp(−Ts/τ)` of the way to its command. 0 = instantaneous.
    pub lag_tau: f64,
}

impl Noise {
    pub fn is_off(&self) -> bool {
        self.pose_std == [0.0; 3] && self.slip_std == 0.0 && self.lag_tau == 0.0
    }

    pub(crate) fn validate(&self) -> Result<()> {
        for (i, s) in self.pose_std.iter().enumerate() {
            if !(s.is_finite() && *s >= 0.0) {
                return Err(invalid(
                    "pose_std",
                    format!("must be finite and >= 0, got {s} at index {i}"),
                ));
            }
        }
        for (name, x) in [("slip_std", self.slip_std), ("lag_tau", self.lag_tau)] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(invalid(name, format!("must be finite and >= 0, got {x}")));
            }
        }
        Ok(())
    }
}

/// Everything but the per-rollout gains and initial poses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    pub robot: Robot,
    pub law: Law,
    pub criteria: Criteria,
    pub noise: Noise,
    /// Seed of the random streams (noise only; initial poses are given).
    pub seed: u64,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            robot: Robot::unlimited(),
            law: Law::Linear,
            criteria: Criteria::default(),
            noise: Noise::default(),
            seed: 0,
        }
    }
}

impl Config {
    pub fn validate(&self) -> Result<()> {
        // Re-check the robot: its fields are public.
        self.robot.validate()?;
        let c = self.criteria;
        for (name, x) in [
            ("position_tol", c.position_tol),
            ("heading_tol", c.heading_tol),
            ("divergence_bound", c.divergence_bound),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return Err(invalid(name, format!("must be finite and > 0, got {x}")));
            }
        }
        if !(c.window.is_finite() && c.window >= 0.0) {
            return Err(invalid(
                "window",
                format!("must be finite and >= 0, got {}", c.window),
            ));
        }
        match self.law {
            Law::Linear => {}
            Law::Scheduled { zeta, g } => {
                for (name, x) in [("zeta", zeta), ("g", g)] {
                    if !(x.is_finite() && x >= 0.0) {
                        return Err(invalid(name, format!("must be finite and >= 0, got {x}")));
                    }
                }
            }
            Law::Nonlinear { g } => {
                if !(g.is_finite() && g >= 0.0) {
                    return Err(invalid("g", format!("must be finite and >= 0, got {g}")));
                }
            }
        }
        self.noise.validate()
    }
}

/// How rollouts get their gains and initial poses.
#[derive(Clone, Copy, Debug)]
pub enum Batch<'a> {
    /// `gains` and `poses` each hold 1 or B entries (one is broadcast); rollout `b` is sample `b`.
    Broadcast {
        gains: &'a [Gains],
        poses: &'a [[f64; 3]],
    },
    /// Every gain against every pose (a tile of a map): rollout `b` runs `gains[b / S]` from
    /// `poses[b % S]` as sample `b % S`, `S = poses.len()` (common random numbers across cells).
    Grid {
        gains: &'a [Gains],
        poses: &'a [[f64; 3]],
    },
}

impl Batch<'_> {
    /// Number of rollouts, after checking the shapes and values.
    pub fn validate(&self) -> Result<usize> {
        let (gains, poses) = match self {
            Batch::Broadcast { gains, poses } | Batch::Grid { gains, poses } => (gains, poses),
        };
        if gains.is_empty() {
            return Err(invalid("gains", "the batch is empty"));
        }
        if poses.is_empty() {
            return Err(invalid("initial_poses", "the batch is empty"));
        }
        all_finite("gains", gains.as_flattened())?;
        all_finite("initial_poses", poses.as_flattened())?;
        match self {
            Batch::Grid { .. } => gains
                .len()
                .checked_mul(poses.len())
                .ok_or_else(|| invalid("gains", "the grid is too large")),
            Batch::Broadcast { .. } => {
                let (g, p) = (gains.len(), poses.len());
                if g != p && g != 1 && p != 1 {
                    return Err(invalid(
                        "gains",
                        format!("batch of {g} does not match initial_poses' batch of {p}"),
                    ));
                }
                Ok(g.max(p))
            }
        }
    }

    /// Gains, initial pose and sample index of rollout `b`.
    #[inline]
    pub fn rollout(&self, b: usize) -> (&Gains, [f64; 3], u64) {
        match *self {
            Batch::Broadcast { gains, poses } => (
                &gains[if gains.len() == 1 { 0 } else { b }],
                poses[if poses.len() == 1 { 0 } else { b }],
                b as u64,
            ),
            Batch::Grid { gains, poses } => {
                let s = poses.len();
                (&gains[b / s], poses[b % s], (b % s) as u64)
            }
        }
    }
}

/// The metrics of one rollout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// `Σ Ts·|e_k|²` over `k = 0..N−1`; `inf` when diverged.
    pub ise: f64,
    /// `e_N`; for a diverged rollout the last finite error before it was frozen.
    pub final_error: [f64; 3],
    pub diverged: bool,
    pub converged: bool,
    /// Time from the start after which every sample stays within tolerance; `inf` if none does.
    pub settling_time: f64,
    /// Fraction of the steps taken in which the saturation or an acceleration limit was active.
    pub saturated_fraction: f64,
}

impl Default for Outcome {
    fn default() -> Self {
        Self {
            ise: 0.0,
            final_error: [0.0; 3],
            diverged: false,
            converged: false,
            settling_time: f64::INFINITY,
            saturated_fraction: 0.0,
        }
    }
}

impl Outcome {
    /// The metrics of a rollout of `n` steps from what it accumulated: `ise`, the last finite
    /// error, the steps taken with a limit active, the last sample out of tolerance and the sample
    /// at which it diverged, if any. Shared by the kernel and the tests' reference loop.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn finish(
        n: usize,
        window_steps: usize,
        ts: f64,
        ise: f64,
        final_error: [f64; 3],
        saturated_steps: usize,
        last_violation: Option<usize>,
        diverged_at: Option<usize>,
    ) -> Self {
        if let Some(kd) = diverged_at {
            return Outcome {
                ise: f64::INFINITY,
                final_error,
                diverged: true,
                converged: false,
                settling_time: f64::INFINITY,
                saturated_fraction: if kd == 0 {
                    0.0
                } else {
                    saturated_steps as f64 / kd as f64
                },
            };
        }
        let settling_time = match last_violation {
            None => 0.0,
            Some(j) if j == n => f64::INFINITY,
            Some(j) => (j + 1) as f64 * ts,
        };
        Outcome {
            ise,
            final_error,
            diverged: false,
            converged: last_violation.is_none_or(|j| j + window_steps < n),
            settling_time,
            saturated_fraction: saturated_steps as f64 / n as f64,
        }
    }
}

/// A batch's outcomes, and its per-step record when one was asked for.
#[derive(Clone, Debug, Default)]
pub struct Simulation {
    pub outcomes: Vec<Outcome>,
    /// `(B, N+1, 3)` row-major.
    pub poses: Option<Vec<f64>>,
    /// `(B, N, 2)` row-major.
    pub inputs: Option<Vec<f64>>,
}

/// Bytes a record of `batch` rollouts of `steps` steps needs.
pub fn record_bytes(batch: usize, steps: usize) -> u128 {
    (batch as u128) * ((steps as u128 + 1) * 3 + steps as u128 * 2) * 8
}
