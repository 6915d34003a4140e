//! Linear analysis of the error model (SPEC §5, paper eqs. 10–17): the linearisation and its
//! controllability, frozen-time poles of the closed loop, the paper's own `k11` rule, and the two
//! exact linear verdicts: the sampled loop of SPEC §7 (product of per-step Jacobians) and, for a
//! periodic reference, the Floquet multipliers of the continuous loop.

use crate::control::{Gains, Law};
use crate::engine::with_threads;
use crate::error::{all_finite, invalid, Result};
use crate::math::{sinc, sinc_prime};
use crate::reference::Reference;
use crate::rollout::Config;
use nalgebra::{Complex, Matrix2, Matrix3, Matrix3x2, Matrix3x6, Vector2, Vector3};
use rayon::prelude::*;

pub type C64 = Complex<f64>;

/// Default relative tolerance of [`controllability_rank`]: a singular value counts when it exceeds
/// `RANK_RTOL · σ_max`, NumPy's `matrix_rank` default `max(3, 6)·ε` for a 3×6 matrix.
pub const RANK_RTOL: f64 = 6.0 * f64::EPSILON;

/// Magnus steps per period of [`linear_map`] and the default of [`floquet_multipliers`]. The
/// exact matrix exponential keeps each step stable for any gain; the error grows with `h·|A_cl|`.
/// On the book's figure-eight (P = 30 s, h = 0.05 s) the largest multiplier is within a relative
/// 3e-11 of a tight `solve_ivp` for gains of order 1 (the book's; 300 steps: 2e-9), 6e-9 for
/// k11 = 10, k23 = 20, and 1e-6 for k11 = 60, k23 = 90: ample for a stability map.
pub const FLOQUET_STEPS: usize = 600;

/// `A` and `B` of the linearised error model (SPEC §5, paper eq. 10).
pub fn linearize(v_r: f64, w_r: f64) -> (Matrix3<f64>, Matrix3x2<f64>) {
    (
        Matrix3::new(0.0, w_r, 0.0, -w_r, 0.0, v_r, 0.0, 0.0, 0.0),
        Matrix3x2::new(-1.0, 0.0, 0.0, 0.0, 0.0, -1.0),
    )
}

/// `[B, AB, A²B]` (paper eq. 11).
pub fn controllability_matrix(v_r: f64, w_r: f64) -> Matrix3x6<f64> {
    let (a, b) = linearize(v_r, w_r);
    let ab = a * b;
    let aab = a * ab;
    let mut c = Matrix3x6::zeros();
    c.fixed_columns_mut::<2>(0).copy_from(&b);
    c.fixed_columns_mut::<2>(2).copy_from(&ab);
    c.fixed_columns_mut::<2>(4).copy_from(&aab);
    c
}

/// Rank of [`controllability_matrix`] by SVD: the number of singular values above `rtol · σ_max`.
pub fn controllability_rank(v_r: f64, w_r: f64, rtol: f64) -> usize {
    let s = controllability_matrix(v_r, w_r).singular_values();
    let cut = rtol * s.max();
    s.iter().filter(|&&x| x > cut).count()
}

/// `A_cl = A + B K = [[−k11, w_r − k12, −k13], [−w_r, 0, v_r], [−k21, −k22, −k23]]`.
///
/// The paper's eq. 15 prints the last row as `+k21 +k22 +k23`: a sign slip, since `B`'s second
/// column is `(0, 0, −1)` (eq. 10); its eq. 16 inherits it. [`paper_matrix`] keeps the slip.
#[inline]
pub fn closed_loop(k: &Gains, v_r: f64, w_r: f64) -> Matrix3<f64> {
    Matrix3::new(
        -k[0],
        w_r - k[1],
        -k[2],
        -w_r,
        0.0,
        v_r,
        -k[3],
        -k[4],
        -k[5],
    )
}

/// The closed loop as the paper's eq. 15 prints it, last row `+k21 +k22 +k23`.
pub fn paper_matrix(k: &Gains, v_r: f64, w_r: f64) -> Matrix3<f64> {
    Matrix3::new(-k[0], w_r - k[1], -k[2], -w_r, 0.0, v_r, k[3], k[4], k[5])
}

/// `(a, b, c)` of the characteristic polynomial `λ³ + aλ² + bλ + c` of a 3×3 matrix.
fn charpoly(m: &Matrix3<f64>) -> (f64, f64, f64) {
    charpoly9(std::array::from_fn(|i| m[(i / 3, i % 3)]))
}

/// [`charpoly`] from the row-major entries: nalgebra's `trace` and 3×3 `determinant`, operation
/// for operation, so that either gives the same bits.
#[inline(always)]
fn charpoly9(m: [f64; 9]) -> (f64, f64, f64) {
    let [m00, m01, m02, m10, m11, m12, m20, m21, m22] = m;
    let minors = m00 * m11 - m01 * m10 + m00 * m22 - m02 * m20 + m11 * m22 - m12 * m21;
    let trace = 0.0 + m00 + m11 + m22;
    let det = m00 * (m11 * m22 - m21 * m12) - m01 * (m10 * m22 - m20 * m12)
        + m02 * (m10 * m21 - m20 * m11);
    (-trace, minors, -det)
}

/// The depressed form `y³ + p y + q` of `λ³ + aλ² + bλ + c` under `λ = y − a/3`: `(p, q)`.
fn depressed(a: f64, b: f64, c: f64) -> (f64, f64) {
    let a3 = a / 3.0;
    (b - a * a3, (2.0 * a3 * a3 - b) * a3 + c)
}

/// `λ³ + aλ² + bλ + c` at `r`.
#[inline]
fn cubic_at(r: f64, a: f64, b: f64, c: f64) -> f64 {
    ((r + a) * r + b) * r + c
}

/// One real root of `λ³ + aλ² + bλ + c` in closed form: Cardano's formula (its cancellation-free
/// branch) with one real root, the trigonometric form (the largest root) with three.
fn closed_form_root(a: f64, b: f64, c: f64) -> f64 {
    let (p, q) = depressed(a, b, c);
    let (hq, p3) = (0.5 * q, p / 3.0);
    let disc = hq * hq + p3 * p3 * p3;
    let y = if disc > 0.0 {
        let u = -(hq + disc.sqrt().copysign(hq)).cbrt();
        if u == 0.0 {
            0.0
        } else {
            u - p3 / u
        }
    } else {
        trig_root(p, q)
    };
    y - a / 3.0
}

/// The largest root `2√(−p/3) cos(acos(·)/3)` of `y³ + p y + q` when all three are real.
fn trig_root(p: f64, q: f64) -> f64 {
    let m = (-p / 3.0).sqrt();
    if m == 0.0 {
        return 0.0;
    }
    let cos3 = (-0.5 * q / (m * m * m)).clamp(-1.0, 1.0);
    2.0 * m * (cos3.acos() / 3.0).cos()
}

/// Newton steps on the cubic from `r` while they reduce the residual; returns the root and
/// whether the residual reached rounding level (Horner's error bound, about `6ε` times the sum
/// of the terms' moduli).
fn newton(r: f64, a: f64, b: f64, c: f64) -> (f64, bool) {
    let ([r], [ok]) = newton_lanes([r], &[a], &[b], &[c]);
    (r, ok)
}

/// [`newton`] on `L` cubics side by side: a lane stops where the scalar loop would break (a zero
/// residual or derivative, or a step that does not reduce the residual) and keeps its value while
/// the others go on, so each lane gives the scalar bits.
#[inline(always)]
fn newton_lanes<const L: usize>(
    mut r: [f64; L],
    a: &[f64; L],
    b: &[f64; L],
    c: &[f64; L],
) -> ([f64; L], [bool; L]) {
    let mut f = [0.0; L];
    for l in 0..L {
        f[l] = cubic_at(r[l], a[l], b[l], c[l]);
    }
    let mut active = [true; L];
    for _ in 0..8 {
        let mut any = false;
        for l in 0..L {
            let df = (3.0 * r[l] + 2.0 * a[l]) * r[l] + b[l];
            let next = r[l] - f[l] / df;
            let f_next = cubic_at(next, a[l], b[l], c[l]);
            // `!(x >= y)`, not `x < y`: a NaN residual is taken, as the scalar loop takes it.
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            let go = active[l] & (f[l] != 0.0) & (df != 0.0) & !(f_next.abs() >= f[l].abs());
            r[l] = if go { next } else { r[l] };
            f[l] = if go { f_next } else { f[l] };
            active[l] = go;
            any |= go;
        }
        if !any {
            break;
        }
    }
    let mut ok = [false; L];
    for l in 0..L {
        let ra = r[l].abs();
        let scale = ((ra + a[l].abs()) * ra + b[l].abs()) * ra + c[l].abs();
        ok[l] = f[l].abs() <= 8.0 * f64::EPSILON * scale;
    }
    (r, ok)
}

/// The other two roots after deflating the real root `r`, the quadratic's constant term taken
/// from whichever of `b` or `c` loses fewer digits; returned after `r`.
fn deflate(r: f64, a: f64, b: f64, c: f64) -> [C64; 3] {
    deflate_lanes(&[r], &[a], &[b], &[c]).get(0)
}

/// [`deflate`] on `L` cubics side by side, without branches (both sides of each choice are
/// computed and one is selected) so that it runs across lanes.
#[inline(always)]
fn deflate_lanes<const L: usize>(
    r: &[f64; L],
    a: &[f64; L],
    b: &[f64; L],
    c: &[f64; L],
) -> Roots<L> {
    let mut z = Roots {
        r: *r,
        re1: [0.0; L],
        im1: [0.0; L],
        re2: [0.0; L],
        im2: [0.0; L],
    };
    for l in 0..L {
        let (r, a, b, c) = (r[l], a[l], b[l], c[l]);
        let sum = -(a + r);
        let (from_c, from_b) = (-c / r, b - r * sum);
        let prod = if r * r * r.abs() > c.abs() {
            from_c
        } else {
            from_b
        };
        let h = 0.5 * sum;
        let d = h * h - prod;
        // √d for a real pair, √(−d) for a complex one (the sign is lost to `copysign` in the
        // first).
        let root = d.abs().sqrt();
        let big = h + root.copysign(h);
        let ratio = prod / big;
        let small = if big == 0.0 { 0.0 } else { ratio };
        let real = d >= 0.0;
        z.re1[l] = if real { big } else { h };
        z.im1[l] = if real { 0.0 } else { root };
        z.re2[l] = if real { small } else { h };
        z.im2[l] = if real { 0.0 } else { -root };
    }
    z
}

/// The three roots of `λ³ + aλ² + bλ + c`: a closed-form real root polished by Newton, then the
/// deflated quadratic. The first root returned is real.
pub fn cubic_roots(a: f64, b: f64, c: f64) -> [C64; 3] {
    deflate(newton(closed_form_root(a, b, c), a, b, c).0, a, b, c)
}

/// The real root [`cubic_roots`] starts from.
fn fresh_root(a: f64, b: f64, c: f64) -> f64 {
    newton(closed_form_root(a, b, c), a, b, c).0
}

/// Roots of `L` sequences of slowly varying cubics (one per reference sample) side by side:
/// Newton from the previous sample's real root, which needs no transcendental function, falling
/// back to [`cubic_roots`] in a lane where it does not converge. A lane's results depend only on
/// its own sequence, never on the other lanes or on threads.
#[derive(Default)]
struct Tracker<const L: usize>(Option<[f64; L]>);

/// The roots of `L` cubics as [`deflate`] gives them, by lane: the real root `r`, then the other
/// two.
struct Roots<const L: usize> {
    r: [f64; L],
    re1: [f64; L],
    im1: [f64; L],
    re2: [f64; L],
    im2: [f64; L],
}

impl<const L: usize> Roots<L> {
    fn get(&self, l: usize) -> [C64; 3] {
        [
            C64::new(self.r[l], 0.0),
            C64::new(self.re1[l], self.im1[l]),
            C64::new(self.re2[l], self.im2[l]),
        ]
    }

    /// [`max_re`] of lane `l`.
    #[inline(always)]
    fn max_re(&self, l: usize) -> f64 {
        self.r[l].max(self.re1[l]).max(self.re2[l])
    }
}

impl<const L: usize> Tracker<L> {
    #[inline(always)]
    fn roots(&mut self, a: &[f64; L], b: &[f64; L], c: &[f64; L]) -> Roots<L> {
        let r = match self.0 {
            Some(r0) => {
                let (mut r, ok) = newton_lanes(r0, a, b, c);
                if !ok.iter().all(|&ok| ok) {
                    for l in 0..L {
                        if !ok[l] {
                            r[l] = fresh_root(a[l], b[l], c[l]);
                        }
                    }
                }
                r
            }
            None => std::array::from_fn(|l| fresh_root(a[l], b[l], c[l])),
        };
        self.0 = Some(r);
        deflate_lanes(&r, a, b, c)
    }
}

/// Sorted by decreasing real part (then decreasing imaginary part).
fn sorted(mut z: [C64; 3]) -> [C64; 3] {
    // `+ 0.0` makes −0 and +0 equal.
    z.sort_by(|x, y| {
        (y.re + 0.0)
            .total_cmp(&(x.re + 0.0))
            .then(y.im.total_cmp(&x.im))
    });
    z
}

/// Eigenvalues of a 3×3 matrix from its characteristic polynomial, sorted as [`sorted`].
pub fn eigenvalues3(m: &Matrix3<f64>) -> [C64; 3] {
    let (a, b, c) = charpoly(m);
    sorted(cubic_roots(a, b, c))
}

/// Frozen poles of the exact closed loop at one sample, from a tracker.
fn tracked_poles(tracker: &mut Tracker<1>, g: &Gains, v: f64, w: f64) -> [C64; 3] {
    tracked_poles_lanes(tracker, &g.map(|x| [x]), v, w).get(0)
}

/// [`tracked_poles`] of `L` gain rows (each the law's gain at zero) at one sample.
#[inline(always)]
fn tracked_poles_lanes<const L: usize>(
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

fn max_re(z: &[C64; 3]) -> f64 {
    z[0].re.max(z[1].re).max(z[2].re)
}

/// Checks a law's constants and a gain row.
fn check(law: &Law, k: &Gains) -> Result<()> {
    Config {
        law: *law,
        ..Config::default()
    }
    .validate()?;
    all_finite("gains", k)
}

/// Frozen-time eigenvalues of `A_cl` along a reference.
#[derive(Clone, Debug, PartialEq)]
pub struct FrozenPoles {
    /// Per sample `k = 0..N`, sorted as [`eigenvalues3`].
    pub poles: Vec<[C64; 3]>,
    /// The largest real part over all samples, and the first sample where it occurs.
    pub worst_real: f64,
    pub worst_index: usize,
}

/// Eigenvalues of `A_cl(t_k)` with the law's gain at zero error (`K` itself for the linear law).
pub fn frozen_poles(reference: &Reference, law: &Law, k: &Gains) -> Result<FrozenPoles> {
    check(law, k)?;
    let mut tracker = Tracker::default();
    let poles: Vec<[C64; 3]> = (0..reference.t.len())
        .map(|i| {
            let (v, w) = (reference.v[i], reference.w[i]);
            sorted(tracked_poles(
                &mut tracker,
                &law.gain_at_zero(k, v, w),
                v,
                w,
            ))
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
fn paper_t_with(tracker: &mut Tracker<1>, k: &Gains, v_r: f64, w_r: f64) -> f64 {
    paper_t_lanes(tracker, &k.map(|x| [x]), v_r, w_r)[0]
}

/// [`paper_t_with`] of `L` gain rows at one sample.
#[inline(always)]
fn paper_t_lanes<const L: usize>(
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

fn paper_rule_with(tracker: &mut Tracker<1>, k: &Gains, v_r: f64, w_r: f64) -> (f64, f64, bool) {
    let t = paper_t_with(tracker, k, v_r, w_r);
    let bound = paper_bound(t);
    (t, bound, k[0] > bound)
}

fn paper_bound(t: f64) -> f64 {
    if t > 0.0 {
        3.0 * t
    } else {
        -1.5 * t
    }
}

/// `L` gain rows by entry, `g[c][l]` entry `c` of lane `l`.
type GainLanes<const L: usize> = [[f64; L]; 6];

/// The gain rows by entry, and whether they are the law's gain at zero everywhere (the linear
/// law's gain does not depend on the feedforward).
#[inline(always)]
fn gain_lanes<const L: usize>(law: &Law, k: &[Gains; L]) -> (GainLanes<L>, bool) {
    let mut g = [[0.0; L]; 6];
    for (l, k) in k.iter().enumerate() {
        for c in 0..6 {
            g[c][l] = k[c];
        }
    }
    (g, matches!(law, Law::Linear))
}

/// The law's gain at zero error of each lane at the feedforward `(v, w)`, by entry: the rows
/// themselves when `constant` (see [`gain_lanes`]), else [`Law::gain_at_zero`] lane by lane.
#[inline(always)]
fn gain_at_zero_lanes<const L: usize>(
    law: &Law,
    k: &[Gains; L],
    (rows, constant): &(GainLanes<L>, bool),
    v: f64,
    w: f64,
) -> GainLanes<L> {
    if *constant {
        return *rows;
    }
    let mut g = [[0.0; L]; 6];
    for (l, k) in k.iter().enumerate() {
        let gl = law.gain_at_zero(k, v, w);
        for c in 0..6 {
            g[c][l] = gl[c];
        }
    }
    g
}

/// Per lane, the largest real part of the frozen poles over all samples and the paper's verdict
/// (its rule at every sample), each lane as [`frozen_poles`] and [`paper_criterion`] give them.
#[inline(always)]
fn frozen_lanes<const L: usize>(
    reference: &Reference,
    law: &Law,
    k: &[Gains; L],
) -> ([f64; L], [bool; L]) {
    let mut frozen = [f64::NEG_INFINITY; L];
    let mut paper_ok = [true; L];
    let (mut exact, mut paper) = (Tracker::<L>::default(), Tracker::<L>::default());
    let rows = gain_lanes(law, k);
    for (&v, &w) in reference.v.iter().zip(&reference.w) {
        let g = gain_at_zero_lanes(law, k, &rows, v, w);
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
    let (mut exact, mut paper) = (Tracker::default(), Tracker::default());
    for i in 0..n {
        let (v, w) = (reference.v[i], reference.w[i]);
        let g = law.gain_at_zero(k, v, w);
        let (t, bound, ok) = paper_rule_with(&mut paper, &g, v, w);
        out.t.push(t);
        out.bound.push(bound);
        out.ok.push(ok);
        out.frozen_ok
            .push(max_re(&tracked_poles(&mut exact, &g, v, w)) < 0.0);
    }
    Ok(out)
}

/// `R(θ)` of SPEC §3 restricted to the plane, and its derivative.
fn rot(theta: f64) -> (Matrix2<f64>, Matrix2<f64>) {
    let (s, c) = theta.sin_cos();
    (Matrix2::new(c, s, -s, c), Matrix2::new(-s, c, -c, -s))
}

/// The Jacobian of one SPEC §7 step (limits off) at zero error, split by what depends on the
/// gains: `J = base + a G_vᵀ + b G_wᵀ`, with `G = ∂u/∂e` the law's gain at zero error.
#[derive(Clone, Copy, Debug)]
struct StepTerms {
    base: Matrix3<f64>,
    a: Vector3<f64>,
    b: Vector3<f64>,
    v_r: f64,
    w_r: f64,
}

impl StepTerms {
    /// Step `k → k+1` of `reference`. The chain: `q(e)` by `pose_from_error` (`θ = θ_r − e3`,
    /// `p = p_r − R(θ)ᵀ e12`), `u(e)` by the law, the arc `θ' = θ + wTs`, `φ = θ + wTs/2`,
    /// `s = vTs sinc(wTs/2)`, `p' = p + s(cos φ, sin φ)`, then `e'12 = R(θ')(p_r' − p')`,
    /// `e'3 = θ_r' − θ'`. The nominal arc from the reference pose with `(v_r, w_r)` misses sample
    /// `k+1` by `d = p_r' − p'`, so `∂e'12/∂θ'` keeps the term `R'(θ')d`.
    fn new(reference: &Reference, k: usize) -> Self {
        let ts = reference.ts;
        let (v, w, th) = (reference.v[k], reference.w[k], reference.theta[k]);
        let half = 0.5 * w * ts;
        let s0 = v * ts * sinc(half);
        let phi = th + half;
        let (sp, cp) = phi.sin_cos();
        let (c_phi, n_phi) = (Vector2::new(cp, sp), Vector2::new(-sp, cp));
        let d = Vector2::new(reference.x[k + 1], reference.y[k + 1])
            - (Vector2::new(reference.x[k], reference.y[k]) + s0 * c_phi);
        let (r0, _) = rot(th);
        let (r1, dr1) = rot(th + w * ts);
        // ∂s/∂e = α G_v + β G_w.
        let alpha = ts * sinc(half);
        let beta = v * ts * sinc_prime(half) * 0.5 * ts;

        let mut base = Matrix3::zeros();
        base.fixed_view_mut::<2, 2>(0, 0)
            .copy_from(&(r1 * r0.transpose()));
        base.fixed_view_mut::<2, 1>(0, 2)
            .copy_from(&(r1 * (s0 * n_phi) - dr1 * d));
        base[(2, 2)] = 1.0;
        let a2 = -alpha * (r1 * c_phi);
        let b2 = -(r1 * (beta * c_phi + 0.5 * ts * s0 * n_phi)) + ts * (dr1 * d);
        Self {
            base,
            a: Vector3::new(a2[0], a2[1], 0.0),
            b: Vector3::new(b2[0], b2[1], -ts),
            v_r: v,
            w_r: w,
        }
    }

    #[inline]
    fn jacobian(&self, g: &Gains) -> Matrix3<f64> {
        let gv = nalgebra::RowVector3::new(g[0], g[1], g[2]);
        let gw = nalgebra::RowVector3::new(g[3], g[4], g[5]);
        self.base + self.a * gv + self.b * gw
    }
}

/// `∂e_{k+1}/∂e_k` at `e_k = 0` of the SPEC §7 step with limits off.
pub fn step_jacobian(
    reference: &Reference,
    law: &Law,
    k: &Gains,
    step: usize,
) -> Result<Matrix3<f64>> {
    check(law, k)?;
    if step >= reference.steps() {
        return Err(invalid(
            "step",
            format!(
                "must be < {} (the number of steps), got {step}",
                reference.steps()
            ),
        ));
    }
    let t = StepTerms::new(reference, step);
    Ok(t.jacobian(&law.gain_at_zero(k, t.v_r, t.w_r)))
}

fn all_step_terms(reference: &Reference) -> Vec<StepTerms> {
    (0..reference.steps())
        .map(|k| StepTerms::new(reference, k))
        .collect()
}

/// Eigenvalues of a 3×3 matrix by Schur (robust on the ill-conditioned products and monodromy
/// matrices), or NaN where it is not finite or the iteration does not converge: nalgebra's
/// unbounded Schur iteration never ends on NaN entries.
fn schur_eigenvalues(m: &Matrix3<f64>) -> [C64; 3] {
    let nan = [C64::new(f64::NAN, f64::NAN); 3];
    if !m.iter().all(|x| x.is_finite()) {
        return nan;
    }
    match nalgebra::Schur::try_new(*m, f64::EPSILON, 10_000) {
        Some(s) => {
            let e = s.complex_eigenvalues();
            [e[0], e[1], e[2]]
        }
        None => nan,
    }
}

/// Largest modulus of the eigenvalues of a 3×3 matrix, NaN as [`schur_eigenvalues`].
fn spectral_radius(m: &Matrix3<f64>) -> f64 {
    let z = schur_eigenvalues(m);
    z[0].norm().max(z[1].norm()).max(z[2].norm())
}

/// Spectral radii of `J_{N−1}···J_0` for `L` gain rows. The running product is rescaled by
/// powers of two whenever it leaves `[2^-400, 2^400]` (exact, no rounding), the exponent kept
/// apart, so it neither overflows nor underflows; a result is `inf` or 0 only beyond `f64`'s
/// range.
#[inline(always)]
fn sampled_lanes<const L: usize>(terms: &[StepTerms], law: &Law, k: &[Gains; L]) -> [f64; L] {
    const BIG: f64 = 2.582249878086908e120; // 2^400
    let mut p = identity::<L>();
    let mut exp2 = [0i32; L];
    let rows = gain_lanes(law, k);
    for t in terms {
        let g = gain_at_zero_lanes(law, k, &rows, t.v_r, t.w_r);
        let mut j = [[0.0; L]; 9];
        for (i, row) in j.iter_mut().enumerate() {
            let (r, c) = (i / 3, i % 3);
            let (base, a, b) = (t.base[(r, c)], t.a[r], t.b[r]);
            for l in 0..L {
                row[l] = base + a * g[c][l] + b * g[3 + c][l];
            }
        }
        p = mul(&j, &p);
        // The largest modulus of each lane (`f64::max` without its NaN rule, which is moot from
        // 0: a NaN entry never wins either way).
        let mut m = [0.0f64; L];
        for row in &p {
            for l in 0..L {
                let x = row[l].abs();
                m[l] = if x > m[l] { x } else { m[l] };
            }
        }
        // A zero product stays zero; a non-finite one ends as NaN.
        let rescale = |m: f64| m.is_finite() && m > 0.0 && !(1.0 / BIG..=BIG).contains(&m);
        let mut any = false;
        for &m in &m {
            any |= (m > BIG) & (m <= f64::MAX) | (m < 1.0 / BIG) & (m > 0.0);
        }
        if any {
            for l in 0..L {
                if rescale(m[l]) {
                    let e = m[l].log2().round() as i32;
                    for row in p.iter_mut() {
                        row[l] *= 2f64.powi(-e);
                    }
                    exp2[l] += e;
                }
            }
        }
    }
    std::array::from_fn(|l| {
        let m = Matrix3::from_fn(|i, j| p[3 * i + j][l]);
        if m.iter().all(|x| x.is_finite()) {
            spectral_radius(&m) * 2f64.powi(exp2[l])
        } else {
            f64::NAN
        }
    })
}

/// The spectral radius of the product of the per-step Jacobians over the whole reference: for a
/// periodic reference sampled over one period, the exact linear verdict on the sampled loop
/// (< 1 stable, > 1 unstable).
pub fn sampled_spectral_radius(reference: &Reference, law: &Law, k: &Gains) -> Result<f64> {
    check(law, k)?;
    let [rho] = sampled_lanes(&all_step_terms(reference), law, &[*k]);
    Ok(rho)
}

/// The reference's period, or an error naming it.
fn period_of(reference: &Reference) -> Result<f64> {
    reference.period().ok_or_else(|| {
        invalid(
            "reference",
            format!(
                "Floquet multipliers need a periodic reference (figure_eight or circle), got {:?}",
                reference.kind()
            ),
        )
    })
}

/// Feedforward `(v_r, w_r)` at the Gauss nodes of each Magnus step.
type Nodes = [[(f64, f64); 3]];

/// Feedforward at the three Gauss–Legendre nodes `1/2 ∓ √15/10, 1/2` of each of `steps` steps
/// over `[0, period]`.
fn gauss_nodes(reference: &Reference, period: f64, steps: usize) -> Vec<[(f64, f64); 3]> {
    let h = period / steps as f64;
    let off = 15f64.sqrt() / 10.0;
    (0..steps)
        .map(|j| {
            let t = j as f64 * h;
            [0.5 - off, 0.5, 0.5 + off].map(|c| reference.feedforward_at(t + c * h))
        })
        .collect()
}

/// 1/j! for j = 0..=16.
const INV_FACT: [f64; 17] = {
    let mut f = [1.0; 17];
    let mut j = 1;
    while j < 17 {
        f[j] = f[j - 1] / j as f64;
        j += 1;
    }
    f
};

/// The fewest halvings `s` with `norm / 2^s ≤ 1/2`, read off the binary exponent (no `log2`),
/// capped where `2^-s` stays a normal number; without branches, in integers as wide as the
/// lanes, so that it runs across them.
#[inline(always)]
fn halvings(norm: f64) -> i64 {
    // norm = f · 2^e with f in [1/2, 1): e + 1 halvings, or e when f = 1/2 exactly.
    let bits = norm.to_bits();
    let e = ((bits >> 52) & 0x7ff) as i64 - 1022;
    let s = if bits & ((1u64 << 52) - 1) == 0 {
        e
    } else {
        e + 1
    };
    if norm <= 0.5 {
        0
    } else {
        s.min(1000)
    }
}

/// `L` 3×3 matrices side by side, `m[i][l]` entry `i` (row-major) of lane `l`, so that the
/// compiler turns each operation into vector instructions across the lanes. Each lane sees the
/// same IEEE operations in the same order whatever `L` and the instruction set (no fused
/// multiply-add), so a lane of a group gives the same bits as a group of one.
type Lanes<const L: usize> = [[f64; L]; 9];

/// Gain rows integrated together by [`linear_map`] (one AVX-512 register of f64, two of AVX2).
const LANES: usize = 8;

#[inline(always)]
fn zip<const L: usize>(a: &Lanes<L>, b: &Lanes<L>, f: impl Fn(f64, f64) -> f64) -> Lanes<L> {
    let mut c = [[0.0; L]; 9];
    for i in 0..9 {
        for l in 0..L {
            c[i][l] = f(a[i][l], b[i][l]);
        }
    }
    c
}

#[inline(always)]
fn mul<const L: usize>(a: &Lanes<L>, b: &Lanes<L>) -> Lanes<L> {
    let mut c = [[0.0; L]; 9];
    for i in 0..3 {
        for j in 0..3 {
            for l in 0..L {
                c[3 * i + j][l] = a[3 * i][l] * b[j][l]
                    + a[3 * i + 1][l] * b[3 + j][l]
                    + a[3 * i + 2][l] * b[6 + j][l];
            }
        }
    }
    c
}

#[inline(always)]
fn identity<const L: usize>() -> Lanes<L> {
    let mut m = [[0.0; L]; 9];
    for i in [0, 4, 8] {
        m[i] = [1.0; L];
    }
    m
}

#[inline(always)]
fn comm<const L: usize>(a: &Lanes<L>, b: &Lanes<L>) -> Lanes<L> {
    zip(&mul(a, b), &mul(b, a), |x, y| x - y)
}

/// `exp` of each lane: scaled by `2^-s` to 1-norm ≤ 1/2, the degree-16 Taylor polynomial
/// (truncation below 2e-20 relative) by Paterson–Stockmeyer in `X⁴` (six products), squared back
/// `s` times (a lane needing fewer squarings keeps its value).
#[inline(always)]
fn expm<const L: usize>(m: &Lanes<L>) -> Lanes<L> {
    // The 1-norm of each lane (`f64::max` without its NaN rule, which is moot from 0).
    let mut norm = [0.0f64; L];
    for j in 0..3 {
        for l in 0..L {
            let col = m[j][l].abs() + m[3 + j][l].abs() + m[6 + j][l].abs();
            norm[l] = if col > norm[l] { col } else { norm[l] };
        }
    }
    let mut s = [0i64; L];
    // 2^-s, exactly.
    let mut down = [0.0; L];
    for l in 0..L {
        s[l] = halvings(norm[l]);
        down[l] = f64::from_bits(((1023 - s[l]) as u64) << 52);
    }
    let mut x = [[0.0; L]; 9];
    for i in 0..9 {
        for l in 0..L {
            x[i][l] = m[i][l] * down[l];
        }
    }
    let x2 = mul(&x, &x);
    let x3 = mul(&x2, &x);
    let x4 = mul(&x2, &x2);
    let f = &INV_FACT;
    #[inline(always)]
    fn block<const L: usize>(
        f: &[f64; 17],
        b: usize,
        x: &Lanes<L>,
        x2: &Lanes<L>,
        x3: &Lanes<L>,
    ) -> Lanes<L> {
        let mut c = [[0.0; L]; 9];
        for i in 0..9 {
            let one = if i % 4 == 0 { f[4 * b] } else { 0.0 };
            for l in 0..L {
                c[i][l] = one
                    + x[i][l] * f[4 * b + 1]
                    + x2[i][l] * f[4 * b + 2]
                    + x3[i][l] * f[4 * b + 3];
            }
        }
        c
    }
    let mut e = zip(&block(f, 3, &x, &x2, &x3), &x4, |p, q| p + q * f[16]);
    e = zip(&block(f, 2, &x, &x2, &x3), &mul(&x4, &e), |p, q| p + q);
    e = zip(&block(f, 1, &x, &x2, &x3), &mul(&x4, &e), |p, q| p + q);
    e = zip(&block(f, 0, &x, &x2, &x3), &mul(&x4, &e), |p, q| p + q);
    let rounds = s.iter().copied().max().unwrap_or(0);
    for round in 0..rounds {
        let sq = mul(&e, &e);
        for i in 0..9 {
            for l in 0..L {
                e[i][l] = if round < s[l] { sq[i][l] } else { e[i][l] };
            }
        }
    }
    e
}

/// `A_cl` of each lane's gain row at the feedforward `(v, w)`.
#[inline(always)]
fn closed_loop_lanes<const L: usize>(
    law: &Law,
    k: &[Gains; L],
    rows: &(GainLanes<L>, bool),
    (v, w): (f64, f64),
) -> Lanes<L> {
    let g = gain_at_zero_lanes(law, k, rows, v, w);
    let mut a = [[0.0; L]; 9];
    // closed_loop's entries.
    for l in 0..L {
        a[0][l] = -g[0][l];
        a[1][l] = w - g[1][l];
        a[2][l] = -g[2][l];
        a[3][l] = -w;
        a[4][l] = 0.0;
        a[5][l] = v;
        a[6][l] = -g[3][l];
        a[7][l] = -g[4][l];
        a[8][l] = -g[5][l];
    }
    a
}

/// [`closed_loop_lanes`] from `template`, its value at `(0, 0)`, when the gains are constant:
/// only the entries holding `v` and `w` change.
#[inline(always)]
fn closed_loop_from<const L: usize>(
    law: &Law,
    k: &[Gains; L],
    rows: &(GainLanes<L>, bool),
    template: &Lanes<L>,
    (v, w): (f64, f64),
) -> Lanes<L> {
    if !rows.1 {
        return closed_loop_lanes(law, k, rows, (v, w));
    }
    let mut a = *template;
    for (a1, g1) in a[1].iter_mut().zip(&rows.0[1]) {
        *a1 = w - g1;
    }
    a[3] = [-w; L];
    a[5] = [v; L];
    a
}

/// Monodromy matrices of `ė = A_cl(t) e` over one period for `L` gain rows by the sixth-order
/// Magnus integrator on three Gauss nodes (Blanes, Casas & Ros 2000): with `A_i` at the nodes,
/// `α1 = hA2`, `α2 = √15h/3 (A3 − A1)`, `α3 = 10h/3 (A3 − 2A2 + A1)`, `C1 = [α1, α2]`,
/// `C2 = −[α1, 2α3 + C1]/60`, `Ω = α1 + α3/12 + [−20α1 − α3 + C1, α2 + C2]/240`, `Φ ← exp(Ω) Φ`.
/// The exact exponential keeps every step stable however stiff the gains make `A_cl`.
#[inline(always)]
fn monodromy_lanes<const L: usize>(
    nodes: &Nodes,
    period: f64,
    law: &Law,
    k: &[Gains; L],
) -> [Matrix3<f64>; L] {
    let h = period / nodes.len() as f64;
    let (c2, c3) = (15f64.sqrt() * h / 3.0, 10.0 * h / 3.0);
    let mut phi = identity::<L>();
    let rows = gain_lanes(law, k);
    let template = closed_loop_lanes(law, k, &rows, (0.0, 0.0));
    for &[n1, n2, n3] in nodes {
        let (a1, a2, a3) = (
            closed_loop_from(law, k, &rows, &template, n1),
            closed_loop_from(law, k, &rows, &template, n2),
            closed_loop_from(law, k, &rows, &template, n3),
        );
        let al1 = zip(&a2, &a2, |p, _| p * h);
        let al2 = zip(&a3, &a1, |p, q| (p - q) * c2);
        let al3 = zip(&zip(&a3, &a2, |p, q| p - 2.0 * q), &a1, |p, q| (p + q) * c3);
        let k1 = comm(&al1, &al2);
        let k2 = zip(
            &comm(&al1, &zip(&al3, &k1, |p, q| 2.0 * p + q)),
            &k1,
            |p, _| p * (-1.0 / 60.0),
        );
        let left = zip(&zip(&al1, &al3, |p, q| -20.0 * p - q), &k1, |p, q| p + q);
        let right = zip(&al2, &k2, |p, q| p + q);
        let tail = comm(&left, &right);
        // Products by the rounded reciprocals, not divisions (a division costs several
        // products, and these are the two left in the step).
        let omega = zip(
            &zip(&al1, &al3, |p, q| p + q * (1.0 / 12.0)),
            &tail,
            |p, q| p + q * (1.0 / 240.0),
        );
        phi = mul(&expm(&omega), &phi);
    }
    std::array::from_fn(|l| Matrix3::from_fn(|i, j| phi[3 * i + j][l]))
}

/// Gain rows of one root-tracker work item of [`linear_map`]: two groups of [`LANES`], whose
/// sequential Newton steps (a chain of divisions from sample to sample) then overlap in two
/// registers instead of waiting on one.
const ROWS: usize = 2 * LANES;

/// Defines `$name` running `$body` compiled for AVX-512F (where `$avx512` says so) or AVX2 where
/// the CPU has it, else as it is: the same bits on every path, since the lanes' operations and
/// their order do not change and nothing is fused. The Magnus products are twice as fast with
/// two AVX2 registers per entry as with one AVX-512 register on the machine this was tuned on
/// (a Xeon with AVX-512), the other kernels a little faster with AVX-512.
macro_rules! dispatch {
    ($name:ident, avx512: $avx512:literal, ($($arg:ident: $t:ty),*) -> $ret:ty = $body:expr) => {
        fn $name($($arg: $t),*) -> $ret {
            #[inline(always)]
            fn run($($arg: $t),*) -> $ret {
                $body
            }
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                fn avx512($($arg: $t),*) -> $ret {
                    run($($arg),*)
                }
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $t),*) -> $ret {
                    run($($arg),*)
                }
                if $avx512 && std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the CPU supports AVX-512F, checked just above.
                    return unsafe { avx512($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2, checked just above.
                    return unsafe { avx2($($arg),*) };
                }
            }
            run($($arg),*)
        }
    };
}

dispatch!(sampled_kernel, avx512: true, (
    terms: &[StepTerms],
    law: &Law,
    k: &[Gains; LANES]
) -> [f64; LANES] = sampled_lanes(terms, law, k));

dispatch!(monodromy_kernel, avx512: false, (
    nodes: &Nodes,
    period: f64,
    law: &Law,
    k: &[Gains; LANES]
) -> [Matrix3<f64>; LANES] = monodromy_lanes(nodes, period, law, k));

dispatch!(frozen_kernel, avx512: true, (
    reference: &Reference,
    law: &Law,
    k: &[Gains; ROWS]
) -> ([f64; ROWS], [bool; ROWS]) = frozen_lanes(reference, law, k));

/// The monodromy matrix over one period with `steps` Magnus steps.
pub fn monodromy(
    reference: &Reference,
    law: &Law,
    k: &Gains,
    steps: usize,
) -> Result<Matrix3<f64>> {
    check(law, k)?;
    let period = period_of(reference)?;
    if steps == 0 {
        return Err(invalid("steps", "must be >= 1, got 0"));
    }
    let [m] = monodromy_lanes(&gauss_nodes(reference, period, steps), period, law, &[*k]);
    Ok(m)
}

/// Floquet multipliers of the continuous closed loop over one period, by decreasing modulus, with
/// `steps` Magnus steps ([`FLOQUET_STEPS`] is what [`linear_map`] uses; stiffer gains need more
/// for the same accuracy). The feedforward is exact for the analytic families. NaN when the
/// integration overflows: gains so stiff that `h·|A_cl|` is in the thousands.
pub fn floquet_multipliers(
    reference: &Reference,
    law: &Law,
    k: &Gains,
    steps: usize,
) -> Result<[C64; 3]> {
    let mut z = schur_eigenvalues(&monodromy(reference, law, k, steps)?);
    z.sort_by(|x, y| y.norm().total_cmp(&x.norm()).then(y.im.total_cmp(&x.im)));
    Ok(z)
}

/// One cell of a gain map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapCell {
    /// Max over samples of the largest real part of the frozen poles.
    pub frozen_max_real: f64,
    pub sampled_spectral_radius: f64,
    /// The paper's rule holds at every sample.
    pub paper_ok: bool,
    /// Spectral radius of the monodromy matrix; NaN for a non-periodic reference.
    pub floquet_radius: f64,
}

/// The linear figures for many gain rows on one reference, parallel over rows. What depends on
/// the reference alone (step terms, Gauss-node feedforward) is computed once.
pub fn linear_map(
    reference: &Reference,
    law: &Law,
    gains: &[Gains],
    threads: Option<usize>,
) -> Result<Vec<MapCell>> {
    Config {
        law: *law,
        ..Config::default()
    }
    .validate()?;
    all_finite("gains", gains.as_flattened())?;
    let terms = all_step_terms(reference);
    let period = reference.period();
    let nodes = period.map(|p| gauss_nodes(reference, p, FLOQUET_STEPS));
    let floquet = nodes.as_deref().zip(period);
    // Each pass in items of up to its width of rows, the last padded by repeating its final row.
    fn padded<const W: usize>(ks: &[Gains]) -> [Gains; W] {
        std::array::from_fn(|l| ks[l.min(ks.len() - 1)])
    }
    let frozen = |ks: &[Gains]| frozen_kernel(reference, law, &padded(ks));
    let products = |ks: &[Gains]| {
        let k = padded(ks);
        let floquet = floquet.map_or([f64::NAN; LANES], |(nodes, period)| {
            monodromy_kernel(nodes, period, law, &k).map(|m| spectral_radius(&m))
        });
        (sampled_kernel(&terms, law, &k), floquet)
    };
    let (frozen, products): (Vec<_>, Vec<_>) = with_threads(threads, |par| {
        if par {
            (
                gains.par_chunks(ROWS).map(frozen).collect(),
                gains.par_chunks(LANES).map(products).collect(),
            )
        } else {
            (
                gains.chunks(ROWS).map(frozen).collect(),
                gains.chunks(LANES).map(products).collect(),
            )
        }
    })?;
    Ok((0..gains.len())
        .map(|i| {
            let (f, p) = (&frozen[i / ROWS], &products[i / LANES]);
            let (fl, pl) = (i % ROWS, i % LANES);
            MapCell {
                frozen_max_real: f.0[fl],
                sampled_spectral_radius: p.0[pl],
                paper_ok: f.1[fl],
                floquet_radius: p.1[pl],
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::arc_step;
    use crate::tracking::{pose_from_error, tracking_error};
    use proptest::prelude::*;

    const LAWS: [Law; 3] = [
        Law::Linear,
        Law::Scheduled { zeta: 0.9, g: 85.0 },
        Law::Nonlinear { g: 85.0 },
    ];
    const BOOK: Gains = [2.0, 0.0, 0.0, 0.0, 5.0, 5.0];

    fn fig8() -> Reference {
        Reference::figure_eight(0.033, 30.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap()
    }

    fn sorted_schur(m: &Matrix3<f64>) -> Vec<C64> {
        let mut z: Vec<C64> = m.complex_eigenvalues().iter().copied().collect();
        z.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
        z
    }

    #[test]
    fn eigenvalues_of_a_are_zero_and_plus_minus_i_w() {
        for (v, w) in [(0.3, 0.7), (-0.2, -1.5), (0.0, 2.0), (1.0, 0.0)] {
            let (a, _) = linearize(v, w);
            let z = eigenvalues3(&a);
            for want in [C64::new(0.0, w), C64::new(0.0, 0.0), C64::new(0.0, -w)] {
                assert!(
                    z.iter().any(|g| (g - want).norm() < 1e-12),
                    "{v} {w}: {z:?}"
                );
            }
        }
    }

    #[test]
    fn rank_is_three_unless_standing_still() {
        assert_eq!(controllability_rank(0.0, 0.0, RANK_RTOL), 2);
        for (v, w) in [(0.3, 0.0), (0.0, 0.4), (-0.2, 1.0), (1e-6, 0.0)] {
            assert_eq!(controllability_rank(v, w, RANK_RTOL), 3, "{v} {w}");
        }
        // A tolerance above the small singular value drops it.
        assert_eq!(controllability_rank(1e-6, 0.0, 1e-3), 2);
    }

    #[test]
    fn closed_loop_has_the_spec_signs_and_the_paper_does_not() {
        let k = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let (v, w) = (0.3, 0.7);
        let want = Matrix3::new(-1.0, w - 2.0, -3.0, -w, 0.0, v, -4.0, -5.0, -6.0);
        assert_eq!(closed_loop(&k, v, w), want);
        let p = paper_matrix(&k, v, w);
        assert_eq!(p.fixed_rows::<2>(0), want.fixed_rows::<2>(0));
        assert_eq!(p.row(2), -want.row(2));
    }

    proptest! {
        #[test]
        fn closed_form_eigenvalues_match_schur(m in proptest::array::uniform9(-5.0..5.0f64)) {
            let m = Matrix3::from_row_slice(&m);
            let ours = eigenvalues3(&m);
            let theirs = sorted_schur(&m);
            for (a, b) in ours.iter().zip(&theirs) {
                prop_assert!((a - b).norm() < 1e-8 * (1.0 + m.norm()), "{ours:?} vs {theirs:?}");
            }
        }

        #[test]
        fn halvings_bring_the_norm_to_one_half(x in 1e-3..1e6f64) {
            let s = halvings(x) as i32;
            prop_assert!(x / 2f64.powi(s) <= 0.5);
            prop_assert!(s == 0 || x / 2f64.powi(s - 1) > 0.5);
        }

        #[test]
        fn expm_matches_nalgebra_in_every_lane(
            m in proptest::array::uniform9(-20.0..20.0f64), s in 0.001..1.0f64,
        ) {
            // Lanes of different norms (different squaring counts) side by side.
            let lanes: Lanes<3> = std::array::from_fn(|i| [m[i] * s, m[i] * 0.01, m[8 - i] * 0.2]);
            let e = expm(&lanes);
            for l in 0..3 {
                let one: Lanes<1> = std::array::from_fn(|i| [lanes[i][l]]);
                let single = expm(&one);
                let theirs = Matrix3::from_fn(|i, j| lanes[3 * i + j][l]).exp();
                for i in 0..9 {
                    prop_assert_eq!(e[i][l].to_bits(), single[i][0].to_bits());
                    let t = theirs[(i / 3, i % 3)];
                    prop_assert!((e[i][l] - t).abs() <= 1e-12 * theirs.norm(), "{} {}", l, i);
                }
            }
        }
    }

    #[test]
    fn cubic_handles_repeated_and_zero_roots() {
        // (λ − 1)³, λ³, λ²(λ + 2), (λ − 2)(λ² + 1).
        for (abc, want) in [
            ((-3.0, 3.0, -1.0), [1.0, 1.0, 1.0]),
            ((0.0, 0.0, 0.0), [0.0, 0.0, 0.0]),
            ((2.0, 0.0, 0.0), [0.0, 0.0, -2.0]),
        ] {
            let mut z = cubic_roots(abc.0, abc.1, abc.2);
            z.sort_by(|x, y| y.re.total_cmp(&x.re));
            for (g, w) in z.iter().zip(want) {
                assert!((g - C64::new(w, 0.0)).norm() < 1e-5, "{abc:?}: {z:?}");
            }
        }
        let z = cubic_roots(-2.0, 1.0, -2.0);
        assert!(z.iter().any(|r| (r - C64::new(2.0, 0.0)).norm() < 1e-14));
        assert!(z.iter().any(|r| (r - C64::new(0.0, 1.0)).norm() < 1e-14));
    }

    #[test]
    fn frozen_poles_along_a_circle_are_constant_and_match_schur() {
        let c = Reference::circle(0.05, 5.0, [0.0, 0.0], 1.0, 5.0, 1).unwrap();
        let f = frozen_poles(&c, &Law::Linear, &BOOK).unwrap();
        assert_eq!(f.poles.len(), c.t.len());
        let want = sorted_schur(&closed_loop(&BOOK, c.v[0], c.w[0]));
        for p in &f.poles {
            for (a, b) in p.iter().zip(&want) {
                assert!((a - b).norm() < 1e-12);
            }
        }
        assert!((f.worst_real - want[0].re).abs() < 1e-12);
    }

    #[test]
    fn paper_t_is_the_papers_real_eigenvalue() {
        // With one real root, −k11/3 + t is the real eigenvalue of eq. 15 with k23 = 0.
        let r = fig8();
        let k = [2.0, 0.3, 0.1, 0.2, 5.0, 5.0];
        for i in (0..r.t.len()).step_by(37) {
            let (v, w) = (r.v[i], r.w[i]);
            let mut k0 = k;
            k0[5] = 0.0;
            let z = sorted_schur(&paper_matrix(&k0, v, w));
            let t = paper_t(&k, v, w);
            let lambda = -k[0] / 3.0 + t;
            let complex_pair = z.iter().filter(|x| x.im.abs() > 1e-9).count() == 2;
            if complex_pair {
                assert!(z.iter().any(|x| (x - C64::new(lambda, 0.0)).norm() < 1e-9));
            }
            // With three real roots, t = 2 Re σ2 is one of them too (the trigonometric root).
            assert!(
                z.iter().any(|x| (x.re - lambda).abs() < 1e-9),
                "{z:?} vs {lambda}"
            );
            let (_, bound, ok) = paper_rule(&k, v, w);
            assert_eq!(ok, k[0] > bound);
        }
    }

    /// `e_{k+1}` of the SPEC §7 step with limits off, from `e_k`, by the actual step functions.
    fn step(r: &Reference, law: &Law, k: &Gains, i: usize, e: [f64; 3]) -> [f64; 3] {
        let q = pose_from_error(r.pose(i), e);
        let (v, w) = law.command(k, e, r.v[i], r.w[i]);
        tracking_error(arc_step(q, v, w, r.ts), r.pose(i + 1))
    }

    #[test]
    fn step_jacobian_matches_finite_differences() {
        let refs = [
            fig8(),
            Reference::figure_eight(0.1, 30.0, [0.0, 0.0], [1.0, 0.5], 30.0, -1).unwrap(),
            Reference::circle(0.2, 10.0, [0.0, 0.0], 1.0, 7.0, 1).unwrap(),
        ];
        let k = [2.0, 0.4, -0.3, 0.2, 5.0, 5.0];
        for r in &refs {
            for law in &LAWS {
                for i in [0, 3, r.steps() / 3, r.steps() - 1] {
                    let j = step_jacobian(r, law, &k, i).unwrap();
                    let h = 1e-6;
                    for c in 0..3 {
                        let (mut ep, mut em) = ([0.0; 3], [0.0; 3]);
                        ep[c] = h;
                        em[c] = -h;
                        let (p, m) = (step(r, law, &k, i, ep), step(r, law, &k, i, em));
                        for row in 0..3 {
                            let fd = (p[row] - m[row]) / (2.0 * h);
                            assert!(
                                (fd - j[(row, c)]).abs() < 1e-7,
                                "{law:?} step {i} J[{row},{c}] = {} vs fd {fd}",
                                j[(row, c)]
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn sampled_radius_is_the_radius_of_the_plain_product() {
        let r = Reference::figure_eight(0.033, 3.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
        let mut p = Matrix3::identity();
        for i in 0..r.steps() {
            p = step_jacobian(&r, &Law::Linear, &BOOK, i).unwrap() * p;
        }
        let got = sampled_spectral_radius(&r, &Law::Linear, &BOOK).unwrap();
        assert!((got - spectral_radius(&p)).abs() < 1e-12 * got);
        // Far past k·Ts = 2: ρ ≈ |1 − k11 Ts|^N, near f64's top, reached without overflow.
        let k = [150.0, 0.0, 0.0, 0.0, 5.0, 5.0];
        let long = Reference::figure_eight(0.033, 16.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
        let rho = sampled_spectral_radius(&long, &Law::Linear, &k).unwrap();
        let per_step = rho.ln() / long.steps() as f64;
        assert!(rho.is_finite() && rho > 1e200, "{rho}");
        assert!(
            (per_step - (150.0f64 * 0.033 - 1.0).ln()).abs() < 0.05,
            "{per_step}"
        );
    }

    #[test]
    fn sampled_boundary_is_near_k_ts_two() {
        let r = fig8();
        let rho = |k11: f64| {
            sampled_spectral_radius(&r, &Law::Linear, &[k11, 0.0, 0.0, 0.0, 5.0, 5.0]).unwrap()
        };
        let edge = 2.0 / r.ts;
        assert!(rho(0.99 * edge) < 1.0 && rho(1.01 * edge) > 1.0);
    }

    #[test]
    fn floquet_on_a_circle_is_the_exponential() {
        // Constant feedforward: the monodromy is exp(A_cl P) exactly.
        let c = Reference::circle(0.033, 12.0, [0.0, 0.0], 0.8, 12.0, 1).unwrap();
        let k = [0.3, 0.1, 0.0, 0.0, 0.8, 0.4];
        let m = monodromy(&c, &Law::Linear, &k, 50).unwrap();
        let want = (closed_loop(&k, c.v[0], c.w[0]) * 12.0).exp();
        assert!((m - want).norm() < 1e-12 * want.norm());
        let z = floquet_multipliers(&c, &Law::Linear, &k, FLOQUET_STEPS).unwrap();
        assert!((z[0].norm() - spectral_radius(&want)).abs() < 1e-12);
    }

    #[test]
    fn floquet_converges_with_steps() {
        let r = fig8();
        let k = [0.5, 0.0, 0.0, 0.0, 2.0, 1.0];
        let fine = monodromy(&r, &Law::Linear, &k, 4 * FLOQUET_STEPS).unwrap();
        let ours = monodromy(&r, &Law::Linear, &k, FLOQUET_STEPS).unwrap();
        let rho = spectral_radius(&fine);
        let err = (fine - ours).norm();
        assert!(err < 1e-10 * rho, "{err} vs {rho} {}", fine.norm());
    }

    #[test]
    fn map_agrees_with_the_functions_for_every_law_and_thread_count() {
        let r = Reference::figure_eight(0.033, 30.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
        let gains = [
            BOOK,
            [10.0, 0.5, 0.0, 0.1, 3.0, 2.0],
            [70.0, 0.0, 0.0, 0.0, 5.0, 5.0],
            [0.5, 0.0, 0.0, 0.0, 2.0, 1.0],
            [30.0, 0.2, 0.1, 0.3, 4.0, 50.0],
        ];
        for law in &LAWS {
            let one = linear_map(&r, law, &gains, Some(1)).unwrap();
            assert_eq!(one, linear_map(&r, law, &gains, Some(2)).unwrap());
            for (c, k) in one.iter().zip(&gains) {
                let f = frozen_poles(&r, law, k).unwrap();
                assert_eq!(c.frozen_max_real, f.worst_real);
                assert_eq!(
                    c.sampled_spectral_radius,
                    sampled_spectral_radius(&r, law, k).unwrap()
                );
                assert_eq!(c.paper_ok, paper_criterion(&r, law, k).unwrap().holds());
                let m = monodromy(&r, law, k, FLOQUET_STEPS).unwrap();
                assert_eq!(c.floquet_radius, spectral_radius(&m));
                let z = floquet_multipliers(&r, law, k, FLOQUET_STEPS).unwrap();
                assert!((c.floquet_radius - z[0].norm()).abs() <= 1e-14 * z[0].norm());
            }
        }
        let line = Reference::line(0.1, 2.0, [0.0, 0.0], 0.0, 0.3, 1).unwrap();
        assert!(linear_map(&line, &Law::Linear, &gains, None).unwrap()[0]
            .floquet_radius
            .is_nan());
    }

    #[test]
    fn absurdly_stiff_gains_give_nan_not_a_hang() {
        let r = fig8();
        let k = [1e6, 0.0, 0.0, 0.0, 5.0, 5.0];
        let z = floquet_multipliers(&r, &Law::Linear, &k, 10).unwrap();
        assert!(z.iter().all(|z| z.re.is_nan() || z.norm().is_finite()));
        let cell = linear_map(&r, &Law::Linear, &[k], Some(1)).unwrap()[0];
        assert!(cell.floquet_radius.is_nan() || cell.floquet_radius.is_finite());
        assert!(spectral_radius(&Matrix3::from_element(f64::NAN)).is_nan());
    }

    #[test]
    fn bad_input_is_named() {
        let line = Reference::line(0.1, 2.0, [0.0, 0.0], 0.0, 0.3, 1).unwrap();
        let e = floquet_multipliers(&line, &Law::Linear, &BOOK, FLOQUET_STEPS).unwrap_err();
        assert!(e.to_string().starts_with("reference"), "{e}");
        let nan = [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!(frozen_poles(&line, &Law::Linear, &nan)
            .unwrap_err()
            .to_string()
            .starts_with("gains"));
        let bad_law = Law::Scheduled {
            zeta: -1.0,
            g: 85.0,
        };
        assert!(sampled_spectral_radius(&line, &bad_law, &BOOK).is_err());
        assert!(step_jacobian(&line, &Law::Linear, &BOOK, line.steps()).is_err());
        assert!(linear_map(&line, &Law::Linear, &[BOOK], Some(0)).is_err());
    }
}
