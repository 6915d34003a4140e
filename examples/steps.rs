//! Drives the lane kernel for timing and instruction counts (callgrind):
//! `steps PATH B N REPS THREADS` (PATH: avx512, avx2, baseline; THREADS 0 = run_range serial).
use std::time::Instant;
use wmr_fast::kernel::{self, Path};
use wmr_fast::rollout::{simulate, Batch, Outcome};

#[path = "../benches/common/mod.rs"]
mod common;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let path = match a.get(1).map(|s| s.as_str()).unwrap_or("avx512") {
        "avx2" => Path::Avx2,
        "baseline" => Path::Baseline,
        _ => Path::Avx512,
    };
    let arg = |i: usize, d: usize| a.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (b, n, reps, threads) = (arg(2, 4096), arg(3, 1000), arg(4, 5), arg(5, 0));
    let (r, cfg, gains, poses) = common::setup(b, n);
    let batch = Batch::Broadcast {
        gains: &gains,
        poses: &poses,
    };
    let mut out = vec![Outcome::default(); b];
    let mut best = f64::INFINITY;
    let mut sum = 0.0;
    for _ in 0..reps {
        let t = Instant::now();
        if threads == 0 {
            kernel::run_range(path, &r, &cfg, &batch, 0, &mut out, false);
        } else {
            out = simulate(&r, &cfg, &batch, false, Some(threads))
                .unwrap()
                .outcomes;
        }
        best = best.min(t.elapsed().as_secs_f64());
        sum += out.iter().map(|o| o.ise).sum::<f64>();
    }
    println!(
        "{:?} B={b} N={n} threads={threads}: best {:.1} M robot-steps/s (check {sum:e})",
        path,
        (b * n) as f64 / best / 1e6
    );
}
