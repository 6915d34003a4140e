//! Cost of `analysis::linear_map` on the default sweep's grid (48×48 gain rows `[k11, 0, 0, 0, 5,
//! k23]`, `k = geomspace(0.5, 80, 48)`, figure-eight at Ts = 0.033, law "linear"), on one thread:
//! one sweep tile of 144 rows and the whole grid of 2304, and the single-gain functions for one
//! row of it.
//!
//! `cargo bench --bench linear_map` (release profile); criterion reports time per call.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;
use std::time::Duration;
use wmr_fast::analysis::{self, FLOQUET_STEPS};
use wmr_fast::{Gains, Law, Reference};

fn grid() -> Vec<Gains> {
    let k: Vec<f64> = (0..48)
        .map(|i| 0.5 * 160f64.powf(i as f64 / 47.0))
        .collect();
    k.iter()
        .flat_map(|&k11| k.iter().map(move |&k23| [k11, 0.0, 0.0, 0.0, 5.0, k23]))
        .collect()
}

fn bench(c: &mut Criterion) {
    let r = Reference::figure_eight(0.033, 30.0, [1.1, 0.9], [0.7, 0.7], 30.0, 1).unwrap();
    let law = Law::Linear;
    let gains = grid();
    let mut group = c.benchmark_group("linear_map");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    for rows in [144, 2304] {
        // A tile from the middle of the grid, stiff and soft rows mixed.
        let start = (gains.len() - rows) / 2;
        let tile = &gains[start..start + rows];
        group.bench_function(BenchmarkId::new("1 thread", format!("{rows} rows")), |b| {
            b.iter(|| black_box(analysis::linear_map(&r, &law, tile, 0, Some(1)).unwrap()))
        });
    }
    let k = gains[gains.len() / 2];
    group.bench_function("frozen_poles", |b| {
        b.iter(|| black_box(analysis::frozen_poles(&r, &law, &k).unwrap()))
    });
    group.bench_function("paper_criterion", |b| {
        b.iter(|| black_box(analysis::paper_criterion(&r, &law, &k).unwrap()))
    });
    group.bench_function("sampled_spectral_radius", |b| {
        b.iter(|| black_box(analysis::sampled_spectral_radius(&r, &law, &k, 0).unwrap()))
    });
    group.bench_function("floquet_multipliers", |b| {
        b.iter(|| black_box(analysis::floquet_multipliers(&r, &law, &k, FLOQUET_STEPS).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
