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
            // WPILib's own domain for RAMSETE.
            Law::Ramsete { b, zeta } => {
                if !(b.is_finite() && b > 0.0) {
                    return Err(invalid("b", format!("must be finite and > 0, got {b}")));
                }
                if !(zeta > 0.0 && zeta < 1.0) {
                    return Err(invalid("zeta", format!("must be in (0, 1), got {zeta}")));
                }
            }
            // Bryson's tolerances: an infinite `q` weighs an error not at all; `r` must be
            // finite for `R` to be invertible.
            Law::Ltv { q, r } | Law::Lqr { q, r } => {
                for (name, x) in [("q1", q[0]), ("q2", q[1]), ("q3", q[2])] {
                    if x.is_nan() || x <= 0.0 {
                        return Err(invalid(name, format!("must be > 0, got {x}")));
                    }
                }
                for (name, x) in [("r1", r[0]), ("r2", r[1])] {
                    if !(x.is_finite() && x > 0.0) {
                        return Err(invalid(name, format!("must be finite and > 0, got {x}")));
                    }
                }
            }
        }
        self.noise.validate()
    }
}

/// The real robot against the controller's model (SPEC §9), per rollout and constant over it:
/// the commands reach the wheels `delay_steps` steps late, each wheel's ground speed is its speed
/// times `wheel_scale` (right, left: wheel-radius errors), and the real wheel base is
/// `wheel_base_scale` times the controller's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant {
    pub delay_steps: usize,
    pub wheel_base_scale: f64,
    pub wheel_scale: [f64; 2],
}

impl Default for Plant {
    fn default() -> Self {
        Self {
            delay_steps: 0,
            wheel_base_scale: 1.0,
            wheel_scale: [1.0, 1.0],
        }
    }
}

impl Plant {
    /// The most steps a delay may have: fewer than the reference's, and small enough for the
    /// kernel's per-rollout command queue.
    pub const MAX_DELAY: usize = 1 << 16;

    /// A plant from a row `[delay_steps, wheel_base_scale, wheel_scale_right, wheel_scale_left]`.
    pub fn from_row(row: [f64; 4]) -> Result<Self> {
        let d = row[0];
        if !(d.is_finite() && d >= 0.0 && d.fract() == 0.0 && d <= Self::MAX_DELAY as f64) {
            return Err(invalid(
                "delay_steps",
                format!(
                    "must be a whole number of steps in [0, {}], got {d}",
                    Self::MAX_DELAY
                ),
            ));
        }
        let p = Self {
            delay_steps: d as usize,
            wheel_base_scale: row[1],
            wheel_scale: [row[2], row[3]],
        };
        p.check_scales()?;
        Ok(p)
    }

    fn check_scales(&self) -> Result<()> {
        let s = self.wheel_base_scale;
        if !(s.is_finite() && s > 0.0) {
            return Err(invalid(
                "wheel_base_scale",
                format!("must be finite and > 0, got {s}"),
            ));
        }
        for (i, s) in self.wheel_scale.iter().enumerate() {
            if !(s.is_finite() && *s > 0.0) {
                return Err(invalid(
                    "wheel_scale",
                    format!("must be finite and > 0, got {s} at index {i}"),
                ));
            }
        }
        Ok(())
    }

    /// Checks the plant for a reference of `steps` steps.
    pub fn validate(&self, steps: usize) -> Result<()> {
        if self.delay_steps >= steps || self.delay_steps > Self::MAX_DELAY {
            return Err(invalid(
                "delay_steps",
                format!(
                    "must be below the reference's {steps} steps (and at most {}), got {}",
                    Self::MAX_DELAY,
                    self.delay_steps
                ),
            ));
        }
        self.check_scales()
    }

    /// Whether the wheels' ground speeds or the wheel base differ from the model.
    pub fn mismatched(&self) -> bool {
        self.wheel_base_scale != 1.0 || self.wheel_scale != [1.0, 1.0]
    }
}

/// How rollouts get their gains, initial poses and plants.
#[derive(Clone, Copy, Debug)]
pub struct Batch<'a> {
    pub gains: &'a [Gains],
    pub poses: &'a [[f64; 3]],
    /// None (every rollout the nominal plant), one (shared), or one per rollout (broadcast) or
    /// per scenario (grid).
    pub plants: &'a [Plant],
    /// Every gain against every pose (a tile of a map): rollout `b` runs `gains[b / S]` from
    /// `poses[b % S]` with `plants[b % S]` as sample `b % S`, `S = poses.len()` (common random
    /// numbers across cells). Otherwise `gains`, `poses` and `plants` each hold 1 or B entries
    /// (one is broadcast), and rollout `b` is sample `first_sample + b`.
    pub grid: bool,
    /// The sample (noise streams) of the first rollout of a broadcast batch: a map's scenario
    /// `s` is sample `s`, so a rollout from its pose with `first_sample = s` reruns it. 0 in a
    /// grid.
    pub first_sample: u64,
}

impl<'a> Batch<'a> {
    /// `gains` and `poses` each with 1 or B entries; the nominal plant.
    pub fn broadcast(gains: &'a [Gains], poses: &'a [[f64; 3]]) -> Self {
        Self {
            gains,
            poses,
            plants: &[],
            grid: false,
            first_sample: 0,
        }
    }

    /// Every gain against every pose; the nominal plant.
    pub fn grid(gains: &'a [Gains], poses: &'a [[f64; 3]]) -> Self {
        Self {
            grid: true,
            ..Self::broadcast(gains, poses)
        }
    }

    /// The same batch with these plants.
    pub fn with_plants(self, plants: &'a [Plant]) -> Self {
        Self { plants, ..self }
    }

    /// The same batch, its rollout `b` sample `first_sample + b` (see [`Self::first_sample`]).
    pub fn with_first_sample(self, first_sample: u64) -> Self {
        Self {
            first_sample,
            ..self
        }
    }
}

impl Batch<'_> {
    /// Number of rollouts, after checking the shapes and values (plants against a reference of
    /// `steps` steps).
    pub fn validate(&self, steps: usize) -> Result<usize> {
        let (gains, poses) = (self.gains, self.poses);
        if gains.is_empty() {
            return Err(invalid("gains", "the batch is empty"));
        }
        if poses.is_empty() {
            return Err(invalid("initial_poses", "the batch is empty"));
        }
        all_finite("gains", gains.as_flattened())?;
        all_finite("initial_poses", poses.as_flattened())?;
        for p in self.plants {
            p.validate(steps)?;
        }
        let n = self.plants.len();
        if self.grid {
            if n > 1 && n != poses.len() {
                return Err(invalid(
                    "plant",
                    format!(
                        "has {n} rows, one per scenario ({}) or one expected",
                        poses.len()
                    ),
                ));
            }
            return gains
                .len()
                .checked_mul(poses.len())
                .ok_or_else(|| invalid("gains", "the grid is too large"));
        }
        let (g, p) = (gains.len(), poses.len());
        if g != p && g != 1 && p != 1 {
            return Err(invalid(
                "gains",
                format!("batch of {g} does not match initial_poses' batch of {p}"),
            ));
        }
        let b = g.max(p);
        if self.first_sample.checked_add(b as u64).is_none() {
            return Err(invalid(
                "first_sample",
                format!("{} + {b} rollouts overflows", self.first_sample),
            ));
        }
        if n > 1 && b > 1 && n != b {
            return Err(invalid(
                "plant",
                format!("batch of {n} does not match the batch of {b}"),
            ));
        }
        Ok(b.max(n))
    }

    /// Gains, initial pose and sample index of rollout `b`.
    #[inline]
    pub fn rollout(&self, b: usize) -> (&Gains, [f64; 3], u64) {
        let (gains, poses) = (self.gains, self.poses);
        if self.grid {
            let s = poses.len();
            (&gains[b / s], poses[b % s], (b % s) as u64)
        } else {
            (
                &gains[if gains.len() == 1 { 0 } else { b }],
                poses[if poses.len() == 1 { 0 } else { b }],
                self.first_sample + b as u64,
            )
        }
    }

    /// The plant of rollout `b`.
    #[inline]
    pub fn plant(&self, b: usize) -> Plant {
        match self.plants.len() {
            0 => Plant::default(),
            1 => self.plants[0],
            _ if self.grid => self.plants[b % self.poses.len()],
            _ => self.plants[b],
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
