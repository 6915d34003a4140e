//! Lanes of `u32` for ChaCha ([`super::rng`]), written out per instruction set: adds, xors and
//! rotates, exact in every implementation. The compiler's vectoriser turned the portable form's
//! 16 rows of 16 lanes into scalar code or gathers depending on what surrounds it, at a cost of
//! several times the rounds themselves.
//!
//! The x86 types hold registers of their instruction set and are created only inside functions
//! compiled for it, as [`super::simd`]'s (the invariant the `SAFETY` comments rely on).

/// A row of ChaCha state: one word per lane of [`Words::Lanes`].
pub(super) trait Words: Copy {
    /// The lanes as an array.
    type Lanes: Copy;
    fn splat(x: u32) -> Self;
    fn load(a: &Self::Lanes) -> Self;
    fn store(self, a: &mut Self::Lanes);
    /// Wrapping add, lane by lane.
    fn add(self, o: Self) -> Self;
    /// `(self ^ o)` rotated left by `r` bits, lane by lane.
    fn xor_rotl(self, o: Self, r: u32) -> Self;
    /// [`super::ziggurat::fast`] on 16 lanes, with the same bits; an instruction set may write it
    /// out.
    #[inline(always)]
    fn ziggurat(words: &[u32; 16], out: &mut [f64; 16]) -> u32 {
        super::ziggurat::fast(words, out)
    }
}

/// One lane.
impl Words for u32 {
    type Lanes = [u32; 1];
    #[inline(always)]
    fn splat(x: u32) -> Self {
        x
    }
    #[inline(always)]
    fn load(a: &[u32; 1]) -> Self {
        a[0]
    }
    #[inline(always)]
    fn store(self, a: &mut [u32; 1]) {
        a[0] = self;
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.wrapping_add(o)
    }
    #[inline(always)]
    fn xor_rotl(self, o: Self, r: u32) -> Self {
        (self ^ o).rotate_left(r)
    }
}

/// Sixteen lanes, portable (other architectures).
impl Words for [u32; 16] {
    type Lanes = [u32; 16];
    #[inline(always)]
    fn splat(x: u32) -> Self {
        [x; 16]
    }
    #[inline(always)]
    fn load(a: &[u32; 16]) -> Self {
        *a
    }
    #[inline(always)]
    fn store(self, a: &mut [u32; 16]) {
        *a = self;
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        std::array::from_fn(|l| self[l].wrapping_add(o[l]))
    }
    #[inline(always)]
    fn xor_rotl(self, o: Self, r: u32) -> Self {
        std::array::from_fn(|l| (self[l] ^ o[l]).rotate_left(r))
    }
}

#[cfg(target_arch = "x86_64")]
pub(super) use x86::{Avx2Words, Avx512Words, Sse2Words};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Words;
    use std::arch::x86_64::*;

    /// Sixteen lanes in four SSE2 registers.
    #[derive(Clone, Copy)]
    pub struct Sse2Words([__m128i; 4]);
    /// Sixteen lanes in two AVX2 registers.
    #[derive(Clone, Copy)]
    pub struct Avx2Words([__m256i; 2]);
    /// Sixteen lanes in an AVX-512 register.
    #[derive(Clone, Copy)]
    pub struct Avx512Words(__m512i);

    impl Words for Sse2Words {
        type Lanes = [u32; 16];
        #[inline(always)]
        fn splat(x: u32) -> Self {
            // SAFETY: see the module comment.
            Self([unsafe { _mm_set1_epi32(x as i32) }; 4])
        }
        #[inline(always)]
        fn load(a: &[u32; 16]) -> Self {
            // SAFETY: `a` holds 16 words; see the module comment.
            Self(std::array::from_fn(|i| unsafe {
                _mm_loadu_si128(a[4 * i..].as_ptr().cast())
            }))
        }
        #[inline(always)]
        fn store(self, a: &mut [u32; 16]) {
            for (i, v) in self.0.into_iter().enumerate() {
                // SAFETY: `a` holds 16 words; see the module comment.
                unsafe { _mm_storeu_si128(a[4 * i..].as_mut_ptr().cast(), v) }
            }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            // SAFETY: see the module comment.
            Self(std::array::from_fn(|i| unsafe {
                _mm_add_epi32(self.0[i], o.0[i])
            }))
        }
        #[inline(always)]
        fn xor_rotl(self, o: Self, r: u32) -> Self {
            // SAFETY: see the module comment.
            Self(std::array::from_fn(|i| unsafe {
                let x = _mm_xor_si128(self.0[i], o.0[i]);
                let (l, rr) = (
                    _mm_cvtsi32_si128(r as i32),
                    _mm_cvtsi32_si128(32 - r as i32),
                );
                _mm_or_si128(_mm_sll_epi32(x, l), _mm_srl_epi32(x, rr))
            }))
        }
    }

    impl Words for Avx2Words {
        type Lanes = [u32; 16];
        #[inline(always)]
        fn splat(x: u32) -> Self {
            // SAFETY: see the module comment.
            Self([unsafe { _mm256_set1_epi32(x as i32) }; 2])
        }
        #[inline(always)]
        fn load(a: &[u32; 16]) -> Self {
            // SAFETY: `a` holds 16 words; see the module comment.
            Self(std::array::from_fn(|i| unsafe {
                _mm256_loadu_si256(a[8 * i..].as_ptr().cast())
            }))
        }
        #[inline(always)]
        fn store(self, a: &mut [u32; 16]) {
            for (i, v) in self.0.into_iter().enumerate() {
                // SAFETY: `a` holds 16 words; see the module comment.
                unsafe { _mm256_storeu_si256(a[8 * i..].as_mut_ptr().cast(), v) }
            }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            // SAFETY: see the module comment.
            Self(std::array::from_fn(|i| unsafe {
                _mm256_add_epi32(self.0[i], o.0[i])
            }))
        }
        #[inline(always)]
        fn xor_rotl(self, o: Self, r: u32) -> Self {
            // SAFETY: see the module comment.
            Self(std::array::from_fn(|i| unsafe {
                let x = _mm256_xor_si256(self.0[i], o.0[i]);
                let (l, rr) = (
                    _mm_cvtsi32_si128(r as i32),
                    _mm_cvtsi32_si128(32 - r as i32),
                );
                _mm256_or_si256(_mm256_sll_epi32(x, l), _mm256_srl_epi32(x, rr))
            }))
        }
    }

    impl Words for Avx512Words {
        type Lanes = [u32; 16];
        #[inline(always)]
        fn splat(x: u32) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm512_set1_epi32(x as i32) })
        }
        #[inline(always)]
        fn load(a: &[u32; 16]) -> Self {
            // SAFETY: `a` holds 16 words; see the module comment.
            Self(unsafe { _mm512_loadu_si512(a.as_ptr().cast()) })
        }
        #[inline(always)]
        fn store(self, a: &mut [u32; 16]) {
            // SAFETY: `a` holds 16 words; see the module comment.
            unsafe { _mm512_storeu_si512(a.as_mut_ptr().cast(), self.0) }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm512_add_epi32(self.0, o.0) })
        }
        #[inline(always)]
        fn xor_rotl(self, o: Self, r: u32) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe {
                _mm512_rolv_epi32(_mm512_xor_si512(self.0, o.0), _mm512_set1_epi32(r as i32))
            })
        }
        #[inline(always)]
        fn ziggurat(words: &[u32; 16], out: &mut [f64; 16]) -> u32 {
            // SAFETY: see the module comment.
            unsafe { super::super::ziggurat::fast_avx512(words, out) }
        }
    }
}
