//! The tests' reference: SPEC §7 as a plain scalar loop with libm's trigonometry, one rollout at a
//! time, and its noise drawn by ARS built on the `aes` crate's round and a libm Ziggurat (its own
//! strips) on the stream layout of [`super::rng`]. Compiled for tests only: `simulate` and every
//! sweep run in the lane kernel; this is the second implementation they are checked against.

use crate::control::Gains;
use crate::reference::Reference;
use crate::robot::{accel_limit, arc_step, body_to_wheels, saturate, wheels_to_body};
use crate::rollout::{Config, Outcome, Plant};
use crate::scenario::Purpose;
use crate::tracking::tracking_error;
use std::collections::VecDeque;

/// The Ziggurat's boxes as [`super::ziggurat`] documents them, built here with libm from the
/// formulas: per box its width `x_i` (rounded up to 40 bits), bottom, height, and `c_i`, the
/// curve's `x` at its top.
struct Boxes {
    x: Vec<f64>,
    bottom: Vec<f64>,
    height: Vec<f64>,
    c: Vec<f64>,
}

/// The tail beyond the Ziggurat's `R`, and its box count.
const R: f64 = 4.216_370_409_5;
const LAYERS: usize = 2048;
/// `∫_r^∞ exp(−t²/2) dt` by Simpson's rule on `[r, r + 12]` with `h = 1e-4` (the truncation
/// error is below 1e-15 relative at `r ≈ 4`), summed with Kahan's compensation.
pub(crate) fn tail_mass(r: f64) -> f64 {
    let n = 120_000;
    let h = 12.0 / n as f64;
    let (mut sum, mut carry) = (0.0_f64, 0.0_f64);
    for k in 0..=n {
        let t = r + k as f64 * h;
        let w = if k == 0 || k == n {
            1.0
        } else {
            [2.0, 4.0][k % 2]
        };
        let y = w * (-0.5 * t * t).exp() - carry;
        let s = sum + y;
        carry = (s - sum) - y;
        sum = s;
    }
    h / 3.0 * sum
}

static BOXES: std::sync::LazyLock<Boxes> = std::sync::LazyLock::new(|| {
    let f = |x: f64| (-0.5 * x * x).exp();
    let inverse = |y: f64| (-2.0 * y.ln()).sqrt();
    let up = |x: f64| f64::from_bits((x.to_bits() + 0xfff) & !0xfff);
    let v = R * f(R) + tail_mass(R);
    let mut b = Boxes {
        x: vec![],
        bottom: vec![],
        height: vec![],
        c: vec![],
    };
    let mut bottom = 0.0;
    for i in 0..LAYERS {
        let x = up(if i == 0 { v / f(R) } else { inverse(bottom) });
        let top = bottom + v / x;
        b.c.push(match i {
            0 => R,
            i if i == LAYERS - 1 => 0.0,
            _ => inverse(top),
        });
        b.x.push(x);
        b.bottom.push(bottom);
        b.height.push(v / x);
        bottom = top;
    }
    b
});

/// SplitMix64 from `state`, as Steele, Lea & Flood give it.
struct SplitMix64(u64);

impl SplitMix64 {
    fn mix(mut z: u64) -> u64 {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        Self::mix(self.0)
    }
}

/// ARS with `rounds` rounds (Salmon et al. 2011, as Random123's `ars4x32`) of counter `ctr` under
/// `key` (low and high 64-bit halves), from the `aes` crate's AES round: `aesenclast` is a round
/// under a zero key with its MixColumns undone, then the key.
pub(crate) fn ars(key: [u64; 2], ctr: [u64; 2], rounds: u64) -> [u32; 4] {
    let bytes = |v: [u64; 2]| {
        let mut b = [0u8; 16];
        b[..8].copy_from_slice(&v[0].to_le_bytes());
        b[8..].copy_from_slice(&v[1].to_le_bytes());
        aes::Block::from(b)
    };
    let weyl = [0x9E37_79B9_7F4A_7C15_u64, 0xBB67_AE85_84CA_A73B];
    let round_key = |r: u64| {
        bytes([
            key[0].wrapping_add(r.wrapping_mul(weyl[0])),
            key[1].wrapping_add(r.wrapping_mul(weyl[1])),
        ])
    };
    let mut x = bytes([ctr[0] ^ key[0], ctr[1] ^ key[1]]);
    for r in 1..rounds {
        aes::hazmat::cipher_round(&mut x, &round_key(r));
    }
    aes::hazmat::cipher_round(&mut x, &bytes([0, 0]));
    aes::hazmat::inv_mix_columns(&mut x);
    let last = round_key(rounds);
    std::array::from_fn(|k| {
        let w = |b: &aes::Block| u32::from_le_bytes(b[4 * k..4 * k + 4].try_into().unwrap());
        w(&x) ^ w(&last)
    })
}

/// The normals of one `(seed, purpose, sample)` stream, in order, as [`super::rng`] documents
/// them: normal `j` is the Ziggurat on the stream's 32-bit word `j`, retrying with the words of
/// its own SplitMix64 stream.
pub(crate) struct Normals {
    key: [u64; 2],
    /// The words of the current counter, and the next counter.
    words: [u32; 4],
    taken: usize,
    counter: u64,
    retry: u64,
    sample: u64,
    j: u64,
}

impl Normals {
    pub(crate) fn new(seed: u64, purpose: Purpose, sample: u64) -> Self {
        let mix = SplitMix64::mix;
        Self {
            key: [seed, purpose as u64],
            words: [0; 4],
            taken: 4,
            counter: 0,
            retry: mix(mix(seed) ^ purpose as u64),
            sample,
            j: 0,
        }
    }

    pub(crate) fn next(&mut self) -> f64 {
        let mix = SplitMix64::mix;
        let mut more = SplitMix64(mix(mix(self.retry ^ self.sample) ^ self.j));
        self.j += 1;
        if self.taken == 4 {
            self.words = ars(
                self.key,
                [self.counter, self.sample],
                super::ars::ROUNDS as u64,
            );
            (self.counter, self.taken) = (self.counter + 1, 0);
        }
        let mut w = self.words[self.taken];
        self.taken += 1;
        let unit = |w: u64| (w >> 12) as f64 / (1u64 << 52) as f64;
        let f = |x: f64| (-0.5 * x * x).exp();
        let b = &*BOXES;
        loop {
            let i = (w & 2047) as usize;
            let sign = if w & 2048 != 0 { -1.0 } else { 1.0 };
            let u = ((w >> 12) as f64 + 0.5) / (1u64 << 20) as f64;
            let z = u * b.x[i];
            if z < b.c[i] {
                return sign * z;
            }
            if i == 0 {
                loop {
                    let a = -(1.0 - unit(more.next_u64())).ln() / R;
                    let t = -(1.0 - unit(more.next_u64())).ln();
                    if 2.0 * t > a * a {
                        return sign * (R + a);
                    }
                }
            }
            if b.bottom[i] + unit(more.next_u64()) * b.height[i] < f(z) {
                return sign * z;
            }
            w = more.next_u64() as u32;
        }
    }
}

/// One rollout of SPEC §7 and §9 from `pose0` with gains `k` on `plant`; `sample` keys its random
/// streams. With `record`, the poses `(N+1)·3` and the driven inputs `N·2` (NaN after a
/// divergence).
pub(crate) fn rollout(
    reference: &Reference,
    cfg: &Config,
    k: &Gains,
    pose0: [f64; 3],
    sample: u64,
    plant: Plant,
    mut record: Option<(&mut [f64], &mut [f64])>,
) -> Outcome {
    let n = reference.steps();
    let ts = reference.ts;
    let robot = &cfg.robot;
    let crit = &cfg.criteria;
    let noise = &cfg.noise;
    let wheel_path = robot.a_max.is_finite()
        || noise.slip_std > 0.0
        || noise.lag_tau > 0.0
        || plant != Plant::default();
    // The commands on their way to the wheels: the robot starts with `d` rest commands queued.
    let mut queue: VecDeque<(f64, f64)> =
        std::iter::repeat_n((0.0, 0.0), plant.delay_steps).collect();
    let dv_max = robot.a_max * ts;
    let lag = 1.0 - (-ts / noise.lag_tau).exp();
    let mut pose_rng =
        (noise.pose_std != [0.0; 3]).then(|| Normals::new(cfg.seed, Purpose::PoseNoise, sample));
    let mut slip_rng =
        (noise.slip_std > 0.0).then(|| Normals::new(cfg.seed, Purpose::Slip, sample));
    let window_steps = crit.window_steps(ts, n);
    let bound2 = crit.divergence_bound * crit.divergence_bound;
    let steps = crate::analysis::step_gains(&cfg.law, reference).expect("a validated law");

    let mut q = pose0;
    let mut cmd_prev = (0.0, 0.0); // wheel commands start at rest (SPEC §6.3)
    let mut actual = (0.0, 0.0); // wheel speeds after the lag
    let mut ise = 0.0_f64;
    let mut saturated_steps = 0usize;
    let mut last_violation: Option<usize> = None;
    let mut e_final = [0.0; 3];
    let mut diverged_at: Option<usize> = None;

    if let Some((poses, _)) = record.as_mut() {
        poses[..3].copy_from_slice(&q);
    }
    for kk in 0..=n {
        let e = tracking_error(q, reference.pose(kk));
        let d2 = e[0] * e[0] + e[1] * e[1];
        if !(d2 <= bound2 && d2.is_finite() && e[2].is_finite() && ise.is_finite()) {
            diverged_at = Some(kk);
            break;
        }
        e_final = e;
        if d2 > crit.position_tol * crit.position_tol || e[2].abs() > crit.heading_tol {
            last_violation = Some(kk);
        }
        if kk == n {
            break;
        }
        ise += ts * (d2 + e[2] * e[2]);
        let e_seen = match pose_rng.as_mut() {
            None => e,
            Some(g) => {
                let m = [g.next(), g.next(), g.next()];
                let qm = [
                    q[0] + noise.pose_std[0] * m[0],
                    q[1] + noise.pose_std[1] * m[1],
                    q[2] + noise.pose_std[2] * m[2],
                ];
                tracking_error(qm, reference.pose(kk))
            }
        };
        let k = steps.as_ref().map_or(k, |s| &s[kk]);
        let (v, w) = cfg.law.command(k, e_seen, reference.v[kk], reference.w[kk]);
        let (mut v, mut w, mut limited) = saturate(v, w, robot);
        if wheel_path {
            let (vr, vl) = body_to_wheels(v, w, robot.wheel_base);
            queue.push_back((vr, vl));
            let (vr, vl) = queue.pop_front().expect("the queue holds d + 1 commands");
            let (vr, ar) = accel_limit(vr, cmd_prev.0, dv_max);
            let (vl, al) = accel_limit(vl, cmd_prev.1, dv_max);
            cmd_prev = (vr, vl);
            limited |= ar || al;
            actual = if noise.lag_tau > 0.0 {
                (
                    actual.0 + lag * (vr - actual.0),
                    actual.1 + lag * (vl - actual.1),
                )
            } else {
                (vr, vl)
            };
            let (mut dr, mut dl) = actual;
            if let Some(g) = slip_rng.as_mut() {
                dr *= 1.0 + noise.slip_std * g.next();
                dl *= 1.0 + noise.slip_std * g.next();
            }
            let [sr, sl] = plant.wheel_scale;
            (v, w) = wheels_to_body(dr * sr, dl * sl, plant.wheel_base_scale * robot.wheel_base);
        }
        saturated_steps += limited as usize;
        q = arc_step(q, v, w, ts);
        if let Some((poses, inputs)) = record.as_mut() {
            inputs[2 * kk] = v;
            inputs[2 * kk + 1] = w;
            poses[3 * (kk + 1)..3 * (kk + 2)].copy_from_slice(&q);
        }
    }

    if let (Some(kd), Some((poses, inputs))) = (diverged_at, record) {
        poses[3 * (kd + 1)..].fill(f64::NAN);
        inputs[2 * kd..].fill(f64::NAN);
    }
    Outcome::finish(
        n,
        window_steps,
        ts,
        ise,
        e_final,
        saturated_steps,
        last_violation,
        diverged_at,
    )
}
