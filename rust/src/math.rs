//! Small scalar functions shared by the model: angle wrapping and sinc (SPEC §3, §7).

/// Wraps an angle to (−π, π] the way SPEC §3 fixes it: `atan2(sin a, cos a)`.
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    let (s, c) = a.sin_cos();
    s.atan2(c)
}

/// `sin z / z`, with the series `1 − z²/6` for `|z| < 1e-4` (SPEC §7) where the quotient loses digits.
#[inline]
pub fn sinc(z: f64) -> f64 {
    if z.abs() < 1e-4 {
        1.0 - z * z / 6.0
    } else {
        z.sin() / z
    }
}

/// Derivative of [`sinc`]: `(z cos z − sin z) / z²`, with the series `−z/3` near 0.
#[inline]
pub fn sinc_prime(z: f64) -> f64 {
    if z.abs() < 1e-4 {
        -z / 3.0
    } else {
        (z * z.cos() - z.sin()) / (z * z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrap_is_in_range_and_keeps_the_angle() {
        for k in -20..=20 {
            let a = 0.37 + k as f64 * 0.9;
            let w = wrap_angle(a);
            assert!(w > -PI - 1e-15 && w <= PI);
            assert!(
                ((a - w) / (2.0 * PI)).fract().abs() < 1e-12
                    || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-12
            );
        }
        assert!((wrap_angle(PI) - PI).abs() < 1e-15);
    }

    #[test]
    fn sinc_is_continuous_at_the_switch() {
        let z = 1e-4;
        assert!((sinc(z * (1.0 - 1e-12)) - z.sin() / z).abs() < 1e-15);
        assert_eq!(sinc(0.0), 1.0);
        assert!((sinc_prime(z * 0.999_999) - (z * z.cos() - z.sin()) / (z * z)).abs() < 1e-8);
    }
}
