//! Branch-free `sin`/`cos`, `sinc` and angle wrapping on [`Vector`]s (libm's are calls that cannot
//! be vectorised), written so that every lane, vector width and CPU path gives the same bits:
//! only IEEE-rounded `+ − × ÷`, compares and selects, no `mul_add`, no `round` (a libm call on
//! baseline x86-64) — rounding to an integer uses the `1.5·2⁵²` trick, which is exact.
//!
//! Accuracy, for `|x| ≤ ARG_LIMIT`: Cody–Waite reduction by π/2 in three parts (fdlibm's
//! `pio2_1`, `pio2_2`, `pio2_2t`, 33 + 33 + 53 bits; the first two products are exact for
//! quadrants below 2²⁰) leaves `r ∈ [−π/4, π/4]` within about 1 ulp, then musl's minimax
//! kernels (`|poly − sin| < 2⁻⁵⁸` relative) give `sin`/`cos` within 2 ulp of the correctly rounded
//! value; the tests measure it against libm. Every other finite argument goes, lane by lane, to a
//! Payne–Hanek reduction ([`reduce_large`], plain scalar integer arithmetic on the bits of 2/π, so
//! the same bits on every path) and the same kernels: the range covers every finite angle, and no
//! rollout ever leaves the lanes. Such arguments are rare (a start heading of 10⁶ rad, gains that
//! turn by more than 2·10⁵ rad in a step): one compare per call tells whether any lane has one.
use super::simd::Vector;

/// Largest argument for which the error bound above holds (quadrant < 2¹⁷, far from 2²⁰).
pub(super) const ARG_LIMIT: f64 = 2.0e5;

/// `1.5·2⁵²`: adding and subtracting it rounds `|x| < 2⁵¹` to the nearest integer (ties to even).
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// π/2 in three parts: 33 bits, the next 33 bits, the rest (fdlibm).
const PIO2_1: f64 = f64::from_bits(0x3ff9_21fb_5440_0000);
const PIO2_2: f64 = f64::from_bits(0x3dd0_b461_1a60_0000);
const PIO2_2T: f64 = f64::from_bits(0x3ba3_198a_2e03_7073);

/// musl's `__sin` and `__cos` minimax coefficients.
const S1: f64 = f64::from_bits(0xbfc5_5555_5555_5549);
const S2: f64 = f64::from_bits(0x3f81_1111_1110_f8a6);
const S3: f64 = f64::from_bits(0xbf2a_01a0_19c1_61d5);
const S4: f64 = f64::from_bits(0x3ec7_1de3_57b1_fe7d);
const S5: f64 = f64::from_bits(0xbe5a_e5e6_8a2b_9ceb);
const S6: f64 = f64::from_bits(0x3de5_d93a_5acf_d57c);

const C1: f64 = f64::from_bits(0x3fa5_5555_5555_554c);
const C2: f64 = f64::from_bits(0xbf56_c16c_16c1_5177);
const C3: f64 = f64::from_bits(0x3efa_01a0_19cb_1590);
const C4: f64 = f64::from_bits(0xbe92_7e4f_809c_52ad);
const C5: f64 = f64::from_bits(0x3e21_ee9e_bdb4_b1c4);
const C6: f64 = f64::from_bits(0xbda8_fae9_be88_38d4);

/// `(sin x, cos x)` lane by lane; NaN for a non-finite `x`.
#[inline(always)]
pub(super) fn sin_cos<V: Vector>(x: V) -> (V, V) {
    let c = V::splat;
    let a = x.abs();
    // Within [−0.78, 0.78] (< π/4: quadrant 0) the kernels are the answer; the general path
    // gives them the same bits (its reduction and quadrant fix-up are exact no-ops there).
    if !V::any(!a.le(c(0.78))) {
        let (s, co, _) = kernels(x);
        return (s, co);
    }
    let tame = a.le(c(ARG_LIMIT));
    if V::any(!tame) {
        // Rare: the other lanes through the vector path, these one by one. Written inline: a
        // function of its own would not inherit the caller's target features.
        let (s, co) = sin_cos_reduced(V::select(tame, x, c(0.0)));
        let (mut xs, mut ss, mut cs) = ([0.0; MAX_WIDTH], [0.0; MAX_WIDTH], [0.0; MAX_WIDTH]);
        x.store(&mut xs);
        s.store(&mut ss);
        co.store(&mut cs);
        for l in 0..V::WIDTH {
            // NaN goes here too: `sin_cos_large` returns NaN for it.
            if xs[l].abs() <= ARG_LIMIT {
                continue;
            }
            (ss[l], cs[l]) = sin_cos_large(xs[l]);
        }
        return (V::load(&ss), V::load(&cs));
    }
    sin_cos_reduced(x)
}

/// [`sin_cos`] for `|x| ≤ ARG_LIMIT`: Cody–Waite, the kernels, the quadrant.
#[inline(always)]
fn sin_cos_reduced<V: Vector>(x: V) -> (V, V) {
    let c = V::splat;
    let t = x * c(std::f64::consts::FRAC_2_PI) + c(ROUNDER);
    let j = t - c(ROUNDER);
    // j·PIO2_1 and j·PIO2_2 are exact, and x − j·PIO2_1 is exact (Sterbenz).
    let r = ((x - j * c(PIO2_1)) - j * c(PIO2_2)) - j * c(PIO2_2T);
    let (sin_r, cos_r, _) = kernels(r);
    V::to_quadrant(t, sin_r, cos_r)
}

/// The widest [`Vector`] the kernel uses, in lanes.
pub(super) const MAX_WIDTH: usize = 16;

/// 2/π's bits after the binary point, 64 at a time, most significant first (1216 bits: enough for
/// the largest double's exponent and a 192-bit window).
const TWO_OVER_PI: [u64; 19] = [
    0xa2f9_836e_4e44_1529,
    0xfc27_57d1_f534_ddc0,
    0xdb62_9599_3c43_9041,
    0xfe51_63ab_debb_c561,
    0xb724_6e3a_424d_d2e0,
    0x0649_2eea_09d1_921c,
    0xfe1d_eb1c_b129_a73e,
    0xe882_35f5_2ebb_4484,
    0xe99c_7026_b45f_7e41,
    0x3991_d639_8353_39f4,
    0x9c84_5f8b_bdf9_283b,
    0x1ff8_97ff_de05_980f,
    0xef2f_118b_5a0a_6d1f,
    0x6d36_7ecf_27cb_09b7,
    0x4f46_3f66_9e5f_ea2d,
    0x7527_bac7_ebe5_f17b,
    0x3d07_39f7_8a52_92ea,
    0x6bfb_5fb1_1f8d_5d08,
    0x5603_3046_fc7b_6bab,
];

/// Payne–Hanek: for a finite `x` with `|x| > 1`, the multiple `j` of π/2 nearest `x` (mod 4) and
/// `r = x − j·π/2 ∈ [−π/4, π/4]`, within about 1e-19 absolute. `x = m·2^e` with an integer `m`;
/// the bits of 2/π that would give multiples of 4 are skipped, the next 192 multiplied by `m`
/// exactly, and the quadrant and 64 bits of fraction read from the product.
pub(super) fn reduce_large(x: f64) -> (u64, f64) {
    let bits = x.abs().to_bits();
    let e = (bits >> 52) as i64 - 1075;
    let m = (bits & ((1 << 52) - 1)) | (1 << 52);
    // Bit i of 2/π (i = 1, 2, … after the point) adds m·2^(e−i): a multiple of 4 for i ≤ e − 2.
    let skip = (e - 2).max(0) as usize;
    let (q, sh) = (skip / 64, (skip % 64) as u32);
    let word = |k: usize| {
        if sh == 0 {
            TWO_OVER_PI[q + k]
        } else {
            (TWO_OVER_PI[q + k] << sh) | (TWO_OVER_PI[q + k + 1] >> (64 - sh))
        }
    };
    let (w0, w1, w2) = (word(0), word(1), word(2));
    // P = m·(w0·2¹²⁸ + w1·2⁶⁴ + w2) in four 64-bit limbs, least significant first.
    let t = m as u128 * w2 as u128;
    let l0 = t as u64;
    let t = m as u128 * w1 as u128 + (t >> 64);
    let l1 = t as u64;
    let t = m as u128 * w0 as u128 + (t >> 64);
    let limbs = [l0, l1, t as u64, (t >> 64) as u64];
    // x·2/π ≡ P·2^−point (mod 4).
    let point = (skip as i64 + 192 - e) as usize;
    let at = |pos: usize| {
        let (i, s) = (pos / 64, pos % 64);
        let lo = limbs[i] >> s;
        if s == 0 || i + 1 >= 4 {
            lo
        } else {
            lo | (limbs[i + 1] << (64 - s))
        }
    };
    let frac = at(point - 64);
    let (mut j, frac) = if frac >= 1 << 63 {
        (at(point).wrapping_add(1), frac as i64) // rounds up: a negative remainder
    } else {
        (at(point), frac as i64)
    };
    let mut r = frac as f64 * (std::f64::consts::FRAC_PI_2 / 18_446_744_073_709_551_616.0);
    if x < 0.0 {
        j = j.wrapping_neg();
        r = -r;
    }
    (j & 3, r)
}

/// `(sin x, cos x)` for any finite `x` by [`reduce_large`] (NaN for NaN or ±∞).
pub(super) fn sin_cos_large(x: f64) -> (f64, f64) {
    if !x.is_finite() {
        return (f64::NAN, f64::NAN);
    }
    let (j, r) = reduce_large(x);
    let (s, c, _) = kernels(r);
    match j {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// An angle wrapped to `[−π, π]` for any finite `a` by [`reduce_large`] (NaN for NaN or ±∞).
pub(super) fn wrap_large(a: f64) -> f64 {
    if !a.is_finite() {
        return f64::NAN;
    }
    let (j, r) = reduce_large(a);
    // a ≡ r + j·π/2 (mod 2π) with j ∈ {0, 1, 2, 3}: pick the turn count that lands in [−π, π].
    let j = match j {
        3 => -1.0,
        2 if r > 0.0 => -2.0,
        j => j as f64,
    };
    (r + j * PIO2_1) + j * (PIO2_2 + PIO2_2T)
}

/// `(sin x, cos x)` from `(sin r, cos r)` of the reduced argument, `t = x·2/π + 1.5·2⁵²`, whose
/// quadrant is `q = j mod 4`, `j = t − 1.5·2⁵²`: sin = (s, c, −s, −c)[q], cos = (c, −s, −c, s)[q].
/// With doubles alone: `rem = j − 4·round(j/4) ∈ {−2, …, 2}`, exact integers, stands for `q`.
/// [`Vector`]s with integer instructions read `q` from the low bits of `t` instead.
#[inline(always)]
pub(super) fn to_quadrant<V: Vector>(t: V, sin_r: V, cos_r: V) -> (V, V) {
    let c = V::splat;
    let j = t - c(ROUNDER);
    let rem = j - c(4.0) * ((j * c(0.25) + c(ROUNDER)) - c(ROUNDER));
    let odd = rem.abs().eq(c(1.0));
    let (s, co) = (V::select(odd, cos_r, sin_r), V::select(odd, sin_r, cos_r));
    let sin_flip = rem.lt(c(-0.5)) | rem.gt(c(1.5)); // q ∈ {2, 3}
    let cos_flip = rem.gt(c(0.5)) | rem.lt(c(-1.5)); // q ∈ {1, 2}
    (V::select(sin_flip, -s, s), V::select(cos_flip, -co, co))
}

/// `(sin h, cos h, sinc h)` for a half step's turn `h`, nearly always in `[−π/4, π/4]`; when every
/// lane is, only the polynomials run (the bits [`sin_cos`] gives there: its reduction and quadrant
/// fix-up are exact no-ops). `sinc` is SPEC §7's: the series `1 − h²/6` for `|h| < 1e-4`, else
/// `sin h / h` — on `[−π/4, π/4]` as the sine polynomial divided by `h` term by term, which
/// saves a division and is as accurate.
#[inline(always)]
pub(super) fn sin_cos_sinc<V: Vector>(h: V) -> (V, V, V) {
    let c = V::splat;
    let (s, co, poly_sinc) = kernels(h);
    // Where every lane has 1e-4 ≤ |h| ≤ 0.78 (< π/4, so its quadrant is 0), the polynomials are
    // the answer; the general path below gives them the same bits.
    let a = h.abs();
    if !V::any(!(a.ge(c(1e-4)) & a.le(c(0.78)))) {
        return (s, co, poly_sinc);
    }
    let first = quadrant(h).eq(c(0.0));
    let (s, co, sinc) = if V::any(!first) {
        let (s_all, co_all) = sin_cos(h);
        (s_all, co_all, V::select(first, poly_sinc, s_all / h))
    } else {
        (s, co, poly_sinc)
    };
    let series = c(1.0) - h * h * c(1.0 / 6.0);
    (s, co, V::select(a.lt(c(1e-4)), series, sinc))
}

/// `round(x·2/π)`: the multiple of π/2 nearest `x`.
#[inline(always)]
fn quadrant<V: Vector>(x: V) -> V {
    let c = V::splat;
    (x * c(std::f64::consts::FRAC_2_PI) + c(ROUNDER)) - c(ROUNDER)
}

/// musl's `__sin` and `__cos` on `[−π/4, π/4]`, and the sine's polynomial divided by `r`.
#[inline(always)]
pub(super) fn kernels<V: Vector>(r: V) -> (V, V, V) {
    let c = V::splat;
    let z = r * r;
    let w = z * z;
    let ps = c(S2) + z * (c(S3) + z * c(S4)) + z * w * (c(S5) + z * c(S6));
    let sin_r = r + z * r * (c(S1) + z * ps);
    let pc = z * (c(C1) + z * (c(C2) + z * c(C3))) + w * w * (c(C4) + z * (c(C5) + z * c(C6)));
    let hz = c(0.5) * z;
    let one_hz = c(1.0) - hz;
    let sinc_r = c(1.0) + z * (c(S1) + z * ps);
    (sin_r, one_hz + (((c(1.0) - one_hz) - hz) + z * pc), sinc_r)
}

/// `sin z / z` given `sin_z = sin z`, with the series `1 − z²/6` for `|z| < 1e-4`, as
/// [`crate::math::sinc`] (SPEC §7).
#[inline(always)]
pub(super) fn sinc<V: Vector>(z: V, sin_z: V) -> V {
    let c = V::splat;
    let series = c(1.0) - z * z * c(1.0 / 6.0); // a multiply: both sides of the select run
    V::select(z.abs().lt(c(1e-4)), series, sin_z / z)
}

const TAU_1: f64 = 4.0 * PIO2_1;
const TAU_2: f64 = 4.0 * PIO2_2;
const TAU_2T: f64 = 4.0 * PIO2_2T;
const FRAC_1_TAU: f64 = 1.0 / std::f64::consts::TAU;
const PI: f64 = std::f64::consts::PI;
const TAU: f64 = std::f64::consts::TAU;

/// An angle wrapped to `[−π, π]` in doubles, which is SPEC's `(−π, π]` (π itself is not a double):
/// `a − 2π·round(a/2π)` with 2π in three parts (exact products for `|a| < 2²¹`). It returns `a`
/// itself for `|a| ≤ π`, where `atan2(sin a, cos a)` is within 1 ulp of `a`; elsewhere it is
/// within 1 ulp of the exact wrap, as `atan2` is. A rounded quotient that lands on the wrong side
/// of ±π is moved back by one turn.
#[inline(always)]
pub(super) fn wrap<V: Vector>(a: V) -> V {
    let c = V::splat;
    let tame = a.abs().le(c(ARG_LIMIT));
    if V::any(!tame) {
        // Rare, as in `sin_cos`: the other lanes through the vector path, these one by one.
        let w = wrap_reduced(V::select(tame, a, c(0.0)));
        let (mut xs, mut ws) = ([0.0; MAX_WIDTH], [0.0; MAX_WIDTH]);
        a.store(&mut xs);
        w.store(&mut ws);
        for l in 0..V::WIDTH {
            if xs[l].abs() <= ARG_LIMIT {
                continue;
            }
            ws[l] = wrap_large(xs[l]);
        }
        return V::load(&ws);
    }
    wrap_reduced(a)
}

/// [`wrap`] for `|a| ≤ ARG_LIMIT`.
#[inline(always)]
fn wrap_reduced<V: Vector>(a: V) -> V {
    let c = V::splat;
    let k = (a * c(FRAC_1_TAU) + c(ROUNDER)) - c(ROUNDER);
    let r = ((a - k * c(TAU_1)) - k * c(TAU_2)) - k * c(TAU_2T);
    let r = V::select(r.gt(c(PI)), r - c(TAU), r);
    V::select(r.lt(c(-PI)), r + c(TAU), r)
}

/// [`wrap`], skipping its work when every lane is within `[−π, π]`, where `wrap` returns its
/// argument (`a/2π` rounds to at most ½ in magnitude, a tie that goes to the even 0, and neither
/// fix-up applies): the same bits.
#[inline(always)]
pub(super) fn wrap_near<V: Vector>(a: V) -> V {
    if V::any(!a.abs().le(V::splat(PI))) {
        wrap(a)
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::ChaCha8Rng;
    use rand_core::{Rng, SeedableRng};

    /// Distance in units in the last place of `want`.
    fn ulps(got: f64, want: f64) -> f64 {
        let ulp = f64::from_bits(want.abs().to_bits() + 1) - want.abs();
        (got - want).abs() / ulp
    }

    fn uniform(g: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((g.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }

    #[test]
    fn sin_cos_within_two_ulp_of_libm() {
        let mut g = ChaCha8Rng::seed_from_u64(1);
        let mut worst: f64 = 0.0;
        for i in 0..2_000_000 {
            let hi = [4.0, 40.0, 1e3, ARG_LIMIT][i % 4];
            let x = uniform(&mut g, -hi, hi);
            let (s, c) = sin_cos(x);
            worst = worst.max(ulps(s, x.sin())).max(ulps(c, x.cos()));
        }
        // Near the multiples of π/2, where the reduction cancels most.
        for j in -2000..2000 {
            let m = j as f64 * std::f64::consts::FRAC_PI_2;
            for x in [m, m.next_up(), m.next_down()] {
                let (s, c) = sin_cos(x);
                // Where sin or cos is near 0, compare absolutely (libm's own error is 1e-16-relative to x).
                assert!((s - x.sin()).abs() <= 2.0 * f64::EPSILON * x.sin().abs().max(1e-16));
                assert!((c - x.cos()).abs() <= 2.0 * f64::EPSILON * x.cos().abs().max(1e-16));
            }
        }
        assert!(worst <= 2.0, "worst error {worst} ulp");
        for x in [0.0, -0.0, 1e-300, -1e-10] {
            assert_eq!(sin_cos(x).0, x);
            assert_eq!(sin_cos(x).1, 1.0);
        }
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::INFINITY).1.is_nan());
    }

    #[test]
    fn every_finite_angle_is_reduced_accurately() {
        let mut g = ChaCha8Rng::seed_from_u64(5);
        let mut worst: f64 = 0.0;
        for i in 0..300_000 {
            // Log-uniform magnitudes from just past the Cody–Waite range to the largest double.
            let mag = 10f64.powf(uniform(&mut g, ARG_LIMIT.log10(), 308.0));
            let x = if i % 2 == 0 { mag } else { -mag };
            let (s, c) = sin_cos(x);
            // Absolute against libm (itself correctly reduced): 2 ulp of 1.
            worst = worst.max((s - x.sin()).abs()).max((c - x.cos()).abs());
            let w = wrap(x);
            assert!((-PI..=PI).contains(&w), "{x} -> {w}");
            let want = x.sin().atan2(x.cos());
            let d = (w - want).abs();
            assert!(d <= 1e-15 || (d - TAU).abs() <= 1e-15, "{x}: {w} vs {want}");
        }
        assert!(worst <= 2.0 * f64::EPSILON, "worst {worst:e}");
        for x in [
            f64::MAX,
            -f64::MAX,
            2.0e5 + 1e-9,
            1e22,
            5e15 * std::f64::consts::PI,
        ] {
            let (s, c) = sin_cos(x);
            assert!((s - x.sin()).abs() <= 2.0 * f64::EPSILON, "{x}");
            assert!((c - x.cos()).abs() <= 2.0 * f64::EPSILON, "{x}");
        }
        // A vector with one huge lane: the others keep their vector-path bits.
        let xs = [0.3, 1e10, -2.0, 7.0];
        #[cfg(target_arch = "x86_64")]
        {
            use super::super::simd::{Avx2, Pair, Sse2};
            let v = <Pair<Sse2> as Vector>::load(&xs);
            let (s, _) = sin_cos(v);
            let mut out = [0.0; 4];
            s.store(&mut out);
            for (o, x) in out.iter().zip(xs) {
                assert_eq!(o.to_bits(), sin_cos(x).0.to_bits(), "{x}");
            }
            let _ = std::marker::PhantomData::<Avx2>;
        }
    }

    #[test]
    fn half_step_path_gives_the_same_bits() {
        for x in [
            0.0,
            -0.0,
            1e-300,
            5e-5,
            0.1,
            -0.5,
            0.78,
            0.79,
            -0.8,
            3.0,
            f64::NAN,
        ] {
            let (a, (s, c, sc)) = (sin_cos(x), sin_cos_sinc(x));
            assert_eq!(
                (a.0.to_bits(), a.1.to_bits()),
                (s.to_bits(), c.to_bits()),
                "{x}"
            );
            assert!((sc - crate::math::sinc(x)).abs() <= 2.0 * f64::EPSILON || x.is_nan());
        }
    }

    #[test]
    fn sinc_matches_the_scalar_one() {
        for z in [0.0, 1e-5, -9.9e-5, 1e-4, 0.3, -2.0, 10.0] {
            assert!((sinc(z, sin_cos(z).0) - crate::math::sinc(z)).abs() <= 2.0 * f64::EPSILON);
        }
    }

    #[test]
    fn wrap_agrees_with_atan2_and_stays_in_range() {
        let spec = |a: f64| a.sin().atan2(a.cos());
        let mut g = ChaCha8Rng::seed_from_u64(2);
        for i in 0..1_000_000 {
            let hi = [3.5, 20.0, 1e3, ARG_LIMIT][i % 4];
            let a = uniform(&mut g, -hi, hi);
            let w = wrap(a);
            assert!((-PI..=PI).contains(&w), "{a} -> {w}");
            let want = spec(a);
            let tol = 2.0 * f64::EPSILON * want.abs();
            assert!((w - want).abs() <= tol, "{a}: {w} vs {want}");
            if a.abs() <= PI {
                assert_eq!(w, a);
            }
        }
        for a in [PI, -PI, 3.0 * PI, -3.0 * PI, 5.0 * PI, TAU, -TAU] {
            let (w, want) = (wrap(a), spec(a));
            assert!((-PI..=PI).contains(&w));
            // At an odd multiple of π the two may pick opposite ends; both are the same angle.
            let d = (w - want).abs();
            assert!(
                d <= 4.0 * f64::EPSILON || (d - TAU).abs() <= 4.0 * f64::EPSILON,
                "{a}"
            );
        }
        assert!(wrap(f64::NAN).is_nan() && wrap(f64::INFINITY).is_nan());
    }

    #[test]
    fn wrap_near_gives_the_bits_of_wrap() {
        let mut g = ChaCha8Rng::seed_from_u64(4);
        let edges = [PI, PI.next_up(), PI.next_down(), 0.0, -0.0, 1e-300];
        let signed = edges.iter().flat_map(|&a| [a, -a]);
        let random = (0..100_000).map(|i| uniform(&mut g, -[3.5, 7.0][i % 2], [3.5, 7.0][i % 2]));
        for a in signed.chain(random).chain([f64::NAN, f64::INFINITY]) {
            assert_eq!(wrap_near(a).to_bits(), wrap(a).to_bits(), "{a}");
            if a.abs() <= PI {
                assert_eq!(wrap(a).to_bits(), a.to_bits(), "{a}");
            }
        }
    }
}
