//! Counter-based random scenarios (SPEC §8). Every random number of sample `s` under seed `seed`
//! comes from ChaCha8 keyed by `(seed, purpose)` on stream `s`, drawn in a fixed order, so a
//! scenario depends on `(seed, sample)` alone: never on thread count, tiling, executor or machine.
//! (The noise the rollouts draw step by step, many words a step, comes from ARS under the same
//! keying instead: see [`crate::kernel::rng`].)

use crate::error::{invalid, Result};
use crate::reference::Reference;
use crate::rollout::Plant;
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
    Plant = 3,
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

/// The ranges a population of robots is drawn from (SPEC §9): inclusive integer delays, and
/// uniform scales of the wheel base and of each wheel (independently).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantSpread {
    pub delay_steps: (usize, usize),
    pub wheel_base_scale: (f64, f64),
    pub wheel_scale: (f64, f64),
}

impl PlantSpread {
    fn validate(&self) -> Result<()> {
        let (lo, hi) = self.delay_steps;
        if lo > hi {
            return Err(invalid(
                "delay_steps",
                format!("the spread ({lo}, {hi}) is reversed"),
            ));
        }
        if hi > Plant::MAX_DELAY {
            return Err(invalid(
                "delay_steps",
                format!("must be at most {}, got {hi}", Plant::MAX_DELAY),
            ));
        }
        for (name, (lo, hi)) in [
            ("wheel_base_scale", self.wheel_base_scale),
            ("wheel_scale", self.wheel_scale),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0) {
                return Err(invalid(
                    name,
                    format!("the spread ({lo}, {hi}) must be finite and > 0"),
                ));
            }
            if lo > hi {
                return Err(invalid(
                    name,
                    format!("the spread ({lo}, {hi}) is reversed"),
                ));
            }
        }
        Ok(())
    }
}

/// The plants of `samples` scenarios drawn from `spread`, scenario `s` from `(seed, s)` alone (its
/// own stream: turning a spread on never moves the initial poses or the noise). Per scenario, in
/// order: the delay (`lo + ⌊u·(hi − lo + 1)⌋`), the wheel-base scale, the right and the left
/// wheel's scale (`lo + u·(hi − lo)`), `u` uniform on [0, 1).
pub fn plant_scenarios(spread: &PlantSpread, seed: u64, samples: usize) -> Result<Vec<Plant>> {
    if samples == 0 {
        return Err(invalid("samples", "must be >= 1, got 0"));
    }
    spread.validate()?;
    let scale = |(lo, hi): (f64, f64), u: f64| if lo == hi { lo } else { lo + u * (hi - lo) };
    Ok((0..samples)
        .map(|s| {
            let mut g = Stream::new(seed, Purpose::Plant, s as u64);
            let (lo, hi) = spread.delay_steps;
            let span = (hi - lo + 1) as f64;
            let delay_steps = lo + ((g.uniform() * span) as usize).min(hi - lo);
            let wheel_base_scale = scale(spread.wheel_base_scale, g.uniform());
            let wheel_scale = [
                scale(spread.wheel_scale, g.uniform()),
                scale(spread.wheel_scale, g.uniform()),
            ];
            Plant {
                delay_steps,
                wheel_base_scale,
                wheel_scale,
            }
        })
        .collect())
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
    fn plants_are_drawn_per_scenario_within_the_spread() {
        let spread = PlantSpread {
            delay_steps: (1, 3),
            wheel_base_scale: (0.95, 1.05),
            wheel_scale: (0.98, 1.02),
        };
        let p = plant_scenarios(&spread, 9, 3000).unwrap();
        assert_eq!(&plant_scenarios(&spread, 9, 10).unwrap()[..], &p[..10]);
        let mut counts = [0usize; 4];
        for q in &p {
            counts[q.delay_steps] += 1;
            assert!((0.95..=1.05).contains(&q.wheel_base_scale));
            assert!(q.wheel_scale.iter().all(|s| (0.98..=1.02).contains(s)));
        }
        // Each delay of 1..=3 about a third of the time (5σ of a binomial).
        assert_eq!(counts[0], 0);
        for c in &counts[1..] {
            assert!(
                (*c as f64 - 1000.0).abs() < 5.0 * (3000.0f64 * 2.0 / 9.0).sqrt(),
                "{counts:?}"
            );
        }
        assert_ne!(p[0].wheel_scale[0], p[0].wheel_scale[1]);
        let fixed = PlantSpread {
            delay_steps: (2, 2),
            wheel_base_scale: (1.0, 1.0),
            wheel_scale: (1.0, 1.0),
        };
        let q = plant_scenarios(&fixed, 1, 5).unwrap();
        assert!(q.iter().all(|q| q.delay_steps == 2 && !q.mismatched()));
        for bad in [
            PlantSpread {
                delay_steps: (3, 1),
                ..spread
            },
            PlantSpread {
                wheel_base_scale: (1.1, 0.9),
                ..spread
            },
            PlantSpread {
                wheel_scale: (0.0, 1.0),
                ..spread
            },
            PlantSpread {
                wheel_scale: (1.0, f64::INFINITY),
                ..spread
            },
        ] {
            assert!(plant_scenarios(&bad, 1, 5).is_err(), "{bad:?}");
        }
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
