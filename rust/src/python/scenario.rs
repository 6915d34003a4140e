//! `initial_poses`: the counter-based scenarios of a map, drawn in Rust.

use super::reference::PyReference;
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

/// The plants of `samples` scenarios drawn from the spreads (SPEC §9), scenario `s` from
/// `(seed, s)` alone: `(samples, 4)` rows `[delay_steps, wheel_base_scale, wheel_scale_right,
/// wheel_scale_left]`.
#[pyfunction]
#[pyo3(signature = (*, delay_steps, wheel_base_scale, wheel_scale, seed, samples))]
fn plant_scenarios<'py>(
    py: Python<'py>,
    delay_steps: (usize, usize),
    wheel_base_scale: (f64, f64),
    wheel_scale: (f64, f64),
    seed: u64,
    samples: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let spread = scenario::PlantSpread {
        delay_steps,
        wheel_base_scale,
        wheel_scale,
    };
    let plants = scenario::plant_scenarios(&spread, seed, samples)?;
    let flat: Vec<f64> = plants
        .iter()
        .flat_map(|p| {
            [
                p.delay_steps as f64,
                p.wheel_base_scale,
                p.wheel_scale[0],
                p.wheel_scale[1],
            ]
        })
        .collect();
    PyArray1::from_vec(py, flat).reshape([samples, 4])
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(initial_poses, m)?)?;
    m.add_function(wrap_pyfunction!(plant_scenarios, m)?)?;
    Ok(())
}
