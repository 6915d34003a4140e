//! Discrete-time Riccati equations for the LQR-based laws (SPEC §10): the algebraic equation by
//! the structure-preserving doubling algorithm, and one step of the backward recursion.
//!
//! Doubling (Chu, Fan, Lin & Wang 2004; WPILib's `DARE` uses it too) converges quadratically, so a
//! few more iterations after WPILib's stopping test (`‖ΔH‖ ≤ 1e-10 ‖H‖`) reach the solution to
//! rounding, which the exact per-sample LTV gains need.

use nalgebra::{Const, DimMin, Matrix2, Matrix2x3, Matrix3, Matrix3x2, SMatrix, Vector2};

/// Doubling iterations at most; from the ill-conditioned `v_r = 1e-4` of the LTV law it takes
/// about 30.
const MAX_ITERATIONS: usize = 200;

/// The stabilising solution `S` of `S = AᵀSA − AᵀSB(BᵀSB + R)⁻¹BᵀSA + Q` for `Q ⪰ 0`, `R ≻ 0`
/// (symmetric), `(A, B)` stabilisable and `(A, Q)` detectable; `None` if the doubling does not
/// converge (the assumptions fail).
pub fn dare(
    a: &Matrix3<f64>,
    b: &Matrix3x2<f64>,
    q: &Matrix3<f64>,
    r: &Matrix2<f64>,
) -> Option<Matrix3<f64>> {
    let g = b * r.try_inverse()? * b.transpose();
    doubling(*a, g, *q)
}

/// [`dare`] of a 2-state, 1-input system (`R = r > 0`).
pub fn dare2(a: &Matrix2<f64>, b: &Vector2<f64>, q: &Matrix2<f64>, r: f64) -> Option<Matrix2<f64>> {
    doubling(*a, b * b.transpose() / r, *q)
}

/// The doubling iteration from `A₀ = A`, `G₀ = BR⁻¹Bᵀ`, `H₀ = Q`, for any square size.
fn doubling<const N: usize>(
    a: SMatrix<f64, N, N>,
    g: SMatrix<f64, N, N>,
    q: SMatrix<f64, N, N>,
) -> Option<SMatrix<f64, N, N>>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    let (mut a_k, mut g_k, mut h_k) = (a, g, q);
    // WPILib stops at the first relative change ≤ 1e-10; quadratic convergence makes two more
    // iterations take that to rounding.
    let mut extra = None;
    for _ in 0..MAX_ITERATIONS {
        let w = SMatrix::<f64, N, N>::identity() + g_k * h_k;
        let lu = w.lu();
        let v1 = lu.solve(&a_k)?;
        let v2 = lu.solve(&g_k)?.transpose();
        let h_next = h_k + v1.transpose() * h_k * a_k;
        g_k += a_k * v2 * a_k.transpose();
        a_k *= v1;
        let change = (h_next - h_k).norm();
        let scale = h_next.norm();
        h_k = h_next;
        if !(change.is_finite() && scale.is_finite()) {
            return None;
        }
        match extra {
            None if change <= 1e-10 * scale => extra = Some(2),
            Some(0) => return Some((h_k + h_k.transpose()) * 0.5),
            Some(n) => extra = Some(n - 1),
            None => {}
        }
    }
    None
}

/// The LQR gain `(BᵀSB + R)⁻¹BᵀSA` of `u = −K x` for the cost-to-go `S` of the next step.
pub fn gain(
    a: &Matrix3<f64>,
    b: &Matrix3x2<f64>,
    r: &Matrix2<f64>,
    s: &Matrix3<f64>,
) -> Option<Matrix2x3<f64>> {
    let bts = b.transpose() * s;
    (bts * b + r).cholesky().map(|c| c.solve(&(bts * a)))
}

/// One step back of the Riccati recursion: the cost-to-go `Q + AᵀS(A − BK)` of this step under
/// its optimal gain `K`, symmetrised.
pub fn step_back(
    a: &Matrix3<f64>,
    b: &Matrix3x2<f64>,
    q: &Matrix3<f64>,
    s: &Matrix3<f64>,
    k: &Matrix2x3<f64>,
) -> Matrix3<f64> {
    symmetric(&(q + a.transpose() * s * (a - b * k)))
}

fn symmetric(m: &Matrix3<f64>) -> Matrix3<f64> {
    (m + m.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    fn residual(a: &Matrix3<f64>, b: &Matrix3x2<f64>, q: &Matrix3<f64>, r: &Matrix2<f64>) -> f64 {
        let s = dare(a, b, q, r).unwrap();
        let k = gain(a, b, r, &s).unwrap();
        let rhs = a.transpose() * s * a - a.transpose() * s * b * k + q;
        (rhs - s).norm() / s.norm()
    }

    /// The unicycle of WPILib's LTV law at `v` over `dt`, exactly discretised.
    fn unicycle(v: f64, dt: f64) -> (Matrix3<f64>, Matrix3x2<f64>) {
        let a = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, v * dt, 0.0, 0.0, 1.0);
        let b = Matrix3x2::new(dt, 0.0, 0.0, 0.5 * v * dt * dt, 0.0, dt);
        (a, b)
    }

    #[test]
    fn solves_the_equation_to_rounding() {
        let q = Matrix3::from_diagonal(&nalgebra::Vector3::new(256.0, 64.0, 0.25));
        let r = Matrix2::from_diagonal(&nalgebra::Vector2::new(1.0, 0.25));
        for v in [1e-4, 0.01, 0.5, 1.0, 9.0, -1.234] {
            let (a, b) = unicycle(v, 0.02);
            assert!(residual(&a, &b, &q, &r) < 1e-13, "v = {v}");
        }
    }

    #[test]
    fn agrees_with_value_iteration() {
        // An unstable, coupled system: iterate the recursion from Q until it stops moving.
        let a = Matrix3::new(1.1, 0.2, 0.0, -0.1, 0.9, 0.3, 0.05, 0.0, 1.02);
        let b = Matrix3x2::new(0.1, 0.0, 0.02, 0.05, 0.0, 0.1);
        let q = Matrix3::new(2.0, 0.1, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0, 0.5);
        let r = Matrix2::new(0.3, 0.05, 0.05, 0.2);
        let mut s = q;
        for _ in 0..20_000 {
            let k = gain(&a, &b, &r, &s).unwrap();
            s = step_back(&a, &b, &q, &s, &k);
        }
        let d = dare(&a, &b, &q, &r).unwrap();
        assert!((d - s).norm() / s.norm() < 1e-12);
    }

    #[test]
    fn no_solution_is_none() {
        // Not stabilisable: an unstable mode the input cannot reach.
        let a = Matrix3::from_diagonal(&nalgebra::Vector3::new(2.0, 0.5, 0.5));
        let b = Matrix3x2::new(0.0, 0.0, 1.0, 0.0, 0.0, 1.0);
        let q = Matrix3::identity();
        let r = Matrix2::identity();
        assert!(dare(&a, &b, &q, &r).is_none());
    }
}
