//! `initial_poses`: the counter-based scenarios of a map, drawn in Rust.

use super::objects::PyReference;
use crate::scenario;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

#[pyfunction]
#[pyo3(signature = (reference, spread, seed, samples))]
fn initial_poses<'py>(
    py: Python<'py>,
    reference: &PyReference,
    spread: (f64, f64, f64),
    seed: u64,
    samples: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let poses = scenario::initial_poses(&reference.inner, spread.into(), seed, samples)?;
    PyArray1::from_vec(py, poses).reshape([samples, 3])
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(initial_poses, m)?)?;
    Ok(())
}
