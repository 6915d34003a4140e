//! Drives the lane kernel for timing and instruction counts (callgrind):
//! `steps PATH B N REPS THREADS CASE` (PATH: avx512, avx2, baseline; THREADS 0 = run_range
//! serial; CASE: plain, pose-noise, slip, lag, all-three, record, plant).
use std::time::Instant;
use wmr_fast::engine::simulate;
use wmr_fast::kernel::{self, Path};
use wmr_fast::rollout::{Batch, Outcome};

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
    let case = a.get(6).map(|s| s.as_str()).unwrap_or("plain");
    let (r, _, gains, poses) = common::setup(b, n);
    let cfg = common::cases()
        .into_iter()
        .find(|(name, _)| *name == case)
        .unwrap_or_else(|| panic!("unknown case {case}"))
        .1;
    let record = case == "record";
    let plant = [common::PLANT];
    let batch = Batch::broadcast(&gains, &poses);
    let batch = if case == "plant" {
        batch.with_plants(&plant)
    } else {
        batch
    };
    let mut out = vec![Outcome::default(); b];
    let (mut rp, mut ri) = if record {
        (vec![0.0; b * 3 * (n + 1)], vec![0.0; b * 2 * n])
    } else {
        (vec![], vec![])
    };
    let mut best = f64::INFINITY;
    let mut sum = 0.0;
    for _ in 0..reps {
        let t = Instant::now();
        if threads == 0 {
            let rec = record.then(|| (&mut rp[..], &mut ri[..]));
            kernel::run_range(path, &r, &cfg, &batch, 0, &mut out, rec, false);
        } else {
            out = simulate(&r, &cfg, &batch, record, Some(threads))
                .unwrap()
                .outcomes;
        }
        best = best.min(t.elapsed().as_secs_f64());
        sum += out.iter().map(|o| o.ise).sum::<f64>();
    }
    println!(
        "{:?} {case} B={b} N={n} threads={threads}: best {:.1} M robot-steps/s (check {sum:e})",
        path,
        (b * n) as f64 / best / 1e6
    );
}
