//! Branch-free `sin`/`cos`, `sinc` and angle wrapping that the compiler can vectorise (libm's are
//! calls it cannot), written so that every lane, vector width and CPU path gives the same bits:
//! only IEEE-rounded `+ − × ÷`, exact bit operations, no `mul_add`, no `round` (a libm call on
//! baseline x86-64) — rounding to an integer uses the `1.5·2⁵²` trick, which is exact.
//!
//! Accuracy, for `|x| ≤ ARG_LIMIT`: Cody–Waite reduction by π/2 in three parts (fdlibm's
//! `pio2_1`, `pio2_2`, `pio2_2t`, 33 + 33 + 53 bits; the first two products are exact for
//! quadrants below 2²⁰) leaves `r ∈ [−π/4, π/4]` within about 1 ulp, then musl's minimax
//! kernels (`|poly − sin| < 2⁻⁵⁸` relative) give `sin`/`cos` within 2 ulp of the correctly rounded
//! value; the tests measure it against libm. Beyond `ARG_LIMIT` the results stay finite but lose
//! accuracy: the rollout kernel hands such rollouts to the libm kernel.

/// Largest argument for which the error bound above holds (quadrant < 2¹⁷, far from 2²⁰).
pub(super) const ARG_LIMIT: f64 = 2.0e5;

/// `1.5·2⁵²`: adding and subtracting it rounds `|x| < 2⁵¹` to the nearest integer (ties to even),
/// and the integer's low bits sit in the low mantissa bits of the sum.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

const FRAC_2_PI: f64 = 6.366_197_723_675_813_824_33e-1;
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin x, cos x)`; NaN for a non-finite `x`.
#[inline(always)]
pub(super) fn sin_cos(x: f64) -> (f64, f64) {
    let t = x * FRAC_2_PI + ROUNDER;
    let j = t - ROUNDER;
    let q = t.to_bits(); // low two bits: the quadrant j mod 4, also for negative j
                         // j·PIO2_1 and j·PIO2_2 are exact, and x − j·PIO2_1 is exact (Sterbenz).
    let r = ((x - j * PIO2_1) - j * PIO2_2) - j * PIO2_2T;

    let z = r * r;
    let w = z * z;
    let ps = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let sin_r = r + z * r * (S1 + z * ps);
    let pc = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_hz = 1.0 - hz;
    let cos_r = one_hz + (((1.0 - one_hz) - hz) + z * pc);

    // Quadrant q: sin = (s, c, −s, −c)[q], cos = (c, −s, −c, s)[q].
    let odd = q & 1 == 1;
    let (s, c) = if odd { (cos_r, sin_r) } else { (sin_r, cos_r) };
    let sin_sign = (q & 2) << 62;
    let cos_sign = (q.wrapping_add(1) & 2) << 62;
    (
        f64::from_bits(s.to_bits() ^ sin_sign),
        f64::from_bits(c.to_bits() ^ cos_sign),
    )
}

/// `sin z / z` with the series `1 − z²/6` for `|z| < 1e-4`, as [`crate::math::sinc`] (SPEC §7).
#[inline(always)]
pub(super) fn sinc(z: f64) -> f64 {
    let series = 1.0 - z * z / 6.0;
    let quotient = sin_cos(z).0 / z;
    if z.abs() < 1e-4 {
        series
    } else {
        quotient
    }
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
pub(super) fn wrap(a: f64) -> f64 {
    let k = (a * FRAC_1_TAU + ROUNDER) - ROUNDER;
    let r = ((a - k * TAU_1) - k * TAU_2) - k * TAU_2T;
    let r = if r > PI { r - TAU } else { r };
    if r < -PI {
        r + TAU
    } else {
        r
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
    fn sinc_matches_the_scalar_one() {
        for z in [0.0, 1e-5, -9.9e-5, 1e-4, 0.3, -2.0, 10.0] {
            assert!((sinc(z) - crate::math::sinc(z)).abs() <= 2.0 * f64::EPSILON);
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
}
