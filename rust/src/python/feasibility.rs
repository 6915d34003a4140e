//! [`crate::feasibility`]: the peaks as plain tuples; `wmr_fast.feasibility` types them.

use super::reference::PyReference;
use super::robot::PyRobot;
use crate::feasibility::Feasibility;
use pyo3::prelude::*;

/// One limit: `(name, ratio, time, need, limit)`.
type Row = (&'static str, f64, f64, f64, f64);

/// Per limit a [`Row`], in the order of [`Feasibility::NAMES`].
#[pyfunction]
fn feasibility(reference: &PyReference, robot: &PyRobot) -> PyResult<Vec<Row>> {
    let f = crate::feasibility::feasibility(&reference.inner, &robot.inner)?;
    Ok(Feasibility::NAMES
        .iter()
        .zip(f.peaks())
        .map(|(&n, p)| (n, p.ratio, p.time, p.need, p.limit))
        .collect())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(feasibility, m)?)?;
    Ok(())
}
