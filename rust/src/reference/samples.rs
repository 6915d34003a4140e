//! References from user samples: uniformly spaced samples with a documented derivative rule,
//! recorded logs (resampled and smoothed by a local cubic regression), and explicit arrays.

use super::{check_direction, feedforward, Reference, Shape, MAX_STEPS, REST_FRACTION, STOP_SPEED};
use crate::error::{all_finite, invalid, positive, Result, WmrError};
use crate::math::wrap_angle;
use std::f64::consts::{PI, TAU};

impl Reference {
    /// The sampling step of uniformly spaced times: each step within `1e-6·ts` of the mean step,
    /// or within the rounding of the timestamps themselves (`4 ε max|t|`, epoch times).
    pub(super) fn uniform_step(t: &[f64], min_len: usize) -> Result<f64> {
        check_times(t, min_len)?;
        let n = t.len() - 1;
        let ts = decimal_step((t[n] - t[0]) / n as f64, t, n);
        match first_uneven_step(t, ts) {
            None => Ok(ts),
            Some(k) => Err(invalid(
                "t",
                format!(
                    "must be uniformly spaced: step {k} is {}, the mean step is {ts} (pass ts= to \
                     resample)",
                    t[k + 1] - t[k]
                ),
            )),
        }
    }

    pub(super) fn check_same_len(t: &[f64], named: &[(&'static str, &[f64])]) -> Result<()> {
        for (name, a) in named {
            if a.len() != t.len() {
                return Err(invalid(
                    name,
                    format!("has {} samples, t has {}", a.len(), t.len()),
                ));
            }
            all_finite(name, a)?;
        }
        Ok(())
    }

    /// A reference from uniformly spaced samples `(t, x, y[, θ])`: [`Reference::from_log`] with
    /// the default [`LogOptions`] (no resampling, no smoothing).
    pub fn from_samples(
        t: &[f64],
        x: &[f64],
        y: &[f64],
        theta: Option<&[f64]>,
        direction: i64,
    ) -> Result<Self> {
        Self::from_log(t, x, y, theta, direction, LogOptions::default())
    }

    /// A reference from recorded samples `(t, x, y[, θ])`, e.g. an odometry log.
    ///
    /// - Time: `t` must be finite and strictly increasing (the error names the first bad index);
    ///   the reference's time starts at 0 (`t − t[0]`).
    /// - Uniform samples with no `ts` (or the same `ts`) and `smooth = 0` keep the rule of
    ///   `numpy.gradient(·, ts, edge_order=2)`: second-order central differences inside,
    ///   second-order one-sided ones at the ends, `ẍ` that rule applied to `ẋ`.
    /// - Otherwise (`ts` given, or `smooth > 0`) the samples are resampled to `t_k = k·ts` by a
    ///   local cubic regression: at each `t_k` a cubic in `t − t_k` is fitted by least squares to
    ///   the samples within `±h` with tricube weights `(1 − |Δt/h|³)³`, `h = max(smooth, 1.5 ×
    ///   the distance to the 6th nearest sample)`; its value and first two derivatives give the
    ///   pose and `ẋ, ẍ`. Non-uniform samples without `ts` are an error; a gap wider than the
    ///   window is bridged by the one fit that reaches across it ([`largest_gap`] names it).
    /// - Then `v_r, θ_r, w_r` follow SPEC §2. With `theta`, `θ_r` is `theta` (wrapped), `w_r` its
    ///   derivative (same rule, unwrapped), and the driving direction is taken from it: where
    ///   `theta` points against the motion (`cos(θ − atan2(ẏ, ẋ)) < 0`) `v_r < 0`, so a cusp passes
    ///   through a stop with its heading; `direction` is then not used. Without `theta`, `d =
    ///   direction`; where the log starts or ends at rest (the samples before the first and after
    ///   the last one at [`REST_FRACTION`] of the top speed or more, and above [`STOP_SPEED`]),
    ///   `θ_r` holds the heading of the nearest moving sample and `w_r = 0` there (`v_r` keeps
    ///   its small speed); a stop between moving samples (two samples in a row between them
    ///   slower than that, or one below [`STOP_SPEED`]), or a log that never moves, is an error
    ///   (no heading there). One slow sample alone is a moving log's noise, not a stop.
    pub fn from_log(
        t: &[f64],
        x: &[f64],
        y: &[f64],
        theta: Option<&[f64]>,
        direction: i64,
        opts: LogOptions,
    ) -> Result<Self> {
        check_times(t, 3)?;
        Self::check_same_len(t, &[("x", x), ("y", y)])?;
        if let Some(th) = theta {
            Self::check_same_len(t, &[("theta", th)])?;
        }
        let d = check_direction(direction)?;
        if let Some(ts) = opts.ts {
            positive("ts", ts)?;
        }
        if !(opts.smooth.is_finite() && opts.smooth >= 0.0) {
            return Err(invalid(
                "smooth",
                format!("must be finite and >= 0, got {}", opts.smooth),
            ));
        }
        let t0 = t[0];
        let tau: Vec<f64> = t.iter().map(|&s| s - t0).collect();
        let n = t.len() - 1;
        let mean = decimal_step(tau[n] / n as f64, t, n);
        let uniform = first_uneven_step(t, mean).is_none();
        let th_unwrapped = theta.map(unwrap);
        let same_ts = opts.ts.is_none_or(|ts| (ts - mean).abs() <= 1e-9 * mean);
        if uniform && same_ts && opts.smooth == 0.0 {
            let ts = mean;
            let dx = gradient(x, ts);
            let dy = gradient(y, ts);
            let ddx = gradient(&dx, ts);
            let ddy = gradient(&dy, ts);
            let tgrid: Vec<f64> = (0..t.len()).map(|k| k as f64 * ts).collect();
            let th = theta.map(|th| (th.to_vec(), gradient(th_unwrapped.as_ref().unwrap(), ts)));
            return Self::assemble(ts, &tgrid, [x, y, &dx, &dy, &ddx, &ddy], th, d);
        }
        let ts = match opts.ts {
            Some(ts) => ts,
            None if uniform => mean,
            None => {
                let k = first_uneven_step(t, mean).unwrap_or(0);
                return Err(invalid(
                    "t",
                    format!(
                        "must be uniformly spaced: step {k} is {}, the mean step is {mean} (pass \
                         ts= to resample)",
                        t[k + 1] - t[k]
                    ),
                ));
            }
        };
        let steps = (tau[n] / ts + 1e-9).floor();
        if steps < 1.0 {
            return Err(invalid(
                "ts",
                format!("{ts} is longer than the whole log ({} s)", tau[n]),
            ));
        }
        if steps > MAX_STEPS as f64 {
            return Err(invalid(
                "ts",
                format!("gives {steps} steps; at most {MAX_STEPS} are allowed"),
            ));
        }
        let tgrid: Vec<f64> = (0..=steps as usize).map(|k| k as f64 * ts).collect();
        let mut cols: Vec<&[f64]> = vec![x, y];
        if let Some(th) = &th_unwrapped {
            cols.push(th);
        }
        let fit = local_cubic(&tau, &cols, &tgrid, opts.smooth);
        let th = theta.map(|_| (fit[2].0.clone(), fit[2].1.clone()));
        Self::assemble(
            ts,
            &tgrid,
            [
                &fit[0].0, &fit[1].0, &fit[0].1, &fit[1].1, &fit[0].2, &fit[1].2,
            ],
            th,
            d,
        )
    }

    /// The samples from positions and derivatives `[x, y, ẋ, ẏ, ẍ, ÿ]` at times `tgrid`, and
    /// `(θ, θ̇)` where the heading is given.
    fn assemble(
        ts: f64,
        tgrid: &[f64],
        [x, y, dx, dy, ddx, ddy]: [&[f64]; 6],
        theta: Option<(Vec<f64>, Vec<f64>)>,
        d: f64,
    ) -> Result<Self> {
        let n = tgrid.len();
        let speeds: Vec<f64> = (0..n)
            .map(|k| (dx[k] * dx[k] + dy[k] * dy[k]).sqrt())
            .collect();
        let heading = |k: usize| feedforward(dx[k], dy[k], ddx[k], ddy[k], d).0;
        // Without headings: the moving samples `first..=last`, and before and after them, at
        // rest, the heading of the first and of the last (an overflow is reported below).
        let overflow = speeds.iter().any(|s| !s.is_finite());
        // Slower than this, a heading from the direction of motion is the log's noise.
        let top = speeds.iter().fold(0.0_f64, |m, &s| m.max(s));
        let slow = if overflow {
            STOP_SPEED
        } else {
            STOP_SPEED.max(REST_FRACTION * top)
        };
        let (first, last, rest_start, rest_end) = if theta.is_some() || overflow {
            (0, n - 1, 0.0, 0.0)
        } else {
            let moving = |&s: &f64| s >= slow;
            match (
                speeds.iter().position(moving),
                speeds.iter().rposition(moving),
            ) {
                (Some(first), Some(last)) => (first, last, heading(first), heading(last)),
                _ => {
                    return Err(WmrError::StopWithoutHeading {
                        t: tgrid[0],
                        speed: speeds[0],
                    })
                }
            }
        };
        let mut r = Self::empty(ts, d, Shape::Samples, n);
        for (k, &speed) in speeds.iter().enumerate() {
            let (th, v, w) = match &theta {
                Some((th, w)) => {
                    let back = speed >= STOP_SPEED && (th[k] - dy[k].atan2(dx[k])).cos() < 0.0;
                    (wrap_angle(th[k]), if back { -speed } else { speed }, w[k])
                }
                None if k < first => (rest_start, d * speed, 0.0),
                None if k > last => (rest_end, d * speed, 0.0),
                // Some speed is not finite: the check below reports the overflow (the stop test
                // would look past the ends, since `first..=last` is then every sample).
                None if overflow => feedforward(dx[k], dy[k], ddx[k], ddy[k], d),
                None => {
                    // A stop lasts: two slow samples in a row. One alone between moving ones is
                    // the noise of a log that moves on (its heading is as noisy as its
                    // neighbours'), unless it is slower than any heading can come from.
                    // (`first < k < last` here: both neighbours exist.)
                    let stopped = speed < slow && (speeds[k - 1] < slow || speeds[k + 1] < slow);
                    if stopped || speed < STOP_SPEED {
                        return Err(WmrError::StopWithoutHeading { t: tgrid[k], speed });
                    }
                    feedforward(dx[k], dy[k], ddx[k], ddy[k], d)
                }
            };
            r.push(tgrid[k], x[k], y[k], th, v, w);
        }
        if theta.is_some() {
            r.direction = if r.v.iter().any(|&v| v < 0.0) {
                -1.0
            } else {
                1.0
            };
        }
        r.check_finite("t, x and y (their derivatives overflow)")?;
        Ok(r)
    }

    /// A reference from explicit arrays: poses and the feedforward `(v_r, w_r)` at every sample, as a
    /// planner would give them. `θ` is wrapped; nothing is derived.
    pub fn from_arrays(
        t: &[f64],
        x: &[f64],
        y: &[f64],
        theta: &[f64],
        v: &[f64],
        w: &[f64],
    ) -> Result<Self> {
        let ts = Self::uniform_step(t, 2)?;
        Self::check_same_len(
            t,
            &[("x", x), ("y", y), ("theta", theta), ("v", v), ("w", w)],
        )?;
        let d = if v.iter().any(|&v| v < 0.0) {
            -1.0
        } else {
            1.0
        };
        let mut r = Self::empty(ts, d, Shape::Samples, t.len());
        for k in 0..t.len() {
            // Re-wrapping an angle already in range could move its last bit.
            let th = if theta[k] > -PI && theta[k] <= PI {
                theta[k]
            } else {
                wrap_angle(theta[k])
            };
            r.push(t[k], x[k], y[k], th, v[k], w[k]);
        }
        Ok(r)
    }
}

/// How [`Reference::from_log`] reads a log: the output step `ts` (None: the log's own, which must
/// then be uniform) and the half-width `smooth` [s] of the local regression (0: none).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LogOptions {
    pub ts: Option<f64>,
    pub smooth: f64,
}

/// How many median steps a log's step may span before [`largest_gap`] names it.
pub const GAP_STEPS: f64 = 5.0;

/// The widest step of a log's times `t` (strictly increasing) where it exceeds both
/// [`GAP_STEPS`] median steps and the regression's half-width `smooth`: `(k, t[k + 1] − t[k],
/// the median step)`, or None. [`Reference::from_log`] bridges such a gap with one cubic fit (its window widens to
/// reach the samples beyond), which need not be the path driven there: dropped messages, a
/// paused recorder.
pub fn largest_gap(t: &[f64], smooth: f64) -> Option<(usize, f64, f64)> {
    if t.len() < 3 {
        return None;
    }
    let steps: Vec<f64> = t.windows(2).map(|p| p[1] - p[0]).collect();
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let (k, gap) = steps
        .iter()
        .copied()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    (gap > GAP_STEPS * median && gap > smooth).then_some((k, gap, median))
}

/// At least `min_len` finite, strictly increasing times; the error names the first bad index.
fn check_times(t: &[f64], min_len: usize) -> Result<()> {
    if t.len() < min_len {
        return Err(invalid(
            "t",
            format!("needs at least {min_len} samples, got {}", t.len()),
        ));
    }
    all_finite("t", t)?;
    for k in 1..t.len() {
        if t[k] == t[k - 1] {
            return Err(invalid(
                "t",
                format!(
                    "must be strictly increasing: index {k} repeats the timestamp {} of index {}",
                    t[k],
                    k - 1
                ),
            ));
        }
        if t[k] < t[k - 1] {
            return Err(invalid(
                "t",
                format!(
                    "must be strictly increasing: index {k} ({}) is before index {} ({})",
                    t[k],
                    k - 1,
                    t[k - 1]
                ),
            ));
        }
    }
    Ok(())
}

/// The first step off the mean `ts` by more than `1e-6·ts` and the timestamps' own rounding.
/// The mean step `ts`, or the shortest decimal (at most 12 digits) within the mean's own
/// rounding error: `t_k = k·0.02` in binary has the mean step 0.019999999999999997, and the
/// step that was meant, and that the user reads back, is 0.02.
fn decimal_step(ts: f64, t: &[f64], n: usize) -> f64 {
    let big = t.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let tol = 4.0 * f64::EPSILON * ts.max(big / n as f64);
    (0..12)
        .filter_map(|digits| format!("{ts:.digits$e}").parse::<f64>().ok())
        .find(|c| (c - ts).abs() <= tol)
        .unwrap_or(ts)
}

fn first_uneven_step(t: &[f64], ts: f64) -> Option<usize> {
    let big = t.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let tol = (1e-6 * ts).max(4.0 * f64::EPSILON * big);
    (0..t.len() - 1).find(|&k| ((t[k + 1] - t[k]) - ts).abs() > tol)
}

/// Local cubic regression (see [`Reference::from_log`]) of each column at the times `grid`:
/// per column, the value and the first and second derivatives.
fn local_cubic(
    tau: &[f64],
    cols: &[&[f64]],
    grid: &[f64],
    smooth: f64,
) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let n = tau.len();
    let mut out: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = cols
        .iter()
        .map(|_| {
            (
                Vec::with_capacity(grid.len()),
                Vec::with_capacity(grid.len()),
                Vec::with_capacity(grid.len()),
            )
        })
        .collect();
    for &g in grid {
        // Distance to the 6th nearest sample, by merging outward from g's insertion point.
        let p = tau.partition_point(|&s| s < g);
        let (mut l, mut r) = (p, p);
        let mut d6 = 0.0f64;
        for _ in 0..6.min(n) {
            let dl = if l > 0 { g - tau[l - 1] } else { f64::INFINITY };
            let dr = if r < n { tau[r] - g } else { f64::INFINITY };
            if dl <= dr {
                d6 = dl;
                l -= 1;
            } else {
                d6 = dr;
                r += 1;
            }
        }
        let h = smooth.max(1.5 * d6);
        let lo = tau.partition_point(|&s| s <= g - h);
        let hi = tau.partition_point(|&s| s < g + h);
        // Normal equations of the weighted fit in z = (t - g)/h.
        let mut a = [[0.0f64; 4]; 4];
        let mut b = vec![[0.0f64; 4]; cols.len()];
        for j in lo..hi {
            let z = (tau[j] - g) / h;
            let q = 1.0 - (z.abs()).powi(3);
            if q <= 0.0 {
                continue;
            }
            let w = q * q * q;
            let phi = [1.0, z, z * z, z * z * z];
            for r in 0..4 {
                for c in 0..4 {
                    a[r][c] += w * phi[r] * phi[c];
                }
                for (bc, col) in b.iter_mut().zip(cols) {
                    bc[r] += w * phi[r] * col[j];
                }
            }
        }
        for (o, bc) in out.iter_mut().zip(&b) {
            let c = solve4(a, *bc);
            o.0.push(c[0]);
            o.1.push(c[1] / h);
            o.2.push(2.0 * c[2] / (h * h));
        }
    }
    out
}

/// `A c = b` for a 4×4 system by Gaussian elimination with partial pivoting.
fn solve4(mut a: [[f64; 4]; 4], mut b: [f64; 4]) -> [f64; 4] {
    for col in 0..4 {
        let piv = (col..4)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap_or(col);
        a.swap(col, piv);
        b.swap(col, piv);
        let pivot_row = a[col];
        for r in col + 1..4 {
            let f = a[r][col] / pivot_row[col];
            for (x, p) in a[r].iter_mut().zip(pivot_row).skip(col) {
                *x -= f * p;
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0; 4];
    for r in (0..4).rev() {
        let mut s = b[r];
        for c in r + 1..4 {
            s -= a[r][c] * x[c];
        }
        x[r] = s / a[r][r];
    }
    x
}

/// `numpy.gradient(a, h, edge_order=2)`.
pub fn gradient(a: &[f64], h: f64) -> Vec<f64> {
    let n = a.len();
    debug_assert!(n >= 3);
    let mut g = vec![0.0; n];
    for k in 1..n - 1 {
        g[k] = (a[k + 1] - a[k - 1]) / (2.0 * h);
    }
    g[0] = (-3.0 * a[0] + 4.0 * a[1] - a[2]) / (2.0 * h);
    g[n - 1] = (3.0 * a[n - 1] - 4.0 * a[n - 2] + a[n - 3]) / (2.0 * h);
    g
}

/// `numpy.unwrap`: removes jumps larger than π between neighbours.
pub fn unwrap(a: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(a.len());
    let mut offset = 0.0;
    for (k, &x) in a.iter().enumerate() {
        if k > 0 {
            let d = x - a[k - 1];
            let dd = (d + PI).rem_euclid(TAU) - PI;
            let dd = if dd == -PI && d > 0.0 { PI } else { dd };
            offset += dd - d;
        }
        out.push(x + offset);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_decimal_step_reads_back_as_written() {
        let steps = |ts: f64, t0: f64, n: usize| -> f64 {
            let t: Vec<f64> = (0..=n).map(|k| t0 + k as f64 * ts).collect();
            Reference::uniform_step(&t, 2).expect("uniform")
        };
        // The mean of 209 steps of 0.02 is 0.019999999999999997 in binary.
        let t: Vec<f64> = (0..=209).map(|k| k as f64 * 0.02).collect();
        assert_ne!((t[209] - t[0]) / 209.0, 0.02);
        assert_eq!(steps(0.02, 0.0, 209), 0.02);
        assert_eq!(steps(0.033, 0.0, 909), 0.033);
        assert_eq!(steps(0.005, 12.5, 4000), 0.005);
        // Epoch stamps: the mean is known only to ~1e-7 s there; it rounds to the decimal.
        assert_eq!(steps(0.02, 1.7e9, 500), 0.02);
        // A step that is no short decimal keeps its mean.
        let third = steps(1.0 / 3.0, 0.0, 30);
        assert!(
            (third - 1.0 / 3.0).abs() < 1e-15 && third != 0.333333333333,
            "{third}"
        );
    }

    #[test]
    fn largest_gap_names_a_dropped_stretch_only() {
        let mut t: Vec<f64> = (0..100).map(|k| k as f64 * 0.02).collect();
        // Jitter of half a step and a smoothing window wider than any step: no gap.
        t[40] += 0.01;
        assert_eq!(largest_gap(&t, 0.2), None);
        assert_eq!(largest_gap(&t, 0.0), None);
        // One second of samples dropped after index 49.
        t.drain(50..100).count();
        t.extend((100..150).map(|k| k as f64 * 0.02));
        let (k, gap, median) = largest_gap(&t, 0.2).expect("the gap");
        assert_eq!(k, 49);
        assert!((median - 0.02).abs() < 1e-12, "{median}");
        assert!((gap - 1.02).abs() < 1e-12, "{gap}");
        // A window wider than the gap bridges it as it bridges any step.
        assert_eq!(largest_gap(&t, 1.5), None);
    }

    fn circle_log(n: usize, dt: f64, t0: f64, jitter: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..n)
            .map(|k| {
                t0 + k as f64 * dt
                    + if k > 0 {
                        jitter * ((k * 7919) % 13) as f64 / 13.0
                    } else {
                        0.0
                    }
            })
            .collect();
        let x = t.iter().map(|&s| ((s - t0) * 0.5).cos()).collect();
        let y = t.iter().map(|&s| ((s - t0) * 0.5).sin()).collect();
        (t, x, y)
    }

    #[test]
    fn an_overflow_from_rest_is_an_error_not_a_panic() {
        // Found by the fuzz (tests/test_bad_input.py): a log at rest whose last y overflows its
        // derivatives took every sample as moving, and the stop test then looked before the
        // first (index usize::MAX).
        let (t, x, y) = ([0.0, 1.0, 2.0, 3.0], [0.0; 4], [0.0, 0.0, 0.0, 1e308]);
        for smooth in [0.0, 0.2] {
            let opts = LogOptions { ts: None, smooth };
            let e = Reference::from_log(&t, &x, &y, None, 1, opts).unwrap_err();
            assert!(e.to_string().contains("overflow"), "{e}");
        }
    }

    #[test]
    fn epoch_stamps_are_uniform_and_start_at_zero() {
        let (t, x, y) = circle_log(200, 0.02, 1.7e9, 0.0);
        let r = Reference::from_samples(&t, &x, &y, None, 1).unwrap();
        assert_eq!(r.t[0], 0.0);
        assert!((r.ts - 0.02).abs() < 1e-6);
        assert!(r.w[1..199].iter().all(|w| (w - 0.5).abs() < 1e-3));
    }

    #[test]
    fn jittered_logs_need_ts_and_are_resampled() {
        let (t, x, y) = circle_log(300, 0.02, 5.0, 0.004);
        let e = Reference::from_samples(&t, &x, &y, None, 1).unwrap_err();
        assert!(e.to_string().contains("ts="), "{e}");
        let opts = LogOptions {
            ts: Some(0.02),
            smooth: 0.0,
        };
        let r = Reference::from_log(&t, &x, &y, None, 1, opts).unwrap();
        assert_eq!(r.ts, 0.02);
        for k in 0..r.t.len() {
            assert!((r.x[k] - (r.t[k] * 0.5).cos()).abs() < 1e-6);
            assert!(
                (r.v[k] - 0.5).abs() < 1e-4 && (r.w[k] - 0.5).abs() < 1e-3,
                "{k}"
            );
        }
    }

    #[test]
    fn bad_timestamps_name_the_first_bad_index() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let e = Reference::from_samples(&[0.0, 0.1, 0.1, 0.2], &x, &x, None, 1).unwrap_err();
        assert!(e.to_string().contains("index 2 repeats"), "{e}");
        let e = Reference::from_samples(&[0.0, 0.1, 0.05, 0.2], &x, &x, None, 1).unwrap_err();
        assert!(e.to_string().contains("index 2 (0.05) is before"), "{e}");
    }

    #[test]
    fn theta_against_the_motion_drives_backwards() {
        let t: Vec<f64> = (0..11).map(|k| k as f64 * 0.1).collect();
        let x: Vec<f64> = t.iter().map(|s| -0.4 * s).collect();
        let y = vec![0.0; 11];
        let th = vec![0.0; 11];
        let r = Reference::from_samples(&t, &x, &y, Some(&th), 1).unwrap();
        assert!(r.v.iter().all(|v| (v + 0.4).abs() < 1e-12));
        assert_eq!(r.direction, -1.0);
    }

    /// 1.5 rad of a unit circle from rest to rest in 5 s (`s = 1.5 (3u² − 2u³)`, top speed and
    /// turn rate 0.45), after and before `pad` samples standing still, at 50 Hz; positions
    /// rounded to `q` m as a CSV log prints them.
    fn rest_to_rest_log(pad: usize, q: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (ts, moving) = (0.02, 251);
        let n = moving + 2 * pad;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * ts).collect();
        let arc = |k: usize| {
            let u = (k.saturating_sub(pad) as f64 * ts / 5.0).min(1.0);
            1.5 * (3.0 * u * u - 2.0 * u * u * u)
        };
        let round = |v: f64| if q > 0.0 { (v / q).round() * q } else { v };
        let x = (0..n).map(|k| round(arc(k).sin())).collect();
        let y = (0..n).map(|k| round(1.0 - arc(k).cos())).collect();
        (t, x, y)
    }

    #[test]
    fn a_log_without_headings_holds_its_heading_where_it_starts_and_ends_at_rest() {
        let smoothed = LogOptions {
            ts: None,
            smooth: 0.2,
        };
        for (pad, q) in [(0, 1e-9), (25, 0.0), (25, 1e-9)] {
            let (t, x, y) = rest_to_rest_log(pad, q);
            for opts in [LogOptions::default(), smoothed] {
                let r = Reference::from_log(&t, &x, &y, None, 1, opts).unwrap();
                let top = r.v.iter().fold(0.0_f64, |m, &v| m.max(v));
                let first = r.v.iter().position(|&v| v >= REST_FRACTION * top).unwrap();
                let last = r.v.iter().rposition(|&v| v >= REST_FRACTION * top).unwrap();
                assert!(first > 0 && last < r.v.len() - 1, "{pad} {q} {opts:?}");
                for k in (0..first).chain(last + 1..r.v.len()) {
                    assert_eq!(r.w[k], 0.0);
                    let held = if k < first {
                        r.theta[first]
                    } else {
                        r.theta[last]
                    };
                    assert_eq!(r.theta[k], held);
                }
                // The true turn rate peaks at 0.45 rad/s; the path starts along 0 and ends
                // along 1.5 rad.
                let peak = r.w.iter().fold(0.0_f64, |m, &w| m.max(w.abs()));
                assert!(peak < 0.5, "{pad} {q} {opts:?}: |w_r| reaches {peak}");
                assert!(r.theta[0].abs() < 0.02, "{}", r.theta[0]);
                assert!((r.theta[r.v.len() - 1] - 1.5).abs() < 0.02);
            }
        }
    }

    #[test]
    fn a_stop_between_moving_samples_or_no_motion_at_all_still_needs_a_heading() {
        let t: Vec<f64> = (0..7).map(|k| k as f64 * 0.1).collect();
        let x = [0.0, 0.1, 0.2, 0.2, 0.2, 0.3, 0.4];
        let e = Reference::from_samples(&t, &x, &[0.0; 7], None, 1).unwrap_err();
        assert!(matches!(e, WmrError::StopWithoutHeading { .. }), "{e}");
        let e = Reference::from_samples(&t, &[0.3; 7], &[0.0; 7], None, 1).unwrap_err();
        assert!(matches!(e, WmrError::StopWithoutHeading { .. }), "{e}");
    }

    #[test]
    fn a_printed_log_that_stops_between_moving_samples_needs_a_heading() {
        // Along x, then along y with a rest between, printed to 0.1 mm by a sensor whose last
        // digit flickers: at the stop the speed is that noise, not 0, and its direction is no
        // heading.
        let (t, x, y) = rest_to_rest_log(25, 1e-4);
        let n = x.len();
        let flicker = |k: usize| 1e-4 * ((k * 7919 % 3) as f64 - 1.0);
        let leg = |k: usize| if k < n { (k, 0) } else { (n - 1, k - n) };
        let tt: Vec<f64> = (0..2 * n).map(|k| k as f64 * 0.02).collect();
        let xx: Vec<f64> = (0..2 * n).map(|k| x[leg(k).0] + flicker(k)).collect();
        let yy: Vec<f64> = (0..2 * n).map(|k| y[leg(k).1] + flicker(k + 1)).collect();
        for opts in [
            LogOptions::default(),
            LogOptions {
                ts: None,
                smooth: 0.2,
            },
        ] {
            let e = Reference::from_log(&tt, &xx, &yy, None, 1, opts).unwrap_err();
            assert!(matches!(e, WmrError::StopWithoutHeading { .. }), "{e}");
        }
        // Each leg alone starts and ends at rest: no error.
        assert!(Reference::from_log(&t, &x, &y, None, 1, LogOptions::default()).is_ok());
    }

    #[test]
    fn one_slow_sample_of_a_moving_log_is_its_noise_not_a_stop() {
        // Along x at 0.5 m/s, 50 Hz; one position jolted back so that the central difference at
        // the sample before it nearly vanishes while its neighbours move (a noisy log's dip):
        // not a stop. Jolted back exactly, that sample gives no direction at all: a stop.
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.02).collect();
        let y = vec![0.0; t.len()];
        let jolted = |back: f64| {
            let mut x: Vec<f64> = t.iter().map(|&t| 0.5 * t).collect();
            x[101] -= back;
            x
        };
        let dip = jolted(0.02 - 1e-4);
        let r = Reference::from_log(&t, &dip, &y, None, 1, LogOptions::default()).unwrap();
        let k = r.t.iter().position(|&s| (s - 2.0).abs() < 1e-9).unwrap();
        assert!(
            r.v[k] < 0.01 && r.v[k - 1] > 0.4 && r.v[k + 1] > 0.4,
            "{:?}",
            &r.v[k - 1..=k + 1]
        );
        let still = jolted(0.02);
        let e = Reference::from_log(&t, &still, &y, None, 1, LogOptions::default()).unwrap_err();
        assert!(matches!(e, WmrError::StopWithoutHeading { .. }), "{e}");
    }
}
