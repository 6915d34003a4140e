//! A group of rollouts stepped together: structure-of-arrays state, steps outer, lanes inner,
//! every branch of SPEC §6–§7 a per-lane select, so the lane loop vectorises and each lane goes
//! through the same arithmetic as every other (its bits do not depend on its lane or group).
//!
//! One step, in SPEC §7's order: the tracking error and the checks of the criteria; the error the
//! controller sees (pose noise, from [`super::rng`]); the law; the saturation; on the wheel path
//! the wheel commands, the acceleration limit, the lag and the slip; the exact arc. The scalar
//! reference of the tests ([`super::reference_loop`]) computes the same expressions with libm;
//! the differences are rounding-level: the trigonometry and wrap of [`super::trig`], `sin θ`/`cos θ`
//! carried from the previous step by angle addition (and the arc's `sin φ`/`cos φ` from them on
//! every other step, see [`ANCHOR`]), the noisy heading's by angle addition too, `cos e3` by angle
//! subtraction, and multiplications by reciprocals where the scalar loop divides (`1/σ`, `1/L`,
//! `1/v_max`, `1/w_max`). A diverged lane is frozen rather than left: its metrics stop changing
//! and its pose is put back on the reference so that the work it still does stays on ordinary
//! numbers.

use super::law::LaneLaw;
use super::rng::{self, FILL};
use super::simd::Vector;
use super::trig::{sin_cos, sin_cos_sinc, wrap_near};
use super::ziggurat::Affine;
use crate::control::Gains;
use crate::reference::Reference;
use crate::rollout::Plant;

/// Lanes in a group: enough independent work per step to hide the latency of one step's chain.
pub(super) const GROUP: usize = 64;

/// Lanes per chunk (two of the widest vectors). A partial group is padded to whole vectors, so
/// that its lanes run through the vector body like all others.
pub(crate) const PAD: usize = 16;

/// Every `ANCHOR`-th step evaluates `sin φ`, `cos φ` of the arc's mid heading `φ = θ + h`; the
/// steps between turn the carried `sin θ`, `cos θ` by `h` instead (see [`run`]), which saves an
/// evaluation of sin and cos on every other step. The carried values drift from `sin_cos(θ)` by
/// an ulp or so per angle addition until the next evaluation: with 2 the tests' worst differences
/// from libm are those of one evaluation per step; with 4 the typical rollouts' grow past 1e-12.
const ANCHOR: usize = 2;

/// What a lane still alive has as `dead_at`.
const ALIVE: f64 = f64::INFINITY;

/// The constants of a batch, derived exactly as the scalar loop derives them (`bound2` capped).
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
    /// The largest wheel speed `|v| + |w|·L/2` (SPEC §9.2).
    pub wheel_speed_max: f64,
    pub wheel_base: f64,
    pub dv_max: f64,
    /// The disturbances that are on (SPEC §7, [`crate::rollout::Noise`]): per-axis standard
    /// deviations of the measured pose, and the keys of their streams.
    pub pose_noise: Option<([f64; 3], rng::Key)>,
    pub slip: Option<(f64, rng::Key)>,
    /// `1 − exp(−Ts/τ)` of the first-order wheel response.
    pub lag: Option<f64>,
}

impl Limits<'_> {
    fn noisy(&self) -> bool {
        self.pose_noise.is_some() || self.slip.is_some()
    }
}

/// [`FILL`] steps of a chunk's disturbances, drawn ahead.
#[derive(Clone, Copy)]
pub(super) struct Draws {
    /// Per step: the measured pose's offsets `δx, δy, δθ` and `sin δθ`, `cos δθ`.
    pose: [[[f64; PAD]; 5]; FILL],
    /// Per step: the wheels' slip factors `1 + σ n` (right, left).
    slip: [[[f64; PAD]; 2]; FILL],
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
    /// The wheels' speeds after the lag (right, left).
    pub act_r: [f64; PAD],
    pub act_l: [f64; PAD],
    /// What the robot drove with this step, `(v, w)` (for a record).
    pub drv_v: [f64; PAD],
    pub drv_w: [f64; PAD],
    pub ise: [f64; PAD],
    /// The last error seen while alive.
    pub e: [[f64; PAD]; 3],
    /// Steps with a limit active, as an exact integer.
    pub saturated: [f64; PAD],
    /// Last sample out of tolerance; −1 for none.
    pub last_violation: [f64; PAD],
    /// Sample at which the rollout diverged; [`ALIVE`] while it has not.
    pub dead_at: [f64; PAD],
    /// Each lane's sample (its random streams), low and high words.
    pub stream: [[u32; PAD]; 2],
    draws: Draws,
    /// The plant (SPEC §9): each lane's delay in steps, its wheels' ground-speed scales (right,
    /// left) and `1/(s_B·L)`, the real wheel base's reciprocal.
    delay: [usize; PAD],
    scale_r: [f64; PAD],
    scale_l: [f64; PAD],
    inv_real_base: [f64; PAD],
    /// The wheel commands of the last `ring.len()` steps (right, left), slot `k mod len` for step
    /// `k`: what the delayed robot receives. Empty without a delay.
    ring: Vec<[[f64; PAD]; 2]>,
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
        act_r: [0.0; PAD],
        act_l: [0.0; PAD],
        drv_v: [0.0; PAD],
        drv_w: [0.0; PAD],
        ise: [0.0; PAD],
        e: [[0.0; PAD]; 3],
        saturated: [0.0; PAD],
        last_violation: [-1.0; PAD],
        dead_at: [ALIVE; PAD],
        stream: [[0; PAD]; 2],
        draws: Draws {
            pose: [[[0.0; PAD]; 5]; FILL],
            slip: [[[1.0; PAD]; 2]; FILL],
        },
        delay: [0; PAD],
        scale_r: [1.0; PAD],
        scale_l: [1.0; PAD],
        inv_real_base: [0.0; PAD],
        ring: Vec::new(),
    };
}

/// Up to [`GROUP`] rollouts in chunks of [`PAD`].
pub(super) struct Group {
    chunks: Vec<Chunk>,
    /// Lanes holding a rollout; the last chunk's others are stepped only up to the vector width.
    used: usize,
    /// Whether any lane has a delay, or a plant that differs from the model.
    delayed: bool,
    mismatched: bool,
}

/// Where a group's per-step record goes: its rollouts' rows of `poses` `(N+1)·3` and `inputs`
/// `N·2`, row-major.
pub(super) struct Record<'a> {
    pub poses: &'a mut [f64],
    pub inputs: &'a mut [f64],
}

/// Steps of a record held per lane before they go out in one contiguous copy per row: the rows
/// of a group's rollouts are far apart, and writing a few bytes into each of them every step
/// spends the time on cache and TLB misses.
const STAGED: usize = 16;

/// A group's record, [`STAGED`] steps at a time: per lane the poses after each step and the
/// inputs driven during it.
struct Stage {
    poses: Vec<[f64; 3 * STAGED]>,
    inputs: Vec<[f64; 2 * STAGED]>,
    /// The first step held, and how many are.
    first: usize,
    held: usize,
}

impl Stage {
    fn new(lanes: usize) -> Self {
        Self {
            poses: vec![[0.0; 3 * STAGED]; lanes],
            inputs: vec![[0.0; 2 * STAGED]; lanes],
            first: 0,
            held: 0,
        }
    }

    fn full(&self) -> bool {
        self.held == STAGED
    }

    /// Step `kk` of every lane holding a rollout.
    #[inline(always)]
    fn push(&mut self, g: &Group, kk: usize) {
        if self.held == 0 {
            self.first = kk;
        }
        let s = self.held;
        for (ci, ch) in g.chunks.iter().enumerate() {
            for i in 0..g.holding(ci) {
                let l = ci * PAD + i;
                self.poses[l][3 * s..3 * s + 3].copy_from_slice(&[ch.x[i], ch.y[i], ch.th[i]]);
                self.inputs[l][2 * s..2 * s + 2].copy_from_slice(&[ch.drv_v[i], ch.drv_w[i]]);
            }
        }
        self.held += 1;
    }

    /// Writes the held steps into the record's rows (of `n` steps) and empties the stage.
    fn flush(&mut self, rec: &mut Record<'_>, n: usize) {
        let (k0, h) = (self.first, self.held);
        for (l, (p, u)) in self.poses.iter().zip(&self.inputs).enumerate() {
            stream(
                &mut rec.poses[l * 3 * (n + 1) + 3 * (k0 + 1)..][..3 * h],
                &p[..3 * h],
            );
            stream(&mut rec.inputs[l * 2 * n + 2 * k0..][..2 * h], &u[..2 * h]);
        }
        self.held = 0;
    }
}

impl Drop for Stage {
    /// Orders the record's streaming stores ([`stream`]) before whatever follows: the group's
    /// last stores to the record, and the threads that read it.
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `sfence` is part of SSE, which every x86-64 CPU has.
        unsafe {
            std::arch::x86_64::_mm_sfence()
        };
    }
}

/// `dst.copy_from_slice(src)` (equal lengths) by non-temporal stores on x86-64: the record is
/// written once and read after the run, so its lines go to memory without first being read into
/// the cache (a plain store's read for ownership) and without evicting the lanes' state; on this
/// project's VM that halved the time of the record's writes in a test of their pattern. The
/// stores are ordered by [`Stage`]'s drop.
#[inline(always)]
fn stream(dst: &mut [f64], src: &[f64]) {
    #[cfg(target_arch = "x86_64")]
    for (d, s) in dst.iter_mut().zip(src) {
        // SAFETY: `d` is a valid, aligned, exclusively borrowed `f64` of 8 bytes, which
        // `movnti` writes whole (SSE2, part of every x86-64 CPU).
        unsafe { std::arch::x86_64::_mm_stream_si64((d as *mut f64).cast(), s.to_bits() as i64) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    dst.copy_from_slice(src);
}

impl Group {
    /// A group for `used` rollouts, at most [`GROUP`], in empty lanes; fill every lane of its
    /// chunks with [`Group::set`].
    pub fn new(used: usize) -> Self {
        debug_assert!(used <= GROUP);
        Self {
            chunks: (0..used.div_ceil(PAD)).map(|_| Chunk::EMPTY).collect(),
            used,
            delayed: false,
            mismatched: false,
        }
    }

    /// Lanes of chunk `ci` that vectors of `width` step: the used ones, padded to the width.
    fn stepped(&self, ci: usize, width: usize) -> usize {
        (self.used - ci * PAD).min(PAD).next_multiple_of(width)
    }

    /// Lanes of chunk `ci` that hold a rollout.
    fn holding(&self, ci: usize) -> usize {
        (self.used - ci * PAD).min(PAD)
    }

    /// Whether any lane's plant differs from the model's (a delay or a mismatch).
    pub fn has_plant(&self) -> bool {
        self.delayed || self.mismatched
    }

    /// Lane `l`: its chunk and its index there.
    pub fn lane(&self, l: usize) -> (&Chunk, usize) {
        (&self.chunks[l / PAD], l % PAD)
    }

    /// Puts a rollout with gains `k` from `pose` on `plant` in lane `l`, drawing from the
    /// streams of `sample`; wheels start at rest (SPEC §6.3), and so does the delayed robot's
    /// queue of commands. `wheel_base` is the controller's.
    pub fn set(
        &mut self,
        l: usize,
        k: &Gains,
        pose: [f64; 3],
        sample: u64,
        plant: Plant,
        wheel_base: f64,
    ) {
        self.delayed |= plant.delay_steps > 0;
        self.mismatched |= plant.mismatched();
        let (c, i) = (&mut self.chunks[l / PAD], l % PAD);
        c.delay[i] = plant.delay_steps;
        c.scale_r[i] = plant.wheel_scale[0];
        c.scale_l[i] = plant.wheel_scale[1];
        c.inv_real_base[i] = 1.0 / (plant.wheel_base_scale * wheel_base);
        if c.ring.len() <= plant.delay_steps {
            c.ring.resize(plant.delay_steps + 1, [[0.0; PAD]; 2]);
        }
        for (kc, ki) in c.k.iter_mut().zip(k) {
            kc[i] = *ki;
        }
        c.x[i] = pose[0];
        c.y[i] = pose[1];
        c.th[i] = pose[2];
        // The one-lane instance of the vector code: the same bits as any lane of a vector.
        (c.sin_th[i], c.cos_th[i]) = sin_cos(pose[2]);
        c.stream[0][i] = sample as u32;
        c.stream[1][i] = (sample >> 32) as u32;
    }
}

/// Draws steps `FILL·fill .. FILL·(fill + 1)` of a chunk's disturbances (see [`super::rng`]).
#[inline(always)]
fn draw<V: Vector>(ch: &mut Chunk, lim: &Limits, fill: u64) {
    if let Some((std, key)) = lim.pose_noise {
        // 3 normals a step, drawn scaled into the step's rows (normal 3k + a is step k's axis
        // a): no scratch array to clear.
        let scaled = std.map(|scale| Affine {
            scale,
            offset: None,
        });
        rng::fill::<V, 3, 5, { 3 * FILL / 16 }>(&key, &ch.stream, fill, scaled, &mut ch.draws.pose);
        for d in ch.draws.pose.iter_mut() {
            for j in (0..PAD).step_by(V::WIDTH) {
                let (s, co) = sin_cos(V::load(&d[2][j..]));
                s.store(&mut d[3][j..]);
                co.store(&mut d[4][j..]);
            }
        }
    }
    if let Some((std, key)) = lim.slip {
        // 2 normals a step, drawn as slip factors `1 + σ n` into the step's rows (normal 2k + w
        // is step k's wheel w).
        let factor = [Affine {
            scale: std,
            offset: Some(1.0),
        }; 2];
        rng::fill::<V, 2, 2, { 2 * FILL / 16 }>(&key, &ch.stream, fill, factor, &mut ch.draws.slip);
    }
}

/// Runs every lane of `g` through all steps, `V::WIDTH` lanes at a time, writing each step to
/// `record` when one is given.
///
/// Compiled per law and per `WHEELS` (whether the wheel path — acceleration limit, lag, slip —
/// runs at all); every other switch (pose noise, slip, lag, the record) is a branch on a value
/// that is the same for every lane and every step, so it is predicted perfectly and costs a
/// compare per vector (see the module doc of [`super`]).
#[inline(always)]
pub(super) fn run<V: Vector, L: LaneLaw, const WHEELS: bool>(
    law: L,
    r: &Reference,
    lim: &Limits,
    g: &mut Group,
    mut record: Option<Record<'_>>,
) {
    let c = V::splat;
    // Reciprocals once: a multiply is much cheaper than a divide, and within an ulp of it.
    let (inv_v_max, inv_w_max) = (c(1.0 / lim.v_max), c(1.0 / lim.w_max));
    let inv_wheel_max = c(1.0 / lim.wheel_speed_max);
    let half_base = c(0.5 * lim.wheel_base);
    let inv_wheel_base = c(1.0 / lim.wheel_base);
    let n = r.steps();
    let noisy = lim.noisy();
    let (delayed, mismatched) = (g.delayed, g.mismatched);
    let mut stage = Stage::new(if record.is_some() { g.used } else { 0 });
    if let Some(rec) = record.as_mut() {
        for l in 0..g.used {
            let (ch, i) = g.lane(l);
            rec.poses[l * 3 * (n + 1)..][..3].copy_from_slice(&[ch.x[i], ch.y[i], ch.th[i]]);
        }
    }
    for kk in 0..n {
        let target = [r.x[kk], r.y[kk], r.theta[kk]].map(c);
        let target_sc = lim.target_sc[kk];
        let target_sc = (c(target_sc.0), c(target_sc.1));
        let feed = law.feed(kk, r.v[kk], r.w[kk]);
        let kf = c(kk as f64);
        let anchor = kk % ANCHOR == 0;
        let slot = kk % FILL;
        let mut any_alive = false;
        for ci in 0..g.chunks.len() {
            let stepped = g.stepped(ci, V::WIDTH);
            let ch = &mut g.chunks[ci];
            if noisy && slot == 0 {
                draw::<V>(ch, lim, (kk / FILL) as u64);
            }
            for j in (0..stepped).step_by(V::WIDTH) {
                let ld = |a: &[f64; PAD]| V::load(&a[j..]);
                let q = pose::<V>(ch, j);
                let [x, y, th, sin_th, cos_th] = q;
                let (e, cos_e3, d2, live) = observe::<V>(ch, j, q, lim, target, target_sc, kf);
                any_alive |= V::any(live);
                let ise = ld(&ch.ise);
                (ise + c(lim.ts) * (d2 + e[2] * e[2])).store_where(live, ise, &mut ch.ise[j..]);

                // What the controller sees: the pose plus its measurement noise (SPEC §7, Noise).
                let (e_seen, cos_seen) = if lim.pose_noise.is_some() {
                    let d = &ch.draws.pose[slot];
                    let ldd = |i: usize| V::load(&d[i][j..]);
                    let (sd, cd) = (ldd(3), ldd(4));
                    let (s_m, c_m) = (sin_th * cd + cos_th * sd, cos_th * cd - sin_th * sd);
                    let dx = target[0] - (x + ldd(0));
                    let dy = target[1] - (y + ldd(1));
                    let e_m = [
                        c_m * dx + s_m * dy,
                        -s_m * dx + c_m * dy,
                        wrap_near(target[2] - (th + ldd(2))),
                    ];
                    (e_m, target_sc.1 * c_m + target_sc.0 * s_m)
                } else {
                    (e, cos_e3)
                };

                // Command and limits (SPEC §4, §6); multiplying by 1/σ = 1 is exact: no select.
                // Written out, as every array here: `array::map` is not inlined into the
                // instruction set's function.
                let k = [
                    ld(&ch.k[0]),
                    ld(&ch.k[1]),
                    ld(&ch.k[2]),
                    ld(&ch.k[3]),
                    ld(&ch.k[4]),
                    ld(&ch.k[5]),
                ];
                let (mut v, mut w) = law.command(&k, e_seen, cos_seen, &feed);
                // One curvature-preserving σ over every speed limit (SPEC §9.2): the box and the
                // faster wheel, `max(|v_R|, |v_L|) = |v| + |w|·L/2`.
                let wheel = v.abs() + w.abs() * half_base;
                let sigma = max(
                    max(max(c(1.0), v.abs() * inv_v_max), w.abs() * inv_w_max),
                    wheel * inv_wheel_max,
                );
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
                    let (mut vr, mut vl) = (v + half, v - half);
                    if delayed {
                        // The robot receives the commands of `delay` steps ago (SPEC §9.4).
                        (vr, vl) = delay::<V>(ch, j, kk, vr, vl);
                    }
                    let dv_max = c(lim.dv_max);
                    let (vr, ar) = accel_limit(vr, ld(&ch.prev_r), dv_max);
                    let (vl, al) = accel_limit(vl, ld(&ch.prev_l), dv_max);
                    vr.store(&mut ch.prev_r[j..]);
                    vl.store(&mut ch.prev_l[j..]);
                    limited = limited | ar | al;
                    // Without lag the wheels drive at their commands (`a + 1·(b − a)` need not
                    // be `b`).
                    let (mut dr, mut dl) = match lim.lag {
                        None => (vr, vl),
                        Some(a) => {
                            let (pr, pl) = (ld(&ch.act_r), ld(&ch.act_l));
                            let (nr, nl) = (pr + c(a) * (vr - pr), pl + c(a) * (vl - pl));
                            nr.store(&mut ch.act_r[j..]);
                            nl.store(&mut ch.act_l[j..]);
                            (nr, nl)
                        }
                    };
                    if lim.slip.is_some() {
                        let d = &ch.draws.slip[slot];
                        dr = dr * V::load(&d[0][j..]);
                        dl = dl * V::load(&d[1][j..]);
                    }
                    if mismatched {
                        // The real wheels and wheel base (SPEC §9.7).
                        dr = dr * ld(&ch.scale_r);
                        dl = dl * ld(&ch.scale_l);
                        v = c(0.5) * (dr + dl);
                        w = (dr - dl) * ld(&ch.inv_real_base);
                    } else {
                        v = c(0.5) * (dr + dl);
                        w = (dr - dl) * inv_wheel_base;
                    }
                }
                let saturated = ld(&ch.saturated);
                (saturated + c(1.0)).store_where(live & limited, saturated, &mut ch.saturated[j..]);
                if record.is_some() {
                    v.store(&mut ch.drv_v[j..]);
                    w.store(&mut ch.drv_w[j..]);
                }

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
                let new = [x + arc * cp, y + arc * sp, th_new, s_new, c_new];
                let held = [target[0], target[1], target[2], target_sc.0, target_sc.1];
                // Selects only when some lane does not move on (the same bits).
                let new = if V::any(!live) {
                    let sel = |i: usize| V::select(live, new[i], held[i]);
                    [sel(0), sel(1), sel(2), sel(3), sel(4)]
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
        if let Some(rec) = record.as_mut() {
            stage.push(g, kk);
            if stage.full() {
                stage.flush(rec, n);
            }
        }
        // Every lane frozen: nothing is left to compute (a record's later rows become NaN).
        if !any_alive {
            if let Some(rec) = record.as_mut() {
                stage.flush(rec, n);
            }
            return;
        }
    }
    if let Some(rec) = record.as_mut() {
        stage.flush(rec, n);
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

/// Queues step `kk`'s wheel commands of lanes `j..j + WIDTH` and returns the ones each lane's
/// robot receives now, those of step `kk − delay` (rest before the first). Lanes differ in their
/// delays, so the reads are one by one; the ring is as long as the chunk's longest delay + 1.
#[inline(always)]
#[allow(clippy::manual_memcpy)] // the slot differs per lane: not a copy of a slice
fn delay<V: Vector>(ch: &mut Chunk, j: usize, kk: usize, vr: V, vl: V) -> (V, V) {
    let len = ch.ring.len();
    let now = kk % len;
    vr.store(&mut ch.ring[now][0][j..]);
    vl.store(&mut ch.ring[now][1][j..]);
    let (mut got_r, mut got_l) = ([0.0; PAD], [0.0; PAD]);
    for i in j..j + V::WIDTH {
        let d = ch.delay[i];
        let slot = if now >= d { now - d } else { now + len - d };
        got_r[i] = ch.ring[slot][0][i];
        got_l[i] = ch.ring[slot][1][i];
    }
    (V::load(&got_r[j..]), V::load(&got_l[j..]))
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
/// violation. `target_sc` is `(sin θ_r, cos θ_r)`. Returns the error, `cos e3 = cos(θ_r − θ)` by
/// angle subtraction (the wrap does not change it), `e1² + e2²`, and which lanes are alive after
/// the check.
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
    // As the scalar loop: past the bound, or not finite — the state, the squared error (it
    // overflows first when the bound is near float64's limit) or the ISE so far. `d2 ≤ bound2`
    // with `bound2` capped at the largest double is `d2` within the bound and finite (`d2` is
    // never −∞), and `e3` is always finite here: `θ` and `θ_r` are (a live lane's `θ` moves on
    // by a finite turn, wrapped over every finite angle).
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
