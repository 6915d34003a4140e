//! Counter-based random scenarios (SPEC §8). Every random number of sample `s` under seed `seed`
//! comes from ChaCha8 keyed by `(seed, purpose)` on stream `s`, drawn in a fixed order, so a
//! scenario depends on `(seed, sample)` alone: never on thread count, tiling, executor or machine.

use crate::error::{invalid, Result};
use crate::reference::Reference;
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use std::f64::consts::TAU;

/// What a stream is for; each purpose has its own key so turning one noise on never shifts another.
#[derive(Clone, Copy, Debug)]
#[repr(u64)]
pub enum Purpose {
    InitialPose = 0,
    PoseNoise = 1,
    Slip = 2,
}

/// A generator for one `(seed, purpose, sample)`.
pub struct Stream(ChaCha8Rng);

impl Stream {
    pub fn new(seed: u64, purpose: Purpose, sample: u64) -> Self {
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&seed.to_le_bytes());
        key[8..16].copy_from_slice(&(purpose as u64).to_le_bytes());
        let mut rng = ChaCha8Rng::from_seed(key);
        rng.set_stream(sample);
        Self(rng)
    }

    /// Uniform on [0, 1) with 53 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Two independent standard normals (Box–Muller).
    #[inline]
    pub fn normal_pair(&mut self) -> (f64, f64) {
        let u1 = 1.0 - self.uniform(); // (0, 1]: the log stays finite
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (TAU * u2).sin_cos();
        (r * c, r * s)
    }
}

/// Initial poses of `samples` scenarios: an error `δ` uniform in `[−spread, spread]` per component,
/// given in the reference's frame at `t_0` (along the heading, across it, heading), so
/// `q_0 = q_r(0) − (R(θ_r)ᵀ (δ1, δ2), δ3)`. Returned row-major `(samples, 3)`.
pub fn initial_poses(
    reference: &Reference,
    spread: [f64; 3],
    seed: u64,
    samples: usize,
) -> Result<Vec<f64>> {
    if samples == 0 {
        return Err(invalid("samples", "must be >= 1, got 0"));
    }
    for (i, s) in spread.iter().enumerate() {
        if !(s.is_finite() && *s >= 0.0) {
            return Err(invalid(
                "init_spread",
                format!("must be finite and >= 0, got {s} at index {i}"),
            ));
        }
    }
    let [xr, yr, thr] = reference.pose(0);
    let (s, c) = thr.sin_cos();
    let mut out = Vec::with_capacity(samples * 3);
    for k in 0..samples {
        let mut g = Stream::new(seed, Purpose::InitialPose, k as u64);
        let d: [f64; 3] = std::array::from_fn(|i| spread[i] * (2.0 * g.uniform() - 1.0));
        out.push(xr - (c * d[0] - s * d[1]));
        out.push(yr - (s * d[0] + c * d[1]));
        out.push(crate::math::wrap_angle(thr - d[2]));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracking::tracking_error;

    #[test]
    fn streams_are_keyed_and_repeatable() {
        let a: Vec<f64> = {
            let mut g = Stream::new(7, Purpose::PoseNoise, 3);
            (0..5).map(|_| g.uniform()).collect()
        };
        let mut g = Stream::new(7, Purpose::PoseNoise, 3);
        assert!(a.iter().all(|&x| x == g.uniform()));
        let mut h = Stream::new(7, Purpose::PoseNoise, 4);
        assert_ne!(a[0], h.uniform());
        let mut p = Stream::new(7, Purpose::Slip, 3);
        assert_ne!(a[0], p.uniform());
    }

    #[test]
    fn normals_have_unit_moments() {
        let mut g = Stream::new(1, Purpose::Slip, 0);
        let n = 200_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..n / 2 {
            let (a, b) = g.normal_pair();
            s1 += a + b;
            s2 += a * a + b * b;
        }
        assert!((s1 / n as f64).abs() < 0.01);
        assert!((s2 / n as f64 - 1.0).abs() < 0.01);
    }

    #[test]
    fn initial_errors_lie_in_the_spread() {
        let r = Reference::figure_eight(0.033, 30.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
        let spread = [0.2, 0.1, 0.5];
        let p = initial_poses(&r, spread, 42, 500).unwrap();
        let again = initial_poses(&r, spread, 42, 10).unwrap();
        assert_eq!(&p[..30], &again[..]);
        for q in p.chunks(3) {
            // With δ3 = 0 the robot-frame error equals δ; in general its norm does.
            let e = tracking_error([q[0], q[1], q[2]], r.pose(0));
            assert!(e[0].hypot(e[1]) <= (0.2f64).hypot(0.1) + 1e-12);
            assert!(e[2].abs() <= 0.5 + 1e-12);
        }
    }
}
