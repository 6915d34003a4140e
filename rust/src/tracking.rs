//! The tracking error in the robot's frame and its exact dynamics (SPEC §3, paper eqs. 6–7).

use crate::math::wrap_angle;

/// `e = R(θ)(q_r − q)`, `e3` wrapped to (−π, π].
#[inline]
pub fn tracking_error(pose: [f64; 3], reference: [f64; 3]) -> [f64; 3] {
    let (s, c) = pose[2].sin_cos();
    let dx = reference[0] - pose[0];
    let dy = reference[1] - pose[1];
    [
        c * dx + s * dy,
        -s * dx + c * dy,
        wrap_angle(reference[2] - pose[2]),
    ]
}

/// The pose whose error against `reference` is `e` (the inverse of [`tracking_error`]).
#[inline]
pub fn pose_from_error(reference: [f64; 3], e: [f64; 3]) -> [f64; 3] {
    let theta = wrap_angle(reference[2] - e[2]);
    let (s, c) = theta.sin_cos();
    // q_r − q = R(θ)ᵀ e12.
    [
        reference[0] - (c * e[0] - s * e[1]),
        reference[1] - (s * e[0] + c * e[1]),
        theta,
    ]
}

/// Exact error dynamics: `ė1 = v_r cos e3 − v + e2 w`, `ė2 = v_r sin e3 − e1 w`, `ė3 = w_r − w`.
#[inline]
pub fn error_rate(e: [f64; 3], v_r: f64, w_r: f64, v: f64, w: f64) -> [f64; 3] {
    let (s3, c3) = e[2].sin_cos();
    [v_r * c3 - v + e[1] * w, v_r * s3 - e[0] * w, w_r - w]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn error_is_zero_on_the_reference(x in -5.0..5.0f64, y in -5.0..5.0f64, th in -3.1..3.1f64) {
            let e = tracking_error([x, y, th], [x, y, th]);
            prop_assert_eq!(e, [0.0, 0.0, 0.0]);
        }

        #[test]
        fn pose_from_error_inverts(x in -5.0..5.0f64, y in -5.0..5.0f64, th in -3.1..3.1f64,
                                   e1 in -1.0..1.0f64, e2 in -1.0..1.0f64, e3 in -3.0..3.0f64) {
            let q = pose_from_error([x, y, th], [e1, e2, e3]);
            let e = tracking_error(q, [x, y, th]);
            prop_assert!((e[0] - e1).abs() < 1e-12 && (e[1] - e2).abs() < 1e-12);
            prop_assert!(wrap_angle(e[2] - e3).abs() < 1e-12);
        }

        /// The exact dynamics agree with a finite difference of the error along both motions.
        #[test]
        fn rate_matches_finite_difference(th in -3.0..3.0f64, thr in -3.0..3.0f64,
                                          v in -1.0..1.0f64, w in -2.0..2.0f64,
                                          vr in -1.0..1.0f64, wr in -2.0..2.0f64) {
            let q = [0.3, -0.2, th];
            let qr = [0.5, 0.1, thr];
            let h = 1e-6;
            let step = |p: [f64; 3], v: f64, w: f64, dt: f64| {
                [p[0] + v * p[2].cos() * dt, p[1] + v * p[2].sin() * dt, p[2] + w * dt]
            };
            let e_plus = tracking_error(step(q, v, w, h), step(qr, vr, wr, h));
            let e_minus = tracking_error(step(q, v, w, -h), step(qr, vr, wr, -h));
            let rate = error_rate(tracking_error(q, qr), vr, wr, v, w);
            for i in 0..3 {
                let fd = wrap_angle(e_plus[i] - e_minus[i]) / (2.0 * h);
                let fd = if i < 2 { (e_plus[i] - e_minus[i]) / (2.0 * h) } else { fd };
                prop_assert!((fd - rate[i]).abs() < 1e-6, "i={} fd={} rate={}", i, fd, rate[i]);
            }
        }
    }
}
