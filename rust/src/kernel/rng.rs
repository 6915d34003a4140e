//! Random normals in the lanes: ChaCha8 for [`PAD`] streams at once, and Box–Muller with the
//! kernel's own `log`, `sqrt`, `sin` and `cos`, so a noisy rollout runs at the speed of a plain one
//! and gives the same bits on every CPU path.
//!
//! **Streams.** Sample `s`'s numbers for a purpose (pose noise, slip) are the 64-bit outputs
//! `x_0, x_1, …` of ChaCha8 keyed by `(seed, purpose)` on stream `s` — exactly what
//! `rand_chacha::ChaCha8Rng` gives for the key [`crate::scenario::Stream`] builds (the tests check
//! it word for word): block `c` of the stream holds `x_{8c} … x_{8c+7}`. All lanes of a group are
//! at the same step, so they share the block counter and differ only in their stream: one
//! ChaCha8 evaluation on 16-lane vectors of `u32` makes one block for each of 16 rollouts.
//!
//! **Normals.** Pair `j` of a stream is Box–Muller on `(x_{2j}, x_{2j+1})`: `u1 = 1 − ⌊x/2¹²⌋·2⁻⁵²`
//! in `(0, 1]`, `u2 = ⌊x'/2¹²⌋·2⁻⁵²` in `[0, 1)`, `ρ = sqrt(−2 ln u1)`, `(n_{2j}, n_{2j+1}) =
//! (ρ cos 2πu2, ρ sin 2πu2)` — exact standard normals up to the rounding of the functions (a few
//! ulp; the tests compare with libm and run moment and Kolmogorov–Smirnov checks). The largest
//! |n| is sqrt(2·52·ln 2) ≈ 8.5. Step `k` uses normals `n_{3k}, n_{3k+1}, n_{3k+2}` of the
//! pose-noise stream (x, y, θ) and `n_{2k}, n_{2k+1}` of the slip stream (right, left wheel).
//!
//! Integer work is written as loops over the lanes' arrays, which the compiler vectorises inside
//! each instruction set's function (`u32` adds, xors and rotates; `u64` shifts and ors): exact, so
//! vectorised or not it gives the same bits.

// Lane loops index several arrays by the same lane: written as index loops for the vectoriser.
#![allow(clippy::needless_range_loop)]

use super::lanes::PAD;
use super::simd::Vector;
use super::trig::kernels;
use crate::scenario::Purpose;

/// Steps of noise drawn per refill of a chunk: 3 blocks of pose noise (24 normals), 2 of slip.
pub(super) const FILL: usize = 8;

/// ChaCha's constant words, "expand 32-byte k".
const SIGMA: [u32; 4] = [0x6170_7865, 0x3320_646e, 0x7962_2d32, 0x6b20_6574];

/// The key of `(seed, purpose)`: the little-endian words of the 32-byte seed of
/// [`crate::scenario::Stream`].
pub(crate) fn key(seed: u64, purpose: Purpose) -> [u32; 8] {
    let p = purpose as u64;
    [
        seed as u32,
        (seed >> 32) as u32,
        p as u32,
        (p >> 32) as u32,
        0,
        0,
        0,
        0,
    ]
}

/// A row of the ChaCha state: one word of each of [`PAD`] lanes, handled as a value so that the
/// compiler keeps the 16 rows in vector registers.
type Row = [u32; PAD];

#[inline(always)]
fn add(a: Row, b: Row) -> Row {
    std::array::from_fn(|l| a[l].wrapping_add(b[l]))
}

#[inline(always)]
fn xor_rot(a: Row, b: Row, r: u32) -> Row {
    std::array::from_fn(|l| (a[l] ^ b[l]).rotate_left(r))
}

/// One quarter round on rows `a, b, c, d`.
macro_rules! quarter {
    ($x:ident, $a:literal, $b:literal, $c:literal, $d:literal) => {
        $x[$a] = add($x[$a], $x[$b]);
        $x[$d] = xor_rot($x[$d], $x[$a], 16);
        $x[$c] = add($x[$c], $x[$d]);
        $x[$b] = xor_rot($x[$b], $x[$c], 12);
        $x[$a] = add($x[$a], $x[$b]);
        $x[$d] = xor_rot($x[$d], $x[$a], 8);
        $x[$c] = add($x[$c], $x[$d]);
        $x[$b] = xor_rot($x[$b], $x[$c], 7);
    };
}

/// Block `counter` of ChaCha8 under `key` on each lane's stream (`streams`: low and high words of
/// the stream number): `out[i][lane]` is the lane's `x_{8·counter + i}`.
#[inline(always)]
pub(super) fn block(
    key: &[u32; 8],
    counter: u64,
    streams: &[[u32; PAD]; 2],
    out: &mut [[u64; PAD]; 8],
) {
    let init: [Row; 16] = [
        [SIGMA[0]; PAD],
        [SIGMA[1]; PAD],
        [SIGMA[2]; PAD],
        [SIGMA[3]; PAD],
        [key[0]; PAD],
        [key[1]; PAD],
        [key[2]; PAD],
        [key[3]; PAD],
        [key[4]; PAD],
        [key[5]; PAD],
        [key[6]; PAD],
        [key[7]; PAD],
        [counter as u32; PAD],
        [(counter >> 32) as u32; PAD],
        streams[0],
        streams[1],
    ];
    let mut x = init;
    // Four double rounds, written out.
    for _ in 0..4 {
        quarter!(x, 0, 4, 8, 12);
        quarter!(x, 1, 5, 9, 13);
        quarter!(x, 2, 6, 10, 14);
        quarter!(x, 3, 7, 11, 15);
        quarter!(x, 0, 5, 10, 15);
        quarter!(x, 1, 6, 11, 12);
        quarter!(x, 2, 7, 8, 13);
        quarter!(x, 3, 4, 9, 14);
    }
    for (i, o) in out.iter_mut().enumerate() {
        let (lo, hi) = (
            add(x[2 * i], init[2 * i]),
            add(x[2 * i + 1], init[2 * i + 1]),
        );
        for l in 0..PAD {
            o[l] = lo[l] as u64 | ((hi[l] as u64) << 32);
        }
    }
}

const ONE: u64 = 0x3ff0_0000_0000_0000;
const MANTISSA: u64 = (1 << 52) - 1;
/// `2⁵²` as bits: or-ing a small integer into its mantissa gives `2⁵² + n` exactly.
const TWO52: u64 = 0x4330_0000_0000_0000;
const SQRT2: f64 = std::f64::consts::SQRT_2;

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

/// `1.5·2⁵²`, as in [`super::trig`].
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// Box–Muller on the lanes' `(a, b)`: `(n0, n1)`, as the module doc says.
#[inline(always)]
pub(super) fn box_muller<V: Vector>(
    a: &[u64; PAD],
    b: &[u64; PAD],
    n0: &mut [f64; PAD],
    n1: &mut [f64; PAD],
) {
    // u1 = 2^k·(1 + f) with 1 + f in [√2/2, √2): fdlibm's split, from the bits.
    let (mut f, mut k, mut u2) = ([0.0; PAD], [0.0; PAD], [0.0; PAD]);
    for l in 0..PAD {
        let u1 = 2.0 - f64::from_bits(ONE | (a[l] >> 12)); // exact (Sterbenz): in (0, 1]
        let bits = u1.to_bits();
        let m = f64::from_bits((bits & MANTISSA) | ONE);
        let e = f64::from_bits(TWO52 | (bits >> 52)) - (4_503_599_627_370_496.0 + 1023.0);
        let big = m > SQRT2;
        f[l] = if big { 0.5 * m } else { m } - 1.0; // exact
        k[l] = if big { e + 1.0 } else { e };
        u2[l] = f64::from_bits(ONE | (b[l] >> 12)) - 1.0; // exact: in [0, 1)
    }
    let c = V::splat;
    for j in (0..PAD).step_by(V::WIDTH) {
        let (f, k, u2) = (V::load(&f[j..]), V::load(&k[j..]), V::load(&u2[j..]));
        // fdlibm's log: k ln 2 + log(1 + f), log(1 + f) = f − (f²/2 − s(f²/2 + R(s²))),
        // s = f/(2 + f); within 1 ulp.
        let s = f / (c(2.0) + f);
        let z = s * s;
        let w = z * z;
        let t1 = w * (c(LG2) + w * (c(LG4) + w * c(LG6)));
        let t2 = z * (c(LG1) + w * (c(LG3) + w * (c(LG5) + w * c(LG7))));
        let r = t2 + t1;
        let hfsq = c(0.5) * f * f;
        let ln = k * c(LN2_HI) - ((hfsq - (s * (hfsq + r) + k * c(LN2_LO))) - f);
        let rho = (c(-2.0) * ln).sqrt();
        // 2πu2 = 2π(u2 − q/4) + qπ/2 with q the nearest quarter turn; u2 − q/4 is exact.
        let t = c(4.0) * u2 + c(ROUNDER);
        let q = t - c(ROUNDER);
        let (sin_r, cos_r, _) = kernels((u2 - c(0.25) * q) * c(std::f64::consts::TAU));
        let (sin_a, cos_a) = V::to_quadrant(t, sin_r, cos_r);
        (rho * cos_a).store(&mut n0[j..]);
        (rho * sin_a).store(&mut n1[j..]);
    }
}

/// `n` consecutive normals of stream `sample` for `(seed, purpose)`, starting at normal 0: the
/// numbers every lane draws (one lane of [`block`] and [`box_muller`]), for tests and for users
/// who want to see the noise.
pub fn normals(seed: u64, purpose: Purpose, sample: u64, n: usize) -> Vec<f64> {
    let key = key(seed, purpose);
    let streams = [[sample as u32; PAD], [(sample >> 32) as u32; PAD]];
    let mut out = Vec::with_capacity(n + 8);
    let mut counter = 0;
    let mut x = [[0; PAD]; 8];
    while out.len() < n {
        block(&key, counter, &streams, &mut x);
        for p in 0..4 {
            let (mut n0, mut n1) = ([0.0; PAD], [0.0; PAD]);
            box_muller::<f64>(&x[2 * p], &x[2 * p + 1], &mut n0, &mut n1);
            out.extend([n0[0], n1[0]]);
        }
        counter += 1;
    }
    out.truncate(n);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Stream;
    use rand_chacha::ChaCha8Rng;
    use rand_core::{Rng, SeedableRng};

    fn rand_chacha(seed: u64, purpose: Purpose, sample: u64) -> ChaCha8Rng {
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&seed.to_le_bytes());
        key[8..16].copy_from_slice(&(purpose as u64).to_le_bytes());
        let mut rng = ChaCha8Rng::from_seed(key);
        rng.set_stream(sample);
        rng
    }

    #[test]
    fn blocks_are_rand_chachas_words() {
        for (seed, purpose) in [(0, Purpose::PoseNoise), (u64::MAX - 3, Purpose::Slip)] {
            let samples: [u64; PAD] =
                std::array::from_fn(|l| [0, 1, 7, 1 << 33, u64::MAX][l % 5].wrapping_add(l as u64));
            let streams = [samples.map(|s| s as u32), samples.map(|s| (s >> 32) as u32)];
            let k = key(seed, purpose);
            let mut want: Vec<ChaCha8Rng> = samples
                .iter()
                .map(|&s| rand_chacha(seed, purpose, s))
                .collect();
            let mut x = [[0; PAD]; 8];
            for counter in 0..5 {
                block(&k, counter, &streams, &mut x);
                for i in 0..8 {
                    for (l, g) in want.iter_mut().enumerate() {
                        assert_eq!(x[i][l], g.next_u64(), "block {counter} word {i} lane {l}");
                    }
                }
            }
        }
        // The same key as the scalar streams of `scenario`.
        let mut s = Stream::new(5, Purpose::Slip, 9);
        let mut g = rand_chacha(5, Purpose::Slip, 9);
        for _ in 0..3 {
            assert_eq!(
                s.uniform(),
                (g.next_u64() >> 11) as f64 / (1u64 << 53) as f64
            );
        }
    }

    /// Box–Muller with libm on the same 64-bit words.
    fn libm_pair(a: u64, b: u64) -> (f64, f64) {
        let u1 = 1.0 - (a >> 12) as f64 / (1u64 << 52) as f64;
        let u2 = (b >> 12) as f64 / (1u64 << 52) as f64;
        let rho = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        (rho * c, rho * s)
    }

    #[test]
    fn normals_are_box_muller_within_a_few_ulp_of_libm() {
        let mut g = rand_chacha(3, Purpose::PoseNoise, 11);
        let mut worst: f64 = 0.0;
        let edge = [0, 1 << 12, u64::MAX, 1 << 63, (1 << 63) - 1, 0x5555 << 40];
        for i in 0..200_000 {
            let (a, b) = if i < 36 {
                (edge[i / 6], edge[i % 6])
            } else {
                (g.next_u64(), g.next_u64())
            };
            let (mut n0, mut n1) = ([0.0; PAD], [0.0; PAD]);
            box_muller::<f64>(&[a; PAD], &[b; PAD], &mut n0, &mut n1);
            let (w0, w1) = libm_pair(a, b);
            for (got, want) in [(n0[0], w0), (n1[0], w1)] {
                // Against the scale of the radius: near a zero of sin or cos the angle's own
                // rounding (2πu2 in libm's argument) dominates.
                let rho = w0.hypot(w1).max(1e-3);
                worst = worst.max((got - want).abs() / (rho * f64::EPSILON));
            }
        }
        assert!(worst <= 8.0, "worst {worst} ulp of the radius");
    }

    #[test]
    fn vector_paths_draw_the_same_normals() {
        let (a, b): ([u64; PAD], [u64; PAD]) = {
            let mut g = rand_chacha(1, Purpose::Slip, 2);
            (
                std::array::from_fn(|_| g.next_u64()),
                std::array::from_fn(|_| g.next_u64()),
            )
        };
        let (mut s0, mut s1) = ([0.0; PAD], [0.0; PAD]);
        box_muller::<f64>(&a, &b, &mut s0, &mut s1);
        #[cfg(target_arch = "x86_64")]
        {
            use super::super::simd::{Pair, Sse2};
            let (mut v0, mut v1) = ([0.0; PAD], [0.0; PAD]);
            box_muller::<Pair<Sse2>>(&a, &b, &mut v0, &mut v1);
            assert_eq!(v0.map(f64::to_bits), s0.map(f64::to_bits));
            assert_eq!(v1.map(f64::to_bits), s1.map(f64::to_bits));
        }
    }

    /// The Kolmogorov–Smirnov distance of `x` (sorted in place) from the standard normal CDF.
    fn ks_distance(x: &mut [f64]) -> f64 {
        x.sort_unstable_by(f64::total_cmp);
        let n = x.len() as f64;
        x.iter()
            .enumerate()
            .map(|(i, &v)| {
                let f = 0.5 * erfc(-v / std::f64::consts::SQRT_2);
                (f - i as f64 / n).abs().max(((i + 1) as f64 / n - f).abs())
            })
            .fold(0.0, f64::max)
    }

    /// erfc to ~1e-15 relative (Numerical Recipes' Chebyshev fit would be 1e-7; this is the
    /// continued fraction / series pair, enough for a KS test at 10⁶ draws, whose critical value
    /// is ~1e-3).
    fn erfc(x: f64) -> f64 {
        if x < 0.0 {
            return 2.0 - erfc(-x);
        }
        if x < 3.0 {
            // erf by its Taylor series: converges fast for x < 3.
            let (mut term, mut sum, mut k) = (x, x, 0.0);
            while term.abs() > 1e-17 * sum.abs() {
                k += 1.0;
                term *= -x * x / k;
                sum += term / (2.0 * k + 1.0);
            }
            1.0 - 2.0 / std::f64::consts::PI.sqrt() * sum
        } else {
            // Lentz's continued fraction.
            let mut f = 0.0;
            for k in (1..200).rev() {
                f = (k as f64 / 2.0) / (x + f);
            }
            (-x * x).exp() / std::f64::consts::PI.sqrt() / (x + f)
        }
    }

    #[test]
    fn normals_pass_moments_and_kolmogorov_smirnov() {
        let n = 1_000_000;
        let mut x = normals(7, Purpose::PoseNoise, 3, n);
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64;
        let kurt = x.iter().map(|v| v.powi(4)).sum::<f64>() / n as f64;
        // 5σ bounds of the sampling error: mean 1/√n, variance √(2/n), fourth moment √(96/n).
        assert!(mean.abs() < 5.0 / (n as f64).sqrt(), "mean {mean}");
        assert!(
            (var - 1.0).abs() < 5.0 * (2.0 / n as f64).sqrt(),
            "variance {var}"
        );
        assert!(
            (kurt - 3.0).abs() < 5.0 * (96.0 / n as f64).sqrt(),
            "E n^4 {kurt}"
        );
        // KS at the 0.1 % level: √n·D < 1.95.
        let d = ks_distance(&mut x);
        assert!(d * (n as f64).sqrt() < 1.95, "KS distance {d}");
        // Consecutive draws are uncorrelated, and so are neighbouring samples' streams.
        let a = normals(7, Purpose::PoseNoise, 3, n);
        let b = normals(7, Purpose::PoseNoise, 4, n);
        let c = normals(7, Purpose::Slip, 3, n);
        let corr =
            |p: &[f64], q: &[f64]| p.iter().zip(q).map(|(u, v)| u * v).sum::<f64>() / n as f64;
        for r in [corr(&a[1..], &a[..n - 1]), corr(&a, &b), corr(&a, &c)] {
            assert!(r.abs() < 5.0 / (n as f64).sqrt(), "correlation {r}");
        }
    }
}
