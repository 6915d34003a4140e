//! The arrays of `simulate(record=True)`: `poses (B, N+1, 3)` and `inputs (B, N, 2)` in one
//! buffer of [`crate::pool`], owned by a small object that is both arrays' base. When the last
//! array on it dies, the owner gives the buffer back to the pool, so that the next record of a
//! similar size is written into memory that is already mapped (no page faults: on this
//! project's VM those cost more than the rollouts, `benches/README.md`).
//!
//! A buffer from the pool holds an older record: the lanes write every element of a record
//! (after a divergence, NaN), which `tests/test_record_memory.py` checks against fresh runs.

use crate::pool::{self, Pages};
use numpy::ndarray::ArrayView3;
use numpy::PyArray3;
use pyo3::exceptions::PyMemoryError;
use pyo3::prelude::*;

/// One record's memory: the poses' `B·(N+1)·3` doubles, then (from a multiple of 8 doubles) the
/// inputs' `B·N·2`.
#[pyclass(frozen, name = "_RecordMemory", module = "wmr_fast._core")]
pub(super) struct RecordMemory {
    /// `None` only once dropped.
    pages: Option<Pages>,
    b: usize,
    n: usize,
    /// Where the inputs start, in doubles.
    at: usize,
}

impl RecordMemory {
    /// Memory for a record of `b` rollouts of `n` steps, from the pool or fresh.
    pub(super) fn new(b: usize, n: usize) -> PyResult<Self> {
        let no_memory = || PyMemoryError::new_err(format!("record: {b} rollouts of {n} steps"));
        // The inputs start after the poses, at a multiple of 8 doubles.
        let at = (n.checked_add(1))
            .and_then(|rows| {
                b.checked_mul(rows)?
                    .checked_mul(3)?
                    .checked_next_multiple_of(8)
            })
            .ok_or_else(no_memory)?;
        let len = (b.checked_mul(n))
            .and_then(|bn| at.checked_add(bn.checked_mul(2)?))
            .ok_or_else(no_memory)?;
        let pages = pool::take(len).ok_or_else(no_memory)?;
        Ok(Self {
            pages: Some(pages),
            b,
            n,
            at,
        })
    }

    /// The poses' and the inputs' elements, for the lanes to write (all of them).
    pub(super) fn slices_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        let (at, inputs) = (self.at, 2 * self.b * self.n);
        let all = (self.pages.as_mut()).map_or_else(Default::default, Pages::as_mut_slice);
        let (poses, rest) = all.split_at_mut(at);
        (&mut poses[..3 * self.b * (self.n + 1)], &mut rest[..inputs])
    }

    /// The two arrays, which keep the memory alive until the last of them dies.
    pub(super) fn into_arrays(self, py: Python<'_>) -> PyResult<[Bound<'_, PyArray3<f64>>; 2]> {
        let (b, n, at) = (self.b, self.n, self.at);
        let ptr = (self.pages.as_ref().map(Pages::as_ptr))
            .ok_or_else(|| PyMemoryError::new_err("record: memory already given back"))?;
        let owner = Bound::new(py, self)?;
        // SAFETY: `ptr` holds `at + 2·b·n` doubles (`new`), the poses' `b·(n+1)·3` first and
        // the inputs' from `at`; the memory stays mapped and in place while `owner` lives (it is
        // given back to the pool only in its drop), and `owner` is the base of both arrays.
        unsafe {
            let poses = ArrayView3::from_shape_ptr([b, n + 1, 3], ptr);
            let inputs = ArrayView3::from_shape_ptr([b, n, 2], ptr.add(at));
            Ok([
                PyArray3::borrow_from_array(&poses, owner.clone().into_any()),
                PyArray3::borrow_from_array(&inputs, owner.into_any()),
            ])
        }
    }
}

impl Drop for RecordMemory {
    fn drop(&mut self) {
        if let Some(p) = self.pages.take() {
            pool::give(p);
        }
    }
}

/// Hands the memory of every record no array uses any more back to the OS; returns its bytes.
#[pyfunction]
fn release_record_memory() -> usize {
    pool::release()
}

/// `(idle bytes, limit)` of the record memory kept for reuse.
#[pyfunction]
fn record_memory() -> (usize, usize) {
    pool::usage()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(release_record_memory, m)?)?;
    m.add_function(wrap_pyfunction!(record_memory, m)?)?;
    Ok(())
}
