//! ARS (Salmon, Moraes, Dror & Shaw 2011, "Parallel random numbers: as easy as 1, 2, 3"): a
//! counter-based generator made of the AES round, so that a block of four 32-bit words costs a
//! handful of `aesenc` instructions — one per round for four blocks at once with VAES on 512 bits.
//!
//! **The function**, as Random123's `ars4x32`: the 128-bit counter `c` and key `k` (two 64-bit
//! halves each, little-endian words), round keys `k_r = k + r·W` per 64-bit half (wrapping),
//! `W = (0x9E3779B97F4A7C15, 0xBB67AE8584CAA73B)`, and
//! `x = aesenclast(aesenc(…aesenc(c ⊕ k_0, k_1)…, k_{R−1}), k_R)`: `R − 1` full AES rounds and a
//! last one without MixColumns. The four words are `x`'s, low first. The tests check Random123's
//! known answers at 10 rounds; the kernel uses [`ROUNDS`].
//!
//! **Three forms, the same bits:** VAES on 512 bits (four blocks an instruction), AES-NI on 128
//! bits, and the AES round in software (byte tables built at compile time from the S-box's
//! definition) for CPUs without AES-NI. Each call picks the fastest the CPU has; the tests check
//! every form against the others and against the known answers. AES is exactly specified, so the
//! choice cannot change a bit.

// Lane loops index several arrays by the same lane: written as index loops.
#![allow(clippy::needless_range_loop)]

/// Rounds of the kernel's streams. Salmon et al. find ARS with 5 rounds the fewest that pass
/// TestU01's BigCrush ("Crush-resistant"); Random123 uses 7 by default, which leaves two rounds
/// of margin, as we do.
pub(super) const ROUNDS: usize = 7;

/// The Weyl increment of the key schedule, low and high 64-bit halves.
const WEYL: [u64; 2] = [0x9E37_79B9_7F4A_7C15, 0xBB67_AE85_84CA_A73B];

/// Round key `r` of `key`.
#[inline(always)]
fn round_key(key: [u64; 2], r: usize) -> [u64; 2] {
    [
        key[0].wrapping_add((r as u64).wrapping_mul(WEYL[0])),
        key[1].wrapping_add((r as u64).wrapping_mul(WEYL[1])),
    ]
}

/// Multiplication by `x` in GF(2⁸) modulo AES's polynomial `x⁸ + x⁴ + x³ + x + 1`.
const fn xtime(a: u8) -> u8 {
    (a << 1) ^ if a & 0x80 != 0 { 0x1b } else { 0 }
}

const fn gf_mul(mut a: u8, mut b: u8) -> u8 {
    let mut p = 0;
    while b != 0 {
        if b & 1 != 0 {
            p ^= a;
        }
        a = xtime(a);
        b >>= 1;
    }
    p
}

/// AES's S-box from its definition (FIPS-197 §5.1.1): the inverse in GF(2⁸) (`a²⁵⁴`, 0 for 0),
/// then the affine map `b ⊕ (b ⋘ 1) ⊕ (b ⋘ 2) ⊕ (b ⋘ 3) ⊕ (b ⋘ 4) ⊕ 0x63`.
const fn sbox() -> [u8; 256] {
    let mut s = [0u8; 256];
    let mut a = 0;
    while a < 256 {
        // a^254 by square and multiply.
        let (mut inv, mut base, mut e) = (1u8, a as u8, 254u32);
        while e != 0 {
            if e & 1 != 0 {
                inv = gf_mul(inv, base);
            }
            base = gf_mul(base, base);
            e >>= 1;
        }
        let b = if a == 0 { 0 } else { inv };
        s[a] = b ^ b.rotate_left(1) ^ b.rotate_left(2) ^ b.rotate_left(3) ^ b.rotate_left(4) ^ 0x63;
        a += 1;
    }
    s
}

static SBOX: [u8; 256] = sbox();

/// SubBytes and MixColumns of one byte in row 0 of a column: `(2s, s, s, 3s)` as a
/// little-endian word; rows 1–3 are its rotations.
const fn mix_table() -> [u32; 256] {
    let s = sbox();
    let mut t = [0u32; 256];
    let mut a = 0;
    while a < 256 {
        let v = s[a];
        t[a] = u32::from_le_bytes([gf_mul(v, 2), v, v, gf_mul(v, 3)]);
        a += 1;
    }
    t
}

static MIX: [u32; 256] = mix_table();

/// `aesenc` (`last = false`) or `aesenclast` in software on a block's four little-endian words:
/// ShiftRows takes row `r` of output column `c` from input column `c + r`.
#[inline(always)]
fn round_soft(x: [u32; 4], k: [u64; 2], last: bool) -> [u32; 4] {
    let kw = [
        k[0] as u32,
        (k[0] >> 32) as u32,
        k[1] as u32,
        (k[1] >> 32) as u32,
    ];
    let byte = |c: usize, r: usize| ((x[(c + r) % 4] >> (8 * r)) & 0xff) as usize;
    std::array::from_fn(|c| {
        let w = if last {
            (0..4).fold(0, |w, r| w | u32::from(SBOX[byte(c, r)]) << (8 * r))
        } else {
            (0..4).fold(0, |w, r| w ^ MIX[byte(c, r)].rotate_left(8 * r as u32))
        };
        w ^ kw[c]
    })
}

/// ARS-`R` of counter `ctr` under `key` in software: the reference form, and the one for CPUs
/// without AES-NI.
pub(crate) fn block_soft<const R: usize>(key: [u64; 2], ctr: [u64; 2]) -> [u32; 4] {
    let c = [ctr[0] ^ key[0], ctr[1] ^ key[1]];
    let mut x = [
        c[0] as u32,
        (c[0] >> 32) as u32,
        c[1] as u32,
        (c[1] >> 32) as u32,
    ];
    for r in 1..=R {
        x = round_soft(x, round_key(key, r), r == R);
    }
    x
}

/// The counter of quarter `q` of block `counter`: a block is four ARS counters.
#[inline(always)]
fn quarter(counter: u64, q: usize) -> u64 {
    counter.wrapping_mul(4).wrapping_add(q as u64)
}

/// Block `counter` of one stream (its words `16·counter … 16·counter + 15`) in software: one lane
/// of [`block16`].
pub(crate) fn block_lane(key: [u64; 2], stream: u64, counter: u64) -> [u32; 16] {
    let mut w = [0; 16];
    for q in 0..4 {
        w[4 * q..4 * q + 4]
            .copy_from_slice(&block_soft::<ROUNDS>(key, [quarter(counter, q), stream]));
    }
    w
}

/// The kernel's words for 16 lanes: lane `l`'s words `16·counter … 16·counter + 15` of its
/// stream `s_l` (`streams`: low and high 32 bits) into `out[i][l]` — word `4q + k` is word `k`
/// of ARS-[`ROUNDS`] at counter `(4·counter + q, s_l)` under `key`.
pub(super) fn block16(
    key: [u64; 2],
    counter: u64,
    streams: &[[u32; 16]; 2],
    out: &mut [[u32; 16]; 16],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("vaes") {
            // SAFETY: the CPU has AVX-512F and VAES.
            return unsafe { x86::block16_vaes::<ROUNDS>(key, counter, streams, out) };
        }
        if is_x86_feature_detected!("aes") {
            // SAFETY: the CPU has AES-NI (and SSE2, as every x86-64 CPU).
            return unsafe { x86::block16_aesni::<ROUNDS>(key, counter, streams, out) };
        }
    }
    block16_soft::<ROUNDS>(key, counter, streams, out);
}

/// [`block16`] in software.
pub(super) fn block16_soft<const R: usize>(
    key: [u64; 2],
    counter: u64,
    streams: &[[u32; 16]; 2],
    out: &mut [[u32; 16]; 16],
) {
    for l in 0..16 {
        let stream = u64::from(streams[0][l]) | (u64::from(streams[1][l]) << 32);
        for q in 0..4 {
            let x = block_soft::<R>(key, [quarter(counter, q), stream]);
            for k in 0..4 {
                out[4 * q + k][l] = x[k];
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub(super) mod x86 {
    use super::{quarter, round_key};
    use std::arch::x86_64::*;

    /// A round key as a 128-bit register.
    #[inline(always)]
    unsafe fn key128(k: [u64; 2]) -> __m128i {
        _mm_set_epi64x(k[1] as i64, k[0] as i64)
    }

    /// [`super::block16`] with AES-NI: one block per instruction, four lanes transposed at a
    /// time.
    ///
    /// # Safety
    /// Only on a CPU with AES-NI.
    #[target_feature(enable = "aes,sse2")]
    pub unsafe fn block16_aesni<const R: usize>(
        key: [u64; 2],
        counter: u64,
        streams: &[[u32; 16]; 2],
        out: &mut [[u32; 16]; 16],
    ) {
        // Round keys 0..=R (R < 16).
        let mut keys = [_mm_setzero_si128(); 16];
        for (r, k) in keys.iter_mut().enumerate().take(R + 1) {
            *k = key128(round_key(key, r));
        }
        for p in 0..4 {
            for q in 0..4 {
                let mut x: [__m128i; 4] = std::array::from_fn(|k| {
                    let l = 4 * p + k;
                    let s = u64::from(streams[0][l]) | (u64::from(streams[1][l]) << 32);
                    _mm_xor_si128(key128([quarter(counter, q), s]), keys[0])
                });
                for r in 1..R {
                    for v in x.iter_mut() {
                        *v = _mm_aesenc_si128(*v, keys[r]);
                    }
                }
                for v in x.iter_mut() {
                    *v = _mm_aesenclast_si128(*v, keys[R]);
                }
                // Rows of words: word w of lanes 4p … 4p + 3.
                let t0 = _mm_unpacklo_epi32(x[0], x[1]);
                let t1 = _mm_unpacklo_epi32(x[2], x[3]);
                let t2 = _mm_unpackhi_epi32(x[0], x[1]);
                let t3 = _mm_unpackhi_epi32(x[2], x[3]);
                let rows = [
                    _mm_unpacklo_epi64(t0, t1),
                    _mm_unpackhi_epi64(t0, t1),
                    _mm_unpacklo_epi64(t2, t3),
                    _mm_unpackhi_epi64(t2, t3),
                ];
                for (w, row) in rows.into_iter().enumerate() {
                    // SAFETY: 4 words within row 4q + w of `out`, from lane 4p.
                    unsafe { _mm_storeu_si128(out[4 * q + w][4 * p..].as_mut_ptr().cast(), row) };
                }
            }
        }
    }

    /// [`super::block16`] with VAES on 512 bits: four blocks an instruction, the 128-bit lane
    /// `p` of register `k` holding sample lane `4p + k`, so that the transpose gives rows of
    /// sixteen lanes in order.
    ///
    /// # Safety
    /// Only on a CPU with AVX-512F and VAES.
    #[target_feature(enable = "avx512f,vaes")]
    pub unsafe fn block16_vaes<const R: usize>(
        key: [u64; 2],
        counter: u64,
        streams: &[[u32; 16]; 2],
        out: &mut [[u32; 16]; 16],
    ) {
        // Round keys 0..=R (R < 16), in every 128-bit lane.
        let mut keys = [_mm512_setzero_si512(); 16];
        for (r, k) in keys.iter_mut().enumerate().take(R + 1) {
            *k = _mm512_broadcast_i32x4(key128(round_key(key, r)));
        }
        // SAFETY: 16 words each.
        let (lo, hi) = unsafe {
            (
                _mm512_loadu_si512(streams[0].as_ptr().cast()),
                _mm512_loadu_si512(streams[1].as_ptr().cast()),
            )
        };
        // The streams' halves in words 2 and 3 of each 128-bit lane (words 0 and 1 are replaced
        // by the counter below).
        let s: [__m512i; 4] = std::array::from_fn(|k| {
            let k = k as i32;
            let idx = _mm512_setr_epi32(
                0,
                0,
                k,
                16 + k,
                0,
                0,
                4 + k,
                20 + k,
                0,
                0,
                8 + k,
                24 + k,
                0,
                0,
                12 + k,
                28 + k,
            );
            _mm512_permutex2var_epi32(lo, idx, hi)
        });
        for q in 0..4 {
            let c = _mm512_set1_epi64(quarter(counter, q) as i64);
            let mut x: [__m512i; 4] = std::array::from_fn(|k| {
                _mm512_xor_si512(_mm512_mask_blend_epi64(0b0101_0101, s[k], c), keys[0])
            });
            for r in 1..R {
                for v in x.iter_mut() {
                    *v = _mm512_aesenc_epi128(*v, keys[r]);
                }
            }
            for v in x.iter_mut() {
                *v = _mm512_aesenclast_epi128(*v, keys[R]);
            }
            let t0 = _mm512_unpacklo_epi32(x[0], x[1]);
            let t1 = _mm512_unpacklo_epi32(x[2], x[3]);
            let t2 = _mm512_unpackhi_epi32(x[0], x[1]);
            let t3 = _mm512_unpackhi_epi32(x[2], x[3]);
            let rows = [
                _mm512_unpacklo_epi64(t0, t1),
                _mm512_unpackhi_epi64(t0, t1),
                _mm512_unpacklo_epi64(t2, t3),
                _mm512_unpackhi_epi64(t2, t3),
            ];
            for (w, row) in rows.into_iter().enumerate() {
                // SAFETY: row 4q + w of `out` holds 16 words.
                unsafe { _mm512_storeu_si512(out[4 * q + w].as_mut_ptr().cast(), row) };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Random123's known answers for `ars4x32` at 10 rounds (`kat_vectors`): counter and key as
    /// four 32-bit words each, low first, and the four output words.
    const KAT: [([u32; 4], [u32; 4], [u32; 4]); 3] = [
        (
            [0; 4],
            [0; 4],
            [0x8d73ee19, 0x506401ef, 0x13c2dbe4, 0x0cbe9c0d],
        ),
        (
            [0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344],
            [0xa4093822, 0x299f31d0, 0x082efa98, 0xec4e6c89],
            [0xa516e7d6, 0x8357ad74, 0x5b59b3ec, 0x8763fff3],
        ),
        (
            [0xffffffff; 4],
            [0xffffffff, 0xffffffff, 0, 0],
            [0xbb3743b1, 0x9f635551, 0xecbc87fc, 0xa19478a9],
        ),
    ];

    fn halves(w: [u32; 4]) -> [u64; 2] {
        [
            u64::from(w[0]) | (u64::from(w[1]) << 32),
            u64::from(w[2]) | (u64::from(w[3]) << 32),
        ]
    }

    #[test]
    fn the_sbox_is_fips_197s() {
        // FIPS-197 Figure 7's first row and a few others.
        assert_eq!(SBOX[..8], [0x63, 0x7c, 0x77, 0x7b, 0xf2, 0x6b, 0x6f, 0xc5]);
        assert_eq!([SBOX[0x53], SBOX[0xff], SBOX[0x10]], [0xed, 0x16, 0xca]);
        let mut seen = [false; 256];
        for &b in SBOX.iter() {
            seen[b as usize] = true;
        }
        assert!(seen.iter().all(|&s| s), "a permutation");
    }

    #[test]
    fn software_ars_gives_random123s_known_answers() {
        for (ctr, key, want) in KAT {
            assert_eq!(block_soft::<10>(halves(key), halves(ctr)), want);
            // The tests' reference, on the `aes` crate's round, too.
            assert_eq!(
                super::super::reference_loop::ars(halves(key), halves(ctr), 10),
                want
            );
        }
    }

    #[test]
    fn software_ars_is_the_aes_crates() {
        let mut z = 0x243f_6a88_85a3_08d3_u64;
        let mut next = || {
            z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
            (z ^ (z >> 31)).wrapping_mul(0xbf58_476d_1ce4_e5b9)
        };
        for _ in 0..2000 {
            let (key, ctr) = ([next(), next()], [next(), next()]);
            assert_eq!(
                block_soft::<ROUNDS>(key, ctr),
                super::super::reference_loop::ars(key, ctr, ROUNDS as u64)
            );
        }
    }

    /// Streams with both halves in use, and counters across a carry.
    fn cases() -> Vec<([u64; 2], u64, [[u32; 16]; 2])> {
        let samples: [u64; 16] = std::array::from_fn(|l| {
            [0, 1, 7, 1 << 33, u64::MAX][l % 5].wrapping_add(0x1_0000_0001 * l as u64)
        });
        let streams = [samples.map(|s| s as u32), samples.map(|s| (s >> 32) as u32)];
        let mut v = Vec::new();
        for key in [[0, 0], [5, 2], [u64::MAX, 0x243f_6a88_85a3_08d3]] {
            for counter in [0, 1, 0x3fff_ffff_ffff_ffff] {
                v.push((key, counter, streams));
            }
        }
        v
    }

    #[test]
    fn every_lane_is_its_own_streams_blocks() {
        for (key, counter, streams) in cases() {
            let mut out = [[0; 16]; 16];
            block16_soft::<ROUNDS>(key, counter, &streams, &mut out);
            for l in 0..16 {
                let s = u64::from(streams[0][l]) | (u64::from(streams[1][l]) << 32);
                for q in 0..4u64 {
                    let x = block_soft::<ROUNDS>(key, [quarter(counter, q as usize), s]);
                    for k in 0..4 {
                        assert_eq!(out[4 * q as usize + k][l], x[k]);
                    }
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn aes_ni_and_vaes_give_the_softwares_bits() {
        let mut tested = 0;
        for (key, counter, streams) in cases() {
            for rounds in [ROUNDS, 10] {
                let mut want = [[0; 16]; 16];
                let mut got = [[0; 16]; 16];
                let soft = |o: &mut [[u32; 16]; 16]| match rounds {
                    10 => block16_soft::<10>(key, counter, &streams, o),
                    _ => block16_soft::<ROUNDS>(key, counter, &streams, o),
                };
                soft(&mut want);
                if is_x86_feature_detected!("aes") {
                    // SAFETY: the CPU has AES-NI.
                    unsafe {
                        match rounds {
                            10 => x86::block16_aesni::<10>(key, counter, &streams, &mut got),
                            _ => x86::block16_aesni::<ROUNDS>(key, counter, &streams, &mut got),
                        }
                    }
                    assert_eq!(got, want, "AES-NI, {rounds} rounds");
                    tested += 1;
                }
                if is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("vaes") {
                    got = [[0; 16]; 16];
                    // SAFETY: the CPU has AVX-512F and VAES.
                    unsafe {
                        match rounds {
                            10 => x86::block16_vaes::<10>(key, counter, &streams, &mut got),
                            _ => x86::block16_vaes::<ROUNDS>(key, counter, &streams, &mut got),
                        }
                    }
                    assert_eq!(got, want, "VAES, {rounds} rounds");
                    tested += 1;
                }
            }
        }
        eprintln!("{tested} hardware comparisons");
    }
}
