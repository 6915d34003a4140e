//! References from waypoints (SPEC §11), as WPILib's `TrajectoryGenerator` makes them: the
//! geometry of [`super::spline`], knots by its bisection rule, the time profile of
//! [`super::timing`], then samples at `Ts` with constant acceleration between knots. Heading,
//! curvature and so `w_r = v·κ` come from the spline itself at each sample (no finite differences).
//!
//! As in WPILib, the speed limits hold at the knots, and the profile may overshoot them between
//! knots where the curvature moves on (~0.1 % on ordinary paths, a few % on hairpins). The wheel
//! acceleration is bounded over each interval with its largest `|κ|` and `|dκ/ds|`.

use super::spline::{self, Knot, Segment};
use super::timing::{self, Interval};
use super::{Reference, Shape, MAX_STEPS};
use crate::error::{all_finite, invalid, positive, Result};
use crate::math::wrap_angle;
use crate::robot::Robot;
use std::f64::consts::PI;

/// Limits of a path's time parameterisation. `f64::INFINITY` means no limit (except `v_max`,
/// which must be finite, and `a_max`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathLimits {
    /// Largest speed along the path [m/s].
    pub v_max: f64,
    /// Largest acceleration along the path [m/s²] (also the deceleration).
    pub a_max: f64,
    /// Largest centripetal acceleration `v²|κ|` [m/s²].
    pub centripetal_max: f64,
    /// Largest turn rate `|v κ|` [rad/s].
    pub w_max: f64,
    /// Largest wheel speed `|v|(1 + |κ| L/2)` [m/s].
    pub wheel_speed_max: f64,
    /// Largest wheel acceleration [m/s²], applied as `|a|(1 + |κ| L/2) + v² |dκ/ds| L/2`. Not
    /// bounded: a jump of the curvature at an interior knot of a quintic path (WPILib's curvature
    /// pass leaves one; [`Self::continuous_curvature`] does not), which a sampled reference sees
    /// as a step of `w_r`.
    pub wheel_accel_max: f64,
    /// Wheel base `L` [m] for the wheel limits.
    pub wheel_base: f64,
    /// Speed at the first and the last waypoint [m/s], ≥ 0.
    pub start_speed: f64,
    pub end_speed: f64,
    /// Drive the path backwards: `v_r < 0`, `θ_r` the robot's heading (the path's tangent + π).
    pub reversed: bool,
    /// Poses: join the segments with continuous curvature (see [`super::spline`]) instead of
    /// WPILib's curvature pass, which leaves a step of the curvature, so of `w_r`, at each
    /// interior waypoint. Points: no effect (their cubic is C2 already).
    pub continuous_curvature: bool,
}

impl PathLimits {
    /// Only the path's own limits: no robot.
    pub fn new(v_max: f64, a_max: f64) -> Self {
        Self {
            v_max,
            a_max,
            centripetal_max: f64::INFINITY,
            w_max: f64::INFINITY,
            wheel_speed_max: f64::INFINITY,
            wheel_accel_max: f64::INFINITY,
            wheel_base: Robot::DEFAULT_WHEEL_BASE,
            start_speed: 0.0,
            end_speed: 0.0,
            reversed: false,
            continuous_curvature: false,
        }
    }

    /// Adds a robot's limits: its `v_max` caps the path's, its `w_max` the turn rate, its
    /// `a_max` the wheels' acceleration, and the smaller of its `wheel_speed_max` and the one given
    /// here (if any) the wheels' speed, `|v|(1 + |κ| L/2)`.
    ///
    /// The path's own limits and `wheel_speed_max` are checked first: merged with the robot's by
    /// `min`, a NaN or an `inf` `v_max` would otherwise silently become the robot's limit
    /// (`f64::min` drops a NaN operand).
    pub fn with_robot(mut self, robot: &Robot, wheel_speed_max: Option<f64>) -> Result<Self> {
        self.check()?;
        robot.validate()?;
        if let Some(x) = wheel_speed_max {
            pos_or_inf("wheel_speed_max", x)?;
        }
        self.v_max = self.v_max.min(robot.v_max);
        self.w_max = self.w_max.min(robot.w_max);
        self.wheel_accel_max = self.wheel_accel_max.min(robot.a_max);
        self.wheel_base = robot.wheel_base;
        self.wheel_speed_max = self
            .wheel_speed_max
            .min(wheel_speed_max.unwrap_or(f64::INFINITY))
            .min(robot.wheel_speed_max);
        Ok(self)
    }

    fn check(&self) -> Result<()> {
        positive("v_max", self.v_max)?;
        pos_or_inf("a_max", self.a_max)?;
        pos_or_inf("centripetal_max", self.centripetal_max)?;
        pos_or_inf("w_max", self.w_max)?;
        pos_or_inf("wheel_speed_max", self.wheel_speed_max)?;
        pos_or_inf("wheel_accel_max", self.wheel_accel_max)?;
        positive("wheel_base", self.wheel_base)?;
        for (name, x) in [
            ("start_speed", self.start_speed),
            ("end_speed", self.end_speed),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(invalid(name, format!("must be finite and >= 0, got {x}")));
            }
            if x > self.v_max {
                return Err(invalid(
                    name,
                    format!("{x} m/s is above v_max = {} m/s", self.v_max),
                ));
            }
        }
        Ok(())
    }

    /// The speed cap where the largest `|κ|` is `k` and the largest `|dκ/ds|` is `dk`.
    fn speed_cap(&self, k: f64, dk: f64) -> f64 {
        let wheel = 1.0 + k * 0.5 * self.wheel_base;
        let mut v = self.v_max;
        if k > 0.0 {
            v = v.min((self.centripetal_max / k).sqrt()).min(self.w_max / k);
        }
        if dk > 0.0 {
            // A wheel's acceleration at constant speed is v² |dκ/ds| L/2.
            v = v.min((self.wheel_accel_max / (dk * 0.5 * self.wheel_base)).sqrt());
        }
        v.min(self.wheel_speed_max / wheel)
    }

    /// The acceleration limits over an interval whose largest `|κ|` is `k`, `|dκ/ds|` is `dk`.
    fn interval(&self, k: f64, dk: f64) -> Interval {
        Interval {
            a: self.a_max,
            wheel: self.wheel_accel_max,
            b: 1.0 + k * 0.5 * self.wheel_base,
            c: dk * 0.5 * self.wheel_base,
        }
    }
}

/// Points inside each knot interval where the curvature is evaluated for the wheel acceleration,
/// besides its ends.
const INTERIOR: usize = 8;

/// The largest `|κ|` (with a bound on its rise between the points evaluated) and `|dκ/ds|` over
/// the interval from knot `a` to knot `b`.
fn interval_curvature(segments: &[Segment], a: Knot, b: Knot) -> (f64, f64) {
    let (seg, u0) = if b.seg != a.seg {
        (b.seg, 0.0)
    } else {
        (a.seg, a.u)
    };
    let seg = &segments[seg];
    let n = INTERIOR + 1;
    let (mut k, mut dk) = (0.0f64, 0.0f64);
    for j in 0..=n {
        let u = u0 + (b.u - u0) * j as f64 / n as f64;
        k = k.max(seg.eval(u).curvature().abs());
        dk = dk.max(seg.curvature_rate(u).abs());
    }
    // Between two points |κ| rises by at most |dκ/ds| times half their distance.
    (k + 0.5 * dk * (b.s - a.s) / n as f64, dk)
}

/// A limit: > 0, `inf` for none.
fn pos_or_inf(name: &'static str, x: f64) -> Result<()> {
    if x.is_nan() || x <= 0.0 {
        Err(invalid(
            name,
            format!("must be > 0 (inf for no limit), got {x}"),
        ))
    } else {
        Ok(())
    }
}

/// The waypoints as poses or points, checked: at least two, finite, no two in a row at the same
/// place.
fn check_waypoints(flat: &[f64], cols: usize) -> Result<usize> {
    if cols != 2 && cols != 3 {
        return Err(invalid(
            "waypoints",
            format!("expected shape (M, 2) points or (M, 3) poses, got {cols} columns"),
        ));
    }
    if !flat.len().is_multiple_of(cols) {
        return Err(invalid("waypoints", "ragged rows"));
    }
    let m = flat.len() / cols;
    if m < 2 {
        return Err(invalid(
            "waypoints",
            format!("needs at least 2 waypoints, got {m}"),
        ));
    }
    all_finite("waypoints", flat)?;
    for i in 1..m {
        let (a, b) = (&flat[(i - 1) * cols..], &flat[i * cols..]);
        let d = (b[0] - a[0]).hypot(b[1] - a[1]);
        let scale = a[0].abs().max(a[1].abs()).max(1.0);
        if d.is_nan() || d <= 1e-9 * scale {
            return Err(invalid(
                "waypoints",
                format!(
                    "waypoint {i} ({}, {}) repeats waypoint {} (consecutive waypoints must differ)",
                    b[0],
                    b[1],
                    i - 1
                ),
            ));
        }
    }
    Ok(m)
}

/// The poses whose direction of travel (the heading, or the heading + π with `reversed`) points
/// back against the chords beside them — the first and last pose against their one chord, an
/// interior pose against both — with the angle [rad] between them (the smaller for an interior
/// pose) and the heading that would follow the chords (the mean chord direction, less π with
/// `reversed`). The spline then turns back in a loop there: a heading given as the direction of travel
/// with `reversed` (its headings are the robot's, which faces away from its motion), or in
/// degrees. Points (`cols = 2`) have no heading and give none. For a warning, not an error: a
/// path may mean to loop. `flat` as [`Reference::from_waypoints`] takes it, checked.
pub fn backward_poses(flat: &[f64], cols: usize, reversed: bool) -> Vec<(usize, f64, f64)> {
    // Only poses have headings, and a path needs two of them (any input: it also explains an
    // error of from_waypoints).
    if cols != 3 || flat.len() < 6 {
        return Vec::new();
    }
    let m = flat.len() / 3;
    let flip = if reversed { PI } else { 0.0 };
    let chord = |a: usize| (flat[3 * a + 4] - flat[3 * a + 1]).atan2(flat[3 * a + 3] - flat[3 * a]);
    // The angle between pose i's direction of travel and chord a (from pose a to a + 1).
    let off = |i: usize, a: usize| wrap_angle(flat[3 * i + 2] + flip - chord(a)).abs();
    (0..m)
        .filter_map(|i| {
            let (ang, along) = match i {
                0 => (off(0, 0), chord(0)),
                _ if i == m - 1 => (off(i, i - 1), chord(i - 1)),
                _ => {
                    let (a, b) = (chord(i - 1), chord(i));
                    let mean = (a.sin() + b.sin()).atan2(a.cos() + b.cos());
                    (off(i, i - 1).min(off(i, i)), mean)
                }
            };
            (ang > 0.5 * PI).then(|| (i, ang, wrap_angle(along - flip)))
        })
        .collect()
}

impl Reference {
    /// A reference through waypoints (SPEC §11): `flat` holds `M` rows of `cols` numbers, `(x, y, θ)`
    /// poses (`cols = 3`, θ the robot's heading, quintic segments) or `(x, y)` points (`cols = 2`,
    /// a clamped cubic, end headings along the first and last chords), sampled every `ts`.
    pub fn from_waypoints(flat: &[f64], cols: usize, ts: f64, limits: &PathLimits) -> Result<Self> {
        positive("ts", ts)?;
        limits.check()?;
        let m = check_waypoints(flat, cols)?;
        let segments: Vec<Segment> = if cols == 3 {
            let flip = if limits.reversed { PI } else { 0.0 };
            let poses: Vec<[f64; 3]> = (0..m)
                .map(|i| [flat[3 * i], flat[3 * i + 1], flat[3 * i + 2] + flip])
                .collect();
            spline::quintic_through_poses(&poses, limits.continuous_curvature)
        } else {
            let pts: Vec<[f64; 2]> = (0..m).map(|i| [flat[2 * i], flat[2 * i + 1]]).collect();
            spline::cubic_through_points(&pts)
        };
        let knots = spline::knots(&segments)?;
        let s: Vec<f64> = knots.iter().map(|k| k.s).collect();
        let curv: Vec<(f64, f64)> = knots
            .windows(2)
            .map(|p| interval_curvature(&segments, p[0], p[1]))
            .collect();
        let intervals: Vec<Interval> = curv.iter().map(|&(k, dk)| limits.interval(k, dk)).collect();
        // The speed limits at the knots, as WPILib holds them (between knots the profile may
        // overshoot them, by ~0.1 % on ordinary paths: see `from_waypoints`'s documentation),
        // and the cruise cap of the wheel acceleration over the intervals beside each knot.
        let mut cap: Vec<f64> = knots
            .iter()
            .map(|k| limits.speed_cap(segments[k.seg].eval(k.u).curvature().abs(), 0.0))
            .collect();
        for (j, &(_, dk)) in curv.iter().enumerate() {
            let c = limits.speed_cap(0.0, dk);
            cap[j] = cap[j].min(c);
            cap[j + 1] = cap[j + 1].min(c);
        }
        let (first, last) = (cap[0], cap[cap.len() - 1]);
        if limits.start_speed > first * (1.0 + 1e-12) {
            return Err(invalid(
                "start_speed",
                format!(
                    "{} m/s is above the limit {first} m/s at the first waypoint",
                    limits.start_speed
                ),
            ));
        }
        if limits.end_speed > last * (1.0 + 1e-12) {
            return Err(invalid(
                "end_speed",
                format!(
                    "{} m/s is above the limit {last} m/s at the last waypoint",
                    limits.end_speed
                ),
            ));
        }
        let v = timing::speeds(&s, &cap, &intervals, limits.start_speed, limits.end_speed);
        let tol = |x: f64| 1e-9 * x.max(1.0);
        if v[0] < limits.start_speed - tol(limits.start_speed) {
            return Err(invalid(
                "start_speed",
                format!(
                    "{} m/s cannot slow down to end_speed within the path (at most {} m/s at the start)",
                    limits.start_speed, v[0]
                ),
            ));
        }
        let vl = v[v.len() - 1];
        if vl < limits.end_speed - tol(limits.end_speed) {
            return Err(invalid(
                "end_speed",
                format!(
                    "{} m/s cannot be reached within the path (at most {vl} m/s at the end)",
                    limits.end_speed
                ),
            ));
        }
        let profile = timing::integrate(&s, &v);
        let total = profile.t[profile.t.len() - 1];
        let steps = (total / ts - 1e-9).ceil().max(1.0);
        if steps.is_nan() || steps > MAX_STEPS as f64 {
            return Err(invalid(
                "ts",
                format!(
                    "the path takes {total} s, {steps} steps of ts={ts}; at most {MAX_STEPS} are allowed"
                ),
            ));
        }
        let n = steps as usize;
        let d = if limits.reversed { -1.0 } else { 1.0 };
        let mut r = Self::empty(ts, d, Shape::Samples, n + 1);
        let mut i = 0;
        for k in 0..=n {
            let t = (k as f64 * ts).min(total);
            while i + 2 < knots.len() && profile.t[i + 1] <= t {
                i += 1;
            }
            let dt = (t - profile.t[i]).max(0.0);
            let a = profile.a[i];
            let speed = (profile.v[i] + a * dt).max(0.0);
            let ds = profile.v[i] * dt + 0.5 * a * dt * dt;
            let ds = ds.clamp(0.0, s[i + 1] - s[i]);
            let (ka, kb) = (knots[i], knots[i + 1]);
            let (seg, u) = knot_parameter(&segments, ka, kb, ds);
            let p = segments[seg].eval(u);
            let heading = if limits.reversed {
                wrap_angle(p.heading() + PI)
            } else {
                p.heading()
            };
            let speed = if k == n { limits.end_speed } else { speed };
            r.push(t, p.x, p.y, heading, d * speed, speed * p.curvature());
        }
        r.check_finite("waypoints and limits")?;
        Ok(r)
    }
}

/// Segment and parameter at arc length `ds` past knot `a` toward knot `b`.
fn knot_parameter(segments: &[Segment], a: Knot, b: Knot, ds: f64) -> (usize, f64) {
    if b.seg != a.seg {
        // b is the first knot past a segment's end: a sits at u = 1 of segment a.seg.
        return (
            b.seg,
            spline::invert_arc_length(&segments[b.seg], 0.0, b.u, ds),
        );
    }
    (
        a.seg,
        spline::invert_arc_length(&segments[a.seg], a.u, b.u, ds),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line_is_a_trapezoid() {
        let lim = PathLimits::new(1.0, 0.5);
        let r = Reference::from_waypoints(&[0.0, 0.0, 0.0, 4.0, 0.0, 0.0], 3, 0.01, &lim).unwrap();
        let total = r.steps() as f64 * r.ts;
        assert!((total - 6.0).abs() < 0.011, "{total}");
        let vmax = r.v.iter().cloned().fold(0.0, f64::max);
        assert!((vmax - 1.0).abs() < 1e-9);
        assert!(r.w.iter().all(|w| w.abs() < 1e-9));
        assert_eq!(r.v[0], 0.0);
        assert!((r.x.last().unwrap() - 4.0).abs() < 1e-9);
    }

    #[test]
    fn a_heading_against_its_chords_is_found() {
        use std::f64::consts::FRAC_PI_2;
        // Reversed: the robot faces +x while backing to -x; the end pose faces +y (its travel
        // -y) after backing up along +y: that one points back.
        let wp = [2.0, 0.0, 0.0, 0.5, 0.5, 0.6, 0.0, 1.5, FRAC_PI_2];
        let got = backward_poses(&wp, 3, true);
        assert_eq!(got.iter().map(|p| p.0).collect::<Vec<_>>(), vec![2]);
        let chord = (1.0f64).atan2(-0.5);
        assert!((got[0].1 - (FRAC_PI_2 + PI - chord).abs()).abs() < 1e-12);
        assert!((got[0].2 - (chord - PI)).abs() < 1e-12, "{}", got[0].2);
        assert!(backward_poses(
            &[2.0, 0.0, 0.0, 0.5, 0.5, 0.3, 0.0, 1.5, -FRAC_PI_2],
            3,
            true
        )
        .is_empty());
        // Forward, the first pose faces away from its chord; points have no heading.
        assert_eq!(
            backward_poses(&wp, 3, false)
                .iter()
                .map(|p| p.0)
                .collect::<Vec<_>>(),
            vec![0]
        );
        assert!(backward_poses(&[0.0, 0.0, 1.0, 1.0], 2, false).is_empty());
        // An interior pose is flagged only against both chords: a tight turn's tip is not.
        let tip = [0.0, 0.0, 0.0, 1.0, 0.0, 2.0, 0.0, 0.5, PI];
        assert!(backward_poses(&tip, 3, false).is_empty());
        // Too few poses to have a path (it also reads rejected input): nothing, no panic.
        assert!(backward_poses(&[0.0, 0.0, 0.0], 3, false).is_empty());
        assert!(backward_poses(&[], 3, true).is_empty());
        assert!(backward_poses(&[0.0, 0.0, 0.0, 1.0], 3, false).is_empty());
    }

    #[test]
    fn reversed_drives_backwards_with_the_robot_heading() {
        let mut lim = PathLimits::new(1.0, 1.0);
        lim.reversed = true;
        let r = Reference::from_waypoints(&[0.0, 0.0, 0.0, -3.0, 1.0, 0.0], 3, 0.02, &lim).unwrap();
        let mid = r.t.len() / 2;
        assert!(r.v[mid] < -0.5);
        assert!(r.theta[mid].abs() < 0.9, "{}", r.theta[mid]);
        assert_eq!(r.direction, -1.0);
        // w_r = dθ/dt along the samples.
        for k in 1..r.t.len() - 1 {
            let dth = wrap_angle(r.theta[k + 1] - r.theta[k - 1]) / (2.0 * r.ts);
            assert!((dth - r.w[k]).abs() < 0.05, "{k}: {dth} vs {}", r.w[k]);
        }
    }

    #[test]
    fn turn_rate_and_wheel_limits_hold() {
        let robot = Robot::new(0.16, 0.495, 6.19, 1.0).unwrap();
        let lim = PathLimits::new(2.0, 1.0)
            .with_robot(&robot, Some(0.495))
            .unwrap();
        let r = Reference::from_waypoints(&[0.0, 0.0, 1.0, 0.5, 1.0, 0.0, 0.0, 0.5], 2, 0.01, &lim)
            .unwrap();
        for k in 0..r.t.len() {
            assert!(r.v[k].abs() <= 0.495 + 1e-9);
            assert!(r.w[k].abs() <= 6.19 + 1e-6);
            assert!(r.v[k].abs() + r.w[k].abs() * 0.08 <= 0.495 + 1e-3, "{k}");
        }
    }

    #[test]
    fn with_continuous_curvature_the_wheels_accelerate_within_the_limit() {
        // An aisle with a U-turn, a Jackal-like robot: WPILib's pass steps the curvature from
        // 0.67 to 0 at the waypoint (6, 1.5), a step of w_r the wheels cannot follow in one Ts.
        let poses = [
            0.0,
            0.0,
            0.0,
            4.0,
            0.0,
            0.0,
            6.0,
            1.5,
            PI / 2.0,
            4.0,
            3.0,
            PI,
            0.0,
            3.0,
            PI,
        ];
        let robot = Robot::new(0.43, 2.0, 4.0, 2.0).unwrap();
        let ts = 0.02;
        let peak = |continuous| {
            let mut lim = PathLimits::new(1.5, 1.0).with_robot(&robot, None).unwrap();
            lim.centripetal_max = 0.8;
            lim.continuous_curvature = continuous;
            let r = Reference::from_waypoints(&poses, 3, ts, &lim).unwrap();
            let wheels = |k: usize| [r.v[k] + 0.215 * r.w[k], r.v[k] - 0.215 * r.w[k]];
            (1..r.t.len())
                .map(|k| {
                    let (a, b) = (wheels(k - 1), wheels(k));
                    (b[0] - a[0]).abs().max((b[1] - a[1]).abs()) / ts
                })
                .fold(0.0, f64::max)
        };
        let (wpilib, smooth) = (peak(false), peak(true));
        assert!(wpilib > 8.0, "{wpilib}");
        // Within the limit but for the sampling of a profile bounded at the knots.
        assert!(smooth <= 2.0 * 1.01, "{smooth}");
    }

    #[test]
    fn the_smaller_wheel_limit_wins() {
        let robot = Robot::new(0.3, 2.0, f64::INFINITY, f64::INFINITY)
            .unwrap()
            .with_wheel_speed_max(0.4)
            .unwrap();
        let lim = |arg| {
            PathLimits::new(1.0, 1.0)
                .with_robot(&robot, arg)
                .unwrap()
                .wheel_speed_max
        };
        assert_eq!(lim(None), 0.4);
        assert_eq!(lim(Some(0.3)), 0.3);
        assert_eq!(lim(Some(0.6)), 0.4);
        assert_eq!(lim(Some(f64::INFINITY)), 0.4);
        assert_eq!(
            PathLimits::new(1.0, 1.0)
                .with_robot(&Robot::unlimited(), None)
                .unwrap()
                .wheel_speed_max,
            f64::INFINITY
        );
    }

    #[test]
    fn a_robot_does_not_hide_a_bad_v_max() {
        // The fuzz once drew v_max = NaN with robot = Robot.small(): `NaN.min(0.495)` is 0.495, so
        // the path was built at the robot's speed instead of refusing the NaN.
        let robot = Robot::small();
        for bad in [f64::NAN, f64::INFINITY, 0.0, -1.0] {
            let err = PathLimits::new(bad, 1.0)
                .with_robot(&robot, None)
                .unwrap_err();
            assert!(err.to_string().starts_with("v_max"), "{err}");
        }
        for bad in [f64::NAN, 0.0, -0.5] {
            let err = PathLimits::new(1.0, 1.0)
                .with_robot(&robot, Some(bad))
                .unwrap_err();
            assert!(err.to_string().starts_with("wheel_speed_max"), "{err}");
        }
        let err = PathLimits::new(1.0, f64::NAN)
            .with_robot(&robot, None)
            .unwrap_err();
        assert!(err.to_string().starts_with("a_max"), "{err}");
        let lim = PathLimits::new(2.0, 1.0).with_robot(&robot, None).unwrap();
        assert_eq!(lim.v_max, robot.v_max);
    }

    #[test]
    fn bad_waypoints_and_limits_are_named() {
        let lim = PathLimits::new(1.0, 1.0);
        let cases = [
            (
                Reference::from_waypoints(&[0.0, 0.0, 0.0], 3, 0.02, &lim),
                "waypoints",
            ),
            (
                Reference::from_waypoints(&[0.0, 0.0, 0.0, 0.0], 2, 0.02, &lim),
                "waypoints",
            ),
            (
                Reference::from_waypoints(&[0.0, f64::NAN, 1.0, 0.0], 2, 0.02, &lim),
                "waypoints",
            ),
            (
                Reference::from_waypoints(
                    &[0.0, 0.0, 1.0, 0.0],
                    2,
                    0.02,
                    &PathLimits::new(0.0, 1.0),
                ),
                "v_max",
            ),
            (
                Reference::from_waypoints(
                    &[0.0, 0.0, 1.0, 0.0],
                    2,
                    0.02,
                    &PathLimits::new(1.0, -1.0),
                ),
                "a_max",
            ),
            (
                Reference::from_waypoints(
                    &[0.0, 0.0, 1.0, 0.0],
                    2,
                    0.02,
                    &PathLimits {
                        start_speed: 2.0,
                        ..lim
                    },
                ),
                "start_speed",
            ),
            (
                Reference::from_waypoints(
                    &[0.0, 0.0, 1.0, 0.0],
                    2,
                    0.02,
                    &PathLimits {
                        end_speed: 0.99,
                        a_max: 0.1,
                        ..lim
                    },
                ),
                "end_speed",
            ),
            (
                // Opposing headings a hair apart: the spline folds back.
                Reference::from_waypoints(&[0.0, 0.0, 0.0, 1e-7, 0.0, PI], 3, 0.02, &lim),
                "waypoints",
            ),
        ];
        for (r, name) in cases {
            let msg = r.unwrap_err().to_string();
            assert!(msg.starts_with(name), "{msg} should name {name}");
        }
    }
}
