//! The few vector operations the lane kernel needs, for each instruction set: `f64` itself (one
//! lane; other architectures and the unit tests), SSE2 (2 lanes, baseline x86-64), AVX2 (4) and
//! AVX-512F (8). Each is an exact IEEE operation or a bit operation, so every implementation gives
//! the same bits lane for lane. The compiler's auto-vectoriser does not reliably vectorise the
//! long lane loop, so the vectors are written out.
//!
//! The x86 types hold registers of their instruction set; they are private to the kernel, which
//! creates them only inside functions compiled for that set and entered after the CPU reported it
//! (see [`super::Path`]). That is the invariant every `SAFETY` comment below relies on.

use super::ziggurat::Affine;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// A vector of `WIDTH` doubles with a matching mask type.
pub(super) trait Vector:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    type Mask: Copy
        + BitAnd<Output = Self::Mask>
        + BitOr<Output = Self::Mask>
        + Not<Output = Self::Mask>;
    const WIDTH: usize;
    fn splat(x: f64) -> Self;
    /// The first `WIDTH` entries of `a`.
    fn load(a: &[f64]) -> Self;
    fn store(self, a: &mut [f64]);
    /// Stores the lanes where `m` holds, leaving the others of `a`, which holds `old`, as they
    /// are: `select(m, self, old).store(a)`, or a masked store (then `old` is not used, and a
    /// load that made it is dead code).
    #[inline(always)]
    fn store_where(self, m: Self::Mask, old: Self, a: &mut [f64]) {
        Self::select(m, self, old).store(a)
    }
    fn abs(self) -> Self;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn eq(self, o: Self) -> Self::Mask;
    /// `m ? a : b` lane by lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    fn any(m: Self::Mask) -> bool;

    #[inline(always)]
    fn gt(self, o: Self) -> Self::Mask {
        o.lt(self)
    }

    #[inline(always)]
    fn ge(self, o: Self) -> Self::Mask {
        o.le(self)
    }

    /// `o > self ? o : self` lane by lane (`self` where either is NaN); x86's `max` instruction
    /// with `o` first is exactly that.
    #[inline(always)]
    fn max_or_self(self, o: Self) -> Self {
        Self::select(o.gt(self), o, self)
    }

    /// See [`super::trig::to_quadrant`]; every implementation gives the same bits.
    #[inline(always)]
    fn to_quadrant(t: Self, sin_r: Self, cos_r: Self) -> (Self, Self) {
        super::trig::to_quadrant(t, sin_r, cos_r)
    }

    /// [`super::ziggurat::fast`] on 16 lanes, with the same bits; an instruction set may write
    /// it out.
    #[inline(always)]
    fn ziggurat(words: &[u32; 16], out: &mut [f64; 16], a: Affine) -> u32 {
        super::ziggurat::fast(words, out, a)
    }
}

impl Vector for f64 {
    type Mask = bool;
    const WIDTH: usize = 1;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn load(a: &[f64]) -> Self {
        a[0]
    }
    #[inline(always)]
    fn store(self, a: &mut [f64]) {
        a[0] = self;
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
}

/// Implements the arithmetic operators of a register wrapper with the given intrinsics.
#[cfg(target_arch = "x86_64")]
macro_rules! arith {
    ($t:ident, $add:ident, $sub:ident, $mul:ident, $div:ident, $xor:ident, $set1:ident) => {
        impl Add for $t {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                // SAFETY: see the module comment.
                Self(unsafe { $add(self.0, o.0) })
            }
        }
        impl Sub for $t {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                // SAFETY: see the module comment.
                Self(unsafe { $sub(self.0, o.0) })
            }
        }
        impl Mul for $t {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                // SAFETY: see the module comment.
                Self(unsafe { $mul(self.0, o.0) })
            }
        }
        impl Div for $t {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                // SAFETY: see the module comment.
                Self(unsafe { $div(self.0, o.0) })
            }
        }
        impl Neg for $t {
            type Output = Self;
            /// Flips the sign bit, as `f64`'s negation does.
            #[inline(always)]
            fn neg(self) -> Self {
                // SAFETY: see the module comment.
                Self(unsafe { $xor(self.0, $set1(-0.0)) })
            }
        }
    };
}

/// Implements the operators of a mask held in a register of doubles (all bits set = true).
#[cfg(target_arch = "x86_64")]
macro_rules! vector_mask {
    ($m:ident, $and:ident, $or:ident, $xor:ident, $ones:expr) => {
        impl BitAnd for $m {
            type Output = Self;
            #[inline(always)]
            fn bitand(self, o: Self) -> Self {
                // SAFETY: see the module comment.
                Self(unsafe { $and(self.0, o.0) })
            }
        }
        impl BitOr for $m {
            type Output = Self;
            #[inline(always)]
            fn bitor(self, o: Self) -> Self {
                // SAFETY: see the module comment.
                Self(unsafe { $or(self.0, o.0) })
            }
        }
        impl Not for $m {
            type Output = Self;
            #[inline(always)]
            fn not(self) -> Self {
                // SAFETY: see the module comment.
                Self(unsafe { $xor(self.0, $ones) })
            }
        }
    };
}

#[cfg(target_arch = "x86_64")]
pub(super) use x86::{Avx2, Avx512, Sse2};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;
    use std::arch::x86_64::*;

    /// Two lanes in an SSE2 register (baseline x86-64).
    #[derive(Clone, Copy)]
    pub struct Sse2(__m128d);
    #[derive(Clone, Copy)]
    pub struct Sse2Mask(__m128d);

    arith!(
        Sse2,
        _mm_add_pd,
        _mm_sub_pd,
        _mm_mul_pd,
        _mm_div_pd,
        _mm_xor_pd,
        _mm_set1_pd
    );
    vector_mask!(
        Sse2Mask,
        _mm_and_pd,
        _mm_or_pd,
        _mm_xor_pd,
        _mm_cmpeq_pd(_mm_setzero_pd(), _mm_setzero_pd())
    );

    impl Vector for Sse2 {
        type Mask = Sse2Mask;
        const WIDTH: usize = 2;
        #[inline(always)]
        fn splat(x: f64) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm_set1_pd(x) })
        }
        #[inline(always)]
        fn load(a: &[f64]) -> Self {
            let a = &a[..2];
            // SAFETY: `a` holds 2 doubles; see the module comment.
            Self(unsafe { _mm_loadu_pd(a.as_ptr()) })
        }
        #[inline(always)]
        fn store(self, a: &mut [f64]) {
            let a = &mut a[..2];
            // SAFETY: `a` holds 2 doubles; see the module comment.
            unsafe { _mm_storeu_pd(a.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm_andnot_pd(_mm_set1_pd(-0.0), self.0) })
        }
        #[inline(always)]
        fn lt(self, o: Self) -> Sse2Mask {
            // SAFETY: see the module comment.
            Sse2Mask(unsafe { _mm_cmplt_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn le(self, o: Self) -> Sse2Mask {
            // SAFETY: see the module comment.
            Sse2Mask(unsafe { _mm_cmple_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn eq(self, o: Self) -> Sse2Mask {
            // SAFETY: see the module comment.
            Sse2Mask(unsafe { _mm_cmpeq_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn select(m: Sse2Mask, a: Self, b: Self) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm_or_pd(_mm_and_pd(m.0, a.0), _mm_andnot_pd(m.0, b.0)) })
        }
        #[inline(always)]
        fn any(m: Sse2Mask) -> bool {
            // SAFETY: see the module comment.
            unsafe { _mm_movemask_pd(m.0) != 0 }
        }
        #[inline(always)]
        fn max_or_self(self, o: Self) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm_max_pd(o.0, self.0) })
        }
    }

    /// Four lanes in an AVX register.
    #[derive(Clone, Copy)]
    pub struct Avx2(__m256d);
    #[derive(Clone, Copy)]
    pub struct Avx2Mask(__m256d);

    arith!(
        Avx2,
        _mm256_add_pd,
        _mm256_sub_pd,
        _mm256_mul_pd,
        _mm256_div_pd,
        _mm256_xor_pd,
        _mm256_set1_pd
    );
    vector_mask!(
        Avx2Mask,
        _mm256_and_pd,
        _mm256_or_pd,
        _mm256_xor_pd,
        _mm256_castsi256_pd(_mm256_set1_epi64x(-1))
    );

    impl Vector for Avx2 {
        type Mask = Avx2Mask;
        const WIDTH: usize = 4;
        #[inline(always)]
        fn ziggurat(words: &[u32; 16], out: &mut [f64; 16], a: Affine) -> u32 {
            // SAFETY: see the module comment.
            unsafe { super::super::ziggurat::fast_avx2(words, out, a) }
        }
        #[inline(always)]
        fn splat(x: f64) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm256_set1_pd(x) })
        }
        #[inline(always)]
        fn load(a: &[f64]) -> Self {
            let a = &a[..4];
            // SAFETY: `a` holds 4 doubles; see the module comment.
            Self(unsafe { _mm256_loadu_pd(a.as_ptr()) })
        }
        #[inline(always)]
        fn store(self, a: &mut [f64]) {
            let a = &mut a[..4];
            // SAFETY: `a` holds 4 doubles; see the module comment.
            unsafe { _mm256_storeu_pd(a.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
        }
        #[inline(always)]
        fn lt(self, o: Self) -> Avx2Mask {
            // SAFETY: see the module comment.
            Avx2Mask(unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn le(self, o: Self) -> Avx2Mask {
            // SAFETY: see the module comment.
            Avx2Mask(unsafe { _mm256_cmp_pd::<_CMP_LE_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn eq(self, o: Self) -> Avx2Mask {
            // SAFETY: see the module comment.
            Avx2Mask(unsafe { _mm256_cmp_pd::<_CMP_EQ_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn select(m: Avx2Mask, a: Self, b: Self) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm256_blendv_pd(b.0, a.0, m.0) })
        }
        #[inline(always)]
        fn any(m: Avx2Mask) -> bool {
            // SAFETY: see the module comment.
            unsafe { _mm256_movemask_pd(m.0) != 0 }
        }
        #[inline(always)]
        fn max_or_self(self, o: Self) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm256_max_pd(o.0, self.0) })
        }

        /// As AVX-512's: `blendv` reads the swap from bit 0 moved to the sign bit.
        #[inline(always)]
        fn to_quadrant(t: Self, sin_r: Self, cos_r: Self) -> (Self, Self) {
            // SAFETY: see the module comment.
            unsafe {
                let q = _mm256_castpd_si256(t.0);
                let one = _mm256_set1_epi64x(1);
                let two = _mm256_set1_epi64x(2);
                let odd = _mm256_castsi256_pd(_mm256_slli_epi64::<63>(q));
                let s = _mm256_blendv_pd(sin_r.0, cos_r.0, odd);
                let c = _mm256_blendv_pd(cos_r.0, sin_r.0, odd);
                let sin_sign = _mm256_slli_epi64::<62>(_mm256_and_si256(q, two));
                let cos_sign =
                    _mm256_slli_epi64::<62>(_mm256_and_si256(_mm256_add_epi64(q, one), two));
                (
                    Self(_mm256_xor_pd(s, _mm256_castsi256_pd(sin_sign))),
                    Self(_mm256_xor_pd(c, _mm256_castsi256_pd(cos_sign))),
                )
            }
        }
    }

    /// Eight lanes in an AVX-512 register; masks in a mask register.
    #[derive(Clone, Copy)]
    pub struct Avx512(__m512d);
    #[derive(Clone, Copy)]
    pub struct Avx512Mask(__mmask8);

    arith!(
        Avx512,
        _mm512_add_pd,
        _mm512_sub_pd,
        _mm512_mul_pd,
        _mm512_div_pd,
        xor512,
        _mm512_set1_pd
    );

    /// `_mm512_xor_pd` needs AVX-512DQ; AVX-512F has the integer form.
    #[inline(always)]
    unsafe fn xor512(a: __m512d, b: __m512d) -> __m512d {
        // SAFETY: see the module comment.
        unsafe {
            _mm512_castsi512_pd(_mm512_xor_si512(
                _mm512_castpd_si512(a),
                _mm512_castpd_si512(b),
            ))
        }
    }

    impl BitAnd for Avx512Mask {
        type Output = Self;
        #[inline(always)]
        fn bitand(self, o: Self) -> Self {
            Self(self.0 & o.0)
        }
    }
    impl BitOr for Avx512Mask {
        type Output = Self;
        #[inline(always)]
        fn bitor(self, o: Self) -> Self {
            Self(self.0 | o.0)
        }
    }
    impl Not for Avx512Mask {
        type Output = Self;
        #[inline(always)]
        fn not(self) -> Self {
            Self(!self.0)
        }
    }

    impl Vector for Avx512 {
        type Mask = Avx512Mask;
        const WIDTH: usize = 8;
        #[inline(always)]
        fn ziggurat(words: &[u32; 16], out: &mut [f64; 16], a: Affine) -> u32 {
            // SAFETY: see the module comment.
            unsafe { super::super::ziggurat::fast_avx512(words, out, a) }
        }
        #[inline(always)]
        fn splat(x: f64) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm512_set1_pd(x) })
        }
        #[inline(always)]
        fn load(a: &[f64]) -> Self {
            let a = &a[..8];
            // SAFETY: `a` holds 8 doubles; see the module comment.
            Self(unsafe { _mm512_loadu_pd(a.as_ptr()) })
        }
        #[inline(always)]
        fn store(self, a: &mut [f64]) {
            let a = &mut a[..8];
            // SAFETY: `a` holds 8 doubles; see the module comment.
            unsafe { _mm512_storeu_pd(a.as_mut_ptr(), self.0) }
        }
        /// A masked store: no load, no blend.
        #[inline(always)]
        fn store_where(self, m: Avx512Mask, _: Self, a: &mut [f64]) {
            let a = &mut a[..8];
            // SAFETY: `a` holds 8 doubles; see the module comment.
            unsafe { _mm512_mask_storeu_pd(a.as_mut_ptr(), m.0, self.0) }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm512_abs_pd(self.0) })
        }
        #[inline(always)]
        fn lt(self, o: Self) -> Avx512Mask {
            // SAFETY: see the module comment.
            Avx512Mask(unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn le(self, o: Self) -> Avx512Mask {
            // SAFETY: see the module comment.
            Avx512Mask(unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn eq(self, o: Self) -> Avx512Mask {
            // SAFETY: see the module comment.
            Avx512Mask(unsafe { _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn select(m: Avx512Mask, a: Self, b: Self) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm512_mask_blend_pd(m.0, b.0, a.0) })
        }
        #[inline(always)]
        fn any(m: Avx512Mask) -> bool {
            m.0 != 0
        }
        #[inline(always)]
        fn max_or_self(self, o: Self) -> Self {
            // SAFETY: see the module comment.
            Self(unsafe { _mm512_max_pd(o.0, self.0) })
        }

        /// The quadrant from the low two bits of `t`'s mantissa (`t` lies in [2⁵², 2⁵³), where the
        /// mantissa is `2⁵¹ + j`): swap where bit 0 is set, then the sign bits from bit 1.
        #[inline(always)]
        fn to_quadrant(t: Self, sin_r: Self, cos_r: Self) -> (Self, Self) {
            // SAFETY: see the module comment.
            unsafe {
                let q = _mm512_castpd_si512(t.0);
                let one = _mm512_set1_epi64(1);
                let two = _mm512_set1_epi64(2);
                let odd = _mm512_test_epi64_mask(q, one);
                let s = _mm512_mask_blend_pd(odd, sin_r.0, cos_r.0);
                let c = _mm512_mask_blend_pd(odd, cos_r.0, sin_r.0);
                let sin_sign = _mm512_slli_epi64::<62>(_mm512_and_si512(q, two));
                let cos_sign =
                    _mm512_slli_epi64::<62>(_mm512_and_si512(_mm512_add_epi64(q, one), two));
                (
                    Self(xor512(s, _mm512_castsi512_pd(sin_sign))),
                    Self(xor512(c, _mm512_castsi512_pd(cos_sign))),
                )
            }
        }
    }
}

/// Two vectors stepped together: twice the independent work per instruction stream, which hides
/// the latency of the step's long dependency chain.
#[derive(Clone, Copy)]
pub(super) struct Pair<V>(V, V);

macro_rules! pair_op {
    ($tr:ident, $f:ident) => {
        impl<V: Vector> $tr for Pair<V> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                Pair(self.0.$f(o.0), self.1.$f(o.1))
            }
        }
    };
}
pair_op!(Add, add);
pair_op!(Sub, sub);
pair_op!(Mul, mul);
pair_op!(Div, div);

impl<V: Vector> Neg for Pair<V> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Pair(-self.0, -self.1)
    }
}

#[derive(Clone, Copy)]
pub(super) struct PairMask<M>(M, M);

impl<M: BitAnd<Output = M>> BitAnd for PairMask<M> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        PairMask(self.0 & o.0, self.1 & o.1)
    }
}
impl<M: BitOr<Output = M>> BitOr for PairMask<M> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        PairMask(self.0 | o.0, self.1 | o.1)
    }
}
impl<M: Not<Output = M>> Not for PairMask<M> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        PairMask(!self.0, !self.1)
    }
}

impl<V: Vector> Vector for Pair<V> {
    type Mask = PairMask<V::Mask>;
    const WIDTH: usize = 2 * V::WIDTH;
    #[inline(always)]
    fn ziggurat(words: &[u32; 16], out: &mut [f64; 16], a: Affine) -> u32 {
        V::ziggurat(words, out, a)
    }
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Pair(V::splat(x), V::splat(x))
    }
    #[inline(always)]
    fn load(a: &[f64]) -> Self {
        Pair(V::load(a), V::load(&a[V::WIDTH..]))
    }
    #[inline(always)]
    fn store(self, a: &mut [f64]) {
        self.0.store(a);
        self.1.store(&mut a[V::WIDTH..]);
    }
    #[inline(always)]
    fn store_where(self, m: Self::Mask, old: Self, a: &mut [f64]) {
        self.0.store_where(m.0, old.0, a);
        self.1.store_where(m.1, old.1, &mut a[V::WIDTH..]);
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Pair(self.0.abs(), self.1.abs())
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self::Mask {
        PairMask(self.0.lt(o.0), self.1.lt(o.1))
    }
    #[inline(always)]
    fn le(self, o: Self) -> Self::Mask {
        PairMask(self.0.le(o.0), self.1.le(o.1))
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Self::Mask {
        PairMask(self.0.eq(o.0), self.1.eq(o.1))
    }
    #[inline(always)]
    fn select(m: Self::Mask, a: Self, b: Self) -> Self {
        Pair(V::select(m.0, a.0, b.0), V::select(m.1, a.1, b.1))
    }
    #[inline(always)]
    fn any(m: Self::Mask) -> bool {
        V::any(m.0) || V::any(m.1)
    }
    #[inline(always)]
    fn max_or_self(self, o: Self) -> Self {
        Pair(self.0.max_or_self(o.0), self.1.max_or_self(o.1))
    }
    #[inline(always)]
    fn to_quadrant(t: Self, sin_r: Self, cos_r: Self) -> (Self, Self) {
        let (a, b) = (
            V::to_quadrant(t.0, sin_r.0, cos_r.0),
            V::to_quadrant(t.1, sin_r.1, cos_r.1),
        );
        (Pair(a.0, b.0), Pair(a.1, b.1))
    }
}
