//! The differential-drive robot: its kinematics (SPEC §1, the exact arc of §7) and its driving
//! limits (SPEC §6): curvature-preserving velocity saturation and the per-wheel acceleration limit.

use crate::error::{invalid, Result};
use crate::math::{sinc, wrap_angle};

/// A robot's geometry and limits. A limit of `f64::INFINITY` means none.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Robot {
    /// Distance between the wheels `L` [m].
    pub wheel_base: f64,
    /// Largest tangential speed `v_max` [m/s].
    pub v_max: f64,
    /// Largest angular speed `w_max` [rad/s].
    pub w_max: f64,
    /// Largest wheel acceleration `a_max` [m/s²].
    pub a_max: f64,
}

impl Robot {
    /// Wheel base of [`Robot::unlimited`] and of `Robot()` in Python [m].
    pub const DEFAULT_WHEEL_BASE: f64 = 0.16;

    /// A robot with the given limits; each must be > 0 (`inf` for none), the wheel base finite and > 0.
    pub fn new(wheel_base: f64, v_max: f64, w_max: f64, a_max: f64) -> Result<Self> {
        if !(wheel_base.is_finite() && wheel_base > 0.0) {
            return Err(invalid(
                "wheel_base",
                format!("must be finite and > 0, got {wheel_base}"),
            ));
        }
        for (name, x) in [("v_max", v_max), ("w_max", w_max), ("a_max", a_max)] {
            if x.is_nan() || x <= 0.0 {
                return Err(invalid(
                    name,
                    format!("must be > 0 (inf for no limit), got {x}"),
                ));
            }
        }
        Ok(Self {
            wheel_base,
            v_max,
            w_max,
            a_max,
        })
    }

    /// No limits at all: what `robot=None` means.
    pub fn unlimited() -> Self {
        Self {
            wheel_base: Self::DEFAULT_WHEEL_BASE,
            v_max: f64::INFINITY,
            w_max: f64::INFINITY,
            a_max: f64::INFINITY,
        }
    }

    /// Limits from the wheels (SPEC §1): `v_max = ω_M R`, `w_max = 2 ω_M R / L`.
    pub fn from_wheels(
        wheel_radius: f64,
        wheel_speed_max: f64,
        wheel_base: f64,
        a_max: f64,
    ) -> Result<Self> {
        if !(wheel_radius.is_finite() && wheel_radius > 0.0) {
            return Err(invalid(
                "wheel_radius",
                format!("must be finite and > 0, got {wheel_radius}"),
            ));
        }
        if wheel_speed_max.is_nan() || wheel_speed_max <= 0.0 {
            return Err(invalid(
                "wheel_speed_max",
                format!("must be > 0 (inf for no limit), got {wheel_speed_max}"),
            ));
        }
        let v_max = wheel_speed_max * wheel_radius;
        Self::new(wheel_base, v_max, 2.0 * v_max / wheel_base, a_max)
    }

    /// The default robot of the sweep: a small lab robot with `L = 0.16 m`, wheels of `R = 0.033 m`
    /// turning at most `ω_M = 15 rad/s` (`v_max = 0.495 m/s`, `w_max ≈ 6.19 rad/s`) and
    /// `a_max = 1 m/s²`. The default figure-eight needs at most 0.33 m/s, so the limits bind only
    /// while the feedback works on a large error.
    pub fn small() -> Self {
        Self::from_wheels(0.033, 15.0, 0.16, 1.0).expect("constants are valid")
    }

    /// True when any limit is finite.
    pub fn has_limits(&self) -> bool {
        self.v_max.is_finite() || self.w_max.is_finite() || self.a_max.is_finite()
    }
}

/// Wheel speeds `(v_R, v_L)` from body speeds (SPEC §1).
#[inline]
pub fn body_to_wheels(v: f64, w: f64, wheel_base: f64) -> (f64, f64) {
    let half = 0.5 * w * wheel_base;
    (v + half, v - half)
}

/// Body speeds `(v, w)` from wheel speeds (SPEC §1).
#[inline]
pub fn wheels_to_body(v_r: f64, v_l: f64, wheel_base: f64) -> (f64, f64) {
    (0.5 * (v_r + v_l), (v_r - v_l) / wheel_base)
}

/// Curvature-preserving saturation (SPEC §6.1): `σ = max(1, |v|/v_max, |w|/w_max)`, returns
/// `(v/σ, w/σ, σ > 1)`. Infinite limits give ratio 0.
#[inline]
pub fn saturate(v: f64, w: f64, v_max: f64, w_max: f64) -> (f64, f64, bool) {
    let sigma = 1.0_f64.max(v.abs() / v_max).max(w.abs() / w_max);
    if sigma > 1.0 {
        (v / sigma, w / sigma, true)
    } else {
        (v, w, false)
    }
}

/// Acceleration limit of one wheel (SPEC §6.2): moves `prev` toward `cmd` by at most `dv_max`
/// (`a_max · Ts`). Returns the new command and whether the limit was active.
#[inline]
pub fn accel_limit(cmd: f64, prev: f64, dv_max: f64) -> (f64, bool) {
    let dv = cmd - prev;
    if dv.abs() > dv_max {
        (prev + dv_max.copysign(dv), true)
    } else {
        (cmd, false)
    }
}

/// One zero-order-hold step of the unicycle along its exact arc (SPEC §7); `θ'` wrapped.
#[inline]
pub fn arc_step(pose: [f64; 3], v: f64, w: f64, ts: f64) -> [f64; 3] {
    let half = 0.5 * w * ts;
    let s = v * ts * sinc(half);
    let phi = pose[2] + half;
    let (sp, cp) = phi.sin_cos();
    [
        pose[0] + s * cp,
        pose[1] + s * sp,
        wrap_angle(pose[2] + w * ts),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn limits_are_validated() {
        assert!(Robot::new(0.0, 1.0, 1.0, 1.0).is_err());
        assert!(Robot::new(f64::INFINITY, 1.0, 1.0, 1.0).is_err());
        assert!(Robot::new(0.2, -1.0, 1.0, 1.0).is_err());
        assert!(Robot::new(0.2, 1.0, f64::NAN, 1.0).is_err());
        assert!(Robot::new(0.2, 1.0, 1.0, 0.0).is_err());
        assert!(Robot::new(0.2, f64::INFINITY, f64::INFINITY, f64::INFINITY).is_ok());
        let r = Robot::small();
        assert!((r.v_max - 0.495).abs() < 1e-12);
        assert!((r.w_max - 2.0 * 0.495 / 0.16).abs() < 1e-12);
    }

    #[test]
    fn arc_is_exact_for_constant_inputs() {
        // Constant (v, w) from the origin: the exact solution is a circle of radius v/w.
        let (v, w, ts) = (0.7, 1.3, 0.05);
        let mut p = [0.0, 0.0, 0.0];
        for k in 1..=200 {
            p = arc_step(p, v, w, ts);
            let t = k as f64 * ts;
            let r = v / w;
            assert!((p[0] - r * (w * t).sin()).abs() < 1e-12);
            assert!((p[1] - r * (1.0 - (w * t).cos())).abs() < 1e-12);
            assert!((p[2] - wrap_angle(w * t)).abs() < 1e-12);
        }
        // Straight line: w = 0.
        let p = arc_step([1.0, 2.0, 0.5], 2.0, 0.0, 0.1);
        assert!((p[0] - (1.0 + 0.2 * 0.5f64.cos())).abs() < 1e-15);
        assert!((p[1] - (2.0 + 0.2 * 0.5f64.sin())).abs() < 1e-15);
    }

    proptest! {
        #[test]
        fn saturation_keeps_curvature_and_bounds(
            v in -10.0..10.0f64, w in -30.0..30.0f64, vm in 0.01..5.0f64, wm in 0.01..20.0f64,
        ) {
            let (vc, wc, sat) = saturate(v, w, vm, wm);
            prop_assert!(vc.abs() <= vm * (1.0 + 1e-12));
            prop_assert!(wc.abs() <= wm * (1.0 + 1e-12));
            // w/v kept: cross-multiplied so that v = 0 is covered.
            prop_assert!((vc * w - wc * v).abs() <= 1e-12 * (1.0 + (v * w).abs()));
            prop_assert_eq!(sat, v.abs() > vm || w.abs() > wm);
            if !sat { prop_assert!(vc == v && wc == w); }
        }

        #[test]
        fn acceleration_limit_holds(cmd in -5.0..5.0f64, prev in -5.0..5.0f64, dv in 1e-4..1.0f64) {
            let (out, active) = accel_limit(cmd, prev, dv);
            prop_assert!((out - prev).abs() <= dv * (1.0 + 1e-12));
            prop_assert_eq!(active, (cmd - prev).abs() > dv);
            if !active { prop_assert_eq!(out, cmd); }
            // It moves toward the command, never past it.
            prop_assert!((out - prev) * (cmd - prev) >= 0.0);
            prop_assert!((cmd - out).abs() <= (cmd - prev).abs());
        }

        #[test]
        fn wheels_round_trip(v in -3.0..3.0f64, w in -10.0..10.0f64, l in 0.05..1.0f64) {
            let (vr, vl) = body_to_wheels(v, w, l);
            let (v2, w2) = wheels_to_body(vr, vl, l);
            prop_assert!((v - v2).abs() < 1e-12 && (w - w2).abs() < 1e-11);
        }
    }
}
