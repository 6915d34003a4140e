//! References and their feedforward (SPEC §2): the analytic figure-eight, circle and line, user
//! samples with a documented derivative rule, explicit arrays, and paths through waypoints
//! (SPEC §11). Every reference is sampled at `t_k = t_0 + k·Ts`, `k = 0..N`, and carries
//! `θ_r, v_r, w_r` at each sample.

mod analytic;
mod samples;
mod spline;
mod timing;
mod waypoints;

pub use samples::{gradient, largest_gap, unwrap, LogOptions, GAP_STEPS};
pub use waypoints::{backward_poses, PathLimits};

use crate::error::{invalid, positive, Result};
use crate::math::wrap_angle;
use std::f64::consts::{PI, TAU};

/// Below this speed [m/s] a sampled reference counts as stopped: its heading cannot be derived.
pub const STOP_SPEED: f64 = 1e-9;

/// A log without headings that starts or ends slower than this fraction of its top speed (or
/// [`STOP_SPEED`]) is at rest there: those samples hold the heading of the nearest moving sample
/// and `w_r = 0` (the direction of motion, and `w_r = (ẋÿ − ẏẍ)/|ṗ|²`, are meaningless at rest).
pub const REST_FRACTION: f64 = 0.02;

/// Which family a reference belongs to, with what is needed to evaluate it between samples.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    FigureEight {
        center: [f64; 2],
        amplitude: [f64; 2],
        period: f64,
    },
    Circle {
        center: [f64; 2],
        radius: f64,
        period: f64,
    },
    Line {
        start: [f64; 2],
        heading: f64,
        speed: f64,
    },
    /// User samples; feedforward between samples is linearly interpolated.
    Samples,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    pub ts: f64,
    /// Driving direction `d = ±1` (SPEC §2).
    pub direction: f64,
    pub shape: Shape,
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub theta: Vec<f64>,
    pub v: Vec<f64>,
    pub w: Vec<f64>,
}

pub(super) fn check_direction(direction: i64) -> Result<f64> {
    match direction {
        1 => Ok(1.0),
        -1 => Ok(-1.0),
        d => Err(invalid("direction", format!("must be 1 or -1, got {d}"))),
    }
}

/// The most steps an analytic reference may have.
pub const MAX_STEPS: usize = 10_000_000;

/// `N = round(duration / ts)`, at least 1.
pub(super) fn step_count(ts: f64, duration: f64) -> Result<usize> {
    positive("ts", ts)?;
    positive("duration", duration)?;
    let n = (duration / ts).round();
    if n < 1.0 {
        return Err(invalid(
            "duration",
            format!("must hold at least one step of ts={ts}, got {duration}"),
        ));
    }
    if n > MAX_STEPS as f64 {
        // Six f64 columns per sample: the cap keeps a reference under ~0.5 GB.
        return Err(invalid(
            "duration",
            format!(
                "gives {n} steps of ts={ts} (about {:.1} GB of samples); at most {MAX_STEPS} are allowed",
                n * 48.0 / 1e9
            ),
        ));
    }
    Ok(n as usize)
}

/// Feedforward from path derivatives (SPEC §2, eqs. 3–5).
#[inline]
pub(super) fn feedforward(dx: f64, dy: f64, ddx: f64, ddy: f64, d: f64) -> (f64, f64, f64) {
    let theta = if d < 0.0 {
        wrap_angle(dy.atan2(dx) + PI)
    } else {
        dy.atan2(dx)
    };
    let (v, w) = speed_and_turn(dx, dy, ddx, ddy, d);
    (theta, v, w)
}

/// `(v_r, w_r)` alone, for evaluations between samples that need no heading.
#[inline]
fn speed_and_turn(dx: f64, dy: f64, ddx: f64, ddy: f64, d: f64) -> (f64, f64) {
    let sq = dx * dx + dy * dy;
    (d * sq.sqrt(), (dx * ddy - dy * ddx) / sq)
}

impl Reference {
    /// arguments), naming the arguments to look at; never a silent NaN downstream.
    pub(super) fn check_finite(&self, params: &str) -> Result<()> {
        let cols = [
            ("x", &self.x),
            ("y", &self.y),
            ("theta", &self.theta),
            ("v", &self.v),
            ("w", &self.w),
        ];
        for (col, a) in cols {
            if let Some(k) = a.iter().position(|x| !x.is_finite()) {
                return Err(invalid(
                    "reference",
                    format!(
                        "{col} is {} at t={}: out of float64's range, check {params}",
                        a[k], self.t[k]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Checks a reference built field by field (its fields are public, and pickles rebuild it):
    /// at least 2 samples, equal lengths, `ts` finite and > 0, `direction` ±1, finite samples.
    pub fn validate(&self) -> Result<()> {
        positive("ts", self.ts)?;
        if self.direction != 1.0 && self.direction != -1.0 {
            return Err(invalid(
                "direction",
                format!("must be 1 or -1, got {}", self.direction),
            ));
        }
        if self.t.len() < 2 {
            return Err(invalid(
                "reference",
                format!("needs at least 2 samples, got {}", self.t.len()),
            ));
        }
        Self::check_same_len(
            &self.t,
            &[
                ("t", &self.t),
                ("x", &self.x),
                ("y", &self.y),
                ("theta", &self.theta),
                ("v", &self.v),
                ("w", &self.w),
            ],
        )?;
        let finite_params = match self.shape {
            Shape::FigureEight {
                center,
                amplitude,
                period,
            } => center.iter().chain(&amplitude).all(|x| x.is_finite()) && period > 0.0,
            Shape::Circle {
                center,
                radius,
                period,
            } => center.iter().all(|x| x.is_finite()) && radius > 0.0 && period > 0.0,
            Shape::Line {
                start,
                heading,
                speed,
            } => start.iter().all(|x| x.is_finite()) && heading.is_finite() && speed >= 0.0,
            Shape::Samples => true,
        };
        if !finite_params || self.period().is_some_and(|p| !p.is_finite()) {
            return Err(invalid(
                "reference",
                "its shape parameters are out of range",
            ));
        }
        Ok(())
    }

    pub(super) fn empty(ts: f64, direction: f64, shape: Shape, cap: usize) -> Self {
        Self {
            ts,
            direction,
            shape,
            t: Vec::with_capacity(cap),
            x: Vec::with_capacity(cap),
            y: Vec::with_capacity(cap),
            theta: Vec::with_capacity(cap),
            v: Vec::with_capacity(cap),
            w: Vec::with_capacity(cap),
        }
    }

    pub(super) fn push(&mut self, t: f64, x: f64, y: f64, theta: f64, v: f64, w: f64) {
        self.t.push(t);
        self.x.push(x);
        self.y.push(y);
        self.theta.push(theta);
        self.v.push(v);
        self.w.push(w);
    }

    /// The book's figure-eight (SPEC §2): `x = cx + ax sin(2πt/P)`, `y = cy + ay sin(4πt/P)`.
    /// Number of control steps `N` (the reference has `N + 1` samples).
    pub fn steps(&self) -> usize {
        self.t.len() - 1
    }

    /// The period, for the periodic families.
    pub fn period(&self) -> Option<f64> {
        match self.shape {
            Shape::FigureEight { period, .. } | Shape::Circle { period, .. } => Some(period),
            _ => None,
        }
    }

    /// The family's name.
    pub fn kind(&self) -> &'static str {
        match self.shape {
            Shape::FigureEight { .. } => "figure_eight",
            Shape::Circle { .. } => "circle",
            Shape::Line { .. } => "line",
            Shape::Samples => "samples",
        }
    }

    /// Pose of sample `k`.
    #[inline]
    pub fn pose(&self, k: usize) -> [f64; 3] {
        [self.x[k], self.y[k], self.theta[k]]
    }

    /// Feedforward `(v_r, w_r)` at any time `t` (seconds since `t_0`): exact for the analytic
    /// families, linearly interpolated between samples (and held past the ends) for samples.
    pub fn feedforward_at(&self, t: f64) -> (f64, f64) {
        let d = self.direction;
        match self.shape {
            Shape::FigureEight {
                amplitude: [ax, ay],
                period,
                ..
            } => {
                let om = TAU / period;
                let (s1, c1) = (om * t).sin_cos();
                let (s2, c2) = (2.0 * om * t).sin_cos();
                speed_and_turn(
                    ax * om * c1,
                    2.0 * ay * om * c2,
                    -ax * om * om * s1,
                    -4.0 * ay * om * om * s2,
                    d,
                )
            }
            Shape::Circle { radius, period, .. } => (d * TAU * radius / period, TAU / period),
            Shape::Line { speed, .. } => (d * speed, 0.0),
            Shape::Samples => {
                let n = self.steps();
                let u = (t / self.ts).clamp(0.0, n as f64);
                let k = (u.floor() as usize).min(n - 1);
                let f = u - k as f64;
                (
                    self.v[k] + f * (self.v[k + 1] - self.v[k]),
                    self.w[k] + f * (self.w[k + 1] - self.w[k]),
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::WmrError;

    fn fig8() -> Reference {
        Reference::figure_eight(0.033, 30.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap()
    }

    #[test]
    fn figure_eight_has_spec_samples() {
        let r = fig8();
        assert_eq!(r.steps(), 909);
        assert_eq!(r.t.len(), 910);
        assert!((r.x[0] - 1.1).abs() < 1e-15 && (r.y[0] - 0.9).abs() < 1e-15);
        // At t = 0: ẋ = 0.7·2π/30, ẏ = 0.7·4π/30, ẍ = ÿ = 0, so w_r = 0.
        let om = TAU / 30.0;
        assert!((r.v[0] - (0.7 * om).hypot(1.4 * om)).abs() < 1e-15);
        assert!((r.theta[0] - 2.0f64.atan()).abs() < 1e-15);
        assert!(r.w[0].abs() < 1e-15);
    }

    #[test]
    fn reverse_flips_heading_and_speed_not_turn_rate() {
        let f = fig8();
        let b = Reference::figure_eight(0.033, 30.0, [1.1, 0.9], [0.7, 0.7], 30.0, -1).unwrap();
        for k in 0..f.t.len() {
            assert_eq!(b.v[k], -f.v[k]);
            assert!((b.w[k] - f.w[k]).abs() < 1e-15);
            assert!(wrap_angle(b.theta[k] - f.theta[k] - PI).abs() < 1e-12);
        }
    }

    #[test]
    fn samples_agree_with_the_analytic_circle() {
        let c = Reference::circle(0.01, 6.0, [0.0, 0.0], 1.0, 6.0, 1).unwrap();
        let s = Reference::from_samples(&c.t, &c.x, &c.y, None, 1).unwrap();
        for k in 0..c.t.len() {
            assert!((s.v[k] - c.v[k]).abs() < 2e-3);
            assert!((s.w[k] - c.w[k]).abs() < 2e-3);
            assert!(wrap_angle(s.theta[k] - c.theta[k]).abs() < 2e-3);
        }
        assert!((s.ts - 0.01).abs() < 1e-15);
    }

    #[test]
    fn a_stop_needs_a_heading() {
        let t: Vec<f64> = (0..7).map(|k| k as f64 * 0.1).collect();
        let x = vec![0.0, 0.1, 0.2, 0.2, 0.2, 0.3, 0.4];
        let y = vec![0.0; 7];
        let e = Reference::from_samples(&t, &x, &y, None, 1).unwrap_err();
        assert!(matches!(e, WmrError::StopWithoutHeading { .. }), "{e}");
        let th = vec![0.0; 7];
        let r = Reference::from_samples(&t, &x, &y, Some(&th), 1).unwrap();
        assert_eq!(r.w, vec![0.0; 7]);
        assert!(r.v[3].abs() < 1e-12);
    }

    #[test]
    fn bad_arguments_are_named() {
        let cases = [
            Reference::figure_eight(0.0, 30.0, [0.0; 2], [1.0; 2], 30.0, 1),
            Reference::figure_eight(0.033, f64::NAN, [0.0; 2], [1.0; 2], 30.0, 1),
            Reference::figure_eight(0.033, 30.0, [0.0; 2], [1.0; 2], 30.0, 2),
            Reference::circle(0.033, 0.01, [0.0; 2], 1.0, 30.0, 1),
            Reference::circle(0.033, 3.0, [0.0; 2], -1.0, 30.0, 1),
            Reference::line(0.033, 3.0, [0.0; 2], 0.0, f64::INFINITY, 1),
        ];
        let names = ["ts", "duration", "direction", "duration", "radius", "speed"];
        for (c, n) in cases.into_iter().zip(names) {
            let msg = c.unwrap_err().to_string();
            assert!(msg.starts_with(n), "{msg} should name {n}");
        }
        let t = [0.0, 0.1, 0.3];
        assert!(Reference::from_samples(&t, &[0.0; 3], &[0.0; 3], None, 1).is_err());
        assert!(Reference::from_samples(&t[..2], &[0.0; 2], &[0.0; 2], None, 1).is_err());
    }

    #[test]
    fn unwrap_matches_numpy_semantics() {
        let a = [3.0, -3.0, 3.1, -3.1];
        let u = unwrap(&a);
        for k in 1..u.len() {
            assert!((u[k] - u[k - 1]).abs() < PI);
        }
        assert_eq!(u[0], 3.0);
    }

    #[test]
    fn interpolated_feedforward_matches_the_samples() {
        let f = fig8();
        let (v, w) = f.feedforward_at(10.0 * f.ts);
        assert!((v - f.v[10]).abs() < 1e-12 && (w - f.w[10]).abs() < 1e-12);
        let s = Reference::from_arrays(&f.t, &f.x, &f.y, &f.theta, &f.v, &f.w).unwrap();
        let (v, w) = s.feedforward_at(10.5 * f.ts);
        assert!((v - 0.5 * (f.v[10] + f.v[11])).abs() < 1e-12);
        assert!((w - 0.5 * (f.w[10] + f.w[11])).abs() < 1e-12);
    }
}
