//! A group of noise-free rollouts stepped together: structure-of-arrays state, steps outer, lanes
//! inner, every branch of SPEC §6–§7 a per-lane select, so the lane loop vectorises and each lane
//! goes through the same arithmetic as every other (its bits do not depend on its lane or group).
//!
//! The loop mirrors [`crate::rollout::rollout`] expression for expression; the differences are
//! rounding-level: the trigonometry and wrap of [`super::trig`], `sin θ`/`cos θ` carried from the
//! previous step by angle addition (and the arc's `sin φ`/`cos φ` from them on every other step,
//! see [`ANCHOR`]), `cos e3` by angle subtraction, and multiplications by
//! reciprocals where the scalar kernel
//! divides (`1/σ`, `1/L`, `1/v_max`, `1/w_max`). A diverged lane is frozen rather than left: its
//! metrics stop changing and its pose is put back on the reference so that the work it still does
//! stays on ordinary numbers.

use super::law::LaneLaw;
use super::simd::Vector;
use super::trig::{sin_cos, sin_cos_sinc, wrap_near, ARG_LIMIT};
use crate::control::Gains;
use crate::reference::Reference;

/// Lanes in a group: enough independent work per step to hide the latency of one step's chain.
pub(super) const GROUP: usize = 64;

/// Lanes per chunk (two of the widest vectors). A partial group is padded to whole vectors, so
/// that its lanes run through the vector body like all others.
pub(super) const PAD: usize = 16;

/// Every `ANCHOR`-th step evaluates `sin φ`, `cos φ` of the arc's mid heading `φ = θ + h`; the
/// steps between turn the carried `sin θ`, `cos θ` by `h` instead (see [`run`]), which saves an
/// evaluation of sin and cos on every other step. The carried values drift from `sin_cos(θ)` by
/// an ulp or so per angle addition until the next evaluation: with 2 the tests' worst differences
/// from libm are those of one evaluation per step; with 4 the typical rollouts' grow past 1e-12.
const ANCHOR: usize = 2;

/// What a lane still alive has as `dead_at`.
const ALIVE: f64 = f64::INFINITY;

/// The constants of a batch, derived exactly as the scalar kernel derives them (`bound2` capped).
#[derive(Clone, Copy)]
pub(super) struct Limits<'a> {
    /// `(sin θ_r, cos θ_r)` at each sample of the reference ([`sin_cos`], made once per call
    /// rather than once per group).
    pub target_sc: &'a [(f64, f64)],
    pub ts: f64,
    /// The squared divergence bound, at most `f64::MAX` (see [`observe`]).
    pub bound2: f64,
    pub position_tol2: f64,
    pub heading_tol: f64,
    pub v_max: f64,
    pub w_max: f64,
    pub wheel_base: f64,
    pub dv_max: f64,
}

/// The state and running metrics of [`PAD`] rollouts, one array per quantity: the unit the
/// lane loop steps, one [`Vector`] at a time.
pub(super) struct Chunk {
    /// Gains, `k[i][lane]`.
    pub k: [[f64; PAD]; 6],
    pub x: [f64; PAD],
    pub y: [f64; PAD],
    pub th: [f64; PAD],
    /// `sin θ` and `cos θ`, carried from the step that made `θ` (see [`run`]).
    pub sin_th: [f64; PAD],
    pub cos_th: [f64; PAD],
    /// Previous wheel commands (right, left).
    pub prev_r: [f64; PAD],
    pub prev_l: [f64; PAD],
    pub ise: [f64; PAD],
    /// The last error seen while alive.
    pub e: [[f64; PAD]; 3],
    /// Steps with a limit active, as an exact integer.
    pub saturated: [f64; PAD],
    /// Last sample out of tolerance; −1 for none.
    pub last_violation: [f64; PAD],
    /// Sample at which the rollout diverged; [`ALIVE`] while it has not.
    pub dead_at: [f64; PAD],
    /// Set when an argument left the range where [`super::trig`] is accurate: such a lane's
    /// result is thrown away and recomputed by the scalar kernel (1 = set).
    pub out_of_range: [f64; PAD],
}

impl Chunk {
    const EMPTY: Chunk = Chunk {
        k: [[0.0; PAD]; 6],
        x: [0.0; PAD],
        y: [0.0; PAD],
        th: [0.0; PAD],
        sin_th: [0.0; PAD],
        cos_th: [1.0; PAD],
        prev_r: [0.0; PAD],
        prev_l: [0.0; PAD],
        ise: [0.0; PAD],
        e: [[0.0; PAD]; 3],
        saturated: [0.0; PAD],
        last_violation: [-1.0; PAD],
        dead_at: [ALIVE; PAD],
        out_of_range: [0.0; PAD],
    };
}

/// Up to [`GROUP`] rollouts in chunks of [`PAD`].
pub(super) struct Group {
    chunks: Vec<Chunk>,
    /// Lanes holding a rollout; the last chunk's others are stepped only up to the vector width.
    used: usize,
}

impl Group {
    /// A group for `used` rollouts, at most [`GROUP`], in empty lanes; fill every lane of its
    /// chunks with [`Group::set`].
    pub fn new(used: usize) -> Self {
        debug_assert!(used <= GROUP);
        Self {
            chunks: (0..used.div_ceil(PAD)).map(|_| Chunk::EMPTY).collect(),
            used,
        }
    }

    /// Lanes of chunk `ci` that vectors of `width` step: the used ones, padded to the width.
    fn stepped(&self, ci: usize, width: usize) -> usize {
        (self.used - ci * PAD).min(PAD).next_multiple_of(width)
    }

    /// Lane `l`: its chunk and its index there.
    pub fn lane(&self, l: usize) -> (&Chunk, usize) {
        (&self.chunks[l / PAD], l % PAD)
    }

    /// Puts a rollout with gains `k` from `pose` in lane `l`; wheels start at rest (SPEC §6.3).
    pub fn set(&mut self, l: usize, k: &Gains, pose: [f64; 3]) {
        let (c, i) = (&mut self.chunks[l / PAD], l % PAD);
        for (kc, ki) in c.k.iter_mut().zip(k) {
            kc[i] = *ki;
        }
        c.x[i] = pose[0];
        c.y[i] = pose[1];
        let tame = pose[2].abs() <= ARG_LIMIT;
        c.out_of_range[i] = if tame { 0.0 } else { 1.0 };
        c.th[i] = if tame { pose[2] } else { 0.0 };
        // The one-lane instance of the vector code: the same bits as any lane of a vector.
        (c.sin_th[i], c.cos_th[i]) = sin_cos(c.th[i]);
    }
}

/// Runs every lane of `g` through all steps, `V::WIDTH` lanes at a time.
#[inline(always)]
pub(super) fn run<V: Vector, L: LaneLaw, const WHEELS: bool>(
    law: L,
    r: &Reference,
    lim: &Limits,
    g: &mut Group,
) {
    let c = V::splat;
    // Reciprocals once: a multiply is much cheaper than a divide, and within an ulp of it.
    let (inv_v_max, inv_w_max) = (c(1.0 / lim.v_max), c(1.0 / lim.w_max));
    let inv_wheel_base = c(1.0 / lim.wheel_base);
    let n = r.steps();
    for kk in 0..n {
        let target = [r.x[kk], r.y[kk], r.theta[kk]].map(c);
        let target_sc = lim.target_sc[kk];
        let target_sc = (c(target_sc.0), c(target_sc.1));
        let feed = law.feed(r.v[kk], r.w[kk]);
        let kf = c(kk as f64);
        let anchor = kk % ANCHOR == 0;
        let mut any_alive = false;
        for ci in 0..g.chunks.len() {
            let stepped = g.stepped(ci, V::WIDTH);
            let ch = &mut g.chunks[ci];
            for j in (0..stepped).step_by(V::WIDTH) {
                let ld = |a: &[f64; PAD]| V::load(&a[j..]);
                let q = pose::<V>(ch, j);
                let [x, y, th, sin_th, cos_th] = q;
                let (e, cos_e3, d2, live) = observe::<V>(ch, j, q, lim, target, target_sc, kf);
                any_alive |= V::any(live);
                let ise = ld(&ch.ise);
                (ise + c(lim.ts) * (d2 + e[2] * e[2])).store_where(live, ise, &mut ch.ise[j..]);

                // Command and limits (SPEC §4, §6); multiplying by 1/σ = 1 is exact: no select.
                let k = [0, 1, 2, 3, 4, 5].map(|i| ld(&ch.k[i]));
                let (mut v, mut w) = law.command(&k, e, cos_e3, &feed);
                let sigma = max(max(c(1.0), v.abs() * inv_v_max), w.abs() * inv_w_max);
                // 1/σ is exactly 1 where nothing saturates: skip the divide and the products
                // when no lane does.
                let saturating = sigma.gt(c(1.0));
                if V::any(saturating) {
                    let inv_sigma = c(1.0) / sigma;
                    (v, w) = (v * inv_sigma, w * inv_sigma);
                }
                let mut limited = saturating;
                if WHEELS {
                    let half = c(0.5) * w * c(lim.wheel_base);
                    let dv_max = c(lim.dv_max);
                    let (vr, ar) = accel_limit(v + half, ld(&ch.prev_r), dv_max);
                    let (vl, al) = accel_limit(v - half, ld(&ch.prev_l), dv_max);
                    vr.store(&mut ch.prev_r[j..]);
                    vl.store(&mut ch.prev_l[j..]);
                    limited = limited | ar | al;
                    v = c(0.5) * (vr + vl);
                    w = (vr - vl) * inv_wheel_base;
                }
                let saturated = ld(&ch.saturated);
                (saturated + c(1.0)).store_where(live & limited, saturated, &mut ch.saturated[j..]);

                // The exact arc (SPEC §7).
                let ts = c(lim.ts);
                let half = c(0.5) * w * ts;
                let (sin_half, cos_half, sinc_half) = sin_cos_sinc(half);
                let arc = v * ts * sinc_half;
                // sin and cos of φ = θ + half: evaluated every ANCHOR-th step, else by angle
                // addition from the carried sin θ, cos θ (6 operations instead of an evaluation).
                let (sp, cp) = if anchor {
                    sin_cos(th + half)
                } else {
                    (
                        sin_th * cos_half + cos_th * sin_half,
                        cos_th * cos_half - sin_th * sin_half,
                    )
                };
                let th_new = wrap_near(th + w * ts);
                // sin and cos of the next heading θ + 2·half by angle addition: a few ulp from
                // sin_cos(θ') after an anchor, an ulp or so more each step after.
                let s_new = sp * cos_half + cp * sin_half;
                let c_new = cp * cos_half - sp * sin_half;
                let tame = (w * ts).abs().le(c(ARG_LIMIT));
                let flagged = ld(&ch.out_of_range);
                c(1.0).store_where(live & !tame, flagged, &mut ch.out_of_range[j..]);
                let move_on = live & tame;
                let new = [x + arc * cp, y + arc * sp, th_new, s_new, c_new];
                let held = [target[0], target[1], target[2], target_sc.0, target_sc.1];
                // Selects only when some lane does not move on (the same bits).
                let new = if V::any(!move_on) {
                    [0, 1, 2, 3, 4].map(|i| V::select(move_on, new[i], held[i]))
                } else {
                    new
                };
                let state = [
                    &mut ch.x,
                    &mut ch.y,
                    &mut ch.th,
                    &mut ch.sin_th,
                    &mut ch.cos_th,
                ];
                for (a, v) in state.into_iter().zip(new) {
                    v.store(&mut a[j..]);
                }
            }
        }
        if !any_alive {
            return;
        }
    }
    let target = [r.x[n], r.y[n], r.theta[n]].map(c);
    let target_sc = lim.target_sc[n];
    let target_sc = (c(target_sc.0), c(target_sc.1));
    for ci in 0..g.chunks.len() {
        let stepped = g.stepped(ci, V::WIDTH);
        for j in (0..stepped).step_by(V::WIDTH) {
            let ch = &mut g.chunks[ci];
            let q = pose::<V>(ch, j);
            observe::<V>(ch, j, q, lim, target, target_sc, c(n as f64));
        }
    }
}

/// `[x, y, θ, sin θ, cos θ]` of lanes `j..j + WIDTH` of a chunk.
#[inline(always)]
fn pose<V: Vector>(ch: &Chunk, j: usize) -> [V; 5] {
    // Written out: a closure would not inherit the caller's target features, and its loads
    // would not inline.
    [
        V::load(&ch.x[j..]),
        V::load(&ch.y[j..]),
        V::load(&ch.th[j..]),
        V::load(&ch.sin_th[j..]),
        V::load(&ch.cos_th[j..]),
    ]
}

/// The tracking error of lanes `j..j + WIDTH` of a chunk, at [`pose`] `q`, at sample `kf` (SPEC
/// §3) and the checks of SPEC §7: marks lanes diverged, or records their error and any
/// violation. `target_sc` is
/// `(sin θ_r, cos θ_r)`. Returns the error, `cos e3 = cos(θ_r − θ)` by angle subtraction (the wrap
/// does not change it), `e1² + e2²`, and which lanes are alive after the check.
#[inline(always)]
fn observe<V: Vector>(
    ch: &mut Chunk,
    j: usize,
    [x, y, th, s, co]: [V; 5],
    lim: &Limits,
    target: [V; 3],
    target_sc: (V, V),
    kf: V,
) -> ([V; 3], V, V, V::Mask) {
    let c = V::splat;
    let ld = |a: &[f64; PAD]| V::load(&a[j..]);
    let dx = target[0] - x;
    let dy = target[1] - y;
    let e = [
        co * dx + s * dy,
        -s * dx + co * dy,
        wrap_near(target[2] - th),
    ];
    let d2 = e[0] * e[0] + e[1] * e[1];
    // As the scalar kernel: past the bound, or not finite — the state, the squared error (it
    // overflows first when the bound is near float64's limit) or the ISE so far. `d2 ≤ bound2`
    // with `bound2` capped at the largest double is `d2` within the bound and finite (`d2` is
    // never −∞), and `e3` is always finite here: `θ` and `θ_r` are (a lane's `θ` moves on only
    // by a finite, tame turn).
    let ok = d2.le(c(lim.bound2)) & ld(&ch.ise).lt(c(f64::INFINITY));
    let dead_at = ld(&ch.dead_at);
    let alive = dead_at.eq(c(ALIVE));
    let live = alive & ok;
    kf.store_where(alive & !ok, dead_at, &mut ch.dead_at[j..]);
    for (ei, e_new) in ch.e.iter_mut().zip(e) {
        let old = V::load(&ei[j..]);
        e_new.store_where(live, old, &mut ei[j..]);
    }
    let violated = d2.gt(c(lim.position_tol2)) | e[2].abs().gt(c(lim.heading_tol));
    let last = ld(&ch.last_violation);
    kf.store_where(live & violated, last, &mut ch.last_violation[j..]);
    let cos_e3 = target_sc.1 * co + target_sc.0 * s;
    (e, cos_e3, d2, live)
}

/// `f64::max` for operands of which only `b` may be NaN (then `a`).
#[inline(always)]
fn max<V: Vector>(a: V, b: V) -> V {
    a.max_or_self(b)
}

/// [`crate::robot::accel_limit`] as selects; `prev ± dv_max` is `prev + dv_max.copysign(dv)`
/// wherever the limit acts (there `dv` is neither 0 nor NaN).
#[inline(always)]
fn accel_limit<V: Vector>(cmd: V, prev: V, dv_max: V) -> (V, V::Mask) {
    let dv = cmd - prev;
    let active = dv.abs().gt(dv_max);
    if !V::any(active) {
        return (cmd, active); // what the selects give
    }
    let limited = V::select(dv.lt(V::splat(0.0)), prev - dv_max, prev + dv_max);
    (V::select(active, limited, cmd), active)
}
