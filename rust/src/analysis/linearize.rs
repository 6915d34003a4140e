//! The linearised error model (SPEC §5, paper eqs. 10–15): `A`, `B`, controllability and the
//! closed-loop matrix, with the paper's printed sign slip beside the correct one.

use crate::control::Gains;
use nalgebra::{Matrix3, Matrix3x2, Matrix3x6};

/// Default relative tolerance of [`controllability_rank`]: a singular value counts when it exceeds
/// `RANK_RTOL · σ_max`, NumPy's `matrix_rank` default `max(3, 6)·ε` for a 3×6 matrix.
pub const RANK_RTOL: f64 = 6.0 * f64::EPSILON;

/// `A` and `B` of the linearised error model (SPEC §5, paper eq. 10).
pub fn linearize(v_r: f64, w_r: f64) -> (Matrix3<f64>, Matrix3x2<f64>) {
    (
        Matrix3::new(0.0, w_r, 0.0, -w_r, 0.0, v_r, 0.0, 0.0, 0.0),
        Matrix3x2::new(-1.0, 0.0, 0.0, 0.0, 0.0, -1.0),
    )
}

/// `[B, AB, A²B]` (paper eq. 11).
pub fn controllability_matrix(v_r: f64, w_r: f64) -> Matrix3x6<f64> {
    let (a, b) = linearize(v_r, w_r);
    let ab = a * b;
    let aab = a * ab;
    let mut c = Matrix3x6::zeros();
    c.fixed_columns_mut::<2>(0).copy_from(&b);
    c.fixed_columns_mut::<2>(2).copy_from(&ab);
    c.fixed_columns_mut::<2>(4).copy_from(&aab);
    c
}

/// Rank of [`controllability_matrix`] by SVD: the number of singular values above `rtol · σ_max`.
pub fn controllability_rank(v_r: f64, w_r: f64, rtol: f64) -> usize {
    let s = controllability_matrix(v_r, w_r).singular_values();
    let cut = rtol * s.max();
    s.iter().filter(|&&x| x > cut).count()
}

/// `A_cl = A + B K = [[−k11, w_r − k12, −k13], [−w_r, 0, v_r], [−k21, −k22, −k23]]`.
///
/// The paper's eq. 15 prints the last row as `+k21 +k22 +k23`: a sign slip, since `B`'s second
/// column is `(0, 0, −1)` (eq. 10); its eq. 16 inherits it. [`paper_matrix`] keeps the slip.
#[inline]
pub fn closed_loop(k: &Gains, v_r: f64, w_r: f64) -> Matrix3<f64> {
    Matrix3::new(
        -k[0],
        w_r - k[1],
        -k[2],
        -w_r,
        0.0,
        v_r,
        -k[3],
        -k[4],
        -k[5],
    )
}

/// The closed loop as the paper's eq. 15 prints it, last row `+k21 +k22 +k23`.
pub fn paper_matrix(k: &Gains, v_r: f64, w_r: f64) -> Matrix3<f64> {
    Matrix3::new(-k[0], w_r - k[1], -k[2], -w_r, 0.0, v_r, k[3], k[4], k[5])
}
