//! Hostile values through the core's validation and step (issue 6): random `Config`, `Batch` and
//! `Reference` values, including NaN, ±inf, zero, negative, subnormal and huge numbers and empty or
//! mismatched arrays, go through `rollout::validate` and `rollout::simulate`. Neither may panic;
//! both must agree on what is valid; a valid batch gives, for every rollout, metrics that are
//! finite or flagged diverged — never NaN.

use proptest::prelude::*;
use wmr_fast::engine;
use wmr_fast::reference::Shape;
use wmr_fast::rollout::{Batch, Config, Criteria, Noise, Plant};
use wmr_fast::{Law, Reference, Robot};

/// Any f64, weighted toward the values that break arithmetic.
fn hostile() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -10.0..10.0f64,
        2 => 1e-3..1e3f64,
        1 => prop::sample::select(vec![
            0.0,
            -0.0,
            -1.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            1e-300,
            1e300,
            1e154,
        ]),
        1 => any::<f64>(),
    ]
}

/// A limit: mostly plausible, sometimes none (inf), sometimes hostile.
fn limit() -> impl Strategy<Value = f64> {
    prop_oneof![2 => 0.05..10.0f64, 1 => Just(f64::INFINITY), 1 => hostile()]
}

fn robot() -> impl Strategy<Value = Robot> {
    prop_oneof![
        2 => Just(Robot::unlimited()),
        2 => Just(Robot::small()),
        3 => any_robot(),
    ]
}

fn any_robot() -> impl Strategy<Value = Robot> {
    (
        prop_oneof![2 => 0.05..1.0f64, 1 => hostile()],
        limit(),
        limit(),
        limit(),
        limit(),
    )
        .prop_map(|(wheel_base, v_max, w_max, a_max, wheel_speed_max)| Robot {
            wheel_base,
            v_max,
            w_max,
            a_max,
            wheel_speed_max,
        })
}

fn law() -> impl Strategy<Value = Law> {
    prop_oneof![
        Just(Law::Linear),
        Just(Law::Nonlinear { g: Law::BOOK_G }),
        (hostile(), hostile()).prop_map(|(zeta, g)| Law::Scheduled { zeta, g }),
        hostile().prop_map(|g| Law::Nonlinear { g }),
        Just(Law::Scheduled {
            zeta: Law::BOOK_ZETA,
            g: Law::BOOK_G
        }),
    ]
}

fn criteria() -> impl Strategy<Value = Criteria> {
    prop_oneof![
        4 => Just(Criteria::default()),
        2 => (1e-4..1.0f64, 1e-4..1.0f64, 0.0..3.0f64, 1e-2..1e3f64).prop_map(|(p, h, w, d)| {
            Criteria { position_tol: p, heading_tol: h, window: w, divergence_bound: d }
        }),
        2 => (hostile(), hostile(), hostile(), hostile()).prop_map(|(p, h, w, d)| Criteria {
            position_tol: p,
            heading_tol: h,
            window: w,
            divergence_bound: d,
        }),
    ]
}

fn noise() -> impl Strategy<Value = Noise> {
    prop_oneof![
        4 => Just(Noise::default()),
        2 => (prop::array::uniform3(0.0..0.1f64), 0.0..0.2f64, 0.0..0.5f64).prop_map(
            |(pose_std, slip_std, lag_tau)| Noise { pose_std, slip_std, lag_tau }
        ),
        2 => (prop::array::uniform3(hostile()), hostile(), hostile()).prop_map(
            |(pose_std, slip_std, lag_tau)| Noise { pose_std, slip_std, lag_tau }
        ),
    ]
}

fn config() -> impl Strategy<Value = Config> {
    (robot(), law(), criteria(), noise(), any::<u64>()).prop_map(
        |(robot, law, criteria, noise, seed)| Config {
            robot,
            law,
            criteria,
            noise,
            seed,
        },
    )
}

/// Plants (SPEC §9): none, plausible ones, and hostile delays and scales.
fn plants() -> impl Strategy<Value = Vec<Plant>> {
    let plant = (
        prop_oneof![3 => 0usize..4, 1 => Just(1999usize), 1 => Just(usize::MAX / 2)],
        prop_oneof![3 => 0.9..1.1f64, 1 => hostile()],
        prop::array::uniform2(prop_oneof![3 => 0.95..1.05f64, 1 => hostile()]),
    )
        .prop_map(|(delay_steps, wheel_base_scale, wheel_scale)| Plant {
            delay_steps,
            wheel_base_scale,
            wheel_scale,
        });
    prop_oneof![3 => Just(vec![]), 2 => prop::collection::vec(plant, 1..4)]
}

fn gains() -> impl Strategy<Value = Vec<[f64; 6]>> {
    prop_oneof![
        2 => prop::collection::vec(prop::array::uniform6(-20.0..20.0f64), 0..4),
        1 => prop::collection::vec(prop::array::uniform6(hostile()), 0..4),
    ]
}

fn poses() -> impl Strategy<Value = Vec<[f64; 3]>> {
    prop_oneof![
        2 => prop::collection::vec(prop::array::uniform3(-3.0..3.0f64), 0..4),
        1 => prop::collection::vec(prop::array::uniform3(hostile()), 0..4),
    ]
}

/// `(ts, duration)` pairs: hostile, but never more than 2000 steps when both are valid.
fn timing() -> impl Strategy<Value = (f64, f64)> {
    prop_oneof![
        3 => (0.01..0.2f64, 0.01..5.0f64),
        1 => (hostile(), hostile()),
    ]
    .prop_filter("at most 2000 steps", |&(ts, d)| {
        !(ts > 0.0 && ts.is_finite() && d.is_finite() && d / ts > 2000.0)
    })
}

/// A reference from a constructor with random arguments (it may refuse them), or one built field
/// by field, as a pickle or a caller of the public struct could.
fn reference() -> impl Strategy<Value = Option<Reference>> {
    let direction = prop_oneof![4 => Just(1i64), 4 => Just(-1i64), 1 => any::<i64>()];
    prop_oneof![
        (timing(), hostile(), hostile(), hostile(), direction.clone()).prop_map(
            |((ts, d), a, b, p, dir)| Reference::figure_eight(ts, d, [1.0, a], [b, 0.5], p, dir)
                .ok()
        ),
        (timing(), hostile(), hostile(), direction.clone())
            .prop_map(|((ts, d), r, p, dir)| Reference::circle(ts, d, [0.0, 0.0], r, p, dir).ok()),
        (timing(), hostile(), hostile(), direction.clone()).prop_map(|((ts, d), h, s, dir)| {
            Reference::line(ts, d, [0.0, 0.0], h, s, dir).ok()
        }),
        (
            prop::collection::vec(-5.0..5.0f64, 0..8),
            prop::collection::vec(hostile(), 0..8),
            any::<bool>(),
            direction
        )
            .prop_map(|(x, y, with_theta, dir)| {
                let n = x.len();
                let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
                let y: Vec<f64> = y
                    .into_iter()
                    .chain(std::iter::repeat(0.0))
                    .take(n)
                    .collect();
                let theta = vec![0.3; n];
                Reference::from_samples(&t, &x, &y, with_theta.then_some(&theta[..]), dir).ok()
            }),
        (
            hostile(),
            prop_oneof![Just(1.0), Just(-1.0), hostile()],
            prop::collection::vec(prop::collection::vec(hostile(), 0..5), 6),
            0usize..5,
        )
            .prop_map(|(ts, direction, cols, len)| {
                // Mostly equal lengths (so the numbers, not only the shapes, get checked).
                let col = |i: usize| -> Vec<f64> {
                    let c = &cols[i];
                    if len == 4 {
                        c.clone()
                    } else {
                        c.iter()
                            .copied()
                            .chain(std::iter::repeat(0.5))
                            .take(len)
                            .collect()
                    }
                };
                Some(Reference {
                    ts,
                    direction,
                    shape: Shape::Samples,
                    t: col(0),
                    x: col(1),
                    y: col(2),
                    theta: col(3),
                    v: col(4),
                    w: col(5),
                })
            }),
    ]
}

fn threads() -> impl Strategy<Value = Option<usize>> {
    prop::sample::select(vec![
        None,
        Some(0),
        Some(1),
        Some(2),
        Some(1 << 20),
        Some(usize::MAX),
    ])
}

fn check_outcomes(sim: &wmr_fast::Simulation, b: usize, n: usize, record: bool) {
    assert_eq!(sim.outcomes.len(), b);
    for (i, o) in sim.outcomes.iter().enumerate() {
        assert!(!o.ise.is_nan(), "rollout {i}: NaN ise {o:?}");
        assert!(
            o.final_error.iter().all(|x| x.is_finite()),
            "rollout {i}: {o:?}"
        );
        assert!(!o.settling_time.is_nan(), "rollout {i}: {o:?}");
        assert!(
            (0.0..=1.0).contains(&o.saturated_fraction),
            "rollout {i}: {o:?}"
        );
        assert!(
            o.diverged || o.ise.is_finite(),
            "rollout {i}: infinite ise, not flagged: {o:?}"
        );
        assert!(!(o.diverged && o.converged), "rollout {i}: {o:?}");
        if o.diverged {
            assert_eq!(o.ise, f64::INFINITY);
        }
    }
    if record {
        assert_eq!(sim.poses.as_ref().map(Vec::len), Some(b * 3 * (n + 1)));
        assert_eq!(sim.inputs.as_ref().map(Vec::len), Some(b * 2 * n));
    } else {
        assert!(sim.poses.is_none() && sim.inputs.is_none());
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("WMR_PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(512),
        ..ProptestConfig::default()
    })]

    #[test]
    fn validate_and_simulate_never_panic(
        reference in reference(),
        cfg in config(),
        gains in gains(),
        poses in poses(),
        grid in any::<bool>(),
        record in any::<bool>(),
        threads in threads(),
        plants in plants(),
    ) {
        let Some(reference) = reference else { return Ok(()) };
        let batch = if grid {
            Batch::grid(&gains, &poses)
        } else {
            Batch::broadcast(&gains, &poses)
        }
        .with_plants(&plants);
        let checked = engine::validate(&reference, &cfg, &batch, record, u128::MAX);
        let sim = engine::simulate(&reference, &cfg, &batch, record, threads);
        match (&checked, &sim) {
            (Ok(b), Ok(sim)) => check_outcomes(sim, *b, reference.steps(), record),
            (Err(e), Err(f)) => prop_assert_eq!(e, f),
            (Ok(_), Err(e)) => {
                // Only the thread count is checked after validation.
                prop_assert!(e.to_string().starts_with("threads"), "{}", e);
                prop_assert!(matches!(threads, Some(0)) || threads.unwrap_or(0) > wmr_fast::threads::MAX_THREADS);
            }
            (Err(e), Ok(_)) => prop_assert!(false, "validate refused ({e}) but simulate ran"),
        }
        if let Err(e) = &checked {
            prop_assert!(!e.to_string().is_empty());
        }
    }

    /// Valid configurations with extreme gains and poses: every rollout ends finite or flagged.
    #[test]
    fn valid_extremes_are_finite_or_diverged(
        k in prop::array::uniform6(prop_oneof![-1e3..1e3f64, Just(1e300), Just(-1e300), Just(1e12)]),
        p in prop::array::uniform3(prop_oneof![-5.0..5.0f64, Just(1e300), Just(-1e154)]),
        bound in prop_oneof![Just(10.0), 1e-3..1e3f64, Just(1e154), Just(1.3407807929942597e154), Just(f64::MAX)],
        r in prop::sample::select(vec![
            Robot::unlimited(),
            Robot::small(),
            Robot { wheel_base: 5e-324, ..Robot::unlimited() },
            Robot { wheel_base: 1e300, ..Robot::small() },
        ]),
        law in prop::sample::select(vec![
            Law::Linear,
            Law::Scheduled { zeta: 0.9, g: 85.0 },
            Law::Nonlinear { g: 85.0 },
            Law::Nonlinear { g: 1e300 },
        ]),
        lag in prop_oneof![Just(0.0), 1e-3..1.0f64],
    ) {
        let reference = Reference::figure_eight(0.05, 2.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
        let cfg = Config {
            robot: r,
            law,
            criteria: Criteria { divergence_bound: bound, ..Criteria::default() },
            noise: Noise { lag_tau: lag, ..Noise::default() },
            seed: 0,
        };
        let gains = [k];
        let poses = [p];
        let batch = Batch::broadcast(&gains, &poses);
        if engine::validate(&reference, &cfg, &batch, true, u128::MAX).is_ok() {
            let sim = engine::simulate(&reference, &cfg, &batch, true, Some(1)).unwrap();
            check_outcomes(&sim, 1, reference.steps(), true);
        }
    }
}

#[test]
fn validation_names_the_argument() {
    let reference = Reference::circle(0.05, 1.0, [0.0, 0.0], 1.0, 10.0, 1).unwrap();
    let k = [[1.0, 0.0, 0.0, 0.0, 1.0, 1.0]];
    let p = [[0.0, 0.0, 0.0]];
    let ok = Batch::broadcast(&k, &p);
    let bad_cfgs: Vec<(&str, Config)> = vec![
        (
            "wheel_base",
            Config {
                robot: Robot {
                    wheel_base: 0.0,
                    ..Robot::unlimited()
                },
                ..Config::default()
            },
        ),
        (
            "v_max",
            Config {
                robot: Robot {
                    v_max: f64::NAN,
                    ..Robot::unlimited()
                },
                ..Config::default()
            },
        ),
        (
            "a_max",
            Config {
                robot: Robot {
                    a_max: -1.0,
                    ..Robot::unlimited()
                },
                ..Config::default()
            },
        ),
        (
            "wheel_speed_max",
            Config {
                robot: Robot {
                    wheel_speed_max: 0.0,
                    ..Robot::small()
                },
                ..Config::default()
            },
        ),
        (
            "window",
            Config {
                criteria: Criteria {
                    window: f64::INFINITY,
                    ..Criteria::default()
                },
                ..Config::default()
            },
        ),
        (
            "divergence_bound",
            Config {
                criteria: Criteria {
                    divergence_bound: 0.0,
                    ..Criteria::default()
                },
                ..Config::default()
            },
        ),
        (
            "zeta",
            Config {
                law: Law::Scheduled {
                    zeta: f64::NAN,
                    g: 1.0,
                },
                ..Config::default()
            },
        ),
        (
            "pose_std",
            Config {
                noise: Noise {
                    pose_std: [0.0, -1.0, 0.0],
                    ..Noise::default()
                },
                ..Config::default()
            },
        ),
        (
            "lag_tau",
            Config {
                noise: Noise {
                    lag_tau: f64::NAN,
                    ..Noise::default()
                },
                ..Config::default()
            },
        ),
    ];
    for (name, cfg) in bad_cfgs {
        let e = engine::validate(&reference, &cfg, &ok, false, u128::MAX).unwrap_err();
        assert!(e.to_string().starts_with(name), "{e} should name {name}");
    }
    let empty: [[f64; 6]; 0] = [];
    let nan_pose = [[f64::NAN, 0.0, 0.0]];
    let two = [[0.0; 3], [0.0; 3]];
    let three = [[0.0; 6], [0.0; 6], [0.0; 6]];
    let bad_batches: Vec<(&str, Batch<'_>)> = vec![
        ("gains", Batch::broadcast(&empty, &p)),
        ("initial_poses", Batch::grid(&k, &nan_pose)),
        ("gains", Batch::broadcast(&three, &two)),
    ];
    for (name, batch) in bad_batches {
        let e =
            engine::validate(&reference, &Config::default(), &batch, false, u128::MAX).unwrap_err();
        assert!(e.to_string().starts_with(name), "{e} should name {name}");
    }
    let e = engine::validate(&reference, &Config::default(), &ok, true, 10).unwrap_err();
    assert!(e.to_string().starts_with("record"), "{e}");
}

#[test]
fn a_hand_built_reference_is_checked() {
    let good = Reference::line(0.1, 1.0, [0.0, 0.0], 0.0, 0.3, 1).unwrap();
    let k = [[1.0, 0.0, 0.0, 0.0, 1.0, 1.0]];
    let p = [[0.0, 0.0, 0.0]];
    let batch = Batch::broadcast(&k, &p);
    let cases: Vec<Reference> = vec![
        Reference {
            t: vec![],
            x: vec![],
            y: vec![],
            theta: vec![],
            v: vec![],
            w: vec![],
            ..good.clone()
        },
        Reference {
            t: vec![0.0],
            x: vec![0.0],
            y: vec![0.0],
            theta: vec![0.0],
            v: vec![0.0],
            w: vec![0.0],
            ..good.clone()
        },
        Reference {
            w: good.w[1..].to_vec(),
            ..good.clone()
        },
        Reference {
            ts: f64::NAN,
            ..good.clone()
        },
        Reference {
            direction: 0.0,
            ..good.clone()
        },
        Reference {
            v: vec![f64::INFINITY; good.v.len()],
            ..good.clone()
        },
    ];
    for r in cases {
        assert!(engine::validate(&r, &Config::default(), &batch, false, u128::MAX).is_err());
        assert!(engine::simulate(&r, &Config::default(), &batch, true, Some(1)).is_err());
    }
    assert!(engine::simulate(&good, &Config::default(), &batch, true, None).is_ok());
}
