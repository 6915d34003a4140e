//! A group of noise-free rollouts stepped together: structure-of-arrays state, steps outer, lanes
//! inner, every branch of SPEC §6–§7 a per-lane select, so the lane loop vectorises and each lane
//! goes through the same arithmetic as every other (its bits do not depend on its lane or group).
//!
//! The loop mirrors [`crate::rollout::rollout`] expression for expression; the differences are
//! the trigonometry and wrap of [`super::trig`], and that a diverged lane is frozen rather than
//! left: its metrics stop changing and its pose is put back on the reference so that the work it
//! still does stays on ordinary numbers.

use super::law::LaneLaw;
use super::trig::{sin_cos, sinc, wrap, ARG_LIMIT};
use crate::control::Gains;
use crate::reference::Reference;

/// Lanes in a group: enough independent work per step to hide the latency of one step's chain.
pub(super) const GROUP: usize = 64;

/// A partial group is padded to a multiple of this (the widest vector), so that its lanes run
/// through the vector body like all others.
pub(super) const PAD: usize = 8;

/// What a lane still alive has as `dead_at`.
const ALIVE: f64 = f64::INFINITY;

/// The constants of a batch, derived exactly as the scalar kernel derives them.
#[derive(Clone, Copy)]
pub(super) struct Limits {
    pub ts: f64,
    pub bound2: f64,
    pub position_tol2: f64,
    pub heading_tol: f64,
    pub v_max: f64,
    pub w_max: f64,
    pub wheel_base: f64,
    pub dv_max: f64,
}

/// The state and running metrics of up to [`GROUP`] rollouts, one array per quantity.
pub(super) struct Group {
    /// Gains, `k[i][lane]`.
    pub k: [[f64; GROUP]; 6],
    pub x: [f64; GROUP],
    pub y: [f64; GROUP],
    pub th: [f64; GROUP],
    /// Previous wheel commands (right, left).
    pub prev_r: [f64; GROUP],
    pub prev_l: [f64; GROUP],
    pub ise: [f64; GROUP],
    /// The last error seen while alive.
    pub e: [[f64; GROUP]; 3],
    /// Steps with a limit active, as an exact integer.
    pub saturated: [f64; GROUP],
    /// Last sample out of tolerance; −1 for none.
    pub last_violation: [f64; GROUP],
    /// Sample at which the rollout diverged; [`ALIVE`] while it has not.
    pub dead_at: [f64; GROUP],
    /// Set when an argument left the range where [`super::trig`] is accurate: such a lane's
    /// result is thrown away and recomputed by the scalar kernel.
    pub out_of_range: [bool; GROUP],
}

impl Group {
    /// An empty group; fill its lanes with [`Group::set`].
    pub fn new() -> Box<Self> {
        Box::new(Self {
            k: [[0.0; GROUP]; 6],
            x: [0.0; GROUP],
            y: [0.0; GROUP],
            th: [0.0; GROUP],
            prev_r: [0.0; GROUP],
            prev_l: [0.0; GROUP],
            ise: [0.0; GROUP],
            e: [[0.0; GROUP]; 3],
            saturated: [0.0; GROUP],
            last_violation: [-1.0; GROUP],
            dead_at: [ALIVE; GROUP],
            out_of_range: [false; GROUP],
        })
    }

    /// Puts a rollout with gains `k` from `pose` in lane `l`; wheels start at rest (SPEC §6.3).
    pub fn set(&mut self, l: usize, k: &Gains, pose: [f64; 3]) {
        for (i, ki) in k.iter().enumerate() {
            self.k[i][l] = *ki;
        }
        self.x[l] = pose[0];
        self.y[l] = pose[1];
        self.out_of_range[l] = !(pose[2].abs() <= ARG_LIMIT);
        self.th[l] = if self.out_of_range[l] { 0.0 } else { pose[2] };
    }
}

/// Runs the first `m` lanes of `g` (a multiple of [`PAD`], at most [`GROUP`]) through all steps.
#[inline(always)]
pub(super) fn run<L: LaneLaw, const WHEELS: bool>(
    law: L,
    r: &Reference,
    lim: &Limits,
    g: &mut Group,
    m: usize,
) {
    let m = m.min(GROUP);
    let n = r.steps();
    for kk in 0..n {
        let target = [r.x[kk], r.y[kk], r.theta[kk]];
        let feed = law.feed(r.v[kk], r.w[kk]);
        for l in 0..m {
            let (x, th) = ((g.x[l], g.y[l]), g.th[l]);
            let (e, d2, live) = observe(g, l, lim, target, kk as f64);
            let ise = g.ise[l] + lim.ts * (d2 + e[2] * e[2]);
            g.ise[l] = if live { ise } else { g.ise[l] };

            // Command and limits (SPEC §4, §6); dividing by σ = 1 is exact, so no select.
            let k = [
                g.k[0][l], g.k[1][l], g.k[2][l], g.k[3][l], g.k[4][l], g.k[5][l],
            ];
            let (v, w) = law.command(&k, e, &feed);
            let sigma = max(max(1.0, v.abs() / lim.v_max), w.abs() / lim.w_max);
            let (mut v, mut w) = (v / sigma, w / sigma);
            let mut limited = sigma > 1.0;
            if WHEELS {
                let half = 0.5 * w * lim.wheel_base;
                let (vr, ar) = accel_limit(v + half, g.prev_r[l], lim.dv_max);
                let (vl, al) = accel_limit(v - half, g.prev_l[l], lim.dv_max);
                g.prev_r[l] = vr;
                g.prev_l[l] = vl;
                limited |= ar || al;
                v = 0.5 * (vr + vl);
                w = (vr - vl) / lim.wheel_base;
            }
            let saturated = g.saturated[l] + 1.0;
            g.saturated[l] = if live && limited {
                saturated
            } else {
                g.saturated[l]
            };

            // The exact arc (SPEC §7).
            let half = 0.5 * w * lim.ts;
            let arc = v * lim.ts * sinc(half);
            let (sp, cp) = sin_cos(th + half);
            let th_new = wrap(th + w * lim.ts);
            let huge = !((w * lim.ts).abs() <= ARG_LIMIT);
            g.out_of_range[l] |= live && huge;
            let move_on = live && !huge;
            g.x[l] = if move_on { x.0 + arc * cp } else { target[0] };
            g.y[l] = if move_on { x.1 + arc * sp } else { target[1] };
            g.th[l] = if move_on { th_new } else { target[2] };
        }
        if g.dead_at[..m].iter().all(|&d| d != ALIVE) {
            return;
        }
    }
    let target = [r.x[n], r.y[n], r.theta[n]];
    for l in 0..m {
        observe(g, l, lim, target, n as f64);
    }
}

/// The tracking error of lane `l` at sample `kf` (SPEC §3) and the checks of SPEC §7: marks the
/// lane diverged, or records the error and any violation. Returns the error, `e1² + e2²`, and
/// whether the lane is alive after the check.
#[inline(always)]
fn observe(
    g: &mut Group,
    l: usize,
    lim: &Limits,
    target: [f64; 3],
    kf: f64,
) -> ([f64; 3], f64, bool) {
    let (x, y, th) = (g.x[l], g.y[l], g.th[l]);
    let (s, c) = sin_cos(th);
    let dx = target[0] - x;
    let dy = target[1] - y;
    let e = [c * dx + s * dy, -s * dx + c * dy, wrap(target[2] - th)];
    let d2 = e[0] * e[0] + e[1] * e[1];
    let ok = d2 <= lim.bound2 && e[2].is_finite();
    let alive = g.dead_at[l] == ALIVE;
    let live = alive && ok;
    g.dead_at[l] = if alive && !ok { kf } else { g.dead_at[l] };
    for (ei, e_new) in g.e.iter_mut().zip(e) {
        ei[l] = if live { e_new } else { ei[l] };
    }
    let violated = d2 > lim.position_tol2 || e[2].abs() > lim.heading_tol;
    g.last_violation[l] = if live && violated {
        kf
    } else {
        g.last_violation[l]
    };
    (e, d2, live)
}

/// `f64::max` for operands of which only `b` may be NaN (then `a`), as a select.
#[inline(always)]
fn max(a: f64, b: f64) -> f64 {
    if b > a {
        b
    } else {
        a
    }
}

/// [`crate::robot::accel_limit`] as selects.
#[inline(always)]
fn accel_limit(cmd: f64, prev: f64, dv_max: f64) -> (f64, bool) {
    let dv = cmd - prev;
    let active = dv.abs() > dv_max;
    (
        if active {
            prev + dv_max.copysign(dv)
        } else {
            cmd
        },
        active,
    )
}
