//! The vectorised rollout kernel: noise-free rollouts without a record, in groups of lanes
//! stepped together ([`lanes`]) with vectorisable trigonometry ([`trig`]), compiled three times
//! and chosen at run time for the CPU ([`Path`]), so that a wheel built for baseline x86-64 is
//! fast too. Noisy configurations and recorded runs use the scalar kernel
//! [`crate::rollout::rollout`].
//!
//! **Determinism.** Every lane of every group on every path goes through the same IEEE-rounded
//! operations in the same order: no fused multiply-add (none is written, and Rust never contracts
//! `a * b + c` into one; so no path needs FMA hardware and none pays for a software `mul_add`),
//! rounding by an exact add-and-subtract trick, selects instead of branches — the branches there
//! are (skip `1/σ` and its products when no lane of a vector saturates, skip the acceleration
//! limit's selects when no wheel of a vector hits it, skip the selects of the new pose when every
//! lane moves on, skip the reduction of a half-step turn and
//! the `sinc` series when every lane's is within `[1e-4, 0.78]`, skip a wrap when every lane's
//! angle is within `[−π, π]`) choose between computations with the same bits, and a masked store
//! (AVX-512) leaves memory as a select and a store would. Results are
//! therefore bit-identical whatever the thread count, the split of the batch, a rollout's lane or
//! group, the padding of a partial group, and the CPU path (AVX-512, AVX2 or baseline): the tests
//! check all of these. They differ from the libm scalar kernel by rounding only (`sin`, `cos`,
//! the wrap, a few angle additions and reciprocals: an ulp or a few each, see [`lanes`]), which a
//! stiff loop amplifies (tests: 1e-12 relative on typical rollouts, 1e-7 on the worst
//! well-conditioned rollout of a stiff batch).

mod lanes;
mod law;
mod simd;
mod trig;

#[cfg(test)]
mod tests;

use crate::control::Law;
use crate::reference::Reference;
use crate::rollout::{rollout, Batch, Config, Outcome};
use lanes::{Group, Limits, GROUP, PAD};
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

/// Whether the kernel computes `cfg`'s model (otherwise use the scalar kernel).
pub fn supports(cfg: &Config) -> bool {
    cfg.noise.is_off()
}

/// Rollouts `start..start + out.len()` of a validated batch into `out`, on `path` (the baseline
/// if this CPU lacks it); `cfg` must be [`supports`]ed. Parallel over groups when `parallel`.
pub fn run_range(
    path: Path,
    reference: &Reference,
    cfg: &Config,
    batch: &Batch<'_>,
    start: usize,
    out: &mut [Outcome],
    parallel: bool,
) {
    debug_assert!(supports(cfg));
    let path = if path.is_supported() {
        path
    } else {
        Path::Baseline
    };
    let target_sc: Vec<(f64, f64)> = reference.theta.iter().map(|&t| sin_cos(t)).collect();
    let one = |(i, chunk): (usize, &mut [Outcome])| {
        run_group(
            path,
            reference,
            &target_sc,
            cfg,
            batch,
            start + i * GROUP,
            chunk,
        )
    };
    if parallel {
        out.par_chunks_mut(GROUP).enumerate().for_each(one);
    } else {
        out.chunks_mut(GROUP).enumerate().for_each(one);
    }
}

/// Rollouts `first..first + out.len()` (at most [`GROUP`]) as one group.
fn run_group(
    path: Path,
    reference: &Reference,
    target_sc: &[(f64, f64)],
    cfg: &Config,
    batch: &Batch<'_>,
    first: usize,
    out: &mut [Outcome],
) {
    let count = out.len();
    let lanes = count.div_ceil(PAD) * PAD;
    let mut g = Group::new(count);
    for l in 0..lanes {
        // Padding lanes repeat the last rollout: ordinary work, thrown away.
        let (k, pose, _) = batch.rollout(first + l.min(count - 1));
        g.set(l, k, pose);
    }
    let ts = reference.ts;
    let (robot, crit) = (&cfg.robot, &cfg.criteria);
    let lim = Limits {
        target_sc,
        ts,
        bound2: (crit.divergence_bound * crit.divergence_bound).min(f64::MAX),
        position_tol2: crit.position_tol * crit.position_tol,
        heading_tol: crit.heading_tol,
        v_max: robot.v_max,
        w_max: robot.w_max,
        wheel_base: robot.wheel_base,
        dv_max: robot.a_max * ts,
    };
    let wheels = robot.a_max.is_finite();
    match path {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `run_range` picks this path only where the CPU reports AVX-512F.
        Path::Avx512 => unsafe { run_avx512(cfg.law, wheels, reference, &lim, &mut g) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `run_range` picks this path only where the CPU reports AVX2 and FMA.
        Path::Avx2 => unsafe { run_avx2(cfg.law, wheels, reference, &lim, &mut g) },
        _ => run_baseline(cfg.law, wheels, reference, &lim, &mut g),
    }

    let n = reference.steps();
    let window_steps = crit.window_steps(ts, n);
    for (l, o) in out.iter_mut().enumerate() {
        let (c, i) = g.lane(l);
        *o = if c.out_of_range[i] != 0.0 {
            let (k, pose, sample) = batch.rollout(first + l);
            rollout(reference, cfg, k, pose, sample, None)
        } else {
            let index = |x: f64| (x >= 0.0 && x.is_finite()).then_some(x as usize);
            Outcome::finish(
                n,
                window_steps,
                ts,
                c.ise[i],
                [c.e[0][i], c.e[1][i], c.e[2][i]],
                c.saturated[i] as usize,
                index(c.last_violation[i]),
                index(c.dead_at[i]),
            )
        };
    }
}

/// The lane loop for one law and wheel path on vectors `V`, inlined into each instruction set's
/// function.
#[inline(always)]
fn run_any<V: Vector>(law: Law, wheels: bool, r: &Reference, lim: &Limits, g: &mut Group) {
    match (law, wheels) {
        (Law::Linear, false) => lanes::run::<V, _, false>(law::Linear, r, lim, g),
        (Law::Linear, true) => lanes::run::<V, _, true>(law::Linear, r, lim, g),
        (Law::Scheduled { zeta, g: gain }, false) => {
            lanes::run::<V, _, false>(law::Scheduled { zeta, g: gain }, r, lim, g)
        }
        (Law::Scheduled { zeta, g: gain }, true) => {
            lanes::run::<V, _, true>(law::Scheduled { zeta, g: gain }, r, lim, g)
        }
        (Law::Nonlinear { g: gain }, false) => {
            lanes::run::<V, _, false>(law::Nonlinear { g: gain }, r, lim, g)
        }
        (Law::Nonlinear { g: gain }, true) => {
            lanes::run::<V, _, true>(law::Nonlinear { g: gain }, r, lim, g)
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn run_avx512(law: Law, wheels: bool, r: &Reference, lim: &Limits, g: &mut Group) {
    run_any::<simd::Pair<simd::Avx512>>(law, wheels, r, lim, g)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2(law: Law, wheels: bool, r: &Reference, lim: &Limits, g: &mut Group) {
    run_any::<simd::Pair<simd::Avx2>>(law, wheels, r, lim, g)
}

#[cfg(target_arch = "x86_64")]
fn run_baseline(law: Law, wheels: bool, r: &Reference, lim: &Limits, g: &mut Group) {
    run_any::<simd::Pair<simd::Sse2>>(law, wheels, r, lim, g)
}

#[cfg(not(target_arch = "x86_64"))]
fn run_baseline(law: Law, wheels: bool, r: &Reference, lim: &Limits, g: &mut Group) {
    run_any::<f64>(law, wheels, r, lim, g)
}
