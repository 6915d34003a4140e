//! Python arguments read once at the boundary: floats whose overflow is a `ValueError`, the
//! driving direction, and real 1-D and 2-D arrays, each error naming its argument.

use super::InputError;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::Borrowed;

/// A float argument. Like `f64`, but an int beyond float64's range is a `ValueError` instead of
/// an `OverflowError` (pyo3 notes which argument it was).
#[derive(Clone, Copy)]
pub(crate) struct Real(pub f64);

impl<'py> FromPyObject<'_, 'py> for Real {
    type Error = PyErr;
    fn extract(obj: Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        obj.extract::<f64>().map(Real).map_err(|e| {
            if e.is_instance_of::<PyOverflowError>(obj.py()) {
                PyValueError::new_err(format!("out of float64's range ({e})"))
            } else {
                e
            }
        })
    }
}

/// The driving direction: an int, 1 or -1; any other int (however large) is an `InputError`.
#[derive(Clone, Copy)]
pub(crate) struct Direction(pub i64);

impl<'py> FromPyObject<'_, 'py> for Direction {
    type Error = PyErr;
    fn extract(obj: Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        obj.extract::<i64>().map(Direction).map_err(|e| {
            if e.is_instance_of::<PyOverflowError>(obj.py()) {
                InputError::new_err(format!(
                    "direction: must be 1 or -1, got {}",
                    obj.to_owned()
                ))
            } else {
                e
            }
        })
    }
}

/// `numpy.asarray(ob)` when it holds real numbers (ints or floats; not bools, strings, objects
/// or complex); the errors name the argument.
fn real_array<'py>(name: &str, ob: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let arr = ob
        .py()
        .import("numpy")?
        .call_method1("asarray", (ob,))
        .map_err(|e| PyTypeError::new_err(format!("{name}: cannot be read as an array ({e})")))?;
    let dtype = arr.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected real numbers, got dtype {dtype}"
        )));
    }
    Ok(arr)
}

/// A 1-D array of real numbers ([`real_array`]) as float64, any layout.
pub(crate) fn real_vec(name: &str, ob: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let np = ob.py().import("numpy")?;
    let arr = real_array(name, ob)?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 1 {
        return Err(InputError::new_err(format!(
            "{name}: expected a 1-D array, got shape {}",
            arr.getattr("shape")?
        )));
    }
    let arr = np.call_method1("asarray", (arr, "float64"))?;
    let arr = arr.cast_into::<PyArray1<f64>>().map_err(PyErr::from)?;
    let ro = arr.readonly();
    Ok(ro.as_array().iter().copied().collect())
}

/// A 2-D array of real numbers `(rows, cols)` as its flat row-major float64 values and `cols`.
pub(crate) fn real_rows(name: &str, ob: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, usize)> {
    let np = ob.py().import("numpy")?;
    let arr = real_array(name, ob)?;
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    if shape.len() != 2 || !(shape[1] == 2 || shape[1] == 3) {
        return Err(InputError::new_err(format!(
            "{name}: expected shape (M, 2) points or (M, 3) poses, got {:?}",
            shape
        )));
    }
    let flat = np.call_method1("ravel", (np.call_method1("asarray", (arr, "float64"))?,))?;
    Ok((real_vec(name, &flat)?, shape[1]))
}
