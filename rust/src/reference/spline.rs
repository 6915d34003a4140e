//! Hermite spline segments through waypoints, built the way WPILib's `TrajectoryGenerator` builds
//! them (SPEC §11), and their sampling into knots for the time parameterisation.
//!
//! - Poses `(x, y, θ)`: one quintic Hermite segment per pair, tangent magnitude 1.2 × the chord at
//!   both ends, second derivatives 0, then the curvature pass (Sprunk 2008, §4.1.2): at each interior
//!   knot, the chord-weighted mean of the second derivatives of the two cubic Hermite segments with
//!   the same ends and tangents. As in WPILib 2026, the mean is given to the end of the segment
//!   before the knot; the segment after it keeps 0 there, except at the last interior knot (both).
//!   That leaves the curvature a step at every interior knot (also at the last: the two segments'
//!   tangents differ in length, so one second derivative gives two curvatures), which a sampled
//!   reference sees as a step of `w_r`, however slowly it drives there.
//! - Poses with continuous curvature (opt-in, not WPILib's): the same mean taken per unit of
//!   squared parametric speed, `g = α D_a/m_a² + β D_b/m_b²` (`D` the cubics' second derivatives at
//!   the knot, `m` the tangent lengths), given to both sides as `m_a² g` and `m_b² g`. Both sides
//!   then have the curvature `n̂·g` at the knot (and are C2 under the reparameterisation that
//!   matches their speeds); with equal tangent lengths it is the symmetric form of WPILib's pass.
//! - Points `(x, y)`: a clamped cubic through them (each segment on `u ∈ [0, 1]`; the interior
//!   tangents solve `f[i−1] + 4 f[i] + f[i+1] = 3 (p[i+1] − p[i−1])`), end tangents along the first
//!   and last chords with magnitude 1.2 × that chord.

use crate::error::{invalid, Result};
use std::f64::consts::PI;

/// One segment `p(u) = Σ c_k u^k`, `u ∈ [0, 1]`, in power form (a cubic has `c4 = c5 = 0`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Segment {
    cx: [f64; 6],
    cy: [f64; 6],
}

/// Position and the first two derivatives with respect to `u`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Point {
    pub x: f64,
    pub y: f64,
    pub dx: f64,
    pub dy: f64,
    pub ddx: f64,
    pub ddy: f64,
}

impl Point {
    /// Heading of the path's tangent.
    pub fn heading(&self) -> f64 {
        self.dy.atan2(self.dx)
    }
    /// `|dp/du|`.
    pub fn speed(&self) -> f64 {
        self.dx.hypot(self.dy)
    }
    /// Signed curvature `κ = (x′y″ − y′x″) / |p′|³` (independent of the parameterisation).
    pub fn curvature(&self) -> f64 {
        let s = self.speed();
        (self.dx * self.ddy - self.dy * self.ddx) / (s * s * s)
    }
}

fn quintic_coeffs(p0: f64, v0: f64, a0: f64, p1: f64, v1: f64, a1: f64) -> [f64; 6] {
    [
        p0,
        v0,
        0.5 * a0,
        10.0 * (p1 - p0) - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1,
        15.0 * (p0 - p1) + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1,
        6.0 * (p1 - p0) - 3.0 * (v0 + v1) - 0.5 * a0 + 0.5 * a1,
    ]
}

fn cubic_coeffs(p0: f64, v0: f64, p1: f64, v1: f64) -> [f64; 6] {
    [
        p0,
        v0,
        3.0 * (p1 - p0) - 2.0 * v0 - v1,
        2.0 * (p0 - p1) + v0 + v1,
        0.0,
        0.0,
    ]
}

/// Second derivatives at `u = 0` and `u = 1` of the cubic Hermite with these ends and tangents.
fn cubic_second_derivatives(p0: f64, v0: f64, p1: f64, v1: f64) -> (f64, f64) {
    (
        6.0 * (p1 - p0) - 4.0 * v0 - 2.0 * v1,
        6.0 * (p0 - p1) + 2.0 * v0 + 4.0 * v1,
    )
}

fn poly(c: &[f64; 6], u: f64) -> (f64, f64, f64) {
    let p = c[0] + u * (c[1] + u * (c[2] + u * (c[3] + u * (c[4] + u * c[5]))));
    let d = c[1] + u * (2.0 * c[2] + u * (3.0 * c[3] + u * (4.0 * c[4] + u * 5.0 * c[5])));
    let dd = 2.0 * c[2] + u * (6.0 * c[3] + u * (12.0 * c[4] + u * 20.0 * c[5]));
    (p, d, dd)
}

/// Third derivative of the polynomial.
fn poly3(c: &[f64; 6], u: f64) -> f64 {
    6.0 * c[3] + u * (24.0 * c[4] + u * 60.0 * c[5])
}

impl Segment {
    /// `dκ/ds` at `u`: the rate of change of the curvature along the arc [1/m²].
    pub fn curvature_rate(&self, u: f64) -> f64 {
        let p = self.eval(u);
        let (dddx, dddy) = (poly3(&self.cx, u), poly3(&self.cy, u));
        let sp = p.speed();
        let cross = p.dx * p.ddy - p.dy * p.ddx;
        let dot = p.dx * p.ddx + p.dy * p.ddy;
        let dk_du = (p.dx * dddy - p.dy * dddx) / (sp * sp * sp)
            - 3.0 * cross * dot / (sp * sp * sp * sp * sp);
        dk_du / sp
    }

    pub fn eval(&self, u: f64) -> Point {
        let (x, dx, ddx) = poly(&self.cx, u);
        let (y, dy, ddy) = poly(&self.cy, u);
        Point {
            x,
            y,
            dx,
            dy,
            ddx,
            ddy,
        }
    }

    /// Arc length over `[a, b]` by 8-point Gauss–Legendre (exact to ~1e-12 m on a knot interval).
    pub fn arc_length(&self, a: f64, b: f64) -> f64 {
        const X: [f64; 4] = [
            0.183_434_642_495_649_8,
            0.525_532_409_916_329,
            0.796_666_477_413_626_7,
            0.960_289_856_497_536_3,
        ];
        const W: [f64; 4] = [
            0.362_683_783_378_362,
            0.313_706_645_877_887_3,
            0.222_381_034_453_374_5,
            0.101_228_536_290_376_3,
        ];
        let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
        let mut s = 0.0;
        for k in 0..4 {
            s += W[k] * (self.eval(m - h * X[k]).speed() + self.eval(m + h * X[k]).speed());
        }
        s * h
    }
}

fn chord(a: [f64; 2], b: [f64; 2]) -> f64 {
    (b[0] - a[0]).hypot(b[1] - a[1])
}

/// Quintic segments through poses `(x, y, θ)` (θ the path's tangent), with WPILib's curvature
/// pass, or with the curvature continuous at the knots when `continuous` (see the module doc).
pub(crate) fn quintic_through_poses(poses: &[[f64; 3]], continuous: bool) -> Vec<Segment> {
    let n = poses.len() - 1;
    // Tangents per segment end: (dx0, dy0, dx1, dy1) with magnitude 1.2 × the chord.
    let tangents: Vec<[f64; 4]> = (0..n)
        .map(|i| {
            let (a, b) = (poses[i], poses[i + 1]);
            let s = 1.2 * chord([a[0], a[1]], [b[0], b[1]]);
            [
                s * a[2].cos(),
                s * a[2].sin(),
                s * b[2].cos(),
                s * b[2].sin(),
            ]
        })
        .collect();
    // Second derivatives (ddx0, ddy0, ddx1, ddy1) per segment.
    let mut acc = vec![[0.0; 4]; n];
    for j in 1..n {
        let (a, b) = (j - 1, j);
        let (pa, pk, pb) = (poses[j - 1], poses[j], poses[j + 1]);
        let (ta, tb) = (tangents[a], tangents[b]);
        let (_, ddxa) = cubic_second_derivatives(pa[0], ta[0], pk[0], ta[2]);
        let (_, ddya) = cubic_second_derivatives(pa[1], ta[1], pk[1], ta[3]);
        let (ddxb, _) = cubic_second_derivatives(pk[0], tb[0], pb[0], tb[2]);
        let (ddyb, _) = cubic_second_derivatives(pk[1], tb[1], pb[1], tb[3]);
        let d_ab = chord([pa[0], pa[1]], [pk[0], pk[1]]);
        let d_bc = chord([pk[0], pk[1]], [pb[0], pb[1]]);
        let (alpha, beta) = (d_bc / (d_ab + d_bc), d_ab / (d_ab + d_bc));
        if continuous {
            // Tangent lengths squared: 1.2 × the chord, as set above.
            let (ma2, mb2) = (ta[2] * ta[2] + ta[3] * ta[3], tb[0] * tb[0] + tb[1] * tb[1]);
            let (gx, gy) = (
                alpha * ddxa / ma2 + beta * ddxb / mb2,
                alpha * ddya / ma2 + beta * ddyb / mb2,
            );
            acc[a][2] = ma2 * gx;
            acc[a][3] = ma2 * gy;
            acc[b][0] = mb2 * gx;
            acc[b][1] = mb2 * gy;
            continue;
        }
        let (ddx, ddy) = (alpha * ddxa + beta * ddxb, alpha * ddya + beta * ddyb);
        acc[a][2] = ddx;
        acc[a][3] = ddy;
        if j == n - 1 {
            // WPILib 2026 keeps the mean on both sides only at the last interior knot.
            acc[b][0] = ddx;
            acc[b][1] = ddy;
        }
    }
    (0..n)
        .map(|i| {
            let (a, b, t, dd) = (poses[i], poses[i + 1], tangents[i], acc[i]);
            Segment {
                cx: quintic_coeffs(a[0], t[0], dd[0], b[0], t[2], dd[2]),
                cy: quintic_coeffs(a[1], t[1], dd[1], b[1], t[3], dd[3]),
            }
        })
        .collect()
}

/// The clamped cubic through points, end tangents along the first and last chords.
pub(crate) fn cubic_through_points(points: &[[f64; 2]]) -> Vec<Segment> {
    let m = points.len();
    let n = m - 1;
    let (p0, p1) = (points[0], points[1]);
    let (q0, q1) = (points[m - 2], points[m - 1]);
    let s0 = 1.2 * chord(p0, p1);
    let s1 = 1.2 * chord(q0, q1);
    let h0 = (p1[1] - p0[1]).atan2(p1[0] - p0[0]);
    let h1 = (q1[1] - q0[1]).atan2(q1[0] - q0[0]);
    let mut fx = vec![0.0; m];
    let mut fy = vec![0.0; m];
    fx[0] = s0 * h0.cos();
    fy[0] = s0 * h0.sin();
    fx[n] = s1 * h1.cos();
    fy[n] = s1 * h1.sin();
    if m > 2 {
        // Thomas algorithm on the interior unknowns 1..n-1: sub = super = 1, diagonal 4.
        let k = m - 2;
        let mut cstar = vec![0.0; k];
        let mut dx = vec![0.0; k];
        let mut dy = vec![0.0; k];
        for i in 0..k {
            let j = i + 1;
            let mut rx = 3.0 * (points[j + 1][0] - points[j - 1][0]);
            let mut ry = 3.0 * (points[j + 1][1] - points[j - 1][1]);
            if i == 0 {
                rx -= fx[0];
                ry -= fy[0];
            }
            if i == k - 1 {
                rx -= fx[n];
                ry -= fy[n];
            }
            let (cprev, dxp, dyp) = if i == 0 {
                (0.0, 0.0, 0.0)
            } else {
                (cstar[i - 1], dx[i - 1], dy[i - 1])
            };
            let den = 4.0 - cprev;
            cstar[i] = 1.0 / den;
            dx[i] = (rx - dxp) / den;
            dy[i] = (ry - dyp) / den;
        }
        for i in (0..k).rev() {
            let (nx, ny) = if i + 1 < k {
                (fx[i + 2], fy[i + 2])
            } else {
                (0.0, 0.0)
            };
            fx[i + 1] = dx[i] - cstar[i] * nx;
            fy[i + 1] = dy[i] - cstar[i] * ny;
        }
    }
    (0..n)
        .map(|i| Segment {
            cx: cubic_coeffs(points[i][0], fx[i], points[i + 1][0], fx[i + 1]),
            cy: cubic_coeffs(points[i][1], fy[i], points[i + 1][1], fy[i + 1]),
        })
        .collect()
}

/// A knot of the sampled path: where on which segment, and the arc length from the start.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Knot {
    pub seg: usize,
    pub u: f64,
    pub s: f64,
}

const MAX_DX: f64 = 5.0 * 0.0254;
const MAX_DY: f64 = 0.05 * 0.0254;
const MAX_DTHETA: f64 = 0.0872;
const MAX_ITERATIONS: usize = 5000;
/// Below this `|dp/du|` [m] the tangent has no direction: the spline folds back on itself.
const MIN_TANGENT: f64 = 1e-6;

/// The twist `(dx, dy, dθ)` that carries pose `a` to pose `b` along a constant-curvature arc
/// (the log map of SE(2), in `a`'s frame).
fn twist(a: [f64; 3], b: [f64; 3]) -> (f64, f64, f64) {
    let (s, c) = a[2].sin_cos();
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let (rx, ry) = (c * ex + s * ey, -s * ex + c * ey);
    let mut dth = b[2] - a[2];
    dth = (dth + PI).rem_euclid(2.0 * PI) - PI;
    let half = 0.5 * dth;
    let cm1 = dth.cos() - 1.0;
    let half_by_tan = if cm1.abs() < 1e-9 {
        1.0 - dth * dth / 12.0
    } else {
        -(half * dth.sin()) / cm1
    };
    (
        half_by_tan * rx + half * ry,
        -half * rx + half_by_tan * ry,
        dth,
    )
}

/// Knots along all segments by recursive bisection until each piece's twist is within WPILib's
/// tolerances (|dx| ≤ 5 in, |dy| ≤ 0.05 in, |dθ| ≤ 0.0872 rad), with the arc length at each knot.
pub(crate) fn knots(segments: &[Segment]) -> Result<Vec<Knot>> {
    let malformed = |i: usize| {
        invalid(
            "waypoints",
            format!(
                "cannot sample the spline between waypoints {i} and {} (its tangent vanishes, or \
                 it needs over {MAX_ITERATIONS} bisections): close waypoints with opposing \
                 headings, or a segment too long?",
                i + 1
            ),
        )
    };
    let too_long = |i: usize, len: f64| {
        invalid(
            "waypoints",
            format!(
                "cannot sample the spline between waypoints {i} and {}: it is {len:.0} m long, \
                 and {MAX_ITERATIONS} pieces of at most 5 in (WPILib's) cover about {:.0} m; \
                 positions are in metres (millimetres?)",
                i + 1,
                MAX_ITERATIONS as f64 * MAX_DX
            ),
        )
    };
    let pose = |seg: &Segment, u: f64, i: usize| -> Result<([f64; 3], Point)> {
        let p = seg.eval(u);
        if p.speed().is_nan() || p.speed() < MIN_TANGENT {
            return Err(malformed(i));
        }
        Ok(([p.x, p.y, p.heading()], p))
    };
    let mut out = Vec::new();
    pose(&segments[0], 0.0, 0)?;
    out.push(Knot {
        seg: 0,
        u: 0.0,
        s: 0.0,
    });
    for (i, seg) in segments.iter().enumerate() {
        let mut stack = vec![(0.0f64, 1.0f64)];
        let mut iterations = 0;
        while let Some((u0, u1)) = stack.pop() {
            let (a, _) = pose(seg, u0, i)?;
            let (b, _) = pose(seg, u1, i)?;
            let (dx, dy, dth) = twist(a, b);
            if dy.abs() > MAX_DY || dx.abs() > MAX_DX || dth.abs() > MAX_DTHETA {
                let um = 0.5 * (u0 + u1);
                stack.push((um, u1));
                stack.push((u0, um));
            } else {
                let prev = out.last().expect("the first knot");
                let s = prev.s + seg.arc_length(u0, u1);
                out.push(Knot { seg: i, u: u1, s });
            }
            iterations += 1;
            if iterations >= MAX_ITERATIONS {
                let len = seg.arc_length(0.0, 1.0);
                // WPILib's pieces are at most 5 in long: 5000 of them cover about 635 m.
                if len > 0.5 * MAX_ITERATIONS as f64 * MAX_DX {
                    return Err(too_long(i, len));
                }
                return Err(malformed(i));
            }
        }
    }
    Ok(out)
}

/// The parameter `u` in `[u0, u1]` of `seg` at arc length `ds` past `u0` (Newton, bracketed).
pub(crate) fn invert_arc_length(seg: &Segment, u0: f64, u1: f64, ds: f64) -> f64 {
    let total = seg.arc_length(u0, u1);
    if ds <= 0.0 {
        return u0;
    }
    if ds >= total {
        return u1;
    }
    let (mut lo, mut hi) = (u0, u1);
    let mut u = u0 + (u1 - u0) * ds / total;
    for _ in 0..50 {
        let f = seg.arc_length(u0, u) - ds;
        if f.abs() < 1e-13 {
            break;
        }
        if f > 0.0 {
            hi = u;
        } else {
            lo = u;
        }
        let step = f / seg.eval(u).speed();
        let next = u - step;
        u = if next > lo && next < hi {
            next
        } else {
            0.5 * (lo + hi)
        };
    }
    u
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::wrap_angle;

    #[test]
    fn quintic_segments_interpolate_poses_and_tangents() {
        let poses = [
            [0.0, 0.0, 0.0],
            [3.0, 1.0, 0.7],
            [5.0, 3.0, 1.5],
            [6.0, 6.0, 1.2],
        ];
        let segs = quintic_through_poses(&poses, false);
        assert_eq!(segs.len(), 3);
        for (i, s) in segs.iter().enumerate() {
            let (a, b) = (s.eval(0.0), s.eval(1.0));
            assert!((a.x - poses[i][0]).abs() < 1e-12 && (a.y - poses[i][1]).abs() < 1e-12);
            assert!((b.x - poses[i + 1][0]).abs() < 1e-12 && (b.y - poses[i + 1][1]).abs() < 1e-12);
            assert!((a.heading() - poses[i][2]).abs() < 1e-12);
            assert!((b.heading() - poses[i + 1][2]).abs() < 1e-12);
        }
        // The end of segment 0 carries the curvature pass's second derivative.
        let e = segs[0].eval(1.0);
        assert!(e.ddx.abs() + e.ddy.abs() > 0.0);
    }

    #[test]
    fn the_continuous_pass_joins_the_curvature_at_every_knot() {
        let poses = [
            [0.0, 0.0, 0.0],
            [4.0, 0.0, 0.0],
            [6.0, 1.5, PI / 2.0],
            [4.0, 3.0, PI],
            [0.0, 3.0, PI],
        ];
        let step = |segs: &[Segment], i: usize| {
            (segs[i].eval(1.0).curvature() - segs[i + 1].eval(0.0).curvature()).abs()
        };
        let (wpilib, smooth) = (
            quintic_through_poses(&poses, false),
            quintic_through_poses(&poses, true),
        );
        for i in 0..poses.len() - 2 {
            // WPILib's pass leaves a step at each interior knot here (0.67 1/m at the second).
            assert!(
                step(&wpilib, i) > 0.01,
                "knot {}: {}",
                i + 1,
                step(&wpilib, i)
            );
            let k = smooth[i].eval(1.0).curvature();
            assert!(
                step(&smooth, i) < 1e-12 * k.abs().max(1.0),
                "knot {}",
                i + 1
            );
        }
        for (i, s) in smooth.iter().enumerate() {
            let (a, b) = (s.eval(0.0), s.eval(1.0));
            assert!((a.x - poses[i][0]).abs() < 1e-12 && (b.y - poses[i + 1][1]).abs() < 1e-12);
            assert!(wrap_angle(a.heading() - poses[i][2]).abs() < 1e-12);
            assert!(wrap_angle(b.heading() - poses[i + 1][2]).abs() < 1e-12);
        }
        // The ends keep WPILib's zero second derivative (the last up to the rounding of the
        // polynomial's sum).
        let (first, last) = (smooth[0].eval(0.0), smooth[3].eval(1.0));
        assert!(first.ddx == 0.0 && first.ddy == 0.0);
        assert!(last.ddx.abs() < 1e-12 && last.ddy.abs() < 1e-12, "{last:?}");
    }

    #[test]
    fn with_equal_chords_the_continuous_pass_is_wpilibs_mean_on_both_sides() {
        // Chords of 2 m each: one second derivative gives both sides the same curvature.
        let poses = [
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.5],
            [2.0, 2.0, 1.8],
            [0.0, 2.0, 3.0],
        ];
        let (wpilib, smooth) = (
            quintic_through_poses(&poses, false),
            quintic_through_poses(&poses, true),
        );
        // WPILib gives the mean to the segment before each knot, and to both at the last.
        for i in 0..2 {
            let (w, c) = (wpilib[i].eval(1.0), smooth[i].eval(1.0));
            assert!((w.ddx - c.ddx).abs() < 1e-12 && (w.ddy - c.ddy).abs() < 1e-12);
        }
        let (w, c) = (wpilib[2].eval(0.0), smooth[2].eval(0.0));
        assert!((w.ddx - c.ddx).abs() < 1e-12 && (w.ddy - c.ddy).abs() < 1e-12);
    }

    #[test]
    fn cubic_is_c2_through_points() {
        let pts = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0], [4.0, 0.0]];
        let segs = cubic_through_points(&pts);
        for i in 0..segs.len() - 1 {
            let (a, b) = (segs[i].eval(1.0), segs[i + 1].eval(0.0));
            assert!((a.x - b.x).abs() < 1e-12 && (a.dx - b.dx).abs() < 1e-12);
            assert!((a.ddx - b.ddx).abs() < 1e-9 && (a.ddy - b.ddy).abs() < 1e-9);
        }
    }

    #[test]
    fn knots_follow_the_arc_length_of_a_straight_segment() {
        let segs = quintic_through_poses(&[[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]], false);
        let k = knots(&segs).unwrap();
        assert!((k.last().unwrap().s - 2.0).abs() < 1e-12);
        let u = invert_arc_length(&segs[0], 0.0, 1.0, 0.5);
        assert!((segs[0].eval(u).x - 0.5).abs() < 1e-12);
    }

    #[test]
    fn curvature_rate_matches_finite_differences() {
        let segs =
            quintic_through_poses(&[[0.0, 0.0, 0.0], [3.0, 1.0, 0.7], [5.0, 3.0, 1.5]], false);
        for seg in &segs {
            for &u in &[0.1, 0.37, 0.5, 0.81] {
                let h = 1e-5;
                let (a, b) = (seg.eval(u - h), seg.eval(u + h));
                let ds = seg.arc_length(u - h, u + h);
                let fd = (b.curvature() - a.curvature()) / ds;
                let k = seg.curvature_rate(u);
                assert!((fd - k).abs() < 1e-6 * k.abs().max(1.0), "{u}: {fd} vs {k}");
            }
        }
    }

    #[test]
    fn twist_of_an_arc() {
        // A quarter circle of radius 1: dθ = π/2, arc dx = π/2, dy = 0.
        let (dx, dy, dth) = twist([1.0, 0.0, PI / 2.0], [0.0, 1.0, PI]);
        assert!(
            (dx - PI / 2.0).abs() < 1e-12 && dy.abs() < 1e-12 && (dth - PI / 2.0).abs() < 1e-12
        );
    }
}
