//! Per-cell statistics of a map's rollouts (SPEC §8): each cell's `S` scenarios reduced to
//! fractions, order statistics and a mean right where they were computed, so a sweep hands
//! Python one row per cell instead of one per rollout.

use crate::control::Gains;
use crate::engine::{run_range, validate, with_threads};
use crate::error::Result;
use crate::reference::Reference;
use crate::rollout::{Batch, Config, Outcome};
use rayon::prelude::*;

/// The statistics of one cell. Order statistics follow NumPy's `quantile(...,
/// method="inverted_cdf")`: an element of the sample, never an interpolation, so a diverged
/// scenario's `inf` stays `inf` instead of turning into NaN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellStats {
    pub converged_fraction: f64,
    pub diverged_fraction: f64,
    /// ISE quantiles; a diverged scenario counts as `inf`.
    pub ise_median: f64,
    pub ise_p95: f64,
    /// Quantiles of the final position error `hypot(e1, e2)`; `inf` for a diverged scenario.
    pub final_error_median: f64,
    pub final_error_p95: f64,
    /// Median `|e3|` at the end; `inf` for a diverged scenario.
    pub final_heading_error_median: f64,
    /// Settling-time quantiles; `inf` for a scenario that never settled.
    pub settling_time_median: f64,
    pub settling_time_p95: f64,
    pub saturated_fraction_mean: f64,
}

impl CellStats {
    /// The field names, in the order of [`CellStats::values`].
    pub const NAMES: [&'static str; 10] = [
        "converged_fraction",
        "diverged_fraction",
        "ise_median",
        "ise_p95",
        "final_error_median",
        "final_error_p95",
        "final_heading_error_median",
        "settling_time_median",
        "settling_time_p95",
        "saturated_fraction_mean",
    ];

    pub fn values(&self) -> [f64; 10] {
        [
            self.converged_fraction,
            self.diverged_fraction,
            self.ise_median,
            self.ise_p95,
            self.final_error_median,
            self.final_error_p95,
            self.final_heading_error_median,
            self.settling_time_median,
            self.settling_time_p95,
            self.saturated_fraction_mean,
        ]
    }

    /// The statistics of one cell's outcomes (at least one).
    pub fn of(outcomes: &[Outcome]) -> Self {
        let s = outcomes.len() as f64;
        let count = |f: fn(&Outcome) -> bool| outcomes.iter().filter(|o| f(o)).count() as f64 / s;
        let frozen = |o: &Outcome, x: f64| if o.diverged { f64::INFINITY } else { x };
        let mut ise: Vec<f64> = outcomes.iter().map(|o| o.ise).collect();
        let mut pos: Vec<f64> = outcomes
            .iter()
            .map(|o| frozen(o, o.final_error[0].hypot(o.final_error[1])))
            .collect();
        let mut head: Vec<f64> = outcomes
            .iter()
            .map(|o| frozen(o, o.final_error[2].abs()))
            .collect();
        let mut settle: Vec<f64> = outcomes.iter().map(|o| o.settling_time).collect();
        let [ise_median, ise_p95] = quantiles(&mut ise, [0.5, 0.95]);
        let [final_error_median, final_error_p95] = quantiles(&mut pos, [0.5, 0.95]);
        let [final_heading_error_median] = quantiles(&mut head, [0.5]);
        let [settling_time_median, settling_time_p95] = quantiles(&mut settle, [0.5, 0.95]);
        CellStats {
            converged_fraction: count(|o| o.converged),
            diverged_fraction: count(|o| o.diverged),
            ise_median,
            ise_p95,
            final_error_median,
            final_error_p95,
            final_heading_error_median,
            settling_time_median,
            settling_time_p95,
            saturated_fraction_mean: pairwise_sum(
                &outcomes
                    .iter()
                    .map(|o| o.saturated_fraction)
                    .collect::<Vec<_>>(),
            ) / s,
        }
    }
}

/// The sum NumPy's `sum`/`mean` compute for a contiguous float64 row (pairwise, blocks of 128
/// with 8 accumulators), so that a cell's mean equals `r.saturated_fraction.mean()` to the bit.
pub fn pairwise_sum(a: &[f64]) -> f64 {
    let n = a.len();
    if n < 8 {
        a.iter().fold(0.0, |acc, x| acc + x)
    } else if n <= 128 {
        let mut r: [f64; 8] = a[..8].try_into().expect("n >= 8");
        let whole = n - n % 8;
        for block in a[8..whole].chunks_exact(8) {
            for (acc, x) in r.iter_mut().zip(block) {
                *acc += x;
            }
        }
        let res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        a[whole..].iter().fold(res, |acc, x| acc + x)
    } else {
        let half = n / 2;
        let half = half - half % 8;
        pairwise_sum(&a[..half]) + pairwise_sum(&a[half..])
    }
}

/// NumPy's `quantile(xs, qs, method="inverted_cdf")`, sorting `xs` in place: the element at
/// `ceil(n·q) − 1`, computed in floating point exactly as NumPy does (`n·q − 1`, then up unless
/// that is whole). NaN if any element is NaN, as NumPy.
pub fn quantiles<const Q: usize>(xs: &mut [f64], qs: [f64; Q]) -> [f64; Q] {
    if xs.is_empty() || xs.iter().any(|x| x.is_nan()) {
        return [f64::NAN; Q];
    }
    xs.sort_unstable_by(f64::total_cmp);
    let n = xs.len();
    qs.map(|q| {
        let index = n as f64 * q - 1.0;
        let below = index.floor();
        let i = if index - below == 0.0 {
            below
        } else {
            below + 1.0
        };
        xs[(i.max(0.0) as usize).min(n - 1)]
    })
}

/// A tile of a map: every row of `gains` against every pose (sample `s` of a cell is `poses[s]`,
/// common random numbers across cells), reduced to one [`CellStats`] per row. Parallel over
/// rollouts, then over cells, unless `threads` is 1.
pub fn grid_stats(
    reference: &Reference,
    cfg: &Config,
    gains: &[Gains],
    poses: &[[f64; 3]],
    threads: Option<usize>,
) -> Result<Vec<CellStats>> {
    let batch = Batch::Grid { gains, poses };
    let b = validate(reference, cfg, &batch, false, 0)?;
    let mut outcomes = vec![Outcome::default(); b];
    with_threads(threads, |par| {
        run_range(reference, cfg, &batch, 0, &mut outcomes, None, par);
        if par {
            outcomes
                .par_chunks(poses.len())
                .map(CellStats::of)
                .collect()
        } else {
            outcomes.chunks(poses.len()).map(CellStats::of).collect()
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::reference_loop::rollout;
    use crate::robot::Robot;
    use proptest::prelude::*;

    fn outcome(ise: f64, fe: [f64; 3], diverged: bool, settle: f64, sat: f64) -> Outcome {
        Outcome {
            ise,
            final_error: fe,
            diverged,
            converged: !diverged && settle < 1.0,
            settling_time: settle,
            saturated_fraction: sat,
        }
    }

    #[test]
    fn quantiles_pick_elements_as_numpy_inverted_cdf() {
        // numpy.quantile(np.arange(1, n + 1), q, method="inverted_cdf") for these n and q.
        let cases: [(usize, f64, f64); 8] = [
            (1, 0.5, 1.0),
            (2, 0.5, 1.0),
            (3, 0.5, 2.0),
            (4, 0.5, 2.0),
            (20, 0.95, 19.0),
            (21, 0.95, 20.0),
            (128, 0.5, 64.0),
            (128, 0.95, 122.0),
        ];
        for (n, q, want) in cases {
            let mut xs: Vec<f64> = (1..=n).rev().map(|i| i as f64).collect();
            assert_eq!(quantiles(&mut xs, [q]), [want], "n={n} q={q}");
        }
        let mut with_nan = vec![1.0, f64::NAN, 3.0];
        assert!(quantiles(&mut with_nan, [0.5])[0].is_nan());
        let mut with_inf = vec![f64::INFINITY, 1.0, f64::INFINITY];
        assert_eq!(quantiles(&mut with_inf, [0.5, 0.95]), [f64::INFINITY; 2]);
    }

    #[test]
    fn pairwise_sum_groups_as_numpy() {
        // Values whose sum depends on the grouping: 1 + 1e-16 + ... in order loses every 1e-16.
        let mut a = vec![1e-16; 300];
        a[0] = 1.0;
        let in_order = a.iter().fold(0.0, |acc, x| acc + x);
        assert_eq!(in_order, 1.0);
        // numpy.sum(a) and numpy.sum(a[:5]) with a = np.full(300, 1e-16); a[0] = 1.0
        assert_eq!(pairwise_sum(&a), 1.0000000000000289);
        assert_eq!(pairwise_sum(&a[..5]), 1.0);
        assert_eq!(pairwise_sum(&[]), 0.0);
    }

    #[test]
    fn a_diverged_scenario_counts_as_inf() {
        let cell = [
            outcome(1.0, [0.3, 0.4, -0.2], false, 0.5, 0.25),
            outcome(f64::INFINITY, [9.0, 9.0, 3.0], true, f64::INFINITY, 0.5),
            outcome(2.0, [0.0, 0.1, 0.1], false, 2.0, 0.0),
        ];
        let s = CellStats::of(&cell);
        assert_eq!(s.converged_fraction, 1.0 / 3.0);
        assert_eq!(s.diverged_fraction, 1.0 / 3.0);
        assert_eq!((s.ise_median, s.ise_p95), (2.0, f64::INFINITY));
        assert_eq!(
            (s.final_error_median, s.final_error_p95),
            (0.5, f64::INFINITY)
        );
        assert_eq!(s.final_heading_error_median, 0.2);
        assert_eq!(
            (s.settling_time_median, s.settling_time_p95),
            (2.0, f64::INFINITY)
        );
        assert_eq!(s.saturated_fraction_mean, 0.75 / 3.0);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn grid_stats_reduce_the_scalar_rollouts(
            cells in 1usize..4,
            samples in 1usize..40,
            k11 in 0.2f64..8.0,
            threads in 1usize..3,
        ) {
            let reference = Reference::figure_eight(0.05, 4.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
            let cfg = Config { robot: Robot::small(), ..Config::default() };
            let gains: Vec<Gains> = (0..cells)
                .map(|c| [k11 * (c + 1) as f64, 0.0, 0.0, 0.0, 5.0, 2.0])
                .collect();
            let poses: Vec<[f64; 3]> = (0..samples)
                .map(|s| {
                    let f = s as f64 / samples as f64 - 0.5;
                    [1.1 + 0.4 * f, 0.9 - 0.3 * f, 0.8 * f]
                })
                .collect();
            let got = grid_stats(&reference, &cfg, &gains, &poses, Some(threads)).unwrap();
            prop_assert_eq!(got.len(), cells);
            for (k, stats) in gains.iter().zip(&got) {
                // The reference loop's outcomes agree with the kernel's to rounding only.
                let scalar: Vec<Outcome> = poses
                    .iter()
                    .enumerate()
                    .map(|(s, p)| rollout(&reference, &cfg, k, *p, s as u64, None))
                    .collect();
                let want = CellStats::of(&scalar);
                prop_assert_eq!(stats.converged_fraction, want.converged_fraction);
                prop_assert_eq!(stats.diverged_fraction, want.diverged_fraction);
                for (a, b) in stats.values().iter().zip(want.values()) {
                    prop_assert!(a == &b || (a - b).abs() <= 1e-9 * b.abs(), "{} vs {}", a, b);
                }
            }
        }
    }
}
