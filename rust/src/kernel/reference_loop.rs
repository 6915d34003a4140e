//! The tests' reference: SPEC §7 as a plain scalar loop with libm's trigonometry, one rollout at a
//! time, and its noise drawn by `rand_chacha` and libm's Box–Muller on the stream layout of
//! [`super::rng`]. Compiled for tests only: `simulate` and every sweep run in the lane kernel;
//! this is the second implementation they are checked against.

use crate::control::Gains;
use crate::reference::Reference;
use crate::robot::{accel_limit, arc_step, body_to_wheels, saturate, wheels_to_body};
use crate::rollout::{Config, Outcome, Plant};
use crate::scenario::Purpose;
use crate::tracking::tracking_error;
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use std::collections::VecDeque;

/// The normals of one `(seed, purpose, sample)` stream, in order, as [`super::rng`] documents
/// them: pair `j` is Box–Muller on the stream's 64-bit words `2j`, `2j + 1`.
pub(crate) struct Normals {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl Normals {
    pub(crate) fn new(seed: u64, purpose: Purpose, sample: u64) -> Self {
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&seed.to_le_bytes());
        key[8..16].copy_from_slice(&(purpose as u64).to_le_bytes());
        let mut rng = ChaCha8Rng::from_seed(key);
        rng.set_stream(sample);
        Self { rng, spare: None }
    }

    pub(crate) fn next(&mut self) -> f64 {
        if let Some(n) = self.spare.take() {
            return n;
        }
        let (a, b) = (self.rng.next_u64(), self.rng.next_u64());
        let u1 = 1.0 - (a >> 12) as f64 / (1u64 << 52) as f64;
        let u2 = (b >> 12) as f64 / (1u64 << 52) as f64;
        let rho = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(rho * s);
        rho * c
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
