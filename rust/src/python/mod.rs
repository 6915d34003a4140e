//! The pyo3 module `wmr_fast._core`: the only place on the Rust side that knows Python exists.
//! It checks shapes, converts arrays once, releases the GIL around the kernels and turns
//! [`WmrError`] into Python exceptions in one place.

mod analysis;
mod convert;
mod feasibility;
mod record;
mod reference;
mod robot;
mod scenario;
mod simulate;

use crate::error::WmrError;
use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(
    _core,
    InputError,
    PyValueError,
    "An argument is out of its domain; the message names it."
);
create_exception!(
    _core,
    ReferenceStopError,
    InputError,
    "A reference stops and gives no heading there."
);
create_exception!(
    _core,
    TooLargeError,
    InputError,
    "A request would need more memory than allowed."
);

impl From<WmrError> for PyErr {
    fn from(e: WmrError) -> PyErr {
        let msg = e.to_string();
        match e {
            WmrError::Invalid { .. } => InputError::new_err(msg),
            WmrError::StopWithoutHeading { .. } => ReferenceStopError::new_err(msg),
            WmrError::TooLarge { .. } => TooLargeError::new_err(msg),
        }
    }
}

/// A contiguous float64 1-D view; the Python layer normalises dtypes and layout beforehand.
pub(crate) fn slice1<'a>(name: &str, a: &'a PyReadonlyArray1<'_, f64>) -> PyResult<&'a [f64]> {
    a.as_slice()
        .map_err(|_| InputError::new_err(format!("{name}: must be C-contiguous")))
}

/// A contiguous float64 `(rows, cols)` view as its flat slice, with the column count checked.
pub(crate) fn slice2<'a>(
    name: &str,
    a: &'a PyReadonlyArray2<'_, f64>,
    cols: usize,
) -> PyResult<&'a [f64]> {
    let shape = a.shape();
    if shape[1] != cols {
        return Err(InputError::new_err(format!(
            "{name}: expected shape (n, {cols}), got ({}, {})",
            shape[0], shape[1]
        )));
    }
    // `as_slice` also takes a Fortran-ordered array, whose flat order is not row-major.
    if !a.is_c_contiguous() {
        return Err(InputError::new_err(format!("{name}: must be C-contiguous")));
    }
    a.as_slice()
        .map_err(|_| InputError::new_err(format!("{name}: must be C-contiguous")))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("ReferenceStopError", py.get_type::<ReferenceStopError>())?;
    m.add("TooLargeError", py.get_type::<TooLargeError>())?;
    reference::register(m)?;
    robot::register(m)?;
    simulate::register(m)?;
    record::register(m)?;
    scenario::register(m)?;
    analysis::register(m)?;
    feasibility::register(m)?;
    Ok(())
}
