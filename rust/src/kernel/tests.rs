//! The lane kernel against the libm reference loop, and its bits across splits, lanes, threads,
//! CPU paths and records, with and without noise.

use super::reference_loop::rollout;
use super::{run_range, Path};
use crate::control::{Gains, Law};
use crate::engine;
use crate::reference::Reference;
use crate::robot::Robot;
use crate::rollout::{Batch, Config, Criteria, Noise, Outcome, Plant};
use crate::tracking::pose_from_error;
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};

fn fig8() -> Reference {
    Reference::figure_eight(0.033, 30.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap()
}

fn laws() -> [Law; 6] {
    crate::control::EVERY_LAW
}

fn robots() -> [Robot; 4] {
    [
        Robot::unlimited(),
        Robot::small(),
        Robot::new(0.16, 0.4, 3.0, f64::INFINITY).unwrap(),
        // The wheel limit alone (a TurtleBot3's 0.22 m/s), where the box would let a wheel run
        // at 0.4 + 3·0.08 m/s.
        Robot::new(0.16, 0.4, 3.0, 2.0)
            .and_then(|r| r.with_wheel_speed_max(0.22))
            .unwrap(),
    ]
}

fn uniform(g: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * ((g.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
}

/// `b` random gains `k11, k22, k23` in `[0, kmax]` (the map's structure; the cross gains stay 0)
/// and poses with errors up to `spread` (x, y, θ) from the reference's start. With random cross
/// gains too, some bounded rollouts are chaotic: a 1e-15 m change of the start changes their ISE by
/// 30% in the scalar kernel itself, so no two implementations can agree on them.
fn random_batch(
    r: &Reference,
    b: usize,
    kmax: f64,
    spread: [f64; 3],
    seed: u64,
) -> (Vec<Gains>, Vec<[f64; 3]>) {
    let mut g = ChaCha8Rng::seed_from_u64(seed);
    let gains = (0..b)
        .map(|_| {
            let [k11, k22, k23] = std::array::from_fn(|_| uniform(&mut g, 0.0, kmax));
            [k11, 0.0, 0.0, 0.0, k22, k23]
        })
        .collect();
    let poses = (0..b)
        .map(|_| {
            let e = std::array::from_fn(|i| uniform(&mut g, -spread[i], spread[i]));
            pose_from_error(r.pose(0), e)
        })
        .collect();
    (gains, poses)
}

fn scalar(r: &Reference, cfg: &Config, batch: &Batch<'_>, b: usize) -> Vec<Outcome> {
    (0..b)
        .map(|i| {
            let (k, p, s) = batch.rollout(i);
            rollout(r, cfg, k, p, s, batch.plant(i), None)
        })
        .collect()
}

fn fast(path: Path, r: &Reference, cfg: &Config, batch: &Batch<'_>, b: usize) -> Vec<Outcome> {
    let mut out = vec![Outcome::default(); b];
    run_range(path, r, cfg, batch, 0, &mut out, None, false);
    out
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

/// Relative difference of ISE and of the final error (against its scale: it may be ~0 itself).
fn diff(x: &Outcome, y: &Outcome) -> f64 {
    let scale = x.final_error.iter().fold(1e-3, |m: f64, e| m.max(e.abs()));
    x.final_error
        .iter()
        .zip(y.final_error)
        .fold(rel(x.ise, y.ise), |m, (p, q)| m.max((p - q).abs() / scale))
}

/// The largest [`diff`]; flags, settling and saturation agree.
fn compare(a: &[Outcome], b: &[Outcome]) -> f64 {
    let mut worst: f64 = 0.0;
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(
            (x.diverged, x.converged),
            (y.diverged, y.converged),
            "rollout {i}"
        );
        assert_eq!(x.settling_time, y.settling_time, "rollout {i}");
        assert_eq!(x.saturated_fraction, y.saturated_fraction, "rollout {i}");
        worst = worst.max(diff(x, y));
    }
    worst
}

fn bits(o: &[Outcome]) -> Vec<[u64; 8]> {
    o.iter()
        .map(|o| {
            [
                o.ise.to_bits(),
                o.final_error[0].to_bits(),
                o.final_error[1].to_bits(),
                o.final_error[2].to_bits(),
                o.settling_time.to_bits(),
                o.saturated_fraction.to_bits(),
                o.diverged as u64,
                o.converged as u64,
            ]
        })
        .collect()
}

#[test]
fn typical_rollouts_agree_with_libm_to_2e_12() {
    let r = fig8();
    let gains: Vec<Gains> = vec![
        [2.0, 0.0, 0.0, 0.0, 5.0, 5.0],
        [1.0, 0.0, 0.0, 0.0, 3.0, 2.0],
        [4.0, 0.5, 0.0, 0.0, 8.0, 6.0],
    ];
    let poses: Vec<[f64; 3]> = [[0.0, -0.1, 0.0], [0.2, 0.1, -0.5], [-0.1, 0.05, 0.3]]
        .iter()
        .map(|e| pose_from_error(r.pose(0), *e))
        .collect();
    let grid = Batch::grid(&gains, &poses);
    for law in laws() {
        for robot in robots() {
            let cfg = Config {
                robot,
                law,
                ..Config::default()
            };
            let want = scalar(&r, &cfg, &grid, 9);
            assert!(want.iter().all(|o| !o.diverged));
            let worst = compare(&fast(Path::detect(), &r, &cfg, &grid, 9), &want);
            // 2e-12: the wheel limit's σ adds a reciprocal where the reference loop divides.
            assert!(worst <= 2e-12, "{law:?} {robot:?}: {worst:e}");
        }
    }
}

/// How much the libm kernel's own result moves when the start moves by 1e-15 (in x, then in θ):
/// the conditioning of a rollout, which bounds how closely any two implementations can agree.
fn sensitivity(r: &Reference, cfg: &Config, k: &Gains, p: [f64; 3], base: &Outcome) -> f64 {
    [[1e-15, 0.0, 0.0], [0.0, 0.0, 1e-15]]
        .iter()
        .map(|d| {
            let q = [p[0] + d[0], p[1], p[2] + d[2]];
            diff(&rollout(r, cfg, k, q, 0, Plant::default(), None), base)
        })
        .fold(0.0, f64::max)
}

/// Gains up to 20: well-conditioned rollouts agree to 1e-7 and in every flag. A few saturated,
/// never-settling ones are ill-conditioned — the libm kernel itself moves by more than 1e-9 when
/// the start moves by 1e-15 (here 7 of 4096: 1 with the linear law, 6 with the nonlinear, all
/// with limits on); on those the lane kernel stays within 100× that sensitivity, flags agreeing.
#[test]
fn stiff_random_batch_agrees_with_libm_to_1e_7() {
    let r = fig8();
    let (gains, poses) = random_batch(&r, 4096, 20.0, [0.5, 0.5, 1.0], 7);
    let batch = Batch::broadcast(&gains, &poses);
    for law in laws() {
        for robot in [Robot::unlimited(), Robot::small()] {
            let cfg = Config {
                robot,
                law,
                ..Config::default()
            };
            let want = scalar(&r, &cfg, &batch, 4096);
            let got = fast(Path::detect(), &r, &cfg, &batch, 4096);
            let (mut worst, mut ill) = (0.0f64, 0);
            for (i, (x, y)) in got.iter().zip(&want).enumerate() {
                let d = diff(x, y);
                if d <= 1e-7 {
                    worst = worst.max(d);
                    compare(&[*x], &[*y]);
                    continue;
                }
                // Flags agree on these too.
                assert_eq!(
                    (x.diverged, x.converged),
                    (y.diverged, y.converged),
                    "rollout {i}"
                );
                let sens = sensitivity(&r, &cfg, &gains[i], poses[i], y);
                assert!(
                    sens > 1e-9 && d <= 100.0 * sens,
                    "{law:?} {robot:?} {i}: {d:e} vs {sens:e}"
                );
                ill += 1;
            }
            assert!(
                ill <= 16,
                "{law:?} {robot:?}: {ill} ill-conditioned rollouts"
            );
            eprintln!("{law:?} {robot:?}: worst {worst:e}, {ill} ill-conditioned");
        }
    }
}

#[test]
fn divergence_is_caught_at_the_same_sample() {
    let r = fig8();
    let gains: Vec<Gains> = vec![
        [-1.0, 0.0, 0.0, 0.0, -3.0, 5.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ];
    let poses = vec![
        pose_from_error(r.pose(0), [0.3, 0.3, 0.2]),
        [40.0, 0.0, 0.0],
    ];
    let grid = Batch::grid(&gains, &poses);
    let cfg = Config {
        robot: Robot::small(),
        criteria: Criteria {
            divergence_bound: 1.0,
            ..Criteria::default()
        },
        ..Config::default()
    };
    let want = scalar(&r, &cfg, &grid, 4);
    assert_eq!(want.iter().filter(|o| o.diverged).count(), 3);
    let got = fast(Path::detect(), &r, &cfg, &grid, 4);
    assert!(compare(&got, &want) <= 1e-12);
    // Diverged at sample 0: nothing was taken.
    assert_eq!(got[1].saturated_fraction, 0.0);
    assert_eq!(got[1].final_error, [0.0; 3]);
}

/// The criteria's edges are the same in both kernels: a window that ends between two samples, and
/// a squared error that overflows while the distance is within an enormous bound.
#[test]
fn criteria_edges_match_the_scalar_kernel() {
    let r = fig8();
    let n = r.steps();
    let gains: Vec<Gains> = vec![[2.0, 0.0, 0.0, 0.0, 5.0, 5.0]];
    let poses = vec![pose_from_error(r.pose(0), [0.1, 0.1, 0.3])];
    let grid = Batch::grid(&gains, &poses);
    let base = scalar(&r, &Config::default(), &grid, 1)[0];
    let last = (base.settling_time / r.ts).round() as usize - 1; // last sample out of tolerance
                                                                 // The window reaches back to just after `last`, plus 0.6 of a step: rounding would count
                                                                 // `last` in, the rule (samples with t_N − t_k ≤ window) does not.
    let window = ((n - last - 1) as f64 + 0.6) * r.ts;
    let cfg = Config {
        criteria: Criteria {
            window,
            ..Criteria::default()
        },
        ..Config::default()
    };
    let want = scalar(&r, &cfg, &grid, 1);
    assert!(want[0].converged);
    assert!(compare(&fast(Path::detect(), &r, &cfg, &grid, 1), &want) <= 1e-12);

    // Gains 0 keep every angle small, so no lane falls back to libm.
    let gains: Vec<Gains> = vec![[0.0; 6]];
    let poses = vec![[1e155, 0.0, 0.0]];
    let far = Batch::grid(&gains, &poses);
    let cfg = Config {
        criteria: Criteria {
            divergence_bound: 1e200,
            ..Criteria::default()
        },
        ..Config::default()
    };
    let want = scalar(&r, &cfg, &far, 1);
    assert!(want[0].diverged);
    assert!(compare(&fast(Path::detect(), &r, &cfg, &far, 1), &want) <= 1e-12);
}

/// Angles beyond the Cody–Waite range (a start heading of 10⁶ rad, a turn of 10⁷ rad a step)
/// stay in the lanes, reduced by Payne–Hanek: the results agree with libm's.
#[test]
fn angles_of_any_size_stay_in_the_lanes() {
    let r = fig8();
    let gains: Vec<Gains> = vec![
        [2.0, 0.0, 0.0, 0.0, 5.0, 5.0],
        [0.0, 0.0, 0.0, 3e8, 0.0, 0.0],
    ];
    // At 3e12 rad the start heading's own subtraction θ_r − θ loses 5e-4 rad in both kernels (an
    // ulp of 3e12), which the two then spend differently: only flags and finiteness compare there.
    let poses = vec![
        [1.1, 0.8, 1e6],
        [1.1, 0.85, -2.5e5 - 0.3],
        [1.1, 0.85, 0.0],
        [1.1, 0.85, -3e12],
    ];
    let grid = Batch::grid(&gains, &poses);
    let cfg = Config::default();
    let want = scalar(&r, &cfg, &grid, 8);
    for path in Path::available() {
        let got = fast(path, &r, &cfg, &grid, 8);
        assert!(compare(&got[..3], &want[..3]) <= 1e-9, "{path:?}");
        // Ill-conditioned (see above), or turning by ~5e6 rad a step: the heading is as good as
        // noise, but finite and in range.
        for (g, w) in got[3..].iter().zip(&want[3..]) {
            assert_eq!((g.diverged, g.converged), (w.diverged, w.converged));
            assert!(g.ise.is_finite() && g.final_error.iter().all(|e| e.is_finite()));
        }
        assert_eq!(bits(&got), bits(&fast(Path::Baseline, &r, &cfg, &grid, 8)));
    }
}

/// The disturbance cases the tests run: pose noise, slip, lag, and all three.
fn noises() -> [Noise; 4] {
    let pose = Noise {
        pose_std: [0.01, 0.01, 0.02],
        ..Noise::default()
    };
    let slip = Noise {
        slip_std: 0.05,
        ..Noise::default()
    };
    let lag = Noise {
        lag_tau: 0.08,
        ..Noise::default()
    };
    let all = Noise {
        pose_std: [0.005, 0.01, 0.03],
        slip_std: 0.03,
        lag_tau: 0.05,
    };
    [pose, slip, lag, all]
}

/// With every disturbance, the lanes agree with the reference loop (rand_chacha's words and its
/// own libm Ziggurat) to rounding: the same normals reach the same steps.
#[test]
fn noisy_rollouts_agree_with_the_reference_loop() {
    let r = fig8();
    let (gains, poses) = random_batch(&r, 96, 8.0, [0.2, 0.2, 0.5], 5);
    let batch = Batch::broadcast(&gains, &poses);
    for noise in noises() {
        for law in laws() {
            let cfg = Config {
                robot: Robot::small(),
                law,
                noise,
                seed: 11,
                ..Config::default()
            };
            let want = scalar(&r, &cfg, &batch, 96);
            let got = fast(Path::detect(), &r, &cfg, &batch, 96);
            let worst = compare(&got, &want);
            // The LTV and LQR gains are stiff (k11 ≈ 14 and up): noise kicks the loop into its
            // limits, where a normal a few hundred ulp from the reference's (its own Ziggurat
            // tables) and the rounding of a sine grow by orders of magnitude more (measured:
            // 2.4e-5 at worst, LQR with pose noise; a wrong normal would be off by O(1)).
            let tol = if law.is_stepwise() { 1e-4 } else { 1e-9 };
            assert!(worst <= tol, "{noise:?} {law:?}: {worst:e}");
            // The noise acts.
            let clean = fast(
                Path::detect(),
                &r,
                &Config {
                    noise: Noise::default(),
                    ..cfg
                },
                &batch,
                96,
            );
            assert!(
                got.iter().zip(&clean).any(|(a, b)| a.ise != b.ise),
                "{noise:?}"
            );
        }
    }
}

/// A record changes nothing but what is kept: the same outcomes to the bit, and poses and inputs
/// that agree with the reference loop's record (NaN after a divergence in both).
#[test]
fn a_record_keeps_the_bits_and_matches_the_reference_loop() {
    let r = Reference::figure_eight(0.033, 8.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
    let n = r.steps();
    let (mut gains, mut poses) = random_batch(&r, 70, 8.0, [0.2, 0.2, 0.5], 9);
    gains[3] = [-2.0, 0.0, 0.0, 0.0, -3.0, 5.0]; // diverges
    poses[3] = pose_from_error(r.pose(0), [0.3, 0.3, 0.2]);
    let batch = Batch::broadcast(&gains, &poses);
    let b = gains.len();
    let plain = Noise::default();
    for noise in [plain].into_iter().chain(noises()) {
        let cfg = Config {
            robot: Robot::small(),
            noise,
            criteria: Criteria {
                divergence_bound: 0.5,
                ..Criteria::default()
            },
            seed: 3,
            ..Config::default()
        };
        for path in Path::available() {
            let without = fast(path, &r, &cfg, &batch, b);
            let (mut rp, mut ri) = (vec![0.0; b * 3 * (n + 1)], vec![0.0; b * 2 * n]);
            let mut with = vec![Outcome::default(); b];
            run_range(
                path,
                &r,
                &cfg,
                &batch,
                0,
                &mut with,
                Some((&mut rp, &mut ri)),
                true,
            );
            assert_eq!(bits(&with), bits(&without), "{path:?} {noise:?}");
            assert!(with[3].diverged);
            for i in 0..b {
                let (k, p, s) = batch.rollout(i);
                let (mut wp, mut wi) = (vec![0.0; 3 * (n + 1)], vec![0.0; 2 * n]);
                rollout(&r, &cfg, k, p, s, batch.plant(i), Some((&mut wp, &mut wi)));
                let got_p = &rp[i * 3 * (n + 1)..][..3 * (n + 1)];
                let got_i = &ri[i * 2 * n..][..2 * n];
                for (g, w) in got_p.iter().zip(&wp).chain(got_i.iter().zip(&wi)) {
                    assert!(
                        (g.is_nan() && w.is_nan()) || (g - w).abs() <= 1e-9 * (1.0 + w.abs()),
                        "{path:?} {noise:?} rollout {i}: {g} vs {w}"
                    );
                }
            }
        }
    }
}

#[test]
fn bits_do_not_depend_on_split_lane_threads_or_path() {
    let r = Reference::figure_eight(0.033, 6.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
    let b = 203;
    let (gains, poses) = random_batch(&r, b, 12.0, [0.4, 0.4, 1.0], 3);
    let batch = Batch::broadcast(&gains, &poses);
    let cases = laws()
        .into_iter()
        .map(|law| (law, Noise::default()))
        .chain(noises().into_iter().map(|noise| (Law::Linear, noise)));
    for (law, noise) in cases {
        let cfg = Config {
            robot: Robot::small(),
            law,
            noise,
            seed: 42,
            ..Config::default()
        };
        let whole = bits(&fast(Path::detect(), &r, &cfg, &batch, b));
        for path in Path::available() {
            assert_eq!(bits(&fast(path, &r, &cfg, &batch, b)), whole, "{path:?}");
            // Sub-ranges that put each rollout in other lanes, groups and partial groups.
            for cut in [1, 7, 9, 63, 64, 65, 130] {
                let mut out = vec![Outcome::default(); b];
                let (head, tail) = out.split_at_mut(cut);
                run_range(path, &r, &cfg, &batch, 0, head, None, false);
                for (i, piece) in tail.chunks_mut(37).enumerate() {
                    run_range(path, &r, &cfg, &batch, cut + 37 * i, piece, None, true);
                }
                assert_eq!(bits(&out), whole, "{path:?} cut at {cut}");
            }
        }
        for threads in [1, 2] {
            let sim = engine::simulate(&r, &cfg, &batch, false, Some(threads)).unwrap();
            assert_eq!(bits(&sim.outcomes), whole, "threads={threads}");
        }
    }
}

/// One rollout with `first_sample = s` from rollout `s`'s gains and pose draws rollout `s`'s
/// noise: it reruns it to the bit, on every path (a map's scenario is rerun the same way).
#[test]
fn first_sample_reruns_one_rollout_of_a_noisy_batch() {
    let r = fig8();
    let b = 70;
    let (gains, poses) = random_batch(&r, b, 8.0, [0.2, 0.2, 0.5], 9);
    let batch = Batch::broadcast(&gains, &poses);
    for noise in noises() {
        let cfg = Config {
            robot: Robot::small(),
            noise,
            seed: 5,
            ..Config::default()
        };
        let whole = bits(&fast(Path::detect(), &r, &cfg, &batch, b));
        for s in [0, 1, 17, 64, 69] {
            let one = Batch::broadcast(&gains[s..=s], &poses[s..=s]).with_first_sample(s as u64);
            for path in Path::available() {
                assert_eq!(
                    bits(&fast(path, &r, &cfg, &one, 1))[0],
                    whole[s],
                    "{noise:?} {s}"
                );
            }
        }
        if noise.pose_std != [0.0; 3] || noise.slip_std > 0.0 {
            // Another sample draws other noise.
            let other = Batch::broadcast(&gains[17..=17], &poses[17..=17]).with_first_sample(18);
            assert_ne!(
                bits(&fast(Path::detect(), &r, &cfg, &other, 1))[0],
                whole[17]
            );
        }
    }
    let far = Batch::broadcast(&gains, &poses).with_first_sample(u64::MAX - 3);
    assert!(far.validate(r.steps()).is_err());
}

/// Plants of every kind (SPEC §9): delays 0–3, wheel-base and wheel-radius mismatch, shared or one
/// per rollout, with the limits and the disturbances on — the lanes agree with the reference loop.
#[test]
fn plants_agree_with_the_reference_loop() {
    let r = fig8();
    let (gains, poses) = random_batch(&r, 80, 6.0, [0.2, 0.2, 0.5], 21);
    let per_rollout: Vec<Plant> = (0..80)
        .map(|i| Plant {
            delay_steps: i % 4,
            wheel_base_scale: 0.95 + 0.1 * (i % 7) as f64 / 6.0,
            wheel_scale: [1.0 + 0.01 * (i % 3) as f64, 0.99 + 0.005 * (i % 5) as f64],
        })
        .collect();
    let shared = [Plant {
        delay_steps: 2,
        wheel_base_scale: 1.05,
        wheel_scale: [1.0, 0.98],
    }];
    for plants in [&per_rollout[..], &shared[..]] {
        let batch = Batch::broadcast(&gains, &poses).with_plants(plants);
        for (robot, noise) in [
            (Robot::unlimited(), Noise::default()),
            (Robot::small(), Noise::default()),
            (Robot::small(), noises()[3]),
        ] {
            let cfg = Config {
                robot,
                noise,
                seed: 5,
                ..Config::default()
            };
            let want = scalar(&r, &cfg, &batch, 80);
            let got = fast(Path::detect(), &r, &cfg, &batch, 80);
            // With the limits acting on more than half the steps, a command an ulp apart can sit
            // on the other side of a limit in one step: the count of limited steps may differ
            // by one; everything else agrees.
            for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                assert_eq!((g.diverged, g.converged), (w.diverged, w.converged), "{i}");
                assert_eq!(g.settling_time, w.settling_time, "{i}");
                let steps = (g.saturated_fraction - w.saturated_fraction).abs() * r.steps() as f64;
                assert!(steps <= 1.0 + 1e-9, "{i}: {steps} steps apart");
                let d = diff(g, w);
                assert!(
                    d <= 1e-9,
                    "{robot:?} {noise:?} {:?} {i}: {d:e}",
                    batch.plant(i)
                );
            }
            for path in Path::available() {
                assert_eq!(
                    bits(&fast(path, &r, &cfg, &batch, 80)),
                    bits(&got),
                    "{path:?}"
                );
            }
        }
    }
    // The nominal plant, given explicitly, is no plant at all: the same bits.
    let cfg = Config {
        robot: Robot::small(),
        ..Config::default()
    };
    let nominal = [Plant::default()];
    let a = fast(
        Path::detect(),
        &r,
        &cfg,
        &Batch::broadcast(&gains, &poses),
        80,
    );
    let b = fast(
        Path::detect(),
        &r,
        &cfg,
        &Batch::broadcast(&gains, &poses).with_plants(&nominal),
        80,
    );
    assert_eq!(bits(&a), bits(&b));
}

/// One step of delay moves the sampled `e1` channel's boundary from `k11·Ts = 2` to 1 (SPEC §9):
/// along a line with only an along-track error and no limits, `e_{k+1} = e_k − k11·Ts·e_{k−1}`.
#[test]
fn one_step_of_delay_moves_the_boundary_to_k11_ts_1() {
    let r = Reference::line(0.05, 20.0, [0.0, 0.0], 0.0, 0.3, 1).unwrap();
    let poses = vec![[-0.1, 0.0, 0.0]];
    for (d, bound) in [(0, 2.0), (1, 1.0), (2, 0.618_034), (3, 0.445_042)] {
        let gains: Vec<Gains> = [0.95, 1.05]
            .iter()
            .map(|f| [f * bound / r.ts, 0.0, 0.0, 0.0, 0.0, 0.0])
            .collect();
        let plant = [Plant {
            delay_steps: d,
            ..Plant::default()
        }];
        let batch = Batch::grid(&gains, &poses).with_plants(&plant);
        let cfg = Config {
            criteria: Criteria {
                divergence_bound: 1.0,
                ..Criteria::default()
            },
            ..Config::default()
        };
        let out = fast(Path::detect(), &r, &cfg, &batch, 2);
        assert!(out[0].converged, "d={d}: 0.95× the bound should converge");
        assert!(out[1].diverged, "d={d}: 1.05× the bound should diverge");
    }
}
