//! A bounded cache of large `f64` buffers, for the per-step records of `simulate(record=True)`.
//!
//! A record is large (`B·(5N + 3)` doubles: 164 MB at B = 4096, N = 1000) and written once, all
//! of it. Fresh memory from the OS arrives unmapped, and the first write to each of its 4 KB
//! pages faults; on this project's VM those faults cost more than the rollouts that fill the
//! record (`benches/README.md`). Memory a previous record used is already mapped: when its
//! owner is done with a buffer ([`Pool::give`]), the pool keeps it, and the next request of a
//! similar size ([`Pool::take`]) gets it back without a fault, as PyTorch's caching allocator or
//! jemalloc's dirty pages do.
//!
//! The pool holds only buffers nobody uses, at most [`Pool::limit`] bytes and [`MAX_IDLE`] of
//! them (the oldest go back first), and [`release`] empties it. A buffer taken from the pool
//! holds what its last user wrote: its user must write every element before reading any.
//! Buffers come from the global allocator (a large one is a fresh mapping of the system
//! allocator's, a small one heap memory).
//!
//! Idle buffers are not `madvise(MADV_FREE)`d (which would let the OS take them back under
//! memory pressure; it would need buffers mapped page by page): measured here
//! (`benches/README.md`), a write to each page of 164 MB after `MADV_FREE` took 48–69 ms
//! against 1–10 ms without it (and 178 ms on fresh pages), and at 1.6 GB 525–660 ms against
//! 57–83 ms, besides the call itself (3–28 ms at 164 MB, 34–189 ms at 1.6 GB): about as much
//! again as the record's own writes. The bound and [`release`] keep the
//! memory in check instead.
//!
//! Nor are fresh buffers asked for huge pages (`MADV_HUGEPAGE`), which would take a 512th of the
//! faults: on this VM (`defrag` = `madvise`) the first write to 1 GiB so advised took 10.5 s of
//! the kernel compacting memory, against 0.34 s for its 4 KB faults (0.13 s when huge pages were
//! free); nor prefaulted (`MAP_POPULATE`, 0.27–0.29 s on one thread before the lanes start).
//!
//! Plain Rust: the Python layer (`python/record.rs`) wraps a buffer in the owner of the arrays it
//! returns and gives it back here when the last array dies.

use std::alloc::Layout;
use std::ptr::NonNull;
use std::sync::Mutex;

/// A taken buffer may be at most this many times the size asked for (a smaller request gets
/// fresh memory rather than tie up a much larger buffer).
const MAX_OVERSIZE: usize = 2;

/// At most this many idle buffers (a cheap search, and many small records dying together do not
/// fill the pool with buffers too small for a large one).
const MAX_IDLE: usize = 16;

/// The largest pool: 4 GiB, and at most a quarter of the machine's memory (see [`Pool::limit`]).
const MAX_LIMIT: usize = 4 << 30;

/// Zeroed memory for `cap` doubles, a whole number of [`GRAIN`]s, aligned to [`ALIGN`].
pub struct Pages {
    ptr: NonNull<f64>,
    bytes: usize,
}

// SAFETY: `Pages` owns its memory alone (nothing else has its pointer), so moving it to another
// thread moves that ownership; its contents are only reached through `&mut self`.
unsafe impl Send for Pages {}
// SAFETY: through a shared reference `Pages` gives out only its address and size, never access
// to the memory.
unsafe impl Sync for Pages {}

impl Pages {
    /// Fresh memory for at least `len` doubles, zeroed; `None` when the OS refuses it or the size
    /// overflows.
    pub fn new(len: usize) -> Option<Self> {
        let bytes = len.checked_mul(8)?.max(1).checked_next_multiple_of(GRAIN)?;
        let ptr = alloc(bytes)?;
        Some(Self { ptr, bytes })
    }

    /// How many doubles it holds.
    pub fn cap(&self) -> usize {
        self.bytes / 8
    }

    /// Its size in bytes (whole grains).
    pub fn bytes(&self) -> usize {
        self.bytes
    }

    /// The address of its first double.
    pub fn as_ptr(&self) -> *const f64 {
        self.ptr.as_ptr()
    }

    /// All of it: zeros when fresh, else what its last user left there.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        // SAFETY: the memory holds `cap` doubles (every bit pattern is one), is initialised
        // (zeroed by the OS or written since), and `&mut self` makes this the only access.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.as_ptr(), self.cap()) }
    }
}

impl Drop for Pages {
    fn drop(&mut self) {
        free(self.ptr, self.bytes);
    }
}

impl std::fmt::Debug for Pages {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Pages({} bytes at {:p})", self.bytes, self.ptr)
    }
}

/// Idle buffers, oldest first, and the bound on their total size.
#[derive(Debug)]
pub struct Pool {
    idle: Vec<Pages>,
    limit: usize,
}

impl Pool {
    /// An empty pool holding at most `limit` bytes.
    pub const fn new(limit: usize) -> Self {
        Self {
            idle: Vec::new(),
            limit,
        }
    }

    /// The bound on the idle bytes.
    pub fn limit(&self) -> usize {
        self.limit
    }

    /// The bytes held idle now (at most [`MAX_IDLE`] buffers to add up).
    pub fn idle_bytes(&self) -> usize {
        self.idle.iter().map(Pages::bytes).sum()
    }

    /// A buffer for at least `len` doubles: the smallest idle one that fits and is at most
    /// [`MAX_OVERSIZE`] times that, else fresh memory (after handing back to the OS the oldest
    /// idle buffers, so that the idle ones and the new one together stay within the limit).
    /// Whatever is returned: the buffer and the ones to free (drop them outside any lock).
    pub fn take(&mut self, len: usize) -> (Option<Pages>, Vec<Pages>) {
        let fits = |p: &Pages| p.cap() >= len && p.cap() / MAX_OVERSIZE <= len;
        let best = (self.idle.iter().enumerate())
            .filter(|(_, p)| fits(p))
            .min_by_key(|(_, p)| p.cap())
            .map(|(i, _)| i);
        if let Some(i) = best {
            return (Some(self.idle.remove(i)), vec![]);
        }
        let want = len.saturating_mul(8);
        let mut freed = vec![];
        while !self.idle.is_empty() && self.idle_bytes().saturating_add(want) > self.limit {
            freed.push(self.idle.remove(0));
        }
        (None, freed)
    }

    /// Keeps `p` for a later [`Pool::take`], newest last; returns the buffers that no longer fit
    /// within the limit or [`MAX_IDLE`] (`p` itself when it alone is larger than the limit), to
    /// be freed by the caller.
    pub fn give(&mut self, p: Pages) -> Vec<Pages> {
        if p.bytes > self.limit {
            return vec![p];
        }
        self.idle.push(p);
        let mut freed = vec![];
        while self.idle_bytes() > self.limit || self.idle.len() > MAX_IDLE {
            freed.push(self.idle.remove(0));
        }
        freed
    }

    /// Every idle buffer, to be freed by the caller.
    pub fn drain(&mut self) -> Vec<Pages> {
        std::mem::take(&mut self.idle)
    }
}

/// The process's pool of record buffers; its limit is set on first use ([`default_limit`]).
static RECORDS: Mutex<Option<Pool>> = Mutex::new(None);

/// Runs `f` on the process's pool (a panic elsewhere while it was held leaves it usable: its
/// state is consistent between any two of its own statements).
fn with_pool<T>(f: impl FnOnce(&mut Pool) -> T) -> T {
    let mut guard = RECORDS.lock().unwrap_or_else(|e| e.into_inner());
    f(guard.get_or_insert_with(|| Pool::new(default_limit())))
}

/// A buffer for at least `len` doubles from the process's pool, or fresh; `None` when the OS has
/// no memory for it. Not zeroed when reused: write every element before reading any.
pub fn take(len: usize) -> Option<Pages> {
    let (p, freed) = with_pool(|pool| pool.take(len));
    drop(freed);
    p.or_else(|| Pages::new(len))
}

/// Gives a buffer back to the process's pool (or to the OS, past the limit).
pub fn give(p: Pages) {
    let freed = with_pool(|pool| pool.give(p));
    drop(freed);
}

/// Hands every idle buffer of the process's pool back to the OS; returns their bytes.
pub fn release() -> usize {
    let freed = with_pool(|pool| pool.drain());
    freed.iter().map(Pages::bytes).sum()
}

/// The process pool's idle bytes and its limit.
pub fn usage() -> (usize, usize) {
    with_pool(|pool| (pool.idle_bytes(), pool.limit()))
}

/// The pool's bound: [`MAX_LIMIT`] (4 GiB), and at most a quarter of the physical memory (1 GiB
/// when that is unknown). A record of B = 65536 rollouts of N = 1000 steps, 2.6 GB, fits on a
/// machine of 12 GB or more; the memory held is what the process had just used, and past the
/// bound a large request frees idle buffers before it maps its own.
pub fn default_limit() -> usize {
    physical_memory().map_or(1 << 30, |m| (m / 4).min(MAX_LIMIT))
}

/// Buffers are whole multiples of this many bytes (a page on most systems), aligned to 16 bytes:
/// the largest alignment for which the standard library's zeroed allocation is the C library's
/// `calloc`, which takes fresh pages from the OS without writing them (for a larger one it writes
/// every byte, faulting every page in on one thread before the lanes start).
const GRAIN: usize = 4096;
const ALIGN: usize = 16;

/// Zeroed memory from the global allocator: for a large buffer a fresh mapping from the OS (the
/// system allocator's calloc maps it and does not write it), for a small one heap memory, so
/// that many small records alive at once do not each take a mapping of the process's limited
/// count.
fn alloc(bytes: usize) -> Option<NonNull<f64>> {
    let layout = Layout::from_size_align(bytes, ALIGN).ok()?;
    // SAFETY: `layout` has a non-zero size (at least `GRAIN`).
    NonNull::new(unsafe { std::alloc::alloc_zeroed(layout) }.cast())
}

fn free(ptr: NonNull<f64>, bytes: usize) {
    if let Ok(layout) = Layout::from_size_align(bytes, ALIGN) {
        // SAFETY: allocated by `alloc` with this layout (`Pages` keeps its size), freed once.
        unsafe { std::alloc::dealloc(ptr.as_ptr().cast(), layout) };
    }
}

/// The machine's physical memory in bytes.
#[cfg(unix)]
fn physical_memory() -> Option<usize> {
    // SAFETY: `sysconf` only reads constants of the system.
    let (pages, size) = unsafe {
        (
            libc::sysconf(libc::_SC_PHYS_PAGES),
            libc::sysconf(libc::_SC_PAGESIZE),
        )
    };
    usize::try_from(pages)
        .ok()?
        .checked_mul(usize::try_from(size).ok()?)
}

#[cfg(not(unix))]
fn physical_memory() -> Option<usize> {
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAGE_DOUBLES: usize = GRAIN / 8;

    #[test]
    fn fresh_pages_are_zeroed_whole_pages() {
        let mut p = Pages::new(1000).unwrap();
        assert!(p.cap() >= 1000);
        assert_eq!(p.bytes() % GRAIN, 0);
        assert_eq!(p.as_ptr() as usize % ALIGN, 0);
        assert!(p.as_mut_slice().iter().all(|&x| x == 0.0));
        assert!(Pages::new(usize::MAX).is_none());
        assert!(Pages::new(0).is_some_and(|p| p.bytes() == GRAIN));
    }

    #[test]
    fn a_buffer_given_back_is_taken_again_with_its_contents() {
        let mut pool = Pool::new(1 << 20);
        let mut p = Pages::new(3 * PAGE_DOUBLES).unwrap();
        p.as_mut_slice().fill(7.0);
        let addr = p.as_ptr();
        assert!(pool.give(p).is_empty());
        assert_eq!(pool.idle_bytes(), 3 * PAGE_DOUBLES * 8);
        // Too large for a request of less than half its size: fresh memory instead.
        let (none, freed) = pool.take(PAGE_DOUBLES);
        assert!(none.is_none() && freed.is_empty());
        let (got, _) = pool.take(2 * PAGE_DOUBLES);
        let mut got = got.unwrap();
        assert_eq!(got.as_ptr(), addr);
        assert!(got.as_mut_slice().iter().all(|&x| x == 7.0));
        assert_eq!(pool.idle_bytes(), 0);
    }

    #[test]
    fn the_smallest_buffer_that_fits_is_taken() {
        let mut pool = Pool::new(1 << 20);
        let sizes = [8, 4, 5, 16].map(|k| k * PAGE_DOUBLES);
        for s in sizes {
            assert!(pool.give(Pages::new(s).unwrap()).is_empty());
        }
        let (got, _) = pool.take(4 * PAGE_DOUBLES + 1);
        assert_eq!(got.unwrap().cap(), 5 * PAGE_DOUBLES);
        let (got, _) = pool.take(4 * PAGE_DOUBLES);
        assert_eq!(got.unwrap().cap(), 4 * PAGE_DOUBLES);
        assert_eq!(pool.idle_bytes(), 24 * PAGE_DOUBLES * 8);
    }

    #[test]
    fn the_pool_stays_within_its_limit_oldest_out_first() {
        let limit = 10 * PAGE_DOUBLES * 8;
        let mut pool = Pool::new(limit);
        // Larger than the limit alone: straight back.
        let big = Pages::new(11 * PAGE_DOUBLES).unwrap();
        assert_eq!(pool.give(big).len(), 1);
        assert_eq!(pool.idle_bytes(), 0);
        for k in [4, 3, 2] {
            assert!(pool.give(Pages::new(k * PAGE_DOUBLES).unwrap()).is_empty());
        }
        // 4 + 3 + 2 + 3 > 10: the oldest (4) goes.
        let freed = pool.give(Pages::new(3 * PAGE_DOUBLES).unwrap());
        assert_eq!(
            freed.iter().map(Pages::cap).collect::<Vec<_>>(),
            [4 * PAGE_DOUBLES]
        );
        assert_eq!(pool.idle_bytes(), 8 * PAGE_DOUBLES * 8);
        // A request that nothing fits frees the oldest until it fits beside the rest.
        let (none, freed) = pool.take(7 * PAGE_DOUBLES);
        assert!(none.is_none());
        assert_eq!(freed.len(), 2);
        assert_eq!(pool.idle_bytes(), 3 * PAGE_DOUBLES * 8);
        assert!(pool.idle_bytes() <= limit);
        let drained = pool.drain();
        assert_eq!(drained.len(), 1);
        assert_eq!(pool.idle_bytes(), 0);
    }

    #[test]
    fn the_pool_keeps_at_most_max_idle_buffers() {
        let mut pool = Pool::new(1 << 30);
        let freed: usize = (0..MAX_IDLE + 3)
            .map(|_| pool.give(Pages::new(PAGE_DOUBLES).unwrap()).len())
            .sum();
        assert_eq!(freed, 3);
        assert_eq!(pool.idle_bytes(), MAX_IDLE * GRAIN);
    }

    #[test]
    fn the_default_limit_is_at_most_four_gib() {
        let l = default_limit();
        assert!(l > 0 && l <= MAX_LIMIT);
    }
}
