//! Thread pools: a call runs on the threads it asks for, in a pool built once per size.

use crate::error::{invalid, Result};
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
