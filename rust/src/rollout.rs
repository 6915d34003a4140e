//! The batched discrete closed loop of SPEC §7 and its per-rollout metrics, computed on the fly.
//!
//! Each rollout is independent and deterministic, so a batch gives the same bits whatever the
//! thread count or split. Per-step storage exists only when a record is asked for.

use crate::control::{Gains, Law};
use crate::error::{all_finite, invalid, Result, WmrError};
use crate::kernel;
use crate::reference::Reference;
use crate::robot::{accel_limit, arc_step, body_to_wheels, saturate, wheels_to_body, Robot};
use crate::scenario::{Purpose, Stream};
use crate::tracking::tracking_error;
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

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

    fn validate(&self) -> Result<()> {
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
    /// at which it diverged, if any. Shared by the scalar and the lane kernel.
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

/// Per-step storage of one rollout: `poses` `(N+1)·3`, `inputs` `N·2` (what the robot drove with).
pub struct Record<'a> {
    pub poses: &'a mut [f64],
    pub inputs: &'a mut [f64],
}

/// One rollout of SPEC §7 from `pose0` with gains `k`; `sample` keys its random streams.
pub fn rollout(
    reference: &Reference,
    cfg: &Config,
    k: &Gains,
    pose0: [f64; 3],
    sample: u64,
    mut record: Option<Record<'_>>,
) -> Outcome {
    let n = reference.steps();
    let ts = reference.ts;
    let robot = &cfg.robot;
    let crit = &cfg.criteria;
    let noise = &cfg.noise;
    let wheel_path = robot.a_max.is_finite() || noise.slip_std > 0.0 || noise.lag_tau > 0.0;
    let dv_max = robot.a_max * ts;
    let lag = if noise.lag_tau > 0.0 {
        1.0 - (-ts / noise.lag_tau).exp()
    } else {
        1.0
    };
    let measure_noise = noise.pose_std != [0.0; 3];
    let mut pose_rng = measure_noise.then(|| Stream::new(cfg.seed, Purpose::PoseNoise, sample));
    let mut slip_rng = (noise.slip_std > 0.0).then(|| Stream::new(cfg.seed, Purpose::Slip, sample));
    let window_steps = crit.window_steps(ts, n);
    let bound2 = crit.divergence_bound * crit.divergence_bound;

    let mut q = pose0;
    let mut cmd_prev = (0.0, 0.0); // wheel commands start at rest (SPEC §6.3)
    let mut actual = (0.0, 0.0); // wheel speeds after the lag
    let mut ise = 0.0_f64;
    let mut saturated_steps = 0usize;
    let mut last_violation: Option<usize> = None;
    let mut e_final = [0.0; 3];
    let mut diverged_at: Option<usize> = None;

    if let Some(r) = record.as_mut() {
        r.poses[..3].copy_from_slice(&q);
    }
    for kk in 0..=n {
        let e = tracking_error(q, reference.pose(kk));
        let d2 = e[0] * e[0] + e[1] * e[1];
        // Diverged: past the bound, or not finite — the state, the squared error (it overflows
        // first when the bound is near float64's limit) or the ISE so far.
        if !(d2 <= bound2 && d2.is_finite() && e[2].is_finite() && ise.is_finite()) {
            diverged_at = Some(kk);
            break;
        }
        e_final = e;
        if d2 > crit.position_tol * crit.position_tol || e[2].abs() > crit.heading_tol {
            last_violation = Some(kk);
        }
        if kk == n {
            break;
        }
        ise += ts * (d2 + e[2] * e[2]);
        let e_seen = match pose_rng.as_mut() {
            None => e,
            Some(g) => {
                let (n0, n1) = g.normal_pair();
                let (n2, _) = g.normal_pair();
                let qm = [
                    q[0] + noise.pose_std[0] * n0,
                    q[1] + noise.pose_std[1] * n1,
                    q[2] + noise.pose_std[2] * n2,
                ];
                tracking_error(qm, reference.pose(kk))
            }
        };
        let (v, w) = cfg.law.command(k, e_seen, reference.v[kk], reference.w[kk]);
        let (mut v, mut w, mut limited) = saturate(v, w, robot);
        if wheel_path {
            let (vr, vl) = body_to_wheels(v, w, robot.wheel_base);
            let (vr, ar) = accel_limit(vr, cmd_prev.0, dv_max);
            let (vl, al) = accel_limit(vl, cmd_prev.1, dv_max);
            cmd_prev = (vr, vl);
            limited |= ar || al;
            // Without lag the wheels drive at their commands (`a + 1·(b − a)` need not be `b`).
            actual = if noise.lag_tau > 0.0 {
                (
                    actual.0 + lag * (vr - actual.0),
                    actual.1 + lag * (vl - actual.1),
                )
            } else {
                (vr, vl)
            };
            let (mut dr, mut dl) = actual;
            if let Some(g) = slip_rng.as_mut() {
                let (s0, s1) = g.normal_pair();
                dr *= 1.0 + noise.slip_std * s0;
                dl *= 1.0 + noise.slip_std * s1;
            }
            (v, w) = wheels_to_body(dr, dl, robot.wheel_base);
        }
        saturated_steps += limited as usize;
        q = arc_step(q, v, w, ts);
        if let Some(r) = record.as_mut() {
            r.inputs[2 * kk] = v;
            r.inputs[2 * kk + 1] = w;
            r.poses[3 * (kk + 1)..3 * (kk + 2)].copy_from_slice(&q);
        }
    }

    if let (Some(kd), Some(r)) = (diverged_at, record) {
        // Steps never taken are NaN; `diverged` says why.
        r.poses[3 * (kd + 1)..].fill(f64::NAN);
        r.inputs[2 * kd..].fill(f64::NAN);
    }
    Outcome::finish(
        n,
        window_steps,
        ts,
        ise,
        e_final,
        saturated_steps,
        last_violation,
        diverged_at,
    )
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

/// Most threads a call may ask for: each size asked for starts a pool of that many OS threads,
/// kept for the life of the process.
pub const MAX_THREADS: usize = 1024;

/// A thread pool of `n` threads, built once per size and kept.
fn pool(n: usize) -> Result<Arc<rayon::ThreadPool>> {
    static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();
    let mut pools = POOLS
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|p| p.into_inner());
    if let Some(p) = pools.get(&n) {
        return Ok(p.clone());
    }
    let p = Arc::new(
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| invalid("threads", format!("cannot start {n} threads: {e}")))?,
    );
    pools.insert(n, p.clone());
    Ok(p)
}

/// Runs `f` on `threads` threads (`None`: rayon's global pool, every core). `f` gets whether it
/// may go parallel; with one thread it runs inline, with no pool at all.
pub fn with_threads<R: Send>(
    threads: Option<usize>,
    f: impl FnOnce(bool) -> R + Send,
) -> Result<R> {
    match threads {
        Some(0) => Err(invalid("threads", "must be >= 1, got 0")),
        Some(n) if n > MAX_THREADS => Err(invalid(
            "threads",
            format!("must be <= {MAX_THREADS}, got {n}"),
        )),
        Some(1) => Ok(f(false)),
        Some(n) => Ok(pool(n)?.install(|| f(true))),
        None => Ok(f(rayon::current_num_threads() > 1)),
    }
}

/// Checks a batch and its configuration once; returns the number of rollouts.
pub fn validate(
    reference: &Reference,
    cfg: &Config,
    batch: &Batch<'_>,
    record: bool,
    record_limit: u128,
) -> Result<usize> {
    reference.validate()?;
    cfg.validate()?;
    let b = batch.validate()?;
    if record {
        let bytes = record_bytes(b, reference.steps());
        if bytes > record_limit {
            return Err(WmrError::TooLarge {
                name: "record",
                bytes,
                limit: record_limit,
            });
        }
    }
    Ok(b)
}

/// Rollouts `start..start + out.len()` of a validated batch, written into `out` (and `record`,
/// laid out for exactly those rollouts). Parallel over rollouts when `parallel`. Noise-free runs
/// without a record go to the lane kernel ([`crate::kernel`]), the rest to [`rollout`]. A finite
/// `wheel_speed_max` goes to [`rollout`] too until the lane kernel applies it (SPEC §9.2).
pub fn run_range(
    reference: &Reference,
    cfg: &Config,
    batch: &Batch<'_>,
    start: usize,
    out: &mut [Outcome],
    record: Option<(&mut [f64], &mut [f64])>,
    parallel: bool,
) {
    if record.is_none() && kernel::supports(cfg) && !cfg.robot.wheel_speed_max.is_finite() {
        return kernel::run_range(
            kernel::Path::detect(),
            reference,
            cfg,
            batch,
            start,
            out,
            parallel,
        );
    }
    let n = reference.steps();
    let one = |b: usize, o: &mut Outcome, rec: Option<Record<'_>>| {
        let (k, p, s) = batch.rollout(start + b);
        *o = rollout(reference, cfg, k, p, s, rec);
    };
    match (record, parallel) {
        (None, false) => out
            .iter_mut()
            .enumerate()
            .for_each(|(b, o)| one(b, o, None)),
        (None, true) => out
            .par_iter_mut()
            .with_min_len(8)
            .enumerate()
            .for_each(|(b, o)| one(b, o, None)),
        (Some((poses, inputs)), false) => out
            .iter_mut()
            .zip(poses.chunks_mut(3 * (n + 1)))
            .zip(inputs.chunks_mut(2 * n))
            .enumerate()
            .for_each(|(b, ((o, poses), inputs))| one(b, o, Some(Record { poses, inputs }))),
        (Some((poses, inputs)), true) => out
            .par_iter_mut()
            .zip(poses.par_chunks_mut(3 * (n + 1)))
            .zip(inputs.par_chunks_mut(2 * n))
            .enumerate()
            .for_each(|(b, ((o, poses), inputs))| one(b, o, Some(Record { poses, inputs }))),
    }
}

/// A whole batch in one call.
pub fn simulate(
    reference: &Reference,
    cfg: &Config,
    batch: &Batch<'_>,
    record: bool,
    threads: Option<usize>,
) -> Result<Simulation> {
    let b = validate(reference, cfg, batch, record, u128::MAX)?;
    let n = reference.steps();
    let mut outcomes = vec![Outcome::default(); b];
    let mut poses = record.then(|| vec![0.0; b * 3 * (n + 1)]);
    let mut inputs = record.then(|| vec![0.0; b * 2 * n]);
    with_threads(threads, |par| {
        let rec = poses.as_deref_mut().zip(inputs.as_deref_mut());
        run_range(reference, cfg, batch, 0, &mut outcomes, rec, par)
    })?;
    Ok(Simulation {
        outcomes,
        poses,
        inputs,
    })
}
