//! Per-cell statistics of a map's rollouts (SPEC §8): each cell's `S` scenarios reduced to
//! fractions, order statistics and a mean right where they were computed, so a sweep hands
//! Python one row per cell instead of one per rollout.

use crate::control::Gains;
use crate::engine::{run_range, validate};
use crate::error::Result;
use crate::reference::Reference;
use crate::rollout::{Batch, Config, Outcome, Plant};
use crate::threads::with_threads;
use rayon::prelude::*;

/// The statistics of one cell. Medians are NumPy's `median` and percentiles its default
/// `quantile` (`method="linear"`), to the bit, wherever the values they interpolate between are
/// finite. A diverged scenario counts as `inf`; where an interpolation reaches an `inf` with a
/// positive weight the statistic is `inf` (NumPy gives NaN there, from `inf - inf`), and with a
/// zero weight it is the finite lower element. See [`median`] and [`quantiles`].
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
        let [ise_p95] = quantiles(&mut ise, [0.95]);
        let [final_error_p95] = quantiles(&mut pos, [0.95]);
        let [settling_time_p95] = quantiles(&mut settle, [0.95]);
        // `quantiles` sorted them: the medians read the sorted rows.
        let ise_median = median(&ise);
        let final_error_median = median(&pos);
        let final_heading_error_median = median_of(&mut head);
        let settling_time_median = median(&settle);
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

/// NumPy's `quantile(xs, qs)` (the default `method="linear"`), sorting `xs` in place: with
/// `h = (n − 1)·q`, `lo = floor(h)` and `g = h − lo`, the interpolation `x[lo] + g (x[lo+1] −
/// x[lo])`, computed in floating point exactly as NumPy's `_lerp` does (from the upper element,
/// `x[lo+1] − (1 − g)(x[lo+1] − x[lo])`, when `g ≥ 0.5`). NaN if any element is NaN, as NumPy.
///
/// `inf` (a diverged scenario) is not NaN: an interpolation that reaches an `inf` with a weight
/// `g > 0`, or starts from one, is `inf` (NumPy's arithmetic gives NaN from `inf − inf` there),
/// and with `g = 0` it is the lower element, as the formula says.
pub fn quantiles<const Q: usize>(xs: &mut [f64], qs: [f64; Q]) -> [f64; Q] {
    if xs.is_empty() || xs.iter().any(|x| x.is_nan()) {
        return [f64::NAN; Q];
    }
    xs.sort_unstable_by(f64::total_cmp);
    let n = xs.len();
    qs.map(|q| {
        let h = (n - 1) as f64 * q;
        let lo = h.floor();
        if lo >= (n - 1) as f64 {
            return xs[n - 1];
        }
        let lo = lo.max(0.0);
        let g = h - lo;
        let (a, b) = (xs[lo as usize], xs[lo as usize + 1]);
        if g == 0.0 {
            a
        } else if a.is_infinite() || b.is_infinite() {
            // Sorted, no NaN, so `a <= b`: `+inf` if `b` is, else `a` (`-inf`).
            if b.is_infinite() {
                b
            } else {
                a
            }
        } else {
            let d = b - a;
            if g >= 0.5 {
                b - d * (1.0 - g)
            } else {
                a + d * g
            }
        }
    })
}

/// NumPy's `median` of a row already sorted (no NaN, at least one element): the middle element,
/// or the mean of the two middle ones, `(a + b) / 2` as NumPy's `mean` sums and divides, so
/// `inf` if either is `inf`. NaN for an empty row.
pub fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n == 0 || sorted.iter().any(|x| x.is_nan()) {
        return f64::NAN;
    }
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        pairwise_sum(&sorted[n / 2 - 1..n / 2 + 1]) / 2.0
    }
}

/// NumPy's `median(xs)`, sorting `xs` in place; NaN if any element is NaN.
pub fn median_of(xs: &mut [f64]) -> f64 {
    if xs.iter().any(|x| x.is_nan()) {
        return f64::NAN;
    }
    xs.sort_unstable_by(f64::total_cmp);
    median(xs)
}

/// A tile of a map: every row of `gains` against every pose (sample `s` of a cell is `poses[s]`
/// on `plants[s]` (or the one plant, or the nominal one),
/// common random numbers across cells), reduced to one [`CellStats`] per row. Parallel over
/// rollouts, then over cells, unless `threads` is 1.
pub fn grid_stats(
    reference: &Reference,
    cfg: &Config,
    gains: &[Gains],
    poses: &[[f64; 3]],
    plants: &[Plant],
    threads: Option<usize>,
) -> Result<Vec<CellStats>> {
    let batch = Batch::grid(gains, poses).with_plants(plants);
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
    fn quantiles_and_medians_are_numpys_defaults() {
        // numpy.quantile(np.arange(1, n + 1.0), q) and numpy.median(np.arange(1, n + 1.0)).
        let cases: [(usize, f64, f64, f64); 9] = [
            (1, 0.5, 1.0, 1.0),
            (2, 0.5, 1.5, 1.5),
            (3, 0.5, 2.0, 2.0),
            (4, 0.5, 2.5, 2.5),
            (12, 0.95, 11.45, 6.5),
            (20, 0.95, 19.05, 10.5),
            (21, 0.95, 20.0, 11.0),
            (128, 0.5, 64.5, 64.5),
            (128, 0.95, 121.64999999999999, 64.5),
        ];
        for (n, q, want, want_median) in cases {
            let mut xs: Vec<f64> = (1..=n).rev().map(|i| i as f64).collect();
            assert_eq!(quantiles(&mut xs, [q]), [want], "n={n} q={q}");
            assert_eq!(median(&xs), want_median, "n={n}");
            let mut again: Vec<f64> = (1..=n).rev().map(|i| i as f64).collect();
            assert_eq!(median_of(&mut again), want_median, "n={n}");
        }
        let mut with_nan = vec![1.0, f64::NAN, 3.0];
        assert!(quantiles(&mut with_nan, [0.5])[0].is_nan());
        assert!(median_of(&mut with_nan).is_nan());
        // inf: where NumPy's arithmetic gives NaN (inf - inf) the map keeps inf ...
        let mut with_inf = vec![f64::INFINITY, 1.0, f64::INFINITY];
        assert_eq!(quantiles(&mut with_inf, [0.5, 0.95]), [f64::INFINITY; 2]);
        assert_eq!(median(&with_inf), f64::INFINITY);
        // ... as NumPy's mean does for a median between a finite value and inf ...
        let mut half = vec![1.0, f64::INFINITY];
        assert_eq!(median_of(&mut half), f64::INFINITY);
        // ... and a zero weight on an inf neighbour leaves the lower element (NumPy: NaN).
        let mut five = vec![1.0, 2.0, 3.0, f64::INFINITY, f64::INFINITY];
        assert_eq!(quantiles(&mut five, [0.5]), [3.0]);
        assert_eq!(quantiles(&mut five, [0.6]), [f64::INFINITY]);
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
        // S = 3: the medians are the middle elements; p95 interpolates at 1.9 into the inf.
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
        // S = 2: the median is the mean of the two.
        let two = CellStats::of(
            &cell[..1]
                .iter()
                .chain(&cell[2..])
                .copied()
                .collect::<Vec<_>>(),
        );
        assert_eq!(two.ise_median, 1.5);
        assert_eq!(two.ise_p95, 2.0 - (2.0 - 1.0) * (1.0 - 0.95));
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
            let got = grid_stats(&reference, &cfg, &gains, &poses, &[], Some(threads)).unwrap();
            prop_assert_eq!(got.len(), cells);
            for (k, stats) in gains.iter().zip(&got) {
                // The reference loop's outcomes agree with the kernel's to rounding only.
                let scalar: Vec<Outcome> = poses
                    .iter()
                    .enumerate()
                    .map(|(s, p)| rollout(&reference, &cfg, k, *p, s as u64, Default::default(), None))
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
