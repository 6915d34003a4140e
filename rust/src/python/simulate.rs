//! `simulate` (a batch of closed-loop rollouts) and `grid_stats` (a map's tile, reduced per cell),
//! with the GIL released, in blocks so that Ctrl-C is seen between them.

use super::record::RecordMemory;
use super::reference::PyReference;
use super::robot::PyRobot;
use super::{slice2, InputError};
use crate::control::{Gains, Law};
use crate::engine;
use crate::robot::Robot;
use crate::rollout::{Batch, Config, Criteria, Noise, Outcome, Plant};
use crate::stats::{grid_stats as grid_stats_core, CellStats};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Robot-steps per block between two looks at pending signals (about 0.1–1 s of work).
const BLOCK_STEPS: usize = 1 << 24;

/// The constants of every law, as the keyword arguments give them.
pub(crate) struct LawParams {
    pub zeta: f64,
    pub g: f64,
    pub b: f64,
    pub q: [f64; 3],
    pub r: [f64; 2],
}

pub(crate) fn parse_law(law: &str, p: LawParams) -> PyResult<Law> {
    let LawParams { zeta, g, b, q, r } = p;
    match law {
        "linear" => Ok(Law::Linear),
        "scheduled" => Ok(Law::Scheduled { zeta, g }),
        "nonlinear" => Ok(Law::Nonlinear { g }),
        "ramsete" => Ok(Law::Ramsete { b, zeta }),
        "ltv" => Ok(Law::Ltv { q, r }),
        "lqr" => Ok(Law::Lqr { q, r }),
        other => Err(InputError::new_err(format!(
            "law: unknown law {other:?}; expected 'linear', 'scheduled', 'nonlinear', 'ramsete', \
             'ltv' or 'lqr'"
        ))),
    }
}

/// The plants of a `(P, 4)` array `[delay_steps, wheel_base_scale, wheel_scale_right,
/// wheel_scale_left]` (none: the nominal plant).
fn plant_rows(plant: Option<&PyReadonlyArray2<'_, f64>>) -> PyResult<Vec<Plant>> {
    let Some(a) = plant else {
        return Ok(vec![]);
    };
    let flat = slice2("plant", a, 4)?;
    if flat.is_empty() {
        return Err(InputError::new_err("plant: has no rows"));
    }
    Ok(flat
        .as_chunks::<4>()
        .0
        .iter()
        .map(|row| Plant::from_row(*row))
        .collect::<Result<_, _>>()?)
}

/// Rows of 6 gains from a flat slice (shape checked by the caller).
pub(crate) fn gains_rows(flat: &[f64]) -> &[Gains] {
    let (rows, rest) = flat.as_chunks::<6>();
    debug_assert!(rest.is_empty());
    rows
}

pub(crate) fn pose_rows(flat: &[f64]) -> &[[f64; 3]] {
    let (rows, rest) = flat.as_chunks::<3>();
    debug_assert!(rest.is_empty());
    rows
}

/// The configuration from `simulate`'s and `grid_stats`' keyword arguments.
fn config(
    robot: Option<&PyRobot>,
    law: Law,
    (position_tol, heading_tol, window, divergence_bound): (f64, f64, f64, f64),
    (pose_std, slip_std, lag_tau): ((f64, f64, f64), f64, f64),
    seed: u64,
) -> Config {
    Config {
        robot: robot.map_or_else(Robot::unlimited, |r| r.inner),
        law,
        criteria: Criteria {
            position_tol,
            heading_tol,
            window,
            divergence_bound,
        },
        noise: Noise {
            pose_std: pose_std.into(),
            slip_std,
            lag_tau,
        },
        seed,
    }
}

#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (
    reference, gains, initial_poses, *, robot=None, law="linear", zeta=Law::BOOK_ZETA, g=Law::BOOK_G, b=Law::RAMSETE_B,
    q=Law::LTV_Q, r=Law::LTV_R,
    record=false, threads=None, grid=false, position_tol=0.02, heading_tol=0.05, window=1.0,
    divergence_bound=10.0, pose_std=(0.0, 0.0, 0.0), slip_std=0.0, lag_tau=0.0, seed=0,
    record_limit=None, plant=None, first_sample=0,
))]
pub fn simulate<'py>(
    py: Python<'py>,
    reference: &PyReference,
    gains: PyReadonlyArray2<'py, f64>,
    initial_poses: PyReadonlyArray2<'py, f64>,
    robot: Option<&PyRobot>,
    law: &str,
    zeta: f64,
    g: f64,
    b: f64,
    q: [f64; 3],
    r: [f64; 2],
    record: bool,
    threads: Option<usize>,
    grid: bool,
    position_tol: f64,
    heading_tol: f64,
    window: f64,
    divergence_bound: f64,
    pose_std: (f64, f64, f64),
    slip_std: f64,
    lag_tau: f64,
    seed: u64,
    record_limit: Option<u128>,
    plant: Option<PyReadonlyArray2<'py, f64>>,
    first_sample: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let reference = reference.inner.clone();
    let cfg = config(
        robot,
        parse_law(law, LawParams { zeta, g, b, q, r })?,
        (position_tol, heading_tol, window, divergence_bound),
        (pose_std, slip_std, lag_tau),
        seed,
    );
    let gains = gains_rows(slice2("gains", &gains, 6)?);
    let poses = pose_rows(slice2("initial_poses", &initial_poses, 3)?);
    let plants = plant_rows(plant.as_ref())?;
    if grid && first_sample != 0 {
        return Err(InputError::new_err(format!(
            "first_sample: a grid's scenario s is always sample s, got first_sample={first_sample}"
        )));
    }
    let batch = if grid {
        Batch::grid(gains, poses)
    } else {
        Batch::broadcast(gains, poses).with_first_sample(first_sample)
    }
    .with_plants(&plants);
    let b = engine::validate(
        &reference,
        &cfg,
        &batch,
        record,
        record_limit.unwrap_or(u128::MAX),
    )?;
    if threads == Some(0) {
        return Err(InputError::new_err("threads: must be >= 1, got 0"));
    }
    let n = reference.steps();
    let mut outcomes = vec![Outcome::default(); b];
    // The record goes into memory the returned arrays will own, reused from an earlier record
    // when one of a similar size has died (see `record`); the lanes write all of it.
    let mut rec_memory = record.then(|| RecordMemory::new(b, n)).transpose()?;
    let (rec_poses, rec_inputs) = match rec_memory.as_mut() {
        Some(m) => m.slices_mut(),
        None => (Default::default(), Default::default()),
    };
    let block = (BLOCK_STEPS / n).max(1);
    let mut start = 0;
    while start < b {
        let end = (start + block).min(b);
        let out = &mut outcomes[start..end];
        let rec = record.then(|| {
            (
                &mut rec_poses[start * 3 * (n + 1)..end * 3 * (n + 1)],
                &mut rec_inputs[start * 2 * n..end * 2 * n],
            )
        });
        let (reference, cfg, batch) = (&*reference, &cfg, &batch);
        py.detach(|| {
            crate::threads::with_threads(threads, |par| {
                engine::run_range(reference, cfg, batch, start, out, rec, par)
            })
        })?;
        py.check_signals()?;
        start = end;
    }

    let d = PyDict::new(py);
    let col = |f: fn(&Outcome) -> f64| PyArray1::from_vec(py, outcomes.iter().map(f).collect());
    d.set_item("ise", col(|o| o.ise))?;
    d.set_item("settling_time", col(|o| o.settling_time))?;
    d.set_item("saturated_fraction", col(|o| o.saturated_fraction))?;
    let fe: Vec<f64> = outcomes.iter().flat_map(|o| o.final_error).collect();
    d.set_item("final_error", PyArray1::from_vec(py, fe).reshape([b, 3])?)?;
    let flag = |f: fn(&Outcome) -> bool| PyArray1::from_vec(py, outcomes.iter().map(f).collect());
    d.set_item("diverged", flag(|o| o.diverged))?;
    d.set_item("converged", flag(|o| o.converged))?;
    if let Some(m) = rec_memory {
        let [poses, inputs] = m.into_arrays(py)?;
        d.set_item("poses", poses)?;
        d.set_item("inputs", inputs)?;
    }
    Ok(d)
}

/// A tile of a map: every gain row against every initial pose, reduced per row (cell) in Rust.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (
    reference, gains, initial_poses, *, robot=None, law="linear", zeta=Law::BOOK_ZETA, g=Law::BOOK_G, b=Law::RAMSETE_B,
    q=Law::LTV_Q, r=Law::LTV_R,
    threads=None, position_tol=0.02, heading_tol=0.05, window=1.0, divergence_bound=10.0,
    pose_std=(0.0, 0.0, 0.0), slip_std=0.0, lag_tau=0.0, seed=0, plant=None,
))]
pub fn grid_stats<'py>(
    py: Python<'py>,
    reference: &PyReference,
    gains: PyReadonlyArray2<'py, f64>,
    initial_poses: PyReadonlyArray2<'py, f64>,
    robot: Option<&PyRobot>,
    law: &str,
    zeta: f64,
    g: f64,
    b: f64,
    q: [f64; 3],
    r: [f64; 2],
    threads: Option<usize>,
    position_tol: f64,
    heading_tol: f64,
    window: f64,
    divergence_bound: f64,
    pose_std: (f64, f64, f64),
    slip_std: f64,
    lag_tau: f64,
    seed: u64,
    plant: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let reference = reference.inner.clone();
    let cfg = config(
        robot,
        parse_law(law, LawParams { zeta, g, b, q, r })?,
        (position_tol, heading_tol, window, divergence_bound),
        (pose_std, slip_std, lag_tau),
        seed,
    );
    let gains = gains_rows(slice2("gains", &gains, 6)?);
    let poses = pose_rows(slice2("initial_poses", &initial_poses, 3)?);
    let plants = plant_rows(plant.as_ref())?;
    let batch = Batch::grid(gains, poses).with_plants(&plants);
    engine::validate(&reference, &cfg, &batch, false, 0)?;
    let block = (BLOCK_STEPS / (reference.steps() * poses.len())).max(1);
    let mut cells = Vec::with_capacity(gains.len());
    for rows in gains.chunks(block) {
        let (reference, cfg) = (&*reference, &cfg);
        let plants = &plants[..];
        cells.extend(py.detach(|| grid_stats_core(reference, cfg, rows, poses, plants, threads))?);
        py.check_signals()?;
    }
    let d = PyDict::new(py);
    for (i, name) in CellStats::NAMES.iter().enumerate() {
        let col: Vec<f64> = cells.iter().map(|c| c.values()[i]).collect();
        d.set_item(*name, PyArray1::from_vec(py, col))?;
    }
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(grid_stats, m)?)?;
    Ok(())
}
