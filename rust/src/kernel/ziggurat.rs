//! Standard normals from 64-bit words by the Ziggurat method (Marsaglia & Tsang 2000, with the
//! independent retries of Doornik 2005): [`LAYERS`] horizontal strips of equal area `v` cover the
//! density `f(x) = exp(−x²/2)` on `x ≥ 0`; a word picks a strip, a sign and a uniform `u`, and
//! `z = u·x_i` is accepted at once when it lies under the strip above (`u < x_{i+1}/x_i`, 99.8 % of
//! words): a table lookup, a multiply and a compare per lane. The rest — the wedge of a strip
//! beside the curve, and the base strip's overhang that stands for the tail beyond [`R`] — go to
//! [`slow`], which rejects or accepts with further words. The result is an exact standard normal
//! up to the resolution of the 52-bit `u` (and the rounding of `x_i` and of `log` in the rare
//! wedge test).
//!
//! **A word** `w`: bits 0–10 the strip `i`, bit 11 the sign, bits 12–63 `u = ⌊w/2¹²⌋·2⁻⁵²` in
//! `[0, 1)`.
//!
//! **The tables** are built at compile time from the formulas, in plain IEEE arithmetic (this
//! file's own `exp`, `ln` and `sqrt`), so they are the same on every machine: `v = R f(R) + T(R)`
//! with the tail mass `T` by its continued fraction, `x_0 = v/f(R)` (the base strip's virtual
//! width), `x_1 = R`, `x_{i+1} = f⁻¹(f(x_i) + v/x_i)`, `x_LAYERS = 0`. Strip `i ≥ 1` is the box
//! `[0, x_i] × [f(x_i), f(x_i) + v/x_i]`, of area `v` exactly by construction; `R` is chosen a
//! little below the value that closes the recurrence exactly, so that the top strip's box reaches
//! above `f(0) = 1` (by 1e-7 of its area: those points are rejected like any outside the curve)
//! rather than short of it.

// Lane loops index several arrays by the same lane: written as index loops for the vectoriser.
#![allow(clippy::needless_range_loop)]

/// Strips: a 32 KB table for the common case, 0.23 % of words to [`slow`] (1024 strips: 0.43 %,
/// 256: 1.5 %; the fallback's retry block costs several hundred instructions).
const LAYERS: usize = 1 << LAYER_BITS;
const LAYER_BITS: u32 = 11;
const LAYER_MASK: u64 = (LAYERS - 1) as u64;
/// Where the tail begins: 1e-11 below the root of the closure for 2048 strips, 4.216370409511896
/// (see the module doc).
pub(super) const R: f64 = 4.216_370_409_5;

const ONE: u64 = 0x3ff0_0000_0000_0000;
const MANTISSA: u64 = (1 << 52) - 1;
const SIGN: u64 = 1 << 63;

/// `exp(−x²/2)`.
const fn density(x: f64) -> f64 {
    exp(-0.5 * x * x)
}

/// `exp(x)` for the table, `x` in `[−700, 0]`: `2^k·e^r` with `|r| ≤ ln 2 / 2` and a Taylor series
/// of degree 20 (its truncation is below 1e-26).
const fn exp(x: f64) -> f64 {
    // k: x/ln 2 rounded (to nearest, half away from zero: x ≤ 0).
    let k = -((0.5 - x * std::f64::consts::LOG2_E) as i64);
    let kf = k as f64;
    let r = (x - kf * LN2_HI) - kf * LN2_LO;
    let mut p = 1.0;
    let mut i = 20;
    while i > 0 {
        p = 1.0 + r * p / i as f64;
        i -= 1;
    }
    p * f64::from_bits(((1023 + k) as u64) << 52)
}

/// `√x` for the table, `x > 0`: Newton's iteration from a guess that halves the exponent.
const fn sqrt(x: f64) -> f64 {
    let mut y = f64::from_bits((x.to_bits() >> 1) + (ONE >> 1));
    let mut i = 0;
    while i < 8 {
        y = 0.5 * (y + x / y);
        i += 1;
    }
    y
}

/// fdlibm's `log` constants: ln 2 in two parts and the minimax coefficients of `log(1+f)`.
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
const LG1: f64 = f64::from_bits(0x3fe5_5555_5555_5593);
const LG2: f64 = f64::from_bits(0x3fd9_9999_9997_fa04);
const LG3: f64 = f64::from_bits(0x3fd2_4924_9422_9359);
const LG4: f64 = f64::from_bits(0x3fcc_71c5_1d8e_78af);
const LG5: f64 = f64::from_bits(0x3fc7_4664_96cb_03de);
const LG6: f64 = f64::from_bits(0x3fc3_9a09_d078_c69f);
const LG7: f64 = f64::from_bits(0x3fc2_f112_df3e_5244);

/// fdlibm's `log` (within 1 ulp) for positive normal `x`: `k ln 2 + log(1 + f)` with `1 + f` in
/// `[√2/2, √2)`, `log(1 + f) = f − (f²/2 − s(f²/2 + R(s²)))`, `s = f/(2 + f)`. Used for the table
/// and for the wedge and tail tests.
const fn ln(x: f64) -> f64 {
    let bits = x.to_bits();
    let mut m = f64::from_bits((bits & MANTISSA) | ONE);
    let mut k = ((bits >> 52) as i64 - 1023) as f64;
    if m > std::f64::consts::SQRT_2 {
        m *= 0.5; // exact
        k += 1.0;
    }
    let f = m - 1.0; // exact
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let hfsq = 0.5 * f * f;
    k * LN2_HI - ((hfsq - (s * (hfsq + (t2 + t1)) + k * LN2_LO)) - f)
}

/// `∫_R^∞ f = f(R)/(R + 1/(R + 2/(R + …)))`, the continued fraction of Mills' ratio (60 terms:
/// converged to the last bit at `R ≈ 4`).
const fn tail_mass(r: f64) -> f64 {
    let mut cf = 0.0;
    let mut k = 60;
    while k > 0 {
        cf = k as f64 / (r + cf);
        k -= 1;
    }
    density(r) / (r + cf)
}

/// The strips, as the module doc builds them.
struct Tables {
    /// Per strip: `x_{i+1}/x_i` (accept below) and `x_i` (the width `u` scales).
    fast: [[f64; 2]; LAYERS],
    /// Per strip: `f(x_i)` and `v/x_i`, the bottom and the height of its box (strip 0: unused).
    bottom: [f64; LAYERS],
    height: [f64; LAYERS],
}

const fn tables() -> Tables {
    let v = R * density(R) + tail_mass(R);
    let mut x = [0.0; LAYERS + 1];
    x[0] = v / density(R);
    x[1] = R;
    let mut i = 1;
    while i < LAYERS - 1 {
        let top = density(x[i]) + v / x[i];
        assert!(top < 1.0, "R too small: the strips reach f(0) early");
        x[i + 1] = sqrt(-2.0 * ln(top));
        i += 1;
    }
    assert!(
        density(x[LAYERS - 1]) + v / x[LAYERS - 1] > 1.0,
        "R too large: the top strip falls short of f(0)"
    );
    let mut t = Tables {
        fast: [[0.0; 2]; LAYERS],
        bottom: [0.0; LAYERS],
        height: [0.0; LAYERS],
    };
    let mut i = 0;
    while i < LAYERS {
        t.fast[i] = [x[i + 1] / x[i], x[i]];
        if i > 0 {
            t.bottom[i] = density(x[i]);
            t.height[i] = v / x[i];
        }
        i += 1;
    }
    t
}

static TABLES: Tables = tables();

/// `u` of a word, exactly: in `[0, 1)`.
#[inline(always)]
fn uniform(w: u64) -> f64 {
    f64::from_bits(ONE | (w >> 12)) - 1.0
}

/// `±z` with the word's sign bit (`z ≥ 0`).
#[inline(always)]
fn signed(z: f64, w: u64) -> f64 {
    f64::from_bits(z.to_bits() | ((w << (63 - LAYER_BITS)) & SIGN))
}

/// The common case for each lane's word, given as its low and high halves: `out` the normal
/// where the word is accepted at once (elsewhere a value to be replaced); the lanes whose words
/// were not, as bits (lane `l` is bit `l`; `L ≤ 32`).
#[inline(always)]
pub(super) fn fast<const L: usize>(lo: &[u32; L], hi: &[u32; L], out: &mut [f64; L]) -> u32 {
    let mut rejected = 0;
    for l in 0..L {
        let w = u64::from(lo[l]) | (u64::from(hi[l]) << 32);
        let [ratio, width] = TABLES.fast[(lo[l] & LAYER_MASK as u32) as usize];
        let u = uniform(w);
        out[l] = signed(u * width, w);
        rejected |= u32::from(u >= ratio) << l;
    }
    rejected
}

/// Whether [`fast`] accepts word `w`.
#[cfg(test)]
pub(super) fn accepted(w: u64) -> bool {
    uniform(w) < TABLES.fast[(w & LAYER_MASK) as usize][0]
}

/// The normal of word `w`, which [`fast`] rejected, drawing what it needs from `more` (a wedge
/// test takes one word, a tail attempt two, a rejection starts over with one more word).
#[cold]
#[inline(never)]
pub(super) fn slow(mut w: u64, mut more: impl FnMut() -> u64) -> f64 {
    let t = &TABLES;
    loop {
        let i = (w & LAYER_MASK) as usize;
        let u = uniform(w);
        let [ratio, width] = t.fast[i];
        let z = u * width;
        if u < ratio {
            return signed(z, w);
        }
        if i == 0 {
            // The tail beyond R (Marsaglia 1964): a = −ln(u₁)/R, accepted where −2 ln(u₂) > a²,
            // gives R + a with density ∝ f on (R, ∞). u₁, u₂ in (0, 1].
            loop {
                let a = -ln(1.0 - uniform(more())) / R;
                let b = -ln(1.0 - uniform(more()));
                if b + b > a * a {
                    return signed(R + a, w);
                }
            }
        }
        // The wedge: a height uniform in the strip's box, accepted under the curve.
        let y = t.bottom[i] + uniform(more()) * t.height[i];
        if z * z < -2.0 * ln(y) {
            return signed(z, w);
        }
        w = more();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_arithmetic_is_within_a_few_ulp_of_libm() {
        let ulps = |a: f64, b: f64| (a - b).abs() / (b.abs() * f64::EPSILON);
        for i in 1..2000 {
            let x = i as f64 * 0.0053;
            assert!(ulps(density(x), (-0.5 * x * x).exp()) <= 4.0, "exp at {x}");
            assert!(
                ulps(ln(x), x.ln()) <= 2.0 || (x - 1.0).abs() < 1e-2,
                "ln at {x}"
            );
            assert!(ulps(sqrt(x), x.sqrt()) <= 1.0, "sqrt at {x}");
        }
        // Mills' ratio against the reference loop's quadrature of the tail.
        let integral = super::super::reference_loop::tail_mass(R);
        assert!(
            ulps(tail_mass(R), integral) <= 8.0,
            "{} {integral}",
            tail_mass(R)
        );
    }

    #[test]
    fn the_strips_have_equal_areas_and_cover_the_curve() {
        let t = &TABLES;
        let v = t.height[1] * t.fast[1][1];
        for i in 1..LAYERS {
            let [ratio, width] = t.fast[i];
            assert!(
                (t.height[i] * width - v).abs() <= 4.0 * f64::EPSILON * v,
                "strip {i}"
            );
            assert!((0.0..1.0).contains(&ratio));
            // The next strip starts where this one's box ends.
            if i + 1 < LAYERS {
                let next_bottom = t.bottom[i + 1];
                let top = t.bottom[i] + t.height[i];
                assert!((next_bottom - top).abs() <= 4.0 * f64::EPSILON, "strip {i}");
            }
        }
        // The base strip: the rectangle under f(R) and the tail, area v.
        let [ratio, width] = t.fast[0];
        assert!((ratio * width - R).abs() <= 2.0 * f64::EPSILON * R);
        assert!((width * density(R) - v).abs() <= 4.0 * f64::EPSILON * v);
        // The top strip's box reaches just above f(0) = 1.
        let over = t.bottom[LAYERS - 1] + t.height[LAYERS - 1] - 1.0;
        assert!(over > 0.0 && over < 1e-6 * t.height[LAYERS - 1], "{over}");
    }
}
