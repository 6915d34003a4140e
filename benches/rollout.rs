//! Cost per robot-step of the rollout kernel on each CPU path this machine has, on one thread,
//! across batch size B and step count N (figure-eight, `Robot::small()` limits, the book's gains,
//! initial errors up to 0.3 m / 0.5 rad), and per disturbance case at B = 4096, N = 1000: plain,
//! pose noise, slip, lag, all three, a record, and a plant with delay and mismatch.
//!
//! `cargo bench --bench rollout` (release profile); criterion reports time per batch, and the
//! throughput line is in robot-steps (elements) per second.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;
use std::time::Duration;
use wmr_fast::kernel::{self, Path};
use wmr_fast::rollout::{Batch, Outcome};

mod common;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("rollout");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    // B = 1: the latency of one rollout (one padded chunk), what a B = 1 call of simulate waits for.
    for (b, n) in [(1, 909), (64, 1000), (4096, 100), (4096, 1000)] {
        let (r, cfg, gains, poses) = common::setup(b, n);
        let batch = Batch::broadcast(&gains, &poses);
        let mut out = vec![Outcome::default(); b];
        group.throughput(Throughput::Elements((b * n) as u64));
        let id = |name: &str| BenchmarkId::new(name, format!("B={b}/N={n}"));
        for path in Path::available() {
            group.bench_function(id(path.name()), |bench| {
                bench.iter(|| {
                    kernel::run_range(path, &r, &cfg, &batch, 0, &mut out, None, false);
                    black_box(&out);
                })
            });
        }
    }
    let (b, n) = (4096, 1000);
    let (r, _, gains, poses) = common::setup(b, n);
    let plant = [common::PLANT];
    let mut out = vec![Outcome::default(); b];
    let (mut rp, mut ri) = (vec![0.0; b * 3 * (n + 1)], vec![0.0; b * 2 * n]);
    group.throughput(Throughput::Elements((b * n) as u64));
    let path = Path::detect();
    for (case, cfg) in common::cases() {
        let id = BenchmarkId::new(case, format!("B={b}/N={n}"));
        let record = case == "record";
        let batch = Batch::broadcast(&gains, &poses);
        let batch = if case == "plant" {
            batch.with_plants(&plant)
        } else {
            batch
        };
        group.bench_function(id, |bench| {
            bench.iter(|| {
                let rec = record.then(|| (&mut rp[..], &mut ri[..]));
                kernel::run_range(path, &r, &cfg, &batch, 0, &mut out, rec, false);
                black_box(&out);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
