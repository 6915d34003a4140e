//! Random normals in the lanes: ChaCha8 for 16 streams at once, and the Ziggurat of
//! [`super::ziggurat`] on its words, so that the noise is drawn in the lanes, a few cycles a
//! normal, with the same bits on every CPU path.
//!
//! **Streams.** Sample `s`'s numbers for a purpose (pose noise, slip) are the 64-bit outputs
//! `x_0, x_1, …` of ChaCha8 keyed by `(seed, purpose)` on stream `s` — exactly what
//! `rand_chacha::ChaCha8Rng` gives for the key [`crate::scenario::Stream`] builds (the tests check
//! it word for word): block `c` of the stream holds `x_{8c} … x_{8c+7}`. All lanes of a group are
//! at the same step, so they share the block counter and differ only in their stream: one
//! ChaCha8 evaluation on 16-lane vectors of `u32` makes one block for each of 16 rollouts.
//!
//! **Normals.** Normal `j` of a stream is the Ziggurat on word `x_j` (see [`super::ziggurat`] for
//! the bits). The 0.23 % of words it does not accept at once draw their further words from a
//! stream of their own, so that no lane's normal depends on another's: normal `j`'s retry words
//! are, in order, the words of block `j` of ChaCha8 keyed by `(seed, purpose, 1 + b)` (the 64-bit
//! `1 + b` in the key's bytes 16–23, zero in [`key`]) on stream `s`, for `b = 0, 1, …` (8 words a
//! block; nearly all retries need one or two). Step `k` uses normals `n_{3k}, n_{3k+1}, n_{3k+2}`
//! of the pose-noise stream (x, y, θ) and `n_{2k}, n_{2k+1}` of the slip stream (right, left
//! wheel).
//!
//! ChaCha's rows are each instruction set's [`Words`] (`u32` adds, xors and rotates); the
//! Ziggurat's integer work and table lookups are loops over the lanes' arrays, which the
//! compiler vectorises inside each instruction set's function. All of it is exact, and so is the
//! one multiply of an accepted normal: every path gives the same bits.

// Lane loops index several arrays by the same lane: written as index loops for the vectoriser.
#![allow(clippy::needless_range_loop)]

#[cfg(test)]
use super::lanes::PAD;
use super::words::Words;
use super::ziggurat;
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

/// The key of normal `j`'s retry block `b` (see the module doc), from `key`'s.
fn retry_key(key: &[u32; 8], b: u64) -> [u32; 8] {
    let mut k = *key;
    let tag = b + 1;
    (k[4], k[5]) = (tag as u32, (tag >> 32) as u32);
    k
}

/// One quarter round on rows `a, b, c, d`.
macro_rules! quarter {
    ($x:ident, $a:literal, $b:literal, $c:literal, $d:literal) => {
        $x[$a] = $x[$a].add($x[$b]);
        $x[$d] = $x[$d].xor_rotl($x[$a], 16);
        $x[$c] = $x[$c].add($x[$d]);
        $x[$b] = $x[$b].xor_rotl($x[$c], 12);
        $x[$a] = $x[$a].add($x[$b]);
        $x[$d] = $x[$d].xor_rotl($x[$a], 8);
        $x[$c] = $x[$c].add($x[$d]);
        $x[$b] = $x[$b].xor_rotl($x[$c], 7);
    };
}

/// Block `counter` of ChaCha8 under `key` on each lane's stream (`streams`: low and high words of
/// the stream number), computed on rows `W`: `out[2i][lane]` and `out[2i + 1][lane]` are the low
/// and high halves of the lane's `x_{8·counter + i}` (kept apart: the Ziggurat reads the halves).
#[inline(always)]
pub(super) fn block<W: Words>(
    key: &[u32; 8],
    counter: u64,
    streams: &[W::Lanes; 2],
    out: &mut [W::Lanes; 16],
) {
    let s = W::splat;
    let init: [W; 16] = [
        s(SIGMA[0]),
        s(SIGMA[1]),
        s(SIGMA[2]),
        s(SIGMA[3]),
        s(key[0]),
        s(key[1]),
        s(key[2]),
        s(key[3]),
        s(key[4]),
        s(key[5]),
        s(key[6]),
        s(key[7]),
        s(counter as u32),
        s((counter >> 32) as u32),
        W::load(&streams[0]),
        W::load(&streams[1]),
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
    for (o, (x, init)) in out.iter_mut().zip(x.into_iter().zip(init)) {
        x.add(init).store(o);
    }
}

/// Word `i` of lane `l` of a [`block`]: `x_{8·counter + i}`.
#[inline(always)]
fn word<const L: usize>(out: &[[u32; L]; 16], i: usize, l: usize) -> u64 {
    u64::from(out[2 * i][l]) | (u64::from(out[2 * i + 1][l]) << 32)
}

/// Block `counter` of ChaCha8 under `key` on one stream: its words `x_{8·counter} …`, as
/// [`block`] gives them for a lane. For the retries, one lane at a time: SSE2 (every x86-64)
/// turns the whole state in four registers, the textbook single-block form, at under half the
/// instructions of the scalar one.
#[cfg(target_arch = "x86_64")]
fn one_block(key: &[u32; 8], counter: u64, stream: u64) -> [u64; 8] {
    use std::arch::x86_64::*;
    macro_rules! rotl {
        ($x:expr, $l:literal, $r:literal) => {
            _mm_or_si128(_mm_slli_epi32::<$l>($x), _mm_srli_epi32::<$r>($x))
        };
    }
    macro_rules! quarter_rows {
        ($a:ident, $b:ident, $c:ident, $d:ident) => {
            $a = _mm_add_epi32($a, $b);
            $d = rotl!(_mm_xor_si128($d, $a), 16, 16);
            $c = _mm_add_epi32($c, $d);
            $b = rotl!(_mm_xor_si128($b, $c), 12, 20);
            $a = _mm_add_epi32($a, $b);
            $d = rotl!(_mm_xor_si128($d, $a), 8, 24);
            $c = _mm_add_epi32($c, $d);
            $b = rotl!(_mm_xor_si128($b, $c), 7, 25);
        };
    }
    let rows: [[u32; 4]; 4] = [
        SIGMA,
        [key[0], key[1], key[2], key[3]],
        [key[4], key[5], key[6], key[7]],
        [
            counter as u32,
            (counter >> 32) as u32,
            stream as u32,
            (stream >> 32) as u32,
        ],
    ];
    let mut out = [0u64; 8];
    // SAFETY: SSE2 is part of x86-64; every load and store is of 16 bytes within its array.
    unsafe {
        let init = rows.map(|r| _mm_loadu_si128(r.as_ptr().cast()));
        let [mut a, mut b, mut c, mut d] = init;
        for _ in 0..4 {
            quarter_rows!(a, b, c, d);
            // The diagonals into columns and back.
            (b, c, d) = (
                _mm_shuffle_epi32::<0x39>(b),
                _mm_shuffle_epi32::<0x4e>(c),
                _mm_shuffle_epi32::<0x93>(d),
            );
            quarter_rows!(a, b, c, d);
            (b, c, d) = (
                _mm_shuffle_epi32::<0x93>(b),
                _mm_shuffle_epi32::<0x4e>(c),
                _mm_shuffle_epi32::<0x39>(d),
            );
        }
        for (r, (x, x0)) in [a, b, c, d].into_iter().zip(init).enumerate() {
            _mm_storeu_si128(out[2 * r..].as_mut_ptr().cast(), _mm_add_epi32(x, x0));
        }
    }
    out
}

/// See the x86-64 form.
#[cfg(not(target_arch = "x86_64"))]
fn one_block(key: &[u32; 8], counter: u64, stream: u64) -> [u64; 8] {
    let mut x = [[0; 1]; 16];
    block::<u32>(
        key,
        counter,
        &[[stream as u32], [(stream >> 32) as u32]],
        &mut x,
    );
    std::array::from_fn(|i| word(&x, i, 0))
}

/// Normal `j`'s retry words for one stream, block by block (see the module doc).
struct Retry<'a> {
    key: &'a [u32; 8],
    stream: u64,
    j: u64,
    b: u64,
    words: [u64; 8],
    used: usize,
}

impl Retry<'_> {
    fn next(&mut self) -> u64 {
        if self.used == 8 {
            self.words = one_block(&retry_key(self.key, self.b), self.j, self.stream);
            (self.b, self.used) = (self.b + 1, 0);
        }
        self.used += 1;
        self.words[self.used - 1]
    }
}

/// Normal `8·counter + i` of each lane's stream (`streams`: low and high words of the stream
/// numbers) under `key`, from the lanes' [`block`] `counter`.
#[inline(always)]
pub(super) fn normals_of<const L: usize>(
    key: &[u32; 8],
    streams: &[[u32; L]; 2],
    counter: u64,
    block: &[[u32; L]; 16],
    i: usize,
    out: &mut [f64; L],
) {
    let mut rejected = ziggurat::fast(&block[2 * i], &block[2 * i + 1], out);
    while rejected != 0 {
        let l = rejected.trailing_zeros() as usize;
        rejected &= rejected - 1;
        let mut retry = Retry {
            key,
            stream: u64::from(streams[0][l]) | (u64::from(streams[1][l]) << 32),
            j: 8 * counter + i as u64,
            b: 0,
            words: [0; 8],
            used: 8,
        };
        out[l] = ziggurat::slow(word(block, i, l), || retry.next());
    }
}

/// `n` consecutive normals of stream `sample` for `(seed, purpose)`, starting at normal 0: the
/// numbers every lane draws (one lane of [`block`] and [`normals_of`]), for tests and for users
/// who want to see the noise.
pub fn normals(seed: u64, purpose: Purpose, sample: u64, n: usize) -> Vec<f64> {
    let key = key(seed, purpose);
    let streams = [[sample as u32], [(sample >> 32) as u32]];
    let mut out = Vec::with_capacity(n + 8);
    let mut counter = 0;
    let mut x = [[0; 1]; 16];
    while out.len() < n {
        block::<u32>(&key, counter, &streams, &mut x);
        for i in 0..8 {
            let mut z = [0.0];
            normals_of(&key, &streams, counter, &x, i, &mut z);
            out.push(z[0]);
        }
        counter += 1;
    }
    out.truncate(n);
    out
}

#[cfg(test)]
mod tests {
    use super::super::reference_loop::Normals;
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
            let mut x = [[0; PAD]; 16];
            for counter in 0..5 {
                block::<[u32; PAD]>(&k, counter, &streams, &mut x);
                for i in 0..8 {
                    for (l, g) in want.iter_mut().enumerate() {
                        let w = word(&x, i, l);
                        assert_eq!(w, g.next_u64(), "block {counter} word {i} lane {l}");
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

    #[test]
    fn one_lane_blocks_are_rand_chachas_words_too() {
        let k = retry_key(&key(4, Purpose::Slip), 2);
        let mut seed = [0u8; 32];
        seed[..8].copy_from_slice(&4u64.to_le_bytes());
        seed[8..16].copy_from_slice(&(Purpose::Slip as u64).to_le_bytes());
        seed[16..24].copy_from_slice(&3u64.to_le_bytes());
        let mut g = ChaCha8Rng::from_seed(seed);
        g.set_stream(1 << 40);
        g.set_word_pos(16 * 77);
        let mut x = [[0; 1]; 16];
        block::<u32>(&k, 77, &[[0], [1 << 8]], &mut x);
        let one = one_block(&k, 77, 1 << 40);
        for i in 0..8 {
            let w = g.next_u64();
            assert_eq!(word(&x, i, 0), w);
            assert_eq!(one[i], w);
        }
    }

    /// Words of a stream whose normals include some from every path of the Ziggurat.
    fn words(n: usize) -> Vec<u64> {
        let mut g = rand_chacha(1, Purpose::Slip, 2);
        (0..n).map(|_| g.next_u64()).collect()
    }

    #[test]
    fn normals_are_the_reference_loops_ziggurat() {
        // The reference builds its own strips with libm and draws its own retry words with
        // rand_chacha: the same normals, up to the tables' rounding, which the recurrence of the
        // strips amplifies toward the top ones (measured: 377 ulp at worst, 8e-14).
        let n = 1_000_000;
        for (seed, purpose, sample) in [(7, Purpose::PoseNoise, 3), (0, Purpose::Slip, 1 << 35)] {
            let got = normals(seed, purpose, sample, n);
            let mut want = Normals::new(seed, purpose, sample);
            for (j, g) in got.iter().enumerate() {
                let w = want.next();
                let d = (g - w).abs() / (f64::EPSILON * w.abs().max(1.0));
                assert!(d < 2000.0, "normal {j}: {g} against {w}");
            }
        }
        // The fallback runs as often as the strips say (0.23 % of words), tail included.
        let w = words(n);
        let slow = w.iter().filter(|&&w| !ziggurat::accepted(w)).count() as f64 / n as f64;
        assert!((slow - 0.00227).abs() < 0.0003, "{slow}");
    }

    #[test]
    fn every_lane_draws_what_one_lane_draws() {
        let w = words(4000);
        let k = key(9, Purpose::PoseNoise);
        let samples: [u64; PAD] = std::array::from_fn(|l| l as u64 * 0x1_0000_0001);
        let streams = [samples.map(|s| s as u32), samples.map(|s| (s >> 32) as u32)];
        let mut slow = 0;
        for (r, row) in w.chunks_exact(PAD).enumerate() {
            // The words as word 3 of a block `r` of 16 lanes, and of 16 blocks of one lane.
            let mut block = [[0; PAD]; 16];
            for (l, &w) in row.iter().enumerate() {
                (block[6][l], block[7][l]) = (w as u32, (w >> 32) as u32);
            }
            let mut all = [0.0; PAD];
            normals_of(&k, &streams, r as u64, &block, 3, &mut all);
            for l in 0..PAD {
                let mut one_block = [[0; 1]; 16];
                (one_block[6][0], one_block[7][0]) = (block[6][l], block[7][l]);
                let mut one = [0.0];
                let stream = [[streams[0][l]], [streams[1][l]]];
                normals_of(&k, &stream, r as u64, &one_block, 3, &mut one);
                assert_eq!(all[l].to_bits(), one[0].to_bits(), "row {r} lane {l}");
                slow += !ziggurat::accepted(row[l]) as usize;
            }
        }
        assert!(slow > 5, "the fallback ran {slow} times");
    }

    #[test]
    fn the_tail_and_the_wedges_have_their_mass() {
        // 10⁷ draws: |n| beyond R (the tail's own sampler) as often as 2·Φ(−R) says, and the
        // histogram of |n| in bins of 0.05 (most bins hold wedges) within a χ² bound.
        let n = 10_000_000;
        let x = normals(11, Purpose::Slip, 5, n);
        let cdf = |v: f64| 1.0 - erfc(v / std::f64::consts::SQRT_2); // P(|n| < v)
        let beyond = x.iter().filter(|v| v.abs() > ziggurat::R).count() as f64;
        let want = n as f64 * (1.0 - cdf(ziggurat::R));
        assert!(
            (beyond - want).abs() < 5.0 * want.sqrt(),
            "{beyond} beyond R, want {want}"
        );
        let bins = 90;
        let mut count = vec![0.0; bins];
        for v in &x {
            let b = (v.abs() / 0.05) as usize;
            if b < bins {
                count[b] += 1.0;
            }
        }
        let chi2: f64 = (0..bins)
            .map(|b| {
                let e = n as f64 * (cdf(0.05 * (b + 1) as f64) - cdf(0.05 * b as f64));
                (count[b] - e) * (count[b] - e) / e
            })
            .sum();
        let dof = bins as f64;
        assert!(
            chi2 < dof + 6.0 * (2.0 * dof).sqrt(),
            "χ² {chi2} on {bins} bins"
        );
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
