//! The analytic families (SPEC §2): figure-eight, circle and line, with analytic derivatives.

use super::{check_direction, feedforward, step_count, Reference, Shape};
use crate::error::{all_finite, finite, invalid, positive, Result};
use crate::math::wrap_angle;
use std::f64::consts::{PI, TAU};

impl Reference {
    fn analytic(
        ts: f64,
        duration: f64,
        direction: i64,
        shape: Shape,
        eval: impl Fn(f64) -> (f64, f64, f64, f64, f64, f64),
        fixed_heading: Option<f64>,
    ) -> Result<Self> {
        let n = step_count(ts, duration)?;
        let d = check_direction(direction)?;
        let params = match shape {
            Shape::FigureEight { .. } => "amplitude, period and ts",
            Shape::Circle { .. } => "radius, period and ts",
            _ => "start, speed and duration",
        };
        let mut r = Self::empty(ts, d, shape, n + 1);
        for k in 0..=n {
            let t = k as f64 * ts;
            let (x, y, dx, dy, ddx, ddy) = eval(t);
            let (theta, v, w) = match fixed_heading {
                Some(h) => (
                    if d < 0.0 {
                        wrap_angle(h + PI)
                    } else {
                        wrap_angle(h)
                    },
                    d * (dx * dx + dy * dy).sqrt(),
                    0.0,
                ),
                None => feedforward(dx, dy, ddx, ddy, d),
            };
            r.push(t, x, y, theta, v, w);
        }
        r.check_finite(params)?;
        Ok(r)
    }

    /// An error when a sample or its feedforward is not finite (an overflow of extreme but finite
    /// The book's figure-eight (SPEC §2): `x = cx + ax sin(2πt/P)`, `y = cy + ay sin(4πt/P)`.
    pub fn figure_eight(
        ts: f64,
        duration: f64,
        center: [f64; 2],
        amplitude: [f64; 2],
        period: f64,
        direction: i64,
    ) -> Result<Self> {
        all_finite("center", &center)?;
        all_finite("amplitude", &amplitude)?;
        if amplitude[0] == 0.0 {
            // x would stand still where y turns back: the reference stops with no heading.
            return Err(invalid("amplitude", "the x amplitude must be nonzero"));
        }
        positive("period", period)?;
        let om = TAU / period;
        let [cx, cy] = center;
        let [ax, ay] = amplitude;
        Self::analytic(
            ts,
            duration,
            direction,
            Shape::FigureEight {
                center,
                amplitude,
                period,
            },
            |t| {
                let (s1, c1) = (om * t).sin_cos();
                let (s2, c2) = (2.0 * om * t).sin_cos();
                (
                    cx + ax * s1,
                    cy + ay * s2,
                    ax * om * c1,
                    2.0 * ay * om * c2,
                    -ax * om * om * s1,
                    -4.0 * ay * om * om * s2,
                )
            },
            None,
        )
    }

    /// A circle, counter-clockwise from `(cx + r, cy)`: `x = cx + r cos(2πt/P)`, `y = cy + r sin(2πt/P)`;
    /// `v_r = d·2πr/P`, `w_r = 2π/P`.
    pub fn circle(
        ts: f64,
        duration: f64,
        center: [f64; 2],
        radius: f64,
        period: f64,
        direction: i64,
    ) -> Result<Self> {
        all_finite("center", &center)?;
        positive("radius", radius)?;
        positive("period", period)?;
        let om = TAU / period;
        let [cx, cy] = center;
        Self::analytic(
            ts,
            duration,
            direction,
            Shape::Circle {
                center,
                radius,
                period,
            },
            |t| {
                let (s, c) = (om * t).sin_cos();
                (
                    cx + radius * c,
                    cy + radius * s,
                    -radius * om * s,
                    radius * om * c,
                    -radius * om * om * c,
                    -radius * om * om * s,
                )
            },
            None,
        )
    }

    /// A straight line from `start` along `heading` at `speed` ≥ 0 (0: standing still, heading given).
    pub fn line(
        ts: f64,
        duration: f64,
        start: [f64; 2],
        heading: f64,
        speed: f64,
        direction: i64,
    ) -> Result<Self> {
        all_finite("start", &start)?;
        finite("heading", heading)?;
        if !(speed.is_finite() && speed >= 0.0) {
            let back = if speed < 0.0 {
                "; direction = -1 drives in reverse"
            } else {
                ""
            };
            return Err(invalid(
                "speed",
                format!("must be finite and >= 0, got {speed}{back}"),
            ));
        }
        let (s, c) = heading.sin_cos();
        Self::analytic(
            ts,
            duration,
            direction,
            Shape::Line {
                start,
                heading,
                speed,
            },
            |t| {
                (
                    start[0] + speed * c * t,
                    start[1] + speed * s * t,
                    speed * c,
                    speed * s,
                    0.0,
                    0.0,
                )
            },
            Some(heading),
        )
    }
}
