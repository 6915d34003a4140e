//! Frozen-time poles of the closed loop along a reference and the paper's own `k11` rule
//! (eqs. 15–17), for one gain row or for lanes of rows.

use super::eigen::{charpoly9, depressed, sorted, trig_root, Roots, Tracker};
use super::gains::step_gains;
use super::lanes::{gain_at_zero_lanes, gain_lanes, GainLanes, ROWS};
use super::{check, C64};
use crate::control::{Gains, Law};
use crate::error::Result;
use crate::reference::Reference;

/// Frozen poles of the exact closed loop at one sample, from a tracker.
pub(super) fn tracked_poles(tracker: &mut Tracker<1>, g: &Gains, v: f64, w: f64) -> [C64; 3] {
    tracked_poles_lanes(tracker, &g.map(|x| [x]), v, w).get(0)
}

/// [`tracked_poles`] of `L` gain rows (each the law's gain at zero) at one sample.
#[inline(always)]
pub(super) fn tracked_poles_lanes<const L: usize>(
    tracker: &mut Tracker<L>,
    g: &GainLanes<L>,
    v: f64,
    w: f64,
) -> Roots<L> {
    let (mut a, mut b, mut c) = ([0.0; L], [0.0; L], [0.0; L]);
    for l in 0..L {
        // closed_loop's entries, row-major.
        let m = [
            -g[0][l],
            w - g[1][l],
            -g[2][l],
            -w,
            0.0,
            v,
            -g[3][l],
            -g[4][l],
            -g[5][l],
        ];
        (a[l], b[l], c[l]) = charpoly9(m);
    }
    tracker.roots(&a, &b, &c)
}

pub(super) fn max_re(z: &[C64; 3]) -> f64 {
    z[0].re.max(z[1].re).max(z[2].re)
}

/// Frozen-time eigenvalues of `A_cl` along a reference.
#[derive(Clone, Debug, PartialEq)]
pub struct FrozenPoles {
    /// Per sample `k = 0..N`, sorted as [`eigenvalues3`](super::eigenvalues3).
    pub poles: Vec<[C64; 3]>,
    /// The largest real part over all samples, and the first sample where it occurs.
    pub worst_real: f64,
    pub worst_index: usize,
}

/// Eigenvalues of `A_cl(t_k)` with the law's gain at zero error (`K` itself for the linear law).
pub fn frozen_poles(reference: &Reference, law: &Law, k: &Gains) -> Result<FrozenPoles> {
    check(law, k)?;
    let steps = step_gains(law, reference)?;
    let mut tracker = Tracker::default();
    let poles: Vec<[C64; 3]> = (0..reference.t.len())
        .map(|i| {
            let (v, w) = (reference.v[i], reference.w[i]);
            let g = law.gain_at_zero(sample_gain(steps.as_deref(), i).unwrap_or(k), v, w);
            sorted(tracked_poles(&mut tracker, &g, v, w))
        })
        .collect();
    let (worst_index, worst_real) =
        poles
            .iter()
            .map(|p| p[0].re)
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |best, (i, x)| {
                if x > best.1 {
                    (i, x)
                } else {
                    best
                }
            });
    Ok(FrozenPoles {
        poles,
        worst_real,
        worst_index,
    })
}

/// The paper's time-varying part `t = σ2 + σ3/σ2` (eqs. 16–17) at one sample, from Cardano's
/// formula on its printed matrix (eq. 15, sign slip included) with its assumption `k23 = 0`.
///
/// With `λ = y + tr/3` and `y³ + p y + q = 0`: `σ3 = −p/3`, `σ2 = ∛(−q/2 + √(q²/4 + p³/27))`, the
/// real cube root when the radicand is real. When it is not (three real roots) `σ2` is the
/// principal complex root, as MATLAB gives it, and `t = 2 Re σ2` is still real; the paper's
/// "σ1 is the imaginary part" is then false, which is one way its rule fails. Where `σ2 = 0`
/// (only when `p = 0`) the formula reads 0/0 and `t` is its limit, the real root `∛(−q)`.
pub fn paper_t(k: &Gains, v_r: f64, w_r: f64) -> f64 {
    paper_t_with(&mut Tracker::default(), k, v_r, w_r)
}

/// [`paper_t`] with tracked roots. With three real roots MATLAB's principal `σ2` gives
/// `t = 2√(−p/3) cos(acos(−q/2 / √(−p³/27))/3)`, the largest root of the depressed cubic; with one,
/// Cardano's real root. Either is read off the tracked roots; only a disagreement between the
/// discriminant and the roots (a near-double root) falls back to the formula itself.
pub(super) fn paper_t_with(tracker: &mut Tracker<1>, k: &Gains, v_r: f64, w_r: f64) -> f64 {
    paper_t_lanes(tracker, &k.map(|x| [x]), v_r, w_r)[0]
}

/// [`paper_t_with`] of `L` gain rows at one sample.
#[inline(always)]
pub(super) fn paper_t_lanes<const L: usize>(
    tracker: &mut Tracker<L>,
    g: &GainLanes<L>,
    v_r: f64,
    w_r: f64,
) -> [f64; L] {
    let (mut a, mut b, mut c) = ([0.0; L], [0.0; L], [0.0; L]);
    let (mut p, mut q, mut shift, mut disc) = ([0.0; L], [0.0; L], [0.0; L], [0.0; L]);
    for l in 0..L {
        // paper_matrix's entries, row-major, with k23 = 0.
        let m = [
            -g[0][l],
            w_r - g[1][l],
            -g[2][l],
            -w_r,
            0.0,
            v_r,
            g[3][l],
            g[4][l],
            0.0,
        ];
        (a[l], b[l], c[l]) = charpoly9(m);
        (p[l], q[l]) = depressed(a[l], b[l], c[l]);
        // nalgebra's trace.
        shift[l] = (0.0 + m[0] + m[4] + m[8]) / 3.0;
        disc[l] = 0.25 * q[l] * q[l] + p[l] * p[l] * p[l] / 27.0;
    }
    let z = tracker.roots(&a, &b, &c);
    std::array::from_fn(|l| {
        let (p, q, shift, disc) = (p[l], q[l], shift[l], disc[l]);
        let [r, z1, z2] = z.get(l);
        let pair_is_complex = z1.im != 0.0;
        if disc < 0.0 {
            if pair_is_complex {
                trig_root(p, q)
            } else {
                r.re.max(z1.re).max(z2.re) - shift
            }
        } else if pair_is_complex {
            r.re - shift
        } else {
            let s2 = (-0.5 * q + disc.sqrt()).cbrt();
            if s2 == 0.0 {
                (-q).cbrt()
            } else {
                s2 - p / (3.0 * s2)
            }
        }
    })
}

/// The paper's rule (its second eq. 15) at one sample: `k11 > 3t` if `t > 0`, `k11 > −3t/2` if
/// `t < 0` (and `k11 > 0` at `t = 0`, where both read so). Returns `(t, bound, k11 > bound)`.
pub fn paper_rule(k: &Gains, v_r: f64, w_r: f64) -> (f64, f64, bool) {
    paper_rule_with(&mut Tracker::default(), k, v_r, w_r)
}

pub(super) fn paper_rule_with(
    tracker: &mut Tracker<1>,
    k: &Gains,
    v_r: f64,
    w_r: f64,
) -> (f64, f64, bool) {
    let t = paper_t_with(tracker, k, v_r, w_r);
    let bound = paper_bound(t);
    (t, bound, k[0] > bound)
}

pub(super) fn paper_bound(t: f64) -> f64 {
    if t > 0.0 {
        3.0 * t
    } else {
        -1.5 * t
    }
}

/// Per lane, the largest real part of the frozen poles over all samples and the paper's verdict
/// (its rule at every sample), each lane as [`frozen_poles`] and [`paper_criterion`] give them.
#[inline(always)]
pub(super) fn frozen_lanes<const L: usize>(
    reference: &Reference,
    law: &Law,
    steps: Option<&[Gains]>,
    k: &[Gains; L],
) -> ([f64; L], [bool; L]) {
    let mut frozen = [f64::NEG_INFINITY; L];
    let mut paper_ok = [true; L];
    let (mut exact, mut paper) = (Tracker::<L>::default(), Tracker::<L>::default());
    let rows = gain_lanes(law, k);
    for (i, (&v, &w)) in reference.v.iter().zip(&reference.w).enumerate() {
        let g = gain_at_zero_lanes(law, k, &rows, sample_gain(steps, i), v, w);
        let z = tracked_poles_lanes(&mut exact, &g, v, w);
        for (l, f) in frozen.iter_mut().enumerate() {
            *f = f.max(z.max_re(l));
        }
        // A lane's verdict is settled at the first sample that fails; the rule is no longer
        // needed once every lane's is.
        if paper_ok.iter().any(|&ok| ok) {
            let t = paper_t_lanes(&mut paper, &g, v, w);
            for l in 0..L {
                paper_ok[l] = paper_ok[l] && g[0][l] > paper_bound(t[l]);
            }
        }
    }
    (frozen, paper_ok)
}

/// The paper's rule along a reference, beside the exact frozen-time answer.
#[derive(Clone, Debug, PartialEq)]
pub struct PaperCriterion {
    /// Per sample: the paper's `t`, its bound on `k11`, and whether `k11` exceeds it.
    pub t: Vec<f64>,
    pub bound: Vec<f64>,
    pub ok: Vec<bool>,
    /// Per sample: whether every exact frozen pole (correct signs, actual `k23`) has real part < 0.
    pub frozen_ok: Vec<bool>,
}

impl PaperCriterion {
    /// The paper's verdict: its rule holds at every sample.
    pub fn holds(&self) -> bool {
        self.ok.iter().all(|&b| b)
    }
}

/// [`paper_rule`] at every sample, with the law's gain at zero error.
pub fn paper_criterion(reference: &Reference, law: &Law, k: &Gains) -> Result<PaperCriterion> {
    check(law, k)?;
    let n = reference.t.len();
    let mut out = PaperCriterion {
        t: Vec::with_capacity(n),
        bound: Vec::with_capacity(n),
        ok: Vec::with_capacity(n),
        frozen_ok: Vec::with_capacity(n),
    };
    let steps = step_gains(law, reference)?;
    let (mut exact, mut paper) = (Tracker::default(), Tracker::default());
    for i in 0..n {
        let (v, w) = (reference.v[i], reference.w[i]);
        let g = law.gain_at_zero(sample_gain(steps.as_deref(), i).unwrap_or(k), v, w);
        let (t, bound, ok) = paper_rule_with(&mut paper, &g, v, w);
        out.t.push(t);
        out.bound.push(bound);
        out.ok.push(ok);
        out.frozen_ok
            .push(max_re(&tracked_poles(&mut exact, &g, v, w)) < 0.0);
    }
    Ok(out)
}

dispatch!(pub(super) frozen_kernel, avx512: true, (
    reference: &Reference,
    law: &Law,
    steps: Option<&[Gains]>,
    k: &[Gains; ROWS]
) -> ([f64; ROWS], [bool; ROWS]) = frozen_lanes(reference, law, steps, k));

/// A stepwise law's gain at sample `i` (`0..=N`; the final sample keeps the last step's).
fn sample_gain(steps: Option<&[Gains]>, i: usize) -> Option<&Gains> {
    steps.map(|s| &s[i.min(s.len() - 1)])
}
