//! Eigenvalues of 3×3 matrices: closed-form cubic roots polished by Newton (tracked from sample
//! to sample along a reference, lane by lane), and Schur for the ill-conditioned products.

use super::C64;
use nalgebra::allocator::Allocator;
use nalgebra::linalg::balancing::balance_parlett_reinsch;
use nalgebra::{DMatrix, DefaultAllocator, DimDiff, DimSub, Matrix3, OMatrix, OVector, Schur, U1};

/// `(a, b, c)` of the characteristic polynomial `λ³ + aλ² + bλ + c` of a 3×3 matrix.
pub(super) fn charpoly(m: &Matrix3<f64>) -> (f64, f64, f64) {
    charpoly9(std::array::from_fn(|i| m[(i / 3, i % 3)]))
}

/// [`charpoly`] from the row-major entries: nalgebra's `trace` and 3×3 `determinant`, operation
/// for operation, so that either gives the same bits.
#[inline(always)]
pub(super) fn charpoly9(m: [f64; 9]) -> (f64, f64, f64) {
    let [m00, m01, m02, m10, m11, m12, m20, m21, m22] = m;
    let minors = m00 * m11 - m01 * m10 + m00 * m22 - m02 * m20 + m11 * m22 - m12 * m21;
    let trace = 0.0 + m00 + m11 + m22;
    let det = m00 * (m11 * m22 - m21 * m12) - m01 * (m10 * m22 - m20 * m12)
        + m02 * (m10 * m21 - m20 * m11);
    (-trace, minors, -det)
}

/// The depressed form `y³ + p y + q` of `λ³ + aλ² + bλ + c` under `λ = y − a/3`: `(p, q)`.
pub(super) fn depressed(a: f64, b: f64, c: f64) -> (f64, f64) {
    let a3 = a / 3.0;
    (b - a * a3, (2.0 * a3 * a3 - b) * a3 + c)
}

/// `λ³ + aλ² + bλ + c` at `r`.
#[inline]
pub(super) fn cubic_at(r: f64, a: f64, b: f64, c: f64) -> f64 {
    ((r + a) * r + b) * r + c
}

/// One real root of `λ³ + aλ² + bλ + c` in closed form: Cardano's formula (its cancellation-free
/// branch) with one real root, the trigonometric form (the largest root) with three.
pub(super) fn closed_form_root(a: f64, b: f64, c: f64) -> f64 {
    let (p, q) = depressed(a, b, c);
    let (hq, p3) = (0.5 * q, p / 3.0);
    let disc = hq * hq + p3 * p3 * p3;
    let y = if disc > 0.0 {
        let u = -(hq + disc.sqrt().copysign(hq)).cbrt();
        if u == 0.0 {
            0.0
        } else {
            u - p3 / u
        }
    } else {
        trig_root(p, q)
    };
    y - a / 3.0
}

/// The largest root `2√(−p/3) cos(acos(·)/3)` of `y³ + p y + q` when all three are real.
pub(super) fn trig_root(p: f64, q: f64) -> f64 {
    let m = (-p / 3.0).sqrt();
    if m == 0.0 {
        return 0.0;
    }
    let cos3 = (-0.5 * q / (m * m * m)).clamp(-1.0, 1.0);
    2.0 * m * (cos3.acos() / 3.0).cos()
}

/// Newton steps on the cubic from `r` while they reduce the residual; returns the root and
/// whether the residual reached rounding level (Horner's error bound, about `6ε` times the sum
/// of the terms' moduli).
pub(super) fn newton(r: f64, a: f64, b: f64, c: f64) -> (f64, bool) {
    let ([r], [ok]) = newton_lanes([r], &[a], &[b], &[c]);
    (r, ok)
}

/// [`newton`] on `L` cubics side by side: a lane stops where the scalar loop would break (a zero
/// residual or derivative, or a step that does not reduce the residual) and keeps its value while
/// the others go on, so each lane gives the scalar bits.
#[inline(always)]
pub(super) fn newton_lanes<const L: usize>(
    mut r: [f64; L],
    a: &[f64; L],
    b: &[f64; L],
    c: &[f64; L],
) -> ([f64; L], [bool; L]) {
    let mut f = [0.0; L];
    for l in 0..L {
        f[l] = cubic_at(r[l], a[l], b[l], c[l]);
    }
    let mut active = [true; L];
    for _ in 0..8 {
        let mut any = false;
        for l in 0..L {
            let df = (3.0 * r[l] + 2.0 * a[l]) * r[l] + b[l];
            let next = r[l] - f[l] / df;
            let f_next = cubic_at(next, a[l], b[l], c[l]);
            // `!(x >= y)`, not `x < y`: a NaN residual is taken, as the scalar loop takes it.
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            let go = active[l] & (f[l] != 0.0) & (df != 0.0) & !(f_next.abs() >= f[l].abs());
            r[l] = if go { next } else { r[l] };
            f[l] = if go { f_next } else { f[l] };
            active[l] = go;
            any |= go;
        }
        if !any {
            break;
        }
    }
    let mut ok = [false; L];
    for l in 0..L {
        let ra = r[l].abs();
        let scale = ((ra + a[l].abs()) * ra + b[l].abs()) * ra + c[l].abs();
        ok[l] = f[l].abs() <= 8.0 * f64::EPSILON * scale;
    }
    (r, ok)
}

/// The other two roots after deflating the real root `r`, the quadratic's constant term taken
/// from whichever of `b` or `c` loses fewer digits; returned after `r`.
pub(super) fn deflate(r: f64, a: f64, b: f64, c: f64) -> [C64; 3] {
    deflate_lanes(&[r], &[a], &[b], &[c]).get(0)
}

/// [`deflate`] on `L` cubics side by side, without branches (both sides of each choice are
/// computed and one is selected) so that it runs across lanes.
#[inline(always)]
pub(super) fn deflate_lanes<const L: usize>(
    r: &[f64; L],
    a: &[f64; L],
    b: &[f64; L],
    c: &[f64; L],
) -> Roots<L> {
    let mut z = Roots {
        r: *r,
        re1: [0.0; L],
        im1: [0.0; L],
        re2: [0.0; L],
        im2: [0.0; L],
    };
    for l in 0..L {
        let (r, a, b, c) = (r[l], a[l], b[l], c[l]);
        let sum = -(a + r);
        let (from_c, from_b) = (-c / r, b - r * sum);
        let prod = if r * r * r.abs() > c.abs() {
            from_c
        } else {
            from_b
        };
        let h = 0.5 * sum;
        let d = h * h - prod;
        // √d for a real pair, √(−d) for a complex one (the sign is lost to `copysign` in the
        // first).
        let root = d.abs().sqrt();
        let big = h + root.copysign(h);
        let ratio = prod / big;
        let small = if big == 0.0 { 0.0 } else { ratio };
        let real = d >= 0.0;
        z.re1[l] = if real { big } else { h };
        z.im1[l] = if real { 0.0 } else { root };
        z.re2[l] = if real { small } else { h };
        z.im2[l] = if real { 0.0 } else { -root };
    }
    z
}

/// The three roots of `λ³ + aλ² + bλ + c`: a closed-form real root polished by Newton, then the
/// deflated quadratic. The first root returned is real.
pub fn cubic_roots(a: f64, b: f64, c: f64) -> [C64; 3] {
    deflate(newton(closed_form_root(a, b, c), a, b, c).0, a, b, c)
}

/// The real root [`cubic_roots`] starts from.
pub(super) fn fresh_root(a: f64, b: f64, c: f64) -> f64 {
    newton(closed_form_root(a, b, c), a, b, c).0
}

/// Roots of `L` sequences of slowly varying cubics (one per reference sample) side by side:
/// Newton from the previous sample's real root, which needs no transcendental function, falling
/// back to [`cubic_roots`] in a lane where it does not converge. A lane's results depend only on
/// its own sequence, never on the other lanes or on threads.
#[derive(Default)]
pub(super) struct Tracker<const L: usize>(Option<[f64; L]>);

/// The roots of `L` cubics as [`deflate`] gives them, by lane: the real root `r`, then the other
/// two.
pub(super) struct Roots<const L: usize> {
    r: [f64; L],
    re1: [f64; L],
    im1: [f64; L],
    re2: [f64; L],
    im2: [f64; L],
}

impl<const L: usize> Roots<L> {
    pub(super) fn get(&self, l: usize) -> [C64; 3] {
        [
            C64::new(self.r[l], 0.0),
            C64::new(self.re1[l], self.im1[l]),
            C64::new(self.re2[l], self.im2[l]),
        ]
    }

    /// The largest real part of lane `l`.
    #[inline(always)]
    pub(super) fn max_re(&self, l: usize) -> f64 {
        self.r[l].max(self.re1[l]).max(self.re2[l])
    }
}

impl<const L: usize> Tracker<L> {
    #[inline(always)]
    pub(super) fn roots(&mut self, a: &[f64; L], b: &[f64; L], c: &[f64; L]) -> Roots<L> {
        let r = match self.0 {
            Some(r0) => {
                let (mut r, ok) = newton_lanes(r0, a, b, c);
                if !ok.iter().all(|&ok| ok) {
                    for l in 0..L {
                        if !ok[l] {
                            r[l] = fresh_root(a[l], b[l], c[l]);
                        }
                    }
                }
                r
            }
            None => std::array::from_fn(|l| fresh_root(a[l], b[l], c[l])),
        };
        self.0 = Some(r);
        deflate_lanes(&r, a, b, c)
    }
}

/// Sorted by decreasing real part (then decreasing imaginary part).
pub(super) fn sorted(mut z: [C64; 3]) -> [C64; 3] {
    // `+ 0.0` makes −0 and +0 equal.
    z.sort_by(|x, y| {
        (y.re + 0.0)
            .total_cmp(&(x.re + 0.0))
            .then(y.im.total_cmp(&x.im))
    });
    z
}

/// Eigenvalues of a 3×3 matrix from its characteristic polynomial, by decreasing real part (then imaginary part).
pub fn eigenvalues3(m: &Matrix3<f64>) -> [C64; 3] {
    let (a, b, c) = charpoly(m);
    sorted(cubic_roots(a, b, c))
}

/// Eigenvalues of a square matrix by Schur, or `None` where it is not finite or the iteration
/// does not converge. As LAPACK's `dgeev` does, the matrix is balanced first (Parlett–Reinsch:
/// a similarity by powers of two, so the eigenvalues are unchanged), after scaling its largest
/// entry to about 1 (exact, and it keeps the balancing's squared norms in range); and where the
/// iteration still does not converge it runs once more on the transpose. Unbalanced, nalgebra's
/// iteration did not converge on a 7×7 product of a delayed sampled loop (the regression test
/// `dense_radius_converges_on_an_unbalanced_product`), where NumPy's `eigvals` gives the answer.
fn schur_eigenvalues_of<D>(mut m: OMatrix<f64, D, D>) -> Option<OVector<C64, D>>
where
    D: DimSub<U1>,
    DefaultAllocator:
        Allocator<D, DimDiff<D, U1>> + Allocator<DimDiff<D, U1>> + Allocator<D, D> + Allocator<D>,
{
    if !m.iter().all(|x| x.is_finite()) {
        return None;
    }
    let max = m.amax();
    // Within ±1000 both 2^e and 2^−e are normal, so the scaling is exact.
    let e = if max > 0.0 {
        (max.log2().round() as i32).clamp(-1000, 1000)
    } else {
        0
    };
    m *= 2f64.powi(-e);
    balance_parlett_reinsch(&mut m);
    // nalgebra's unbounded iteration (a limit of 0) never ends on some matrices: bounded.
    let limit = 10_000 * m.nrows().max(1);
    let schur = Schur::try_new(m.clone(), f64::EPSILON, limit)
        .or_else(|| Schur::try_new(m.transpose(), f64::EPSILON, limit))?;
    Some(schur.complex_eigenvalues().map(|z| z * 2f64.powi(e)))
}

/// Eigenvalues of a 3×3 matrix by Schur (robust on the ill-conditioned products and monodromy
/// matrices, see [`schur_eigenvalues_of`]), or NaN where it is not finite or the iteration does
/// not converge.
pub(super) fn schur_eigenvalues(m: &Matrix3<f64>) -> [C64; 3] {
    match schur_eigenvalues_of(*m) {
        Some(e) => [e[0], e[1], e[2]],
        None => [C64::new(f64::NAN, f64::NAN); 3],
    }
}

/// Largest modulus of the eigenvalues of a 3×3 matrix, NaN as [`schur_eigenvalues`].
pub(super) fn spectral_radius(m: &Matrix3<f64>) -> f64 {
    let z = schur_eigenvalues(m);
    z[0].norm().max(z[1].norm()).max(z[2].norm())
}

/// Largest modulus of the eigenvalues of a square matrix by Schur (see
/// [`schur_eigenvalues_of`]); NaN where it is not finite or the iteration does not converge.
pub(super) fn dense_spectral_radius(m: &DMatrix<f64>) -> f64 {
    match schur_eigenvalues_of(m.clone()) {
        Some(e) => e.iter().fold(0.0f64, |r, z| r.max(z.norm())),
        None => f64::NAN,
    }
}
