//! Standard normals from 32-bit words by the Ziggurat method (Marsaglia & Tsang 2000, with the
//! independent retries of Doornik 2005): [`LAYERS`] boxes of equal area `v`, stacked, cover the
//! density `f(x) = exp(−x²/2)` on `x ≥ 0`; a word picks a box, a sign and a uniform `u`, and
//! `z = u·x_i` is accepted at once when it lies left of the curve at the box's top (99.8 % of
//! words): one table lookup, a multiply and an integer compare per lane. The rest — the wedge of a
//! box beside the curve, and the base box's overhang that stands for the tail beyond [`R`] — go to
//! [`slow`], which rejects or accepts with further words. The result is an exact standard normal
//! up to the resolution of the 20-bit `u` (a normal is a multiple of `x_i·2⁻²¹`, at most 4e-6,
//! with no bias: `u` is the centre of its cell) and the rounding of the tables and of `log` in the
//! rare wedge test.
//!
//! **A word** `w`: bits 0–10 the box `i`, bit 11 the sign, bits 12–31 `m`, and `u = (m + ½)·2⁻²⁰`
//! in `(0, 1)`. One 32-bit word a normal, not 64: half the generator's work of a noisy step.
//!
//! **The tables** are built at compile time from the formulas, in plain IEEE arithmetic (this
//! file's own `exp`, `ln` and `sqrt`), so they are the same on every machine: `v = R f(R) + T(R)`
//! with the tail mass `T` by its continued fraction. Box `i` is `[0, x_i] × [b_i, b_i + v/x_i]`,
//! area `v`; box 0 (the base) starts at `b_0 = 0` with `x_0 = v/f(R)`, the virtual width whose
//! part beyond `R` stands for the tail; box `i + 1` starts at box `i`'s top, and its width is the
//! curve's `x` at its bottom, `f⁻¹(b_{i+1})`, **rounded up to 40 bits** of mantissa, so that the
//! boxes cover the curve and each width leaves 12 low bits free: one 64-bit entry holds the width
//! and the fast test's threshold `K_i = ⌊4096·c_i/x_i⌋` (`c_i = f⁻¹(top)`, the curve's `x` at the
//! box's top), and `u < K_i/4096` (as `m >> 8 < K_i`) is the conservative form of `z < c_i` that
//! [`slow`] re-tests exactly. `R` is chosen a little below the value that closes the stack
//! exactly, so that the top box reaches above `f(0) = 1` (by 1e-7 of its area: those points are
//! rejected like any outside the curve) rather than short of it.

// Lane loops index several arrays by the same lane: written as index loops for the vectoriser.
#![allow(clippy::needless_range_loop)]

/// Boxes: a 16 KB table for the common case, 0.24 % of words to [`slow`] (1024 boxes: 0.43 %,
/// 256: 1.5 %; the fallback costs a mispredicted branch and a hundred or so instructions).
const LAYERS: usize = 1 << LAYER_BITS;
const LAYER_BITS: u32 = 11;
const LAYER_MASK: u32 = (LAYERS - 1) as u32;
/// Where the tail begins: a little below the root of the closure for 2048 boxes (see the module
/// doc).
pub(super) const R: f64 = 4.216_370_409_5;

const ONE: u64 = 0x3ff0_0000_0000_0000;
const MANTISSA: u64 = (1 << 52) - 1;
/// The low mantissa bits a width leaves for its threshold.
const LOW: u64 = (1 << 12) - 1;
/// `½·2⁻²⁰` in `1 + u`'s mantissa: `u` at its cell's centre.
const HALF_CELL: u64 = 1 << 31;
/// Where a word's `m` goes in `1 + u`'s mantissa: bits 32–51.
const M_BITS: u64 = ((1 << 20) - 1) << 32;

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

/// The boxes, as the module doc builds them.
struct Tables {
    /// Per box: the width `x_i`'s bits with the threshold `K_i` in the low 12.
    fast: [u64; LAYERS],
    /// Per box: `c_i/x_i`, the exact form of the fast test (`u` below it: under the curve).
    ratio: [f64; LAYERS],
    /// Per box: its bottom `b_i` and its height `v/x_i`.
    bottom: [f64; LAYERS],
    height: [f64; LAYERS],
    /// Per [`segment`]: the least `K_i` of its boxes, the AVX-512 form's test from the words
    /// alone (32 entries: the two registers of one `vpermt2d`).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    least: [u32; 32],
}

/// `x > 0` rounded up to a multiple of its 12 low mantissa bits' weight.
const fn round_up(x: f64) -> f64 {
    f64::from_bits((x.to_bits() + LOW) & !LOW)
}

const fn tables() -> Tables {
    let v = R * density(R) + tail_mass(R);
    let mut t = Tables {
        fast: [0; LAYERS],
        ratio: [0.0; LAYERS],
        bottom: [0.0; LAYERS],
        height: [0.0; LAYERS],
        least: [LOW as u32 + 1; 32],
    };
    let mut bottom = 0.0;
    let mut i = 0;
    while i < LAYERS {
        let width = round_up(if i == 0 {
            v / density(R)
        } else {
            sqrt(-2.0 * ln(bottom))
        });
        let height = v / width;
        let top = bottom + height;
        // The curve's x at the box's top: R for the base (beyond it, the tail); none above f(0).
        let c = if i == 0 {
            R
        } else if i == LAYERS - 1 {
            assert!(top > 1.0, "R too large: the top box falls short of f(0)");
            0.0
        } else {
            assert!(top < 1.0, "R too small: the boxes reach f(0) early");
            sqrt(-2.0 * ln(top))
        };
        let ratio = c / width;
        t.ratio[i] = ratio;
        let k = (ratio * 4096.0) as u32;
        t.fast[i] = width.to_bits() | k as u64;
        t.bottom[i] = bottom;
        t.height[i] = height;
        let s = segment(i as u32);
        if k < t.least[s] {
            t.least[s] = k;
        }
        bottom = top;
        i += 1;
    }
    t
}

/// Box `i`'s segment of the stack for the AVX-512 form's first test: its half (bottom or top)
/// and the bit length (0 to `LAYER_BITS − 1`) of its distance `d` from that half's end box
/// (`d = i` or `2047 − i`): 22 segments on a log scale toward both ends, where the thresholds
/// `K_i` change fastest. Their least `K` sends 0.290 % of words to the exact test, against the
/// 0.241 % it rejects (runs of 4 boxes: 0.375 %; of 16: 0.963 %).
const fn segment(i: u32) -> usize {
    let top = i >> (LAYER_BITS - 1);
    let d = if top == 1 { LAYER_MASK - i } else { i };
    (top * LAYER_BITS + (32 - d.leading_zeros())) as usize
}

static TABLES: Tables = tables();

/// `u` of a word, exactly: `(m + ½)·2⁻²⁰` in `(0, 1)`.
#[inline(always)]
fn uniform(w: u32) -> f64 {
    f64::from_bits(ONE | (u64::from(w >> 12) << 32) | HALF_CELL) - 1.0
}

/// A 64-bit word as a uniform in `[0, 1)` (the fallback's further words).
#[inline(always)]
fn uniform64(w: u64) -> f64 {
    f64::from_bits(ONE | (w >> 12)) - 1.0
}

/// `±z` with the word's sign bit (`z ≥ 0`).
#[inline(always)]
fn signed(z: f64, w: u32) -> f64 {
    f64::from_bits(z.to_bits() | (u64::from(w & (1 << LAYER_BITS)) << (63 - LAYER_BITS)))
}

/// A box's width, from its entry.
#[inline(always)]
fn width(entry: u64) -> f64 {
    f64::from_bits(entry & !LOW)
}

/// What a normal `n` is made into as it is drawn: `offset + scale·n`, or `scale·n` without an
/// offset (pose noise's standard deviations, slip's `1 + σ n`), applied while the normals are
/// still in registers.
#[derive(Clone, Copy, Debug)]
pub(super) struct Affine {
    pub scale: f64,
    pub offset: Option<f64>,
}

impl Affine {
    /// The normals themselves (`1·n = n` exactly).
    pub const IDENTITY: Self = Self {
        scale: 1.0,
        offset: None,
    };

    #[inline(always)]
    pub fn apply(self, n: f64) -> f64 {
        let z = self.scale * n;
        match self.offset {
            Some(o) => o + z,
            None => z,
        }
    }
}

/// The common case for each lane's word: `out` the normal, made `a.apply(n)`, where the word is
/// accepted at once (elsewhere a value to be replaced); the lanes whose words were not, as bits
/// (lane `l` is bit `l`; `L ≤ 32`).
#[inline(always)]
pub(super) fn fast<const L: usize>(words: &[u32; L], out: &mut [f64; L], a: Affine) -> u32 {
    let mut rejected = 0;
    for l in 0..L {
        let w = words[l];
        let entry = TABLES.fast[(w & LAYER_MASK) as usize];
        out[l] = a.apply(signed(uniform(w) * width(entry), w));
        rejected |= u32::from(rejects(w, entry)) << l;
    }
    rejected
}

/// The fast test: word `w` of a box with table entry `entry` goes to [`slow`] where
/// `w >> 20 ≥ K` (both below 2¹²).
#[inline(always)]
fn rejects(w: u32, entry: u64) -> bool {
    (w >> 20) >= (entry as u32 & LOW as u32)
}

/// [`fast`] for 16 lanes in AVX-512F, with its bits. The rejection test is made first from the
/// words alone, against the least threshold of the box's [`segment`] (a register-held table,
/// `vpermt2d`), and only the 4.5 % of rows with a lane beyond it are tested exactly, a lane at
/// a time: on Zen 5, a mask made from the gathered entries and moved to a general register (by
/// a mask compare and `kmovw`, by `vpmovq2m` or by `vmovmskpd`) cost 7–8 ns a row of 16
/// normals in a loop of this form alone (14–15 ns against 6.7 without a test), a mask from the
/// words alone 0.3 ns (`benches/README.md`, Zen 5).
///
/// # Safety
/// Only inside a function compiled for AVX-512F.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) unsafe fn fast_avx512(words: &[u32; 16], out: &mut [f64; 16], a: Affine) -> u32 {
    use std::arch::x86_64::*;
    // SAFETY: the caller's AVX-512F; every load and store is of 64 bytes within its array, and
    // every gathered index is below LAYERS (masked).
    unsafe {
        let w = _mm512_loadu_si512(words.as_ptr().cast());
        let box_of = _mm512_and_si512(w, _mm512_set1_epi32(LAYER_MASK as i32));
        let table = TABLES.fast.as_ptr().cast();
        let entries = [
            _mm512_i32gather_epi64::<8>(_mm512_castsi512_si256(box_of), table),
            _mm512_i32gather_epi64::<8>(_mm512_extracti64x4_epi64::<1>(box_of), table),
        ];
        // The segment: the half's bit, and the bit length of the distance d from its end box
        // (d = i XOR 2047 in the top half) from d's exponent as a float (exact, d < 2²⁴; 0 for
        // d = 0, which max makes length 0).
        let top = _mm512_srli_epi32::<{ LAYER_BITS - 1 }>(box_of);
        let flip = _mm512_mullo_epi32(top, _mm512_set1_epi32(LAYER_MASK as i32));
        let d = _mm512_xor_si512(box_of, flip);
        let exponent = _mm512_srli_epi32::<23>(_mm512_castps_si512(_mm512_cvtepi32_ps(d)));
        let length = _mm512_max_epi32(
            _mm512_sub_epi32(exponent, _mm512_set1_epi32(126)),
            _mm512_setzero_si512(),
        );
        let per_half = _mm512_set1_epi32(LAYER_BITS as i32);
        let segment = _mm512_add_epi32(_mm512_mullo_epi32(top, per_half), length);
        let least = TABLES.least.as_ptr();
        let least = _mm512_permutex2var_epi32(
            _mm512_loadu_si512(least.cast()),
            segment,
            _mm512_loadu_si512(least.add(16).cast()),
        );
        let m = _mm512_srli_epi32::<20>(w);
        // The exact test for the lanes beyond their segment's least threshold.
        let mut rejected = 0;
        let mut beyond = u32::from(_mm512_cmpge_epu32_mask(m, least));
        while beyond != 0 {
            let l = beyond.trailing_zeros();
            beyond &= beyond - 1;
            let w = words[l as usize];
            rejected |= u32::from(rejects(w, TABLES.fast[(w & LAYER_MASK) as usize])) << l;
        }
        let halves = [_mm512_castsi512_si256(w), _mm512_extracti64x4_epi64::<1>(w)];
        for h in 0..2 {
            let t = _mm512_cvtepu32_epi64(halves[h]);
            // 1 + u: m into the mantissa's bits 32–51, the half cell and the exponent of 1.
            let one_u = _mm512_ternarylogic_epi64::<0xea>(
                _mm512_slli_epi64::<20>(t),
                _mm512_set1_epi64(M_BITS as i64),
                _mm512_set1_epi64((ONE | HALF_CELL) as i64),
            );
            let u = _mm512_sub_pd(_mm512_castsi512_pd(one_u), _mm512_set1_pd(1.0));
            let width = _mm512_and_si512(entries[h], _mm512_set1_epi64(!LOW as i64));
            let z = _mm512_castpd_si512(_mm512_mul_pd(u, _mm512_castsi512_pd(width)));
            // The sign, bit 11 of the word, into bit 63.
            let signed = _mm512_ternarylogic_epi64::<0xf8>(
                z,
                _mm512_slli_epi64::<52>(t),
                _mm512_set1_epi64(i64::MIN),
            );
            let mut n = _mm512_mul_pd(_mm512_set1_pd(a.scale), _mm512_castsi512_pd(signed));
            if let Some(o) = a.offset {
                n = _mm512_add_pd(_mm512_set1_pd(o), n);
            }
            _mm512_storeu_pd(out[8 * h..].as_mut_ptr(), n);
        }
        rejected
    }
}

/// [`fast`] for 16 lanes in AVX2, with its bits, four lanes to a register: the table entries by
/// scalar loads (AVX2's gathers are microcoded on AMD's Zen 2), the
/// threshold test on 64-bit lanes. The compiler's form of the loop moved the words between
/// registers and the stack and reduced the mask through a chain of ors: with all three
/// disturbances on, this form measured 3–5 % faster on the project's AMD EPYC (Zen 2). A
/// gather measured 10 % slower there, and a form with a sixth fewer vector instructions (the
/// sign and `u` on 32-bit lanes, converted exactly) no faster: the loads are what it costs.
/// The boxes are masked out of the words in two registers rather than lane by lane, and one
/// mask tests all 16 lanes in the common case: together with `a` applied here, not in a pass
/// over the rows, 3.1 instructions fewer a robot-step with all three disturbances on (callgrind,
/// `examples/steps avx2 2048 500 1 0 all-three`: 190.8 → 187.7, of which plain takes 83.7).
///
/// # Safety
/// Only inside a function compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) unsafe fn fast_avx2(words: &[u32; 16], out: &mut [f64; 16], a: Affine) -> u32 {
    use std::arch::x86_64::*;
    let t = &TABLES.fast;
    // SAFETY: the caller's AVX2; every load and store is of 16 or 32 bytes within its array, and
    // every table index is below LAYERS (masked).
    unsafe {
        let mantissa = _mm256_set1_epi64x(M_BITS as i64);
        let one_half = _mm256_set1_epi64x((ONE | HALF_CELL) as i64);
        let sign = _mm256_set1_epi64x(i64::MIN);
        let not_low = _mm256_set1_epi64x(!LOW as i64);
        let low = _mm256_set1_epi64x(LOW as i64);
        let scale = _mm256_set1_pd(a.scale);
        // The boxes masked out of the words two registers at a time, not lane by lane.
        let mut boxes = [0u32; 16];
        let box_mask = _mm256_set1_epi32(LAYER_MASK as i32);
        for half in 0..2 {
            let w = _mm256_loadu_si256(words[8 * half..].as_ptr().cast());
            let b = _mm256_and_si256(w, box_mask);
            _mm256_storeu_si256(boxes[8 * half..].as_mut_ptr().cast(), b);
        }
        let mut accepted = [_mm256_setzero_si256(); 4];
        for h in 0..4 {
            let q = &words[4 * h..4 * h + 4];
            let entry = |l: usize| t[boxes[4 * h + l] as usize] as i64;
            let e = _mm256_set_epi64x(entry(3), entry(2), entry(1), entry(0));
            let w = _mm256_cvtepu32_epi64(_mm_loadu_si128(q.as_ptr().cast()));
            // 1 + u: m into the mantissa's bits 32–51, the half cell and the exponent of 1.
            let one_u = _mm256_or_si256(
                _mm256_and_si256(_mm256_slli_epi64::<20>(w), mantissa),
                one_half,
            );
            let u = _mm256_sub_pd(_mm256_castsi256_pd(one_u), _mm256_set1_pd(1.0));
            let width = _mm256_castsi256_pd(_mm256_and_si256(e, not_low));
            let z = _mm256_castpd_si256(_mm256_mul_pd(u, width));
            // The sign, bit 11 of the word, into bit 63.
            let z = _mm256_or_si256(z, _mm256_and_si256(_mm256_slli_epi64::<52>(w), sign));
            let mut n = _mm256_mul_pd(scale, _mm256_castsi256_pd(z));
            if let Some(o) = a.offset {
                n = _mm256_add_pd(_mm256_set1_pd(o), n);
            }
            _mm256_storeu_pd(out[4 * h..].as_mut_ptr(), n);
            // `w >> 20 ≥ K` rejects: accepted where K > w >> 20 (both below 2¹²).
            accepted[h] = _mm256_cmpgt_epi64(_mm256_and_si256(e, low), _mm256_srli_epi64::<20>(w));
        }
        // One mask for the common case, all 16 accepted (96 % of calls); the lanes only else.
        let all = _mm256_and_si256(
            _mm256_and_si256(accepted[0], accepted[1]),
            _mm256_and_si256(accepted[2], accepted[3]),
        );
        if _mm256_movemask_pd(_mm256_castsi256_pd(all)) == 0xf {
            return 0;
        }
        let mut rejected = 0;
        for (h, a) in accepted.iter().enumerate() {
            let a = _mm256_movemask_pd(_mm256_castsi256_pd(*a)) as u32;
            rejected |= (!a & 0xf) << (4 * h);
        }
        rejected
    }
}

/// The fraction of words [`fast`] rejects: `1 − K_i/4096` on average over the boxes.
#[cfg(test)]
pub(super) fn rejected_fraction() -> f64 {
    let k: u64 = TABLES.fast.iter().map(|e| e & LOW).sum();
    1.0 - k as f64 / (4096.0 * LAYERS as f64)
}

/// Whether [`fast`] accepts word `w`.
#[cfg(test)]
pub(super) fn accepted(w: u32) -> bool {
    let mut out = [0.0];
    fast(&[w], &mut out, Affine::IDENTITY) == 0
}

/// The normal of word `w`, which [`fast`] rejected, drawing what it needs from `more` (a wedge
/// test takes one word, a tail attempt two, a rejection starts over with the low half of one
/// more).
#[cold]
#[inline(never)]
pub(super) fn slow(mut w: u32, mut more: impl FnMut() -> u64) -> f64 {
    let t = &TABLES;
    loop {
        let i = (w & LAYER_MASK) as usize;
        let u = uniform(w);
        let z = u * width(t.fast[i]);
        // The fast test's exact form: its threshold is a little below it.
        if u < t.ratio[i] {
            return signed(z, w);
        }
        if i == 0 {
            // The tail beyond R (Marsaglia 1964): a = −ln(u₁)/R, accepted where −2 ln(u₂) > a²,
            // gives R + a with density ∝ f on (R, ∞). u₁, u₂ in (0, 1].
            loop {
                let a = -ln(1.0 - uniform64(more())) / R;
                let b = -ln(1.0 - uniform64(more()));
                if b + b > a * a {
                    return signed(R + a, w);
                }
            }
        }
        // The wedge: a height uniform in the box, accepted under the curve.
        let y = t.bottom[i] + uniform64(more()) * t.height[i];
        if z * z < -2.0 * ln(y) {
            return signed(z, w);
        }
        w = more() as u32;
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
    fn a_segments_least_threshold_bounds_its_boxes() {
        // The AVX-512 form's first test may send a word to the exact test needlessly, never
        // pass one that the exact test rejects: least K of a segment ≤ each box's K.
        let t = &TABLES;
        let mut sent = 0.0;
        for i in 0..LAYERS {
            let (k, s) = ((t.fast[i] & LOW) as u32, segment(i as u32));
            assert!(s < 22, "box {i}: segment {s}");
            assert!(t.least[s] <= k, "box {i}");
            sent += f64::from(4096 - t.least[s]) / 4096.0;
        }
        // Where the segments' log scale puts them: 0.290 % of words, against 0.241 % rejected.
        let sent = sent / LAYERS as f64;
        assert!((0.0028..0.0030).contains(&sent), "{sent}");
        assert_eq!(
            [segment(0), segment(1), segment(2), segment(1023)],
            [0, 1, 2, 10]
        );
        assert_eq!([segment(2047), segment(2046), segment(1024)], [11, 12, 21]);
    }

    #[test]
    fn the_boxes_have_equal_areas_stack_and_cover_the_curve() {
        let t = &TABLES;
        let v = R * density(R) + tail_mass(R);
        let f = |x: f64| (-0.5 * x * x).exp();
        for i in 0..LAYERS {
            let w = width(t.fast[i]);
            assert_eq!(w.to_bits() & LOW, 0, "box {i}: its width has 40 bits");
            assert!(
                (t.height[i] * w - v).abs() <= 2.0 * f64::EPSILON * v,
                "box {i}"
            );
            let top = t.bottom[i] + t.height[i];
            if i + 1 < LAYERS {
                assert_eq!(
                    t.bottom[i + 1],
                    top,
                    "box {} starts at box {i}'s top",
                    i + 1
                );
            }
            // The box reaches the curve at its bottom (libm's f), by at most 2⁻⁴⁰ of its width.
            if i > 0 {
                assert!(
                    f(w) <= t.bottom[i] * (1.0 + 1e-13),
                    "box {i} short of the curve"
                );
                assert!(f(w * (1.0 - 1e-12)) > t.bottom[i], "box {i} too wide");
            }
            // The fast region lies under the curve, and its threshold just below the exact bound.
            let c = t.ratio[i] * w;
            if i > 0 && i + 1 < LAYERS {
                assert!((f(c) - top).abs() <= 1e-13 * top, "box {i}: c {c}");
            }
            let k = (t.fast[i] & LOW) as f64 / 4096.0;
            assert!(
                k <= t.ratio[i] && k > t.ratio[i] - 1.0 / 4096.0,
                "box {i}: K"
            );
        }
        // The base: the rectangle left of R, and the part beyond standing for the tail's mass.
        let w0 = width(t.fast[0]);
        assert_eq!(t.ratio[0] * w0, R);
        assert!(((w0 - R) * t.height[0] - tail_mass(R)).abs() < 2e-10 * tail_mass(R));
        // The top box reaches just above f(0) = 1.
        let over = t.bottom[LAYERS - 1] + t.height[LAYERS - 1] - 1.0;
        assert!(over > 0.0 && over < 1e-6 * t.height[LAYERS - 1], "{over}");
    }

    /// Words of every box at and around its threshold, with both signs.
    fn edge_words() -> Vec<u32> {
        let mut v = Vec::new();
        for i in 0..LAYERS as u32 {
            let k = (TABLES.fast[i as usize] & LOW) as u32;
            for m in [0, 256 * k.max(1) - 1, 256 * k, 256 * k + 1, (1 << 20) - 1] {
                let w = (m.min((1 << 20) - 1) << 12) | i;
                v.extend([w, w | (1 << LAYER_BITS)]);
            }
        }
        v
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_written_out_forms_give_the_loops_bits() {
        #[target_feature(enable = "avx2")]
        fn avx2(w: &[u32; 16], out: &mut [f64; 16], a: Affine) -> u32 {
            // SAFETY: compiled for AVX2, entered below only where the CPU has it.
            unsafe { fast_avx2(w, out, a) }
        }
        #[target_feature(enable = "avx512f")]
        fn avx512(w: &[u32; 16], out: &mut [f64; 16], a: Affine) -> u32 {
            // SAFETY: as above, for AVX-512F.
            unsafe { fast_avx512(w, out, a) }
        }
        let words = edge_words();
        let mut tested = 0;
        // The normals themselves, a pose noise's scale, a slip's factor.
        let affines = [
            Affine::IDENTITY,
            Affine {
                scale: 0.013,
                offset: None,
            },
            Affine {
                scale: 0.05,
                offset: Some(1.0),
            },
        ];
        for (r, row) in words.chunks_exact(16).enumerate() {
            let row: &[u32; 16] = row.try_into().unwrap();
            let a = affines[r % 3];
            let mut want = [0.0; 16];
            let rejected = fast(row, &mut want, a);
            for (name, has) in [
                ("avx2", is_x86_feature_detected!("avx2")),
                ("avx512", is_x86_feature_detected!("avx512f")),
            ] {
                if !has {
                    continue;
                }
                let mut got = [0.0; 16];
                // SAFETY: the CPU has the feature.
                let r = unsafe {
                    if name == "avx2" {
                        avx2(row, &mut got, a)
                    } else {
                        avx512(row, &mut got, a)
                    }
                };
                assert_eq!(r, rejected, "{name}: the rejected lanes of {row:x?}");
                for l in 0..16 {
                    if rejected & (1 << l) == 0 {
                        assert_eq!(
                            got[l].to_bits(),
                            want[l].to_bits(),
                            "{name}: word {:x}",
                            row[l]
                        );
                    }
                }
                tested += 1;
            }
        }
        assert!(tested > 0 || !is_x86_feature_detected!("avx2"));
    }

    #[test]
    fn the_fast_test_accepts_only_what_the_exact_one_does() {
        // Every box's words at and around its threshold: accepted only with u below c_i/x_i.
        for w in edge_words() {
            let i = (w & LAYER_MASK) as usize;
            if accepted(w) {
                assert!(uniform(w) < TABLES.ratio[i], "box {i} word {w:x}");
            }
        }
    }
}
