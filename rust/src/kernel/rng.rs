//! Random normals in the lanes: ARS ([`super::ars`]) for 16 streams at once, and the Ziggurat of
//! [`super::ziggurat`] on its words, so that the noise is drawn in the lanes, a few cycles a
//! normal, with the same bits on every CPU path.
//!
//! **Streams.** Sample `s`'s numbers for a purpose (pose noise, slip) are the 32-bit words
//! `y_0, y_1, …` of ARS-7 under the key `(seed, purpose)` (low and high 64 bits) at the counters
//! `(b, s)`, `b = 0, 1, …`: counter `b` gives `y_{4b} … y_{4b+3}`. All lanes of a group are at
//! the same step, so they share `b` and differ only in their stream: one call of
//! [`super::ars::block16`] makes words `16·c … 16·c + 15` (a *block* `c`, four counters) for each
//! of 16 rollouts.
//!
//! **Normals.** Normal `j` of a stream is the Ziggurat on word `y_j` (see [`super::ziggurat`] for
//! the bits). The 0.24 % of words it does not accept at once draw their further words from a
//! stream of their own, so that no lane's normal depends on another's: normal `j`'s retry words
//! are SplitMix64 (Steele, Lea & Flood 2014) from the state `σ = mix(mix(h ^ s) ^ j)`, with
//! `h = mix(mix(seed) ^ purpose)` and `mix` SplitMix64's finaliser: word `b` (from 0) is
//! `mix(σ + (b + 1)·γ)`, `γ = 0x9e3779b97f4a7c15` — a few multiplies, where a block of its own
//! would cost a hundred cycles a retry. Nearly all retries need one or two words. Step `k`
//! uses normals `n_{3k}, n_{3k+1}, n_{3k+2}` of the pose-noise stream (x, y, θ) and `n_{2k},
//! n_{2k+1}` of the slip stream (right, left wheel).
//!
//! The Ziggurat's integer work and table lookups are written out for AVX-512 and AVX2, and a
//! loop over the lanes' arrays elsewhere. All of it is exact, and so is the one multiply of an
//! accepted normal: every path gives the same bits.

// Lane loops index several arrays by the same lane: written as index loops for the vectoriser.
#![allow(clippy::needless_range_loop)]

use super::ars;
#[cfg(test)]
use super::lanes::PAD;
use super::simd::Vector;
use super::ziggurat::{self, Affine};
use crate::scenario::Purpose;

/// Steps of noise drawn per refill of a chunk: 3 blocks of pose noise (48 normals), 2 of slip.
pub(super) const FILL: usize = 16;

/// SplitMix64's increment.
const GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// SplitMix64's finaliser (Stafford's mix 13): a bijection of `u64`.
#[inline(always)]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The keys of `(seed, purpose)`'s streams: ARS's and the retries' `h` (see the module doc).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Key {
    pub ars: [u64; 2],
    retry: u64,
}

/// The keys of `(seed, purpose)`.
pub(crate) fn key(seed: u64, purpose: Purpose) -> Key {
    let p = purpose as u64;
    Key {
        ars: [seed, p],
        retry: mix(mix(seed) ^ p),
    }
}

/// Block `counter` of one stream (words `16·counter … 16·counter + 15`), as one lane of
/// [`ars::block16`].
pub(crate) fn block1(key: &Key, stream: u64, counter: u64) -> [u32; 16] {
    ars::block_lane(key.ars, stream, counter)
}

/// Normal `j`'s retry words for stream `stream` (see the module doc).
struct Retry(u64);

impl Retry {
    fn new(key: &Key, stream: u64, j: u64) -> Self {
        Self(mix(mix(key.retry ^ stream) ^ j))
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(GAMMA);
        mix(self.0)
    }
}

/// Normal `normal` of each lane's stream (`streams`: low and high words of the stream numbers)
/// under `key`, from the lanes' `words` for it (word `16·c + i` of [`block`] `c` for normal
/// `16·c + i`): `out` as [`ziggurat::fast`] (or an instruction set's form of it) left it, with
/// the lanes it `rejected` (bit `l` for lane `l`) completed, made `a.apply(n)` as the fast path
/// made the others.
#[inline(always)]
pub(super) fn complete<const L: usize>(
    key: &Key,
    streams: &[[u32; L]; 2],
    normal: u64,
    words: &[u32; L],
    mut rejected: u32,
    out: &mut [f64; L],
    a: Affine,
) {
    while rejected != 0 {
        let l = rejected.trailing_zeros() as usize;
        rejected &= rejected - 1;
        let stream = u64::from(streams[0][l]) | (u64::from(streams[1][l]) << 32);
        let mut retry = Retry::new(key, stream, normal);
        out[l] = a.apply(ziggurat::slow(words[l], || retry.next()));
    }
}

/// Steps `FILL·fill … FILL·(fill + 1) − 1` of `A` normals a step for 16 lanes: normal `A·k + a` of
/// the fill — normal `A·FILL·fill + A·k + a` of each lane's stream, from its blocks
/// `BLOCKS·fill …` (`BLOCKS = A·FILL/16`) — into `out[k][a]`, by `V`'s form of
/// [`ziggurat::fast`] and then [`complete`], made `affine[a].apply(n)` as they are drawn (in
/// registers: a pass of its own over the rows measured about 3 % slower with all three
/// disturbances on); rows `A..R` of each step are left as they are.
#[inline(always)]
pub(super) fn fill<V: Vector, const A: usize, const R: usize, const BLOCKS: usize>(
    key: &Key,
    streams: &[[u32; 16]; 2],
    fill: u64,
    affine: [Affine; A],
    out: &mut [[[f64; 16]; R]; FILL],
) {
    debug_assert!(16 * BLOCKS == A * FILL && A <= R);
    let mut x = [[0; 16]; 16];
    for b in 0..BLOCKS {
        let counter = BLOCKS as u64 * fill + b as u64;
        ars::block16(key.ars, counter, streams, &mut x);
        for i in 0..16 {
            let j = 16 * b + i;
            let out = &mut out[j / A][j % A];
            let a = affine[j % A];
            let rejected = V::ziggurat(&x[i], out, a);
            complete(
                key,
                streams,
                16 * counter + i as u64,
                &x[i],
                rejected,
                out,
                a,
            );
        }
    }
}

/// `n` consecutive normals of stream `sample` for `(seed, purpose)`, starting at normal 0: the
/// numbers every lane draws (one lane of [`block1`] and [`complete`]), for tests and for users
/// who want to see the noise.
pub fn normals(seed: u64, purpose: Purpose, sample: u64, n: usize) -> Vec<f64> {
    let key = key(seed, purpose);
    let streams = [[sample as u32], [(sample >> 32) as u32]];
    let mut out = Vec::with_capacity(n + 16);
    let mut counter = 0;
    while out.len() < n {
        let x = block1(&key, sample, counter).map(|w| [w]);
        for i in 0..16 {
            let mut z = [0.0];
            let rejected = ziggurat::fast(&x[i], &mut z, Affine::IDENTITY);
            let normal = 16 * counter + i as u64;
            complete(
                &key,
                &streams,
                normal,
                &x[i],
                rejected,
                &mut z,
                Affine::IDENTITY,
            );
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

    #[test]
    fn each_lane_of_a_block_is_its_streams_block() {
        for (seed, purpose) in [(0, Purpose::PoseNoise), (u64::MAX - 3, Purpose::Slip)] {
            let samples: [u64; PAD] =
                std::array::from_fn(|l| [0, 1, 7, 1 << 33, u64::MAX][l % 5].wrapping_add(l as u64));
            let streams = [samples.map(|s| s as u32), samples.map(|s| (s >> 32) as u32)];
            let k = key(seed, purpose);
            let mut x = [[0; PAD]; 16];
            for counter in 0..5 {
                ars::block16(k.ars, counter, &streams, &mut x);
                for (l, &s) in samples.iter().enumerate() {
                    let want = block1(&k, s, counter);
                    for i in 0..16 {
                        assert_eq!(x[i][l], want[i], "block {counter} word {i} lane {l}");
                    }
                }
            }
        }
        // Purposes and seeds key different streams.
        let a = block1(&key(5, Purpose::Slip), 9, 0);
        assert_ne!(a, block1(&key(5, Purpose::PoseNoise), 9, 0));
        assert_ne!(a, block1(&key(6, Purpose::Slip), 9, 0));
        assert_ne!(a, block1(&key(5, Purpose::Slip), 10, 0));
    }

    #[test]
    fn retry_words_are_splitmix64() {
        // SplitMix64's published outputs for the state 1234567 (Vigna's splitmix64.c).
        let mut r = Retry(1_234_567);
        let want: [u64; 5] = [
            6_457_827_717_110_365_317,
            3_203_168_211_198_807_973,
            9_817_491_932_198_370_423,
            4_593_380_528_125_082_431,
            16_408_922_859_458_223_821,
        ];
        for w in want {
            assert_eq!(r.next(), w);
        }
        // Each (stream, normal) has its own state.
        let k = key(3, Purpose::Slip);
        let firsts: std::collections::HashSet<u64> = (0..64)
            .flat_map(|s| (0..64).map(move |j| Retry::new(&k, s, j).next()))
            .collect();
        assert_eq!(firsts.len(), 64 * 64);
    }

    /// Words of a stream whose normals include some from every path of the Ziggurat.
    fn words(n: usize) -> Vec<u32> {
        let k = key(1, Purpose::Slip);
        (0..n.div_ceil(16) as u64)
            .flat_map(|c| block1(&k, 2, c))
            .take(n)
            .collect()
    }

    #[test]
    fn normals_are_the_reference_loops_ziggurat() {
        // The reference builds its own boxes with libm and draws its own retry words: the same
        // normals, up to the tables' rounding, which the stack of boxes amplifies toward the top
        // ones.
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
        // The fallback runs as often as the boxes say (within 5σ), tail included: 0.24 %.
        let w = words(n);
        let slow = w.iter().filter(|&&w| !ziggurat::accepted(w)).count() as f64 / n as f64;
        let p = ziggurat::rejected_fraction();
        assert!((0.002..0.003).contains(&p), "{p}");
        assert!(
            (slow - p).abs() < 5.0 * (p / n as f64).sqrt(),
            "{slow} against {p}"
        );
    }

    #[test]
    fn every_lane_draws_what_one_lane_draws() {
        let w = words(4000);
        let k = key(9, Purpose::PoseNoise);
        let samples: [u64; PAD] = std::array::from_fn(|l| l as u64 * 0x1_0000_0001);
        let streams = [samples.map(|s| s as u32), samples.map(|s| (s >> 32) as u32)];
        let mut slow = 0;
        for (r, row) in w.chunks_exact(PAD).enumerate() {
            // The words as normal 16·r + 3 (word 3 of block r) of 16 lanes, and of each lane alone.
            let words: [u32; PAD] = row.try_into().expect("PAD words");
            let normal = 16 * r as u64 + 3;
            let mut all = [0.0; PAD];
            // A slip's factors: the fallback's lanes made so as the others.
            let a = Affine {
                scale: 0.05,
                offset: Some(1.0),
            };
            let rejected = ziggurat::fast(&words, &mut all, a);
            complete(&k, &streams, normal, &words, rejected, &mut all, a);
            for l in 0..PAD {
                let word = [words[l]];
                let mut one = [0.0];
                let stream = [[streams[0][l]], [streams[1][l]]];
                let rejected = ziggurat::fast(&word, &mut one, Affine::IDENTITY);
                let identity = Affine::IDENTITY;
                complete(&k, &stream, normal, &word, rejected, &mut one, identity);
                let one = [a.apply(one[0])];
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
