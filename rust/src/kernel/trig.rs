//! Branch-free `sin`/`cos`, `sinc` and angle wrapping on [`Vector`]s (libm's are calls that cannot
//! be vectorised), written so that every lane, vector width and CPU path gives the same bits:
//! only IEEE-rounded `+ − × ÷`, compares and selects, no `mul_add`, no `round` (a libm call on
//! baseline x86-64) — rounding to an integer uses the `1.5·2⁵²` trick, which is exact.
//!
//! Accuracy, for `|x| ≤ ARG_LIMIT`: Cody–Waite reduction by π/2 in three parts (fdlibm's
//! `pio2_1`, `pio2_2`, `pio2_2t`, 33 + 33 + 53 bits; the first two products are exact for
//! quadrants below 2²⁰) leaves `r ∈ [−π/4, π/4]` within about 1 ulp, then musl's minimax
//! kernels (`|poly − sin| < 2⁻⁵⁸` relative) give `sin`/`cos` within 2 ulp of the correctly rounded
//! value; the tests measure it against libm. Beyond `ARG_LIMIT` the results stay finite but lose
//! accuracy: the rollout kernel hands such rollouts to the libm kernel.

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
    let t = x * c(std::f64::consts::FRAC_2_PI) + c(ROUNDER);
    let j = t - c(ROUNDER);
    // j·PIO2_1 and j·PIO2_2 are exact, and x − j·PIO2_1 is exact (Sterbenz).
    let r = ((x - j * c(PIO2_1)) - j * c(PIO2_2)) - j * c(PIO2_2T);
    let (sin_r, cos_r, _) = kernels(r);
    V::to_quadrant(t, sin_r, cos_r)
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
fn kernels<V: Vector>(r: V) -> (V, V, V) {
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
