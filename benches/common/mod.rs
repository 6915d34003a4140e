//! The rollout workload shared by `benches/rollout.rs` and `examples/steps.rs`: the figure-eight
//! at Ts = 0.033 for N steps, `Robot::small()` limits, the book's gains, and a deterministic
//! spread of B initial errors up to 0.3 m / 0.5 rad; and the disturbance cases of the benches.

#![allow(dead_code)] // each user takes what it needs

use wmr_fast::rollout::{Config, Noise, Plant};
use wmr_fast::tracking::pose_from_error;
use wmr_fast::{Gains, Law, Reference, Robot};

pub fn setup(b: usize, n: usize) -> (Reference, Config, Vec<Gains>, Vec<[f64; 3]>) {
    let ts = 0.033;
    let r = Reference::figure_eight(ts, n as f64 * ts, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
    let cfg = Config {
        robot: Robot::small(),
        ..Config::default()
    };
    let gains = vec![[2.0, 0.0, 0.0, 0.0, 5.0, 5.0]];
    let poses = (0..b)
        .map(|i| {
            let u = |k: usize| ((i * 7919 + k * 104_729) % 1000) as f64 / 500.0 - 1.0;
            pose_from_error(r.pose(0), [0.3 * u(1), 0.3 * u(2), 0.5 * u(3)])
        })
        .collect();
    (r, cfg, gains, poses)
}

/// The plant of the `plant` case: one step of delay, 5 % wheel-base and 2 % left-wheel mismatch.
pub const PLANT: Plant = Plant {
    delay_steps: 1,
    wheel_base_scale: 1.05,
    wheel_scale: [1.0, 0.98],
};

/// The disturbance cases: their names and configurations (`record` is the plain configuration
/// with a per-step record kept, `plant` the plain one on [`PLANT`]). The noise is that of
/// `benches/peers.py`.
pub fn cases() -> Vec<(&'static str, Config)> {
    let plain = Config {
        robot: Robot::small(),
        ..Config::default()
    };
    let with = |noise: Noise| Config { noise, ..plain };
    let pose = Noise {
        pose_std: [0.01, 0.01, 0.01],
        ..Noise::default()
    };
    let slip = Noise {
        slip_std: 0.05,
        ..Noise::default()
    };
    let lag = Noise {
        lag_tau: 0.05,
        ..Noise::default()
    };
    let all = Noise {
        pose_std: pose.pose_std,
        slip_std: slip.slip_std,
        lag_tau: lag.lag_tau,
    };
    vec![
        ("plain", plain),
        ("pose-noise", with(pose)),
        ("slip", with(slip)),
        ("lag", with(lag)),
        ("all-three", with(all)),
        ("record", plain),
        ("plant", plain),
        // The peer laws (SPEC §10) with WPILib's defaults, noise-free.
        (
            "ramsete",
            Config {
                law: Law::Ramsete {
                    b: Law::RAMSETE_B,
                    zeta: Law::RAMSETE_ZETA,
                },
                ..plain
            },
        ),
        (
            "ltv",
            Config {
                law: Law::Ltv {
                    q: Law::LTV_Q,
                    r: Law::LTV_R,
                },
                ..plain
            },
        ),
        (
            "lqr",
            Config {
                law: Law::Lqr {
                    q: Law::LTV_Q,
                    r: Law::LTV_R,
                },
                ..plain
            },
        ),
    ]
}
