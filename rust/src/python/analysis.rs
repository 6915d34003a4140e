//! The linear analysis of `crate::analysis`: shape checks, GIL released around the kernels,
//! matrices returned row-major with the batch first.

// A pyfunction's keyword arguments are its parameters: every law's constants among them.
#![allow(clippy::too_many_arguments)]

use super::reference::PyReference;
use super::simulate::{gains_rows, parse_law, LawParams};
use super::{slice1, slice2, InputError};
use crate::analysis;
use crate::control::{Gains, Law};
use crate::error::{all_finite, Result};
use numpy::{
    Complex64, PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::ops::Index;

type Arr<'py, T> = Bound<'py, numpy::PyArrayDyn<T>>;

/// `v_r` and `w_r` as finite slices of one length.
fn speeds<'a>(
    v_r: &'a PyReadonlyArray1<'_, f64>,
    w_r: &'a PyReadonlyArray1<'_, f64>,
) -> PyResult<(&'a [f64], &'a [f64])> {
    let (v, w) = (slice1("v_r", v_r)?, slice1("w_r", w_r)?);
    if v.len() != w.len() {
        return Err(InputError::new_err(format!(
            "w_r: has {} entries, v_r has {}",
            w.len(),
            v.len()
        )));
    }
    all_finite("v_r", v)?;
    all_finite("w_r", w)?;
    Ok((v, w))
}

/// Gain rows `(n, 6)`, refusing a Fortran-ordered array, which `slice2` would read in memory
/// order (the numpy crate's `as_slice` accepts either contiguity).
fn gain_rows<'a>(gains: &'a PyReadonlyArray2<'_, f64>) -> PyResult<&'a [Gains]> {
    let k = slice2("gains", gains, 6)?;
    if !gains.is_c_contiguous() {
        return Err(InputError::new_err(
            "gains: must be C-contiguous (row-major), got a Fortran-ordered array",
        ));
    }
    Ok(gains_rows(k))
}

/// One gain row `k11 k12 k13 k21 k22 k23`.
fn gain_row(gains: &PyReadonlyArray1<'_, f64>) -> PyResult<Gains> {
    let k = slice1("gains", gains)?;
    let k: Gains = k.try_into().map_err(|_| {
        InputError::new_err(format!(
            "gains: expected 6 values (k11 k12 k13 k21 k22 k23), got {}",
            k.len()
        ))
    })?;
    all_finite("gains", &k)?;
    Ok(k)
}

/// A batch of `rows × cols` matrices as an array of shape `(n, rows, cols)` (nalgebra is
/// column-major, numpy row-major: the entries are copied by index).
fn stack<'py, M: Index<(usize, usize), Output = f64>>(
    py: Python<'py>,
    mats: &[M],
    rows: usize,
    cols: usize,
) -> PyResult<Arr<'py, f64>> {
    let mut flat = Vec::with_capacity(mats.len() * rows * cols);
    for m in mats {
        for i in 0..rows {
            flat.extend((0..cols).map(|j| m[(i, j)]));
        }
    }
    PyArray1::from_vec(py, flat).reshape(vec![mats.len(), rows, cols])
}

#[pyfunction]
fn linearize<'py>(
    py: Python<'py>,
    v_r: PyReadonlyArray1<'py, f64>,
    w_r: PyReadonlyArray1<'py, f64>,
) -> PyResult<(Arr<'py, f64>, Arr<'py, f64>)> {
    let (v, w) = speeds(&v_r, &w_r)?;
    let (a, b): (Vec<_>, Vec<_>) = v
        .iter()
        .zip(w)
        .map(|(&v, &w)| analysis::linearize(v, w))
        .unzip();
    Ok((stack(py, &a, 3, 3)?, stack(py, &b, 3, 2)?))
}

#[pyfunction]
fn controllability_matrix<'py>(
    py: Python<'py>,
    v_r: PyReadonlyArray1<'py, f64>,
    w_r: PyReadonlyArray1<'py, f64>,
) -> PyResult<Arr<'py, f64>> {
    let (v, w) = speeds(&v_r, &w_r)?;
    let c: Vec<_> = v
        .iter()
        .zip(w)
        .map(|(&v, &w)| analysis::controllability_matrix(v, w))
        .collect();
    stack(py, &c, 3, 6)
}

#[pyfunction]
#[pyo3(signature = (v_r, w_r, *, tol=analysis::RANK_RTOL))]
fn controllability_rank<'py>(
    py: Python<'py>,
    v_r: PyReadonlyArray1<'py, f64>,
    w_r: PyReadonlyArray1<'py, f64>,
    tol: f64,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let (v, w) = speeds(&v_r, &w_r)?;
    if !(tol.is_finite() && (0.0..1.0).contains(&tol)) {
        return Err(InputError::new_err(format!(
            "tol: must be finite and in [0, 1), got {tol}"
        )));
    }
    let ranks = py.detach(|| {
        v.iter()
            .zip(w)
            .map(|(&v, &w)| analysis::controllability_rank(v, w, tol) as i64)
            .collect()
    });
    Ok(PyArray1::from_vec(py, ranks))
}

#[pyfunction]
fn closed_loop_matrix<'py>(
    py: Python<'py>,
    gains: PyReadonlyArray2<'py, f64>,
    v_r: PyReadonlyArray1<'py, f64>,
    w_r: PyReadonlyArray1<'py, f64>,
) -> PyResult<Arr<'py, f64>> {
    let (v, w) = speeds(&v_r, &w_r)?;
    let k = gain_rows(&gains)?;
    all_finite("gains", k.as_flattened())?;
    if k.len() != v.len() {
        return Err(InputError::new_err(format!(
            "gains: has {} rows, v_r has {} entries",
            k.len(),
            v.len()
        )));
    }
    let m: Vec<_> = k
        .iter()
        .zip(v.iter().zip(w))
        .map(|(k, (&v, &w))| analysis::closed_loop(k, v, w))
        .collect();
    stack(py, &m, 3, 3)
}

/// The law, the reference and the gain row of a per-reference call.
fn setup(
    reference: &PyReference,
    gains: &PyReadonlyArray1<'_, f64>,
    law: &str,
    params: LawParams,
) -> PyResult<(std::sync::Arc<crate::Reference>, Law, Gains)> {
    Ok((
        reference.inner.clone(),
        parse_law(law, params)?,
        gain_row(gains)?,
    ))
}

fn complex_rows<'py>(py: Python<'py>, rows: &[[Complex64; 3]]) -> PyResult<Arr<'py, Complex64>> {
    let flat: Vec<Complex64> = rows.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat).reshape(vec![rows.len(), 3])
}

#[pyfunction]
#[pyo3(signature = (reference, gains, *, law="linear", zeta=Law::BOOK_ZETA, g=Law::BOOK_G, b=Law::RAMSETE_B,
    q=Law::LTV_Q, r=Law::LTV_R))]
fn frozen_poles<'py>(
    py: Python<'py>,
    reference: &PyReference,
    gains: PyReadonlyArray1<'py, f64>,
    law: &str,
    zeta: f64,
    g: f64,
    b: f64,
    q: [f64; 3],
    r: [f64; 2],
) -> PyResult<(Arr<'py, Complex64>, f64, usize)> {
    let (r, law, k) = setup(reference, &gains, law, LawParams { zeta, g, b, q, r })?;
    let f = py.detach(|| analysis::frozen_poles(&r, &law, &k))?;
    Ok((complex_rows(py, &f.poles)?, f.worst_real, f.worst_index))
}

#[pyfunction]
#[pyo3(signature = (reference, gains, *, law="linear", zeta=Law::BOOK_ZETA, g=Law::BOOK_G, b=Law::RAMSETE_B,
    q=Law::LTV_Q, r=Law::LTV_R))]
fn paper_criterion<'py>(
    py: Python<'py>,
    reference: &PyReference,
    gains: PyReadonlyArray1<'py, f64>,
    law: &str,
    zeta: f64,
    g: f64,
    b: f64,
    q: [f64; 3],
    r: [f64; 2],
) -> PyResult<Bound<'py, PyDict>> {
    let (r, law, k) = setup(reference, &gains, law, LawParams { zeta, g, b, q, r })?;
    let p = py.detach(|| analysis::paper_criterion(&r, &law, &k))?;
    let d = PyDict::new(py);
    d.set_item("holds", p.holds())?;
    d.set_item("t", PyArray1::from_vec(py, p.t))?;
    d.set_item("bound", PyArray1::from_vec(py, p.bound))?;
    d.set_item("ok", PyArray1::from_vec(py, p.ok))?;
    d.set_item("frozen_ok", PyArray1::from_vec(py, p.frozen_ok))?;
    Ok(d)
}

/// A delay in whole steps, `>= 0` (the core checks it against the reference).
fn delay(delay_steps: i64) -> PyResult<usize> {
    usize::try_from(delay_steps)
        .map_err(|_| InputError::new_err(format!("delay_steps: must be >= 0, got {delay_steps}")))
}

#[pyfunction]
#[pyo3(signature = (reference, gains, *, law="linear", zeta=Law::BOOK_ZETA, g=Law::BOOK_G, b=Law::RAMSETE_B,
    q=Law::LTV_Q, r=Law::LTV_R))]
#[allow(clippy::too_many_arguments)]
fn law_gains<'py>(
    py: Python<'py>,
    reference: &PyReference,
    gains: PyReadonlyArray1<'py, f64>,
    law: &str,
    zeta: f64,
    g: f64,
    b: f64,
    q: [f64; 3],
    r: [f64; 2],
) -> PyResult<Arr<'py, f64>> {
    let (r, law, k) = setup(reference, &gains, law, LawParams { zeta, g, b, q, r })?;
    let rows = py.detach(|| analysis::law_gains(&r, &law, &k))?;
    let m: Vec<nalgebra::Matrix2x3<f64>> = rows
        .iter()
        .map(|k| nalgebra::Matrix2x3::from_row_slice(k))
        .collect();
    stack(py, &m, 2, 3)
}

#[pyfunction]
#[pyo3(signature = (reference, gains, *, law="linear", zeta=Law::BOOK_ZETA, g=Law::BOOK_G, b=Law::RAMSETE_B,
    q=Law::LTV_Q, r=Law::LTV_R, delay_steps=0))]
fn step_jacobians<'py>(
    py: Python<'py>,
    reference: &PyReference,
    gains: PyReadonlyArray1<'py, f64>,
    law: &str,
    zeta: f64,
    g: f64,
    b: f64,
    q: [f64; 3],
    r: [f64; 2],
    delay_steps: i64,
) -> PyResult<Arr<'py, f64>> {
    let (r, law, k) = setup(reference, &gains, law, LawParams { zeta, g, b, q, r })?;
    let d = delay(delay_steps)?;
    let j = py.detach(|| {
        (0..r.steps())
            .map(|i| analysis::delayed_step_jacobian(&r, &law, &k, i, d))
            .collect::<Result<Vec<_>>>()
    })?;
    let n = analysis::augmented_dim(d);
    stack(py, &j, n, n)
}

#[pyfunction]
#[pyo3(signature = (reference, gains, *, law="linear", zeta=Law::BOOK_ZETA, g=Law::BOOK_G, b=Law::RAMSETE_B,
    q=Law::LTV_Q, r=Law::LTV_R, delay_steps=0))]
fn sampled_spectral_radius(
    py: Python<'_>,
    reference: &PyReference,
    gains: PyReadonlyArray1<'_, f64>,
    law: &str,
    zeta: f64,
    g: f64,
    b: f64,
    q: [f64; 3],
    r: [f64; 2],
    delay_steps: i64,
) -> PyResult<f64> {
    let (r, law, k) = setup(reference, &gains, law, LawParams { zeta, g, b, q, r })?;
    let d = delay(delay_steps)?;
    Ok(py.detach(|| analysis::sampled_spectral_radius(&r, &law, &k, d))?)
}

#[pyfunction]
#[pyo3(signature = (reference, gains, *, law="linear", zeta=Law::BOOK_ZETA, g=Law::BOOK_G, b=Law::RAMSETE_B,
    q=Law::LTV_Q, r=Law::LTV_R, steps=analysis::FLOQUET_STEPS))]
fn floquet_multipliers<'py>(
    py: Python<'py>,
    reference: &PyReference,
    gains: PyReadonlyArray1<'py, f64>,
    law: &str,
    zeta: f64,
    g: f64,
    b: f64,
    q: [f64; 3],
    r: [f64; 2],
    steps: usize,
) -> PyResult<Bound<'py, PyArray1<Complex64>>> {
    let (r, law, k) = setup(reference, &gains, law, LawParams { zeta, g, b, q, r })?;
    let z = py.detach(|| analysis::floquet_multipliers(&r, &law, &k, steps))?;
    Ok(PyArray1::from_vec(py, z.to_vec()))
}

#[pyfunction]
#[pyo3(signature = (reference, gains, *, law="linear", zeta=Law::BOOK_ZETA, g=Law::BOOK_G, b=Law::RAMSETE_B,
    q=Law::LTV_Q, r=Law::LTV_R, threads=None, delay_steps=0))]
#[allow(clippy::too_many_arguments)]
fn linear_map<'py>(
    py: Python<'py>,
    reference: &PyReference,
    gains: PyReadonlyArray2<'py, f64>,
    law: &str,
    zeta: f64,
    g: f64,
    b: f64,
    q: [f64; 3],
    r: [f64; 2],
    threads: Option<i64>,
    delay_steps: i64,
) -> PyResult<Bound<'py, PyDict>> {
    let law = parse_law(law, LawParams { zeta, g, b, q, r })?;
    let r = reference.inner.clone();
    let d = delay(delay_steps)?;
    let threads = match threads {
        Some(n) if n < 1 => {
            return Err(InputError::new_err(format!(
                "threads: must be >= 1, got {n}"
            )))
        }
        n => n.map(|n| n as usize),
    };
    let k = gain_rows(&gains)?;
    let cells = py.detach(|| analysis::linear_map(&r, &law, k, d, threads))?;
    let d = PyDict::new(py);
    let col =
        |f: fn(&analysis::MapCell) -> f64| PyArray1::from_vec(py, cells.iter().map(f).collect());
    d.set_item("frozen_max_real", col(|c| c.frozen_max_real))?;
    d.set_item(
        "sampled_spectral_radius",
        col(|c| c.sampled_spectral_radius),
    )?;
    d.set_item(
        "paper_ok",
        PyArray1::from_vec(py, cells.iter().map(|c| c.paper_ok).collect()),
    )?;
    d.set_item("floquet_radius", col(|c| c.floquet_radius))?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("FLOQUET_STEPS", analysis::FLOQUET_STEPS)?;
    m.add("RANK_TOL", analysis::RANK_RTOL)?;
    m.add_function(wrap_pyfunction!(linearize, m)?)?;
    m.add_function(wrap_pyfunction!(controllability_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(controllability_rank, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(frozen_poles, m)?)?;
    m.add_function(wrap_pyfunction!(paper_criterion, m)?)?;
    m.add_function(wrap_pyfunction!(law_gains, m)?)?;
    m.add_function(wrap_pyfunction!(step_jacobians, m)?)?;
    m.add_function(wrap_pyfunction!(sampled_spectral_radius, m)?)?;
    m.add_function(wrap_pyfunction!(floquet_multipliers, m)?)?;
    m.add_function(wrap_pyfunction!(linear_map, m)?)?;
    Ok(())
}
