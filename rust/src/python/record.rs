//! The arrays of `simulate(record=True)`: memory mapped straight from the OS (anonymous `mmap`)
//! and handed to NumPy with an owner that unmaps it. Its pages arrive zeroed on the lanes' first
//! writes. On this project's VM those first writes were what a record cost most: through
//! `calloc` (a `Vec`, or NumPy's allocator) they took about twice as long as on fresh mapped
//! pages, and NumPy's huge-page advice, faster at 164 MB, took 2–4× longer again past a
//! gigabyte (`benches/README.md`).

use pyo3::prelude::*;

/// Zeroed `f64`s, mapped from the OS; unmapped when the array on them is freed.
#[cfg(unix)]
#[pyclass(frozen, name = "_RecordMemory", module = "wmr_fast._core")]
pub(super) struct Zeroed {
    ptr: std::ptr::NonNull<f64>,
    len: usize,
    bytes: usize,
}

// SAFETY: the mapping is plain memory that only this object owns; the lanes write it through
// the one `&mut` slice of `slice_mut` before NumPy sees it.
#[cfg(unix)]
unsafe impl Send for Zeroed {}
// SAFETY: as above; shared, it is only read (by NumPy, through the array).
#[cfg(unix)]
unsafe impl Sync for Zeroed {}

#[cfg(unix)]
impl Zeroed {
    pub(super) fn new(len: usize) -> PyResult<Self> {
        let no_memory =
            || pyo3::exceptions::PyMemoryError::new_err(format!("record: {len} doubles"));
        // At least a page: an empty record (N = 0) maps nothing otherwise.
        let bytes = len.checked_mul(8).ok_or_else(no_memory)?.max(1);
        // SAFETY: a fresh private anonymous mapping; no existing memory is touched.
        let p = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                bytes,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
                -1,
                0,
            )
        };
        if p == libc::MAP_FAILED {
            return Err(no_memory());
        }
        let ptr = std::ptr::NonNull::new(p.cast()).ok_or_else(no_memory)?;
        Ok(Self { ptr, len, bytes })
    }

    pub(super) fn slice_mut(&mut self) -> &mut [f64] {
        // SAFETY: the mapping holds `len` doubles, zeroed by the OS, owned by `self`.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.as_ptr(), self.len) }
    }

    /// The memory as a C-ordered array of shape `dims` (`len` elements), which owns it.
    pub(super) fn into_array(
        self,
        py: Python<'_>,
        dims: [usize; 3],
    ) -> PyResult<Bound<'_, numpy::PyArray3<f64>>> {
        debug_assert_eq!(dims.iter().product::<usize>(), self.len);
        // SAFETY: `ptr` holds `len` doubles, valid for as long as their owner, the array's base.
        let view = unsafe { numpy::ndarray::ArrayView3::from_shape_ptr(dims, self.ptr.as_ptr()) };
        let owner = Bound::new(py, self)?.into_any();
        // SAFETY: `owner` keeps the memory mapped for the array's lifetime.
        Ok(unsafe { numpy::PyArray3::borrow_from_array(&view, owner) })
    }
}

#[cfg(unix)]
impl Drop for Zeroed {
    fn drop(&mut self) {
        // SAFETY: the mapping of `new`, unmapped once; no array is left on it.
        unsafe { libc::munmap(self.ptr.as_ptr().cast(), self.bytes) };
    }
}

/// Elsewhere: a zeroed `Vec`, which NumPy takes over.
#[cfg(not(unix))]
pub(super) struct Zeroed(Vec<f64>);

#[cfg(not(unix))]
impl Zeroed {
    pub(super) fn new(len: usize) -> PyResult<Self> {
        Ok(Self(vec![0.0; len]))
    }

    pub(super) fn slice_mut(&mut self) -> &mut [f64] {
        &mut self.0
    }

    pub(super) fn into_array(
        self,
        py: Python<'_>,
        dims: [usize; 3],
    ) -> PyResult<Bound<'_, numpy::PyArray3<f64>>> {
        use numpy::PyArrayMethods;
        numpy::PyArray1::from_vec(py, self.0).reshape(dims)
    }
}
