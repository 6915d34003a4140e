//! The dispatcher on top: checks a batch once, picks the threads ([`crate::threads`]), and runs
//! every rollout in the one kernel ([`crate::kernel`]) on the best instruction set this CPU has.

use crate::error::{Result, WmrError};
use crate::kernel::{self, Path};
use crate::reference::Reference;
use crate::rollout::{record_bytes, Batch, Config, Outcome, Simulation};
use crate::threads::with_threads;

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
    // A stepwise law's gains exist (its Riccati equations are solvable) for this reference.
    crate::analysis::step_gains(&cfg.law, reference)?;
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
