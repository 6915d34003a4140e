//! The one rollout engine: every rollout of `simulate` and of a sweep runs here, in groups of
//! lanes stepped together ([`lanes`]) with vectorisable trigonometry ([`trig`]) and random
//! normals drawn in the lanes ([`rng`]), compiled three times and chosen at run time for the CPU
//! ([`Path`]), so that a wheel built for baseline x86-64 is fast too. Pose noise, slip, lag, a
//! per-step record and angles of any size are all handled in the lanes: there is no second
//! kernel. A plain scalar loop of the same model exists only as the tests' reference
//! (`reference_loop`, compiled for tests alone).
//!
//! **Layers.** [`crate::rollout`] holds the types every part shares (configuration, batch,
//! outcome and its metrics); this module imports it and [`crate::control`], never the reverse;
//! [`crate::engine`] on top validates, picks the threads and calls [`run_range`].
//!
//! **What is compiled per case.** The lane loop is compiled per CPU path (3), per kind of law (4:
//! constant gains per lane, the scheduled closed form, the `sinc` family of the nonlinear law and
//! RAMSETE, a gain per step shared by the lanes for LTV and LQR) and per `WHEELS` (2: whether any
//! wheel stage — acceleration limit, lag, slip, delay, mismatch — runs): 24 copies. Six laws
//! share four kinds: RAMSETE is the nonlinear law with its `k` scheduled, LTV and LQR one table
//! law with a uniform branch on the feedforward's `cos e3`. Everything else — pose noise, slip,
//! lag, delay, mismatch, the record — is a run-time branch on a value that is the same for
//! every lane and every step: a compare and a jump per vector of lanes, predicted perfectly.
//! Instructions per robot-step, callgrind on the AVX2 path (`examples/steps.rs avx2 2048 500 1
//! 0 CASE`, `Robot::small()`): the noise-free loop of the
//! previous kernel, which had none of these branches, 74.8; this one 80.9, with the six branches
//! and the wheel-speed term of σ that `Robot::small()` now has (~1 of the 6) — so a branch costs
//! well under an instruction per robot-step, and compiling them as const generics would multiply
//! the copies (and the build time) for nothing. The cases themselves (re-measured with the
//! Ziggurat normals on 64-bit words, plain 82.7 in that build): lag 85.3, delay and mismatch
//! 102.9, record 114.4, slip 135.0, pose noise 209.0, all three 263.5 (with Box–Muller: slip
//! 155.0, pose noise 237.4, all three 312.0; on 32-bit words with one table entry a normal, plain
//! 85.4: slip 124.1, pose noise 168.5, all three 209.6; with ARS-7's words on AES-NI and the
//! Ziggurat's fast path written out for AVX2, plain 83.7: slip 115.3, pose noise 156.9, all
//! three 190.8) — the normals' words and Ziggurat, not the switches, are what a noisy step
//! costs. Laws and plant features added later follow the same rule: a const generic only where
//! a measured count shows the branch costs, a uniform run-time branch everywhere else, so the
//! matrix grows additively.
//! Everything the lane loop calls must be inlined into the instruction set's function (a helper
//! that is not, `array::map` included, runs its vector operations as calls: measured 2–40×
//! slower), so hot arrays are written out.
//!
//! **Determinism.** Every lane of every group on every path goes through the same IEEE-rounded
//! operations in the same order: no fused multiply-add (none is written, and Rust never contracts
//! `a * b + c` into one; so no path needs FMA hardware and none pays for a software `mul_add`),
//! rounding by an exact add-and-subtract trick, selects instead of branches — the branches there
//! are (skip `1/σ` and its products when no lane of a vector saturates, skip the acceleration
//! limit's selects when no wheel of a vector hits it, skip the selects of the new pose when every
//! lane moves on, skip the reduction of a half-step turn and the `sinc` series when every lane's
//! is within `[1e-4, 0.78]`, skip a wrap when every lane's angle is within `[−π, π]`, take the
//! scalar Payne–Hanek reduction for the lanes beyond `2·10⁵` rad) choose between computations
//! with the same bits, and a masked store (AVX-512) leaves memory as a select and a store would.
//! The random numbers are integer arithmetic keyed by `(seed, sample)`. Results are therefore
//! bit-identical whatever the thread count, the split of the batch, a rollout's lane or group,
//! the padding of a partial group, whether a record is kept, and the CPU path (AVX-512, AVX2 or
//! baseline): the tests check all of these. They differ from the libm reference loop by rounding
//! only (`sin`, `cos`, `log`, the wrap, a few angle additions and reciprocals: an ulp or a few
//! each, see [`lanes`]), which a stiff loop amplifies (tests: 1e-12 relative on typical rollouts,
//! 1e-7 on the worst well-conditioned rollout of a stiff batch).

mod ars;
mod lanes;
mod law;
#[cfg(test)]
pub(crate) mod reference_loop;
pub mod rng;
mod simd;
mod trig;
mod ziggurat;

#[cfg(test)]
mod tests;

use crate::control::{Gains, Law};
use crate::reference::Reference;
use crate::rollout::{Batch, Config, Outcome};
use crate::scenario::Purpose;
use lanes::{Group, Limits, Record, GROUP, PAD};
use law::LaneLaw;
use rayon::prelude::*;
use simd::Vector;
use trig::sin_cos;

/// An instruction set the kernel is compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Path {
    Avx512,
    Avx2,
    Baseline,
}

impl Path {
    /// The best path this CPU runs.
    pub fn detect() -> Self {
        Self::available()[0]
    }

    /// The paths this CPU runs, best first.
    pub fn available() -> Vec<Self> {
        [Path::Avx512, Path::Avx2, Path::Baseline]
            .into_iter()
            .filter(|p| p.is_supported())
            .collect()
    }

    pub fn is_supported(self) -> bool {
        match self {
            #[cfg(target_arch = "x86_64")]
            Path::Avx512 => is_x86_feature_detected!("avx512f"),
            #[cfg(target_arch = "x86_64")]
            Path::Avx2 => is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
            Path::Baseline => true,
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Path::Avx512 => "avx512",
            Path::Avx2 => "avx2",
            Path::Baseline => "baseline",
        }
    }
}

/// Rollouts `start..start + out.len()` of a validated batch into `out`, and into `record` (rows
/// `(N+1)·3` of poses and `N·2` of driven inputs for exactly those rollouts) when given, on
/// `path` (the baseline if this CPU lacks it). Parallel over groups when `parallel`.
#[allow(clippy::too_many_arguments)]
pub fn run_range(
    path: Path,
    reference: &Reference,
    cfg: &Config,
    batch: &Batch<'_>,
    start: usize,
    out: &mut [Outcome],
    record: Option<(&mut [f64], &mut [f64])>,
    parallel: bool,
) {
    let path = if path.is_supported() {
        path
    } else {
        Path::Baseline
    };
    let target_sc: Vec<(f64, f64)> = reference.theta.iter().map(|&t| sin_cos(t)).collect();
    // A validated batch's stepwise law has its gains (`engine::validate` computed them once).
    let steps = crate::analysis::step_gains(&cfg.law, reference)
        .expect("a stepwise law's gains exist once the batch is validated");
    let pre = Precomputed {
        target_sc: &target_sc,
        steps: steps.as_deref(),
    };
    let n = reference.steps();
    let one = |i: usize, chunk: &mut [Outcome], rec: Option<Record<'_>>| {
        let first = start + i * GROUP;
        run_group(path, reference, &pre, cfg, batch, first, chunk, rec)
    };
    match (record, parallel) {
        (None, false) => out
            .chunks_mut(GROUP)
            .enumerate()
            .for_each(|(i, c)| one(i, c, None)),
        (None, true) => out
            .par_chunks_mut(GROUP)
            .enumerate()
            .for_each(|(i, c)| one(i, c, None)),
        (Some((poses, inputs)), false) => out
            .chunks_mut(GROUP)
            .zip(poses.chunks_mut(GROUP * 3 * (n + 1)))
            .zip(inputs.chunks_mut(GROUP * 2 * n))
            .enumerate()
            .for_each(|(i, ((c, poses), inputs))| one(i, c, Some(Record { poses, inputs }))),
        (Some((poses, inputs)), true) => out
            .par_chunks_mut(GROUP)
            .zip(poses.par_chunks_mut(GROUP * 3 * (n + 1)))
            .zip(inputs.par_chunks_mut(GROUP * 2 * n))
            .enumerate()
            .for_each(|(i, ((c, poses), inputs))| one(i, c, Some(Record { poses, inputs }))),
    }
}

/// What every group of a call shares: the reference's `(sin θ_r, cos θ_r)` and a stepwise
/// law's gains.
struct Precomputed<'a> {
    target_sc: &'a [(f64, f64)],
    steps: Option<&'a [Gains]>,
}

/// Rollouts `first..first + out.len()` (at most [`GROUP`]) as one group.
#[allow(clippy::too_many_arguments)]
fn run_group(
    path: Path,
    reference: &Reference,
    pre: &Precomputed<'_>,
    cfg: &Config,
    batch: &Batch<'_>,
    first: usize,
    out: &mut [Outcome],
    mut record: Option<Record<'_>>,
) {
    let count = out.len();
    let lanes = count.div_ceil(PAD) * PAD;
    let mut g = Group::new(count);
    for l in 0..lanes {
        // Padding lanes repeat the last rollout: ordinary work, thrown away.
        let b = first + l.min(count - 1);
        let (k, pose, sample) = batch.rollout(b);
        g.set(l, k, pose, sample, batch.plant(b), cfg.robot.wheel_base);
    }
    let ts = reference.ts;
    let (robot, crit, noise) = (&cfg.robot, &cfg.criteria, &cfg.noise);
    let lim = Limits {
        target_sc: pre.target_sc,
        ts,
        bound2: (crit.divergence_bound * crit.divergence_bound).min(f64::MAX),
        position_tol2: crit.position_tol * crit.position_tol,
        heading_tol: crit.heading_tol,
        v_max: robot.v_max,
        w_max: robot.w_max,
        wheel_speed_max: robot.wheel_speed_max,
        wheel_base: robot.wheel_base,
        dv_max: robot.a_max * ts,
        pose_noise: (noise.pose_std != [0.0; 3])
            .then(|| (noise.pose_std, rng::key(cfg.seed, Purpose::PoseNoise))),
        slip: (noise.slip_std > 0.0).then(|| (noise.slip_std, rng::key(cfg.seed, Purpose::Slip))),
        lag: (noise.lag_tau > 0.0).then(|| 1.0 - (-ts / noise.lag_tau).exp()),
    };
    let wheels =
        robot.a_max.is_finite() || lim.lag.is_some() || lim.slip.is_some() || g.has_plant();
    let rec = record.as_mut().map(|r| Record {
        poses: &mut r.poses[..],
        inputs: &mut r.inputs[..],
    });
    let job = Job {
        law: cfg.law,
        steps: pre.steps,
        wheels,
        reference,
        lim: &lim,
        group: &mut g,
        record: rec,
    };
    match path {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `run_range` picks this path only where the CPU reports AVX-512F.
        Path::Avx512 => unsafe { run_avx512(job) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `run_range` picks this path only where the CPU reports AVX2 and FMA.
        Path::Avx2 => unsafe { run_avx2(job) },
        _ => run_baseline(job),
    }

    let n = reference.steps();
    let window_steps = crit.window_steps(ts, n);
    let index = |x: f64| (x >= 0.0 && x.is_finite()).then_some(x as usize);
    for (l, o) in out.iter_mut().enumerate() {
        let (c, i) = g.lane(l);
        let dead_at = index(c.dead_at[i]);
        if let (Some(kd), Some(r)) = (dead_at, record.as_mut()) {
            // Steps never taken are NaN; `diverged` says why.
            r.poses[l * 3 * (n + 1)..][3 * (kd + 1)..3 * (n + 1)].fill(f64::NAN);
            r.inputs[l * 2 * n..][2 * kd..2 * n].fill(f64::NAN);
        }
        *o = Outcome::finish(
            n,
            window_steps,
            ts,
            c.ise[i],
            [c.e[0][i], c.e[1][i], c.e[2][i]],
            c.saturated[i] as usize,
            index(c.last_violation[i]),
            dead_at,
        );
    }
}

/// One group's run: what the lane loop of [`run_any`] needs.
struct Job<'a, 'r> {
    law: Law,
    /// The per-step gains of a stepwise law.
    steps: Option<&'a [Gains]>,
    wheels: bool,
    reference: &'a Reference,
    lim: &'a Limits<'a>,
    group: &'a mut Group,
    record: Option<Record<'r>>,
}

/// The lane loop for one law and wheel path on vectors `V`, inlined into each instruction set's
/// function.
#[inline(always)]
fn run_any<V: Vector>(j: Job<'_, '_>) {
    let (r, lim, g, rec) = (j.reference, j.lim, j.group, j.record);
    // Inlined too, so that the lanes are compiled inside the instruction set's function.
    #[inline(always)]
    fn go<V: Vector, L: LaneLaw>(
        law: L,
        wheels: bool,
        r: &Reference,
        lim: &Limits,
        g: &mut Group,
        rec: Option<Record<'_>>,
    ) {
        if wheels {
            lanes::run::<V, _, true>(law, r, lim, g, rec)
        } else {
            lanes::run::<V, _, false>(law, r, lim, g, rec)
        }
    }
    let w = j.wheels;
    match (j.law, j.steps) {
        (Law::Scheduled { zeta, g: gain }, _) => {
            go::<V, _>(law::Scheduled { zeta, g: gain }, w, r, lim, g, rec)
        }
        (Law::Nonlinear { g: gain }, _) => {
            let law = law::Nonlinear {
                g: gain,
                ramsete_zeta: None,
            };
            go::<V, _>(law, w, r, lim, g, rec)
        }
        (Law::Ramsete { b, zeta }, _) => {
            let law = law::Nonlinear {
                g: b,
                ramsete_zeta: Some(zeta),
            };
            go::<V, _>(law, w, r, lim, g, rec)
        }
        (Law::Ltv { .. } | Law::Lqr { .. }, Some(gains)) => {
            let cos_ff = matches!(j.law, Law::Lqr { .. });
            go::<V, _>(law::Stepwise { gains, cos_ff }, w, r, lim, g, rec)
        }
        _ => go::<V, _>(law::Linear, w, r, lim, g, rec),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn run_avx512(job: Job<'_, '_>) {
    run_any::<simd::Pair<simd::Avx512>>(job)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2(job: Job<'_, '_>) {
    run_any::<simd::Pair<simd::Avx2>>(job)
}

#[cfg(target_arch = "x86_64")]
fn run_baseline(job: Job<'_, '_>) {
    run_any::<simd::Pair<simd::Sse2>>(job)
}

#[cfg(not(target_arch = "x86_64"))]
fn run_baseline(job: Job<'_, '_>) {
    run_any::<f64>(job)
}
