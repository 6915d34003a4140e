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
    /// Largest ground speed of either wheel `v_wheel_max` [m/s] (SPEC §9.2): `|v| + |w|·L/2`.
    pub wheel_speed_max: f64,
}

impl Robot {
    /// Wheel base of [`Robot::unlimited`] and of `Robot()` in Python [m].
    pub const DEFAULT_WHEEL_BASE: f64 = 0.16;

    /// A robot with the given limits and no wheel-speed limit; each limit must be > 0 (`inf` for
    /// none), the wheel base finite and > 0. [`Robot::with_wheel_speed_max`] adds the wheel limit.
    pub fn new(wheel_base: f64, v_max: f64, w_max: f64, a_max: f64) -> Result<Self> {
        let r = Self {
            wheel_base,
            v_max,
            w_max,
            a_max,
            wheel_speed_max: f64::INFINITY,
        };
        r.validate()?;
        Ok(r)
    }

    /// This robot with each wheel's ground speed limited to `wheel_speed_max` [m/s] (> 0, `inf` for
    /// none).
    pub fn with_wheel_speed_max(self, wheel_speed_max: f64) -> Result<Self> {
        let r = Self {
            wheel_speed_max,
            ..self
        };
        r.validate()?;
        Ok(r)
    }

    /// Checks every field (they are public): the wheel base finite and > 0, each limit > 0 or `inf`.
    pub fn validate(&self) -> Result<()> {
        let wheel_base = self.wheel_base;
        if !(wheel_base.is_finite() && wheel_base > 0.0) {
            return Err(invalid(
                "wheel_base",
                format!("must be finite and > 0, got {wheel_base}"),
            ));
        }
        for (name, x) in [
            ("v_max", self.v_max),
            ("w_max", self.w_max),
            ("a_max", self.a_max),
            ("wheel_speed_max", self.wheel_speed_max),
        ] {
            if x.is_nan() || x <= 0.0 {
                return Err(invalid(
                    name,
                    format!("must be > 0 (inf for no limit), got {x}"),
                ));
            }
        }
        Ok(())
    }

    /// No limits at all: what `robot=None` means.
    pub fn unlimited() -> Self {
        Self {
            wheel_base: Self::DEFAULT_WHEEL_BASE,
            v_max: f64::INFINITY,
            w_max: f64::INFINITY,
            a_max: f64::INFINITY,
            wheel_speed_max: f64::INFINITY,
        }
    }

    /// Limits from the wheels (SPEC §1, §9.2): `v_max = ω_M R`, `w_max = 2 ω_M R / L` (the
    /// paper's box) and each wheel's ground speed at most `ω_M R`. Here `wheel_speed_max` is the
    /// motor's `ω_M` [rad/s]; the field of that name is the ground speed `ω_M R` [m/s].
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
        Self::new(wheel_base, v_max, 2.0 * v_max / wheel_base, a_max)?.with_wheel_speed_max(v_max)
    }

    /// The default robot of the sweep: a small lab robot with `L = 0.16 m`, wheels of `R = 0.033 m`
    /// turning at most `ω_M = 15 rad/s` (`v_max = 0.495 m/s`, `w_max ≈ 6.19 rad/s`) and
    /// `a_max = 1 m/s²`, and each wheel at most `ω_M R = 0.495 m/s` (SPEC §9.2). The default
    /// figure-eight needs at most 0.33 m/s (0.38 m/s on its outer wheel), so the limits bind only
    /// while the feedback works on a large error.
    pub fn small() -> Self {
        Self::from_wheels(0.033, 15.0, 0.16, 1.0).expect("constants are valid")
    }

    /// True when any limit is finite.
    pub fn has_limits(&self) -> bool {
        self.v_max.is_finite()
            || self.w_max.is_finite()
            || self.a_max.is_finite()
            || self.wheel_speed_max.is_finite()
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

/// Curvature-preserving saturation over every speed limit of `robot` (SPEC §6.1, §9.2):
/// `σ = max(1, |v|/v_max, |w|/w_max, (|v| + |w|·L/2)/wheel_speed_max)`, returns
/// `(v/σ, w/σ, σ > 1)`. Infinite limits give ratio 0.
#[inline]
pub fn saturate(v: f64, w: f64, robot: &Robot) -> (f64, f64, bool) {
    let wheel = v.abs() + 0.5 * w.abs() * robot.wheel_base;
    let sigma = 1.0_f64
        .max(v.abs() / robot.v_max)
        .max(w.abs() / robot.w_max)
        .max(wheel / robot.wheel_speed_max);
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
        assert!((r.wheel_speed_max - 0.495).abs() < 1e-12);
        let u = Robot::unlimited();
        for bad in [0.0, -1.0, f64::NAN, -f64::INFINITY] {
            let e = u.with_wheel_speed_max(bad).unwrap_err().to_string();
            assert!(e.starts_with("wheel_speed_max: must be > 0"), "{e}");
        }
        assert_eq!(u.with_wheel_speed_max(0.3).unwrap().wheel_speed_max, 0.3);
        assert!(u.with_wheel_speed_max(f64::INFINITY).unwrap() == u);
        let bad = Robot {
            wheel_speed_max: 0.0,
            ..Robot::small()
        };
        assert!(bad.validate().is_err());
        // From the wheels: the box as before, and each wheel at most ω_M R.
        let w = Robot::from_wheels(0.033, 15.0, 0.16, 1.0).unwrap();
        assert_eq!((w.v_max, w.w_max, w.a_max), (r.v_max, r.w_max, r.a_max));
        assert_eq!(w.wheel_speed_max, 15.0 * 0.033);
        assert!(Robot::from_wheels(0.033, 0.0, 0.16, 1.0).is_err());
    }

    #[test]
    fn wheel_limit_binds_where_the_box_does_not() {
        // 0.2 m/s and 2 rad/s on L = 0.16: inside the box (0.22, 2.84), the outer wheel at 0.36.
        let r = Robot::new(0.16, 0.22, 2.84, f64::INFINITY)
            .unwrap()
            .with_wheel_speed_max(0.22)
            .unwrap();
        let (v, w, sat) = saturate(0.2, 2.0, &r);
        assert!(sat);
        let sigma = (0.2 + 2.0 * 0.08) / 0.22;
        assert!((v - 0.2 / sigma).abs() < 1e-15 && (w - 2.0 / sigma).abs() < 1e-15);
        let (vr, vl) = body_to_wheels(v, w, r.wheel_base);
        assert!((vr.max(vl.abs()) - 0.22).abs() < 1e-15);
        // Without the wheel limit the box lets it through.
        assert_eq!(
            saturate(0.2, 2.0, &Robot::new(0.16, 0.22, 2.84, 1.0).unwrap()),
            (0.2, 2.0, false)
        );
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
            let r = Robot { v_max: vm, w_max: wm, ..Robot::unlimited() };
            let (vc, wc, sat) = saturate(v, w, &r);
            prop_assert!(vc.abs() <= vm * (1.0 + 1e-12));
            prop_assert!(wc.abs() <= wm * (1.0 + 1e-12));
            // w/v kept: cross-multiplied so that v = 0 is covered.
            prop_assert!((vc * w - wc * v).abs() <= 1e-12 * (1.0 + (v * w).abs()));
            prop_assert_eq!(sat, v.abs() > vm || w.abs() > wm);
            if !sat { prop_assert!(vc == v && wc == w); }
        }

        /// SPEC §9.2: with the wheel limit too, no wheel command exceeds `wheel_speed_max`, the
        /// box holds, the curvature is kept, and nothing changes unless some limit is passed.
        #[test]
        fn saturated_wheel_speeds_stay_within_wheel_speed_max(
            v in -10.0..10.0f64, w in -30.0..30.0f64, l in 0.05..1.0f64,
            vm in prop_oneof![0.01..5.0f64, Just(f64::INFINITY)],
            wm in prop_oneof![0.01..20.0f64, Just(f64::INFINITY)],
            vw in 0.01..5.0f64,
        ) {
            let r = Robot::new(l, vm, wm, f64::INFINITY).unwrap().with_wheel_speed_max(vw).unwrap();
            let (vc, wc, sat) = saturate(v, w, &r);
            let (vr, vl) = body_to_wheels(vc, wc, l);
            prop_assert!(vr.abs() <= vw * (1.0 + 1e-12), "{vr} > {vw}");
            prop_assert!(vl.abs() <= vw * (1.0 + 1e-12), "{vl} > {vw}");
            prop_assert!(vc.abs() <= vm * (1.0 + 1e-12));
            prop_assert!(wc.abs() <= wm * (1.0 + 1e-12));
            prop_assert!((vc * w - wc * v).abs() <= 1e-12 * (1.0 + (v * w).abs()));
            // Same direction: the scale is positive.
            prop_assert!(vc * v >= 0.0 && wc * w >= 0.0);
            let (wr, wl) = body_to_wheels(v, w, l);
            let passed = v.abs() > vm || w.abs() > wm || v.abs() + 0.5 * w.abs() * l > vw;
            prop_assert_eq!(sat, passed);
            if !sat {
                prop_assert!(vc == v && wc == w);
                prop_assert!(wr.abs().max(wl.abs()) <= vw * (1.0 + 1e-12));
            } else {
                // The binding limit is reached, not undershot.
                let reach = (vc.abs() / vm).max(wc.abs() / wm).max(vr.abs().max(vl.abs()) / vw);
                prop_assert!((reach - 1.0).abs() < 1e-12, "{reach}");
            }
        }

        #[test]
        fn acceleration_limit_holds(cmd in -5.0..5.0f64, prev in -5.0..5.0f64, dv in 1e-4..1.0f64) {
            let (out, active) = accel_limit(cmd, prev, dv);
            // `prev ± dv` rounds to an ulp of `prev`, which a small `dv` does not absorb.
            prop_assert!((out - prev).abs() <= dv * (1.0 + 1e-12) + 2.0 * f64::EPSILON * prev.abs());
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
