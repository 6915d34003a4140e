//! Can the robot drive the reference at all? Per limit of SPEC §1 and §9.2, the peak ratio of
//! what the reference's feedforward needs to what the robot has, and where it peaks. A ratio
//! above 1 means the loop must saturate on the reference itself, whatever the gains.

use crate::error::Result;
use crate::reference::Reference;
use crate::robot::{body_to_wheels, Robot};

/// The peak of one need over the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// `need / limit` at the peak; 0 where the limit is `inf`.
    pub ratio: f64,
    /// Time of the peak, in s (the first, if it repeats).
    pub time: f64,
    /// What the reference needs there.
    pub need: f64,
    /// What the robot has.
    pub limit: f64,
}

/// Per limit, the reference's peak need against the robot's limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Feasibility {
    /// `|v_r|` against `v_max` [m/s].
    pub speed: Peak,
    /// `|w_r|` against `w_max` [rad/s].
    pub turn_rate: Peak,
    /// `|v_r| + |w_r|·L/2` (the faster wheel) against `wheel_speed_max` [m/s].
    pub wheel_speed: Peak,
    /// `max(|Δv_R|, |Δv_L|)/Ts` of the reference's wheel speeds from sample `k` to `k+1`
    /// (timed at `t_{k+1}`) against `a_max` [m/s²]. The start from rest is not counted: the
    /// loop meets it from its initial error, not from the reference.
    pub wheel_acceleration: Peak,
}

impl Feasibility {
    /// The names of the limits, in the order of [`Feasibility::peaks`].
    pub const NAMES: [&'static str; 4] =
        ["speed", "turn_rate", "wheel_speed", "wheel_acceleration"];

    pub fn peaks(&self) -> [Peak; 4] {
        [
            self.speed,
            self.turn_rate,
            self.wheel_speed,
            self.wheel_acceleration,
        ]
    }

    /// Every ratio is at most 1.
    pub fn feasible(&self) -> bool {
        self.peaks().iter().all(|p| p.ratio <= 1.0)
    }
}

/// A running peak: the first largest need and its sample.
#[derive(Clone, Copy, Default)]
struct Running {
    need: f64,
    at: usize,
}

impl Running {
    #[inline]
    fn see(&mut self, need: f64, at: usize) {
        if need > self.need {
            (self.need, self.at) = (need, at);
        }
    }

    fn peak(self, times: &[f64], limit: f64) -> Peak {
        Peak {
            ratio: if limit.is_finite() {
                self.need / limit
            } else {
                0.0
            },
            time: times[self.at],
            need: self.need,
            limit,
        }
    }
}

/// What `reference` needs of `robot` (SPEC §1, §9.2; feedforward only, no error to correct).
/// One pass over the samples, no allocation: it runs before every limited `simulate`.
pub fn feasibility(reference: &Reference, robot: &Robot) -> Result<Feasibility> {
    robot.validate()?;
    let (v, w, t) = (&reference.v, &reference.w, &reference.t);
    let ts = reference.ts;
    // A reference built by the constructors is valid; only a hand-built one needs the full check
    // (the pass below needs equal lengths, at least 2 samples, ts > 0).
    if t.len() < 2 || v.len() != t.len() || w.len() != t.len() || ts.is_nan() || ts <= 0.0 {
        reference.validate()?;
    }
    let half = 0.5 * robot.wheel_base;
    let [mut speed, mut turn, mut wheel, mut accel] = [Running::default(); 4];
    let mut prev = body_to_wheels(v[0], w[0], robot.wheel_base);
    for (k, (&vk, &wk)) in v.iter().zip(w).enumerate() {
        let (va, wa) = (vk.abs(), wk.abs());
        speed.see(va, k);
        turn.see(wa, k);
        wheel.see(va + wa * half, k);
        let now = body_to_wheels(vk, wk, robot.wheel_base);
        if k > 0 {
            let dv = (now.0 - prev.0).abs().max((now.1 - prev.1).abs());
            accel.see(dv / ts, k);
        }
        prev = now;
    }
    Ok(Feasibility {
        speed: speed.peak(t, robot.v_max),
        turn_rate: turn.peak(t, robot.w_max),
        wheel_speed: wheel.peak(t, robot.wheel_speed_max),
        wheel_acceleration: accel.peak(t, robot.a_max),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig8() -> Reference {
        Reference::figure_eight(0.033, 30.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap()
    }

    #[test]
    fn the_figure_eight_fits_the_small_robot_and_not_a_turtlebot() {
        let r = fig8();
        let small = feasibility(&r, &Robot::small()).unwrap();
        assert!(small.feasible(), "{small:?}");
        let wheels = Robot::from_wheels(0.033, 15.0, 0.16, 1.0).unwrap();
        assert!(feasibility(&r, &wheels).unwrap().feasible());
        // TurtleBot3 Burger: 0.22 m/s, 2.84 rad/s, each wheel at most 0.22 m/s.
        let burger = Robot::new(0.16, 0.22, 2.84, f64::INFINITY)
            .unwrap()
            .with_wheel_speed_max(0.22)
            .unwrap();
        let f = feasibility(&r, &burger).unwrap();
        assert!(!f.feasible());
        let vmax = r.v.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert_eq!(f.speed.need, vmax);
        assert!((f.speed.ratio - vmax / 0.22).abs() < 1e-15 && f.speed.ratio > 1.4);
        assert!(f.wheel_speed.ratio >= f.speed.ratio);
        assert!(f.turn_rate.ratio < 1.0);
        assert_eq!(f.wheel_acceleration.ratio, 0.0);
        let k = r.v.iter().position(|v| v.abs() == vmax).unwrap();
        assert_eq!(f.speed.time, r.t[k]);
        // No limits: nothing is needed of them.
        let u = feasibility(&r, &Robot::unlimited()).unwrap();
        assert!(u.feasible() && u.peaks().iter().all(|p| p.ratio == 0.0));
    }

    #[test]
    fn wheel_acceleration_is_the_largest_step_of_either_wheel() {
        // A circle (radius 0.5 m, period 5 s): constant wheel speeds, no acceleration after the
        // start; a line that speeds up needs its own acceleration.
        let c = Reference::circle(0.05, 5.0, [0.0, 0.0], 0.5, 5.0, 1).unwrap();
        let robot = Robot::new(0.2, 1.0, 10.0, 0.1).unwrap();
        let f = feasibility(&c, &robot).unwrap();
        assert!(f.wheel_acceleration.need < 1e-9, "{f:?}");
        let t: Vec<f64> = (0..=20).map(|i| i as f64 * 0.1).collect();
        let x: Vec<f64> = t.iter().map(|t| t + 0.5 * t * t).collect();
        let y = vec![0.0; t.len()];
        let ramp = Reference::from_samples(&t, &x, &y, None, 1).unwrap();
        let f = feasibility(&ramp, &robot).unwrap();
        assert!((f.wheel_acceleration.need - 1.0).abs() < 0.2, "{f:?}");
        assert!(f.wheel_acceleration.ratio > 5.0 && !f.feasible());
        let bad = Robot {
            wheel_speed_max: -1.0,
            ..robot
        };
        assert!(feasibility(&ramp, &bad).is_err());
    }
}
