//! Cost per robot-step of the rollout kernels: the lane kernel on each CPU path this machine has,
//! and the libm scalar kernel, on one thread, across batch size B and step count N (figure-eight,
//! `Robot::small()` limits, the book's gains, initial errors up to 0.3 m / 0.5 rad).
//!
//! `cargo bench --bench rollout` (release profile); criterion reports time per batch, and the
//! throughput line is in robot-steps (elements) per second.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;
use std::time::Duration;
use wmr_fast::kernel::{self, Path};
use wmr_fast::rollout::{rollout, Batch, Outcome};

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
        let batch = Batch::Broadcast {
            gains: &gains,
            poses: &poses,
        };
        let mut out = vec![Outcome::default(); b];
        group.throughput(Throughput::Elements((b * n) as u64));
        let id = |name: &str| BenchmarkId::new(name, format!("B={b}/N={n}"));
        for path in Path::available() {
            group.bench_function(id(path.name()), |bench| {
                bench.iter(|| {
                    kernel::run_range(path, &r, &cfg, &batch, 0, &mut out, false);
                    black_box(&out);
                })
            });
        }
        group.bench_function(id("scalar-libm"), |bench| {
            bench.iter(|| {
                for (i, o) in out.iter_mut().enumerate() {
                    let (k, p, s) = batch.rollout(i);
                    *o = rollout(&r, &cfg, k, p, s, None);
                }
                black_box(&out);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
