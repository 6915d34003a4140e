//! The dispatcher on top: checks a batch once, picks the threads, and runs every rollout in the
//! one kernel ([`crate::kernel`]) on the best instruction set this CPU has.

use crate::error::{invalid, Result, WmrError};
use crate::kernel::{self, Path};
use crate::reference::Reference;
use crate::rollout::{record_bytes, Batch, Config, Outcome, Simulation};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// Most threads a call may ask for: each size asked for starts a pool of that many OS threads,
/// kept for the life of the process.
pub const MAX_THREADS: usize = 1024;

/// A thread pool of `n` threads, built once per size and kept.
fn pool(n: usize) -> Result<Arc<rayon::ThreadPool>> {
    static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();
    let mut pools = POOLS
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|p| p.into_inner());
    if let Some(p) = pools.get(&n) {
        return Ok(p.clone());
    }
    let p = Arc::new(
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| invalid("threads", format!("cannot start {n} threads: {e}")))?,
    );
    pools.insert(n, p.clone());
    Ok(p)
}

/// Runs `f` on `threads` threads (`None`: rayon's global pool, every core). `f` gets whether it
/// may go parallel; with one thread it runs inline, with no pool at all.
pub fn with_threads<R: Send>(
    threads: Option<usize>,
    f: impl FnOnce(bool) -> R + Send,
) -> Result<R> {
    match threads {
        Some(0) => Err(invalid("threads", "must be >= 1, got 0")),
        Some(n) if n > MAX_THREADS => Err(invalid(
            "threads",
            format!("must be <= {MAX_THREADS}, got {n}"),
        )),
        Some(1) => Ok(f(false)),
        Some(n) => Ok(pool(n)?.install(|| f(true))),
        None => Ok(f(rayon::current_num_threads() > 1)),
    }
}

/// Checks a batch and its configuration once; returns the number of rollouts.
pub fn validate(
    reference: &Reference,
    cfg: &Config,
    batch: &Batch<'_>,
    record: bool,
    record_limit: u128,
) -> Result<usize> {
    reference.validate()?;
    cfg.validate()?;
    let b = batch.validate(reference.steps())?;
    if record {
        let bytes = record_bytes(b, reference.steps());
        if bytes > record_limit {
            return Err(WmrError::TooLarge {
                name: "record",
                bytes,
                limit: record_limit,
            });
        }
    }
    Ok(b)
}

/// Rollouts `start..start + out.len()` of a validated batch, written into `out` (and `record`,
/// laid out for exactly those rollouts). Parallel over rollouts when `parallel`.
pub fn run_range(
    reference: &Reference,
    cfg: &Config,
    batch: &Batch<'_>,
    start: usize,
    out: &mut [Outcome],
    record: Option<(&mut [f64], &mut [f64])>,
    parallel: bool,
) {
    kernel::run_range(
        Path::detect(),
        reference,
        cfg,
        batch,
        start,
        out,
        record,
        parallel,
    )
}

/// A whole batch in one call.
pub fn simulate(
    reference: &Reference,
    cfg: &Config,
    batch: &Batch<'_>,
    record: bool,
    threads: Option<usize>,
) -> Result<Simulation> {
    let b = validate(reference, cfg, batch, record, u128::MAX)?;
    let n = reference.steps();
    let mut outcomes = vec![Outcome::default(); b];
    let mut poses = record.then(|| vec![0.0; b * 3 * (n + 1)]);
    let mut inputs = record.then(|| vec![0.0; b * 2 * n]);
    with_threads(threads, |par| {
        let rec = poses.as_deref_mut().zip(inputs.as_deref_mut());
        run_range(reference, cfg, batch, 0, &mut outcomes, rec, par)
    })?;
    Ok(Simulation {
        outcomes,
        poses,
        inputs,
    })
}
