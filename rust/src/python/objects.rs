//! `Reference` and `Robot` as frozen Python classes wrapping the core's values.

use super::{slice1, InputError};
use crate::reference::{Reference, Shape};
use crate::robot::Robot;
use numpy::{AllowTypeChange, PyArray1, PyArrayLike1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use std::sync::Arc;

/// Any 1-D array-like, converted to float64 by numpy.
type Like<'py> = PyArrayLike1<'py, f64, AllowTypeChange>;

fn vec_of(a: &Like<'_>) -> Vec<f64> {
    a.as_array().iter().copied().collect()
}

#[pyclass(frozen, name = "Reference", module = "wmr_fast._core")]
pub struct PyReference {
    pub(crate) inner: Arc<Reference>,
}

fn wrap(r: crate::Result<Reference>) -> PyResult<PyReference> {
    Ok(PyReference {
        inner: Arc::new(r?),
    })
}

#[pymethods]
impl PyReference {
    #[staticmethod]
    #[pyo3(signature = (ts=0.033, duration=30.0, center=(1.1, 0.9), amplitude=(0.7, 0.7), period=30.0, direction=1))]
    fn figure_eight(
        ts: f64,
        duration: f64,
        center: (f64, f64),
        amplitude: (f64, f64),
        period: f64,
        direction: i64,
    ) -> PyResult<Self> {
        wrap(Reference::figure_eight(
            ts,
            duration,
            center.into(),
            amplitude.into(),
            period,
            direction,
        ))
    }

    #[staticmethod]
    #[pyo3(signature = (ts=0.033, duration=20.0, center=(0.0, 0.0), radius=1.0, period=20.0, direction=1))]
    fn circle(
        ts: f64,
        duration: f64,
        center: (f64, f64),
        radius: f64,
        period: f64,
        direction: i64,
    ) -> PyResult<Self> {
        wrap(Reference::circle(
            ts,
            duration,
            center.into(),
            radius,
            period,
            direction,
        ))
    }

    #[staticmethod]
    #[pyo3(signature = (ts=0.033, duration=10.0, start=(0.0, 0.0), heading=0.0, speed=0.3, direction=1))]
    fn line(
        ts: f64,
        duration: f64,
        start: (f64, f64),
        heading: f64,
        speed: f64,
        direction: i64,
    ) -> PyResult<Self> {
        wrap(Reference::line(
            ts,
            duration,
            start.into(),
            heading,
            speed,
            direction,
        ))
    }

    /// A reference from uniformly spaced samples (see the stub for the derivative rule).
    #[staticmethod]
    #[pyo3(signature = (t, x, y, theta=None, direction=1))]
    fn from_samples(
        t: Like<'_>,
        x: Like<'_>,
        y: Like<'_>,
        theta: Option<Like<'_>>,
        direction: i64,
    ) -> PyResult<Self> {
        let th = theta.map(|a| vec_of(&a));
        wrap(Reference::from_samples(
            &vec_of(&t),
            &vec_of(&x),
            &vec_of(&y),
            th.as_deref(),
            direction,
        ))
    }

    /// A reference from explicit poses and feedforward.
    #[staticmethod]
    fn from_arrays(
        t: Like<'_>,
        x: Like<'_>,
        y: Like<'_>,
        theta: Like<'_>,
        v: Like<'_>,
        w: Like<'_>,
    ) -> PyResult<Self> {
        wrap(Reference::from_arrays(
            &vec_of(&t),
            &vec_of(&x),
            &vec_of(&y),
            &vec_of(&theta),
            &vec_of(&v),
            &vec_of(&w),
        ))
    }

    /// Rebuilds a pickled reference bit for bit.
    #[staticmethod]
    fn _from_state(
        kind: &str,
        params: Vec<f64>,
        ts: f64,
        direction: f64,
        arrays: [PyReadonlyArray1<'_, f64>; 6],
    ) -> PyResult<Self> {
        let p = |i: usize| params.get(i).copied().unwrap_or(f64::NAN);
        let shape = match kind {
            "figure_eight" => Shape::FigureEight {
                center: [p(0), p(1)],
                amplitude: [p(2), p(3)],
                period: p(4),
            },
            "circle" => Shape::Circle {
                center: [p(0), p(1)],
                radius: p(2),
                period: p(3),
            },
            "line" => Shape::Line {
                start: [p(0), p(1)],
                heading: p(2),
                speed: p(3),
            },
            "samples" => Shape::Samples,
            k => return Err(InputError::new_err(format!("kind: unknown {k:?}"))),
        };
        let names = ["t", "x", "y", "theta", "v", "w"];
        let mut cols: Vec<Vec<f64>> = Vec::with_capacity(6);
        for (a, n) in arrays.iter().zip(names) {
            cols.push(slice1(n, a)?.to_vec());
        }
        let [t, x, y, theta, v, w]: [Vec<f64>; 6] = cols.try_into().expect("six columns");
        let r = Reference {
            ts,
            direction,
            shape,
            t,
            x,
            y,
            theta,
            v,
            w,
        };
        // A pickle may come from anywhere: the state must be a valid reference.
        r.validate()?;
        Ok(Self { inner: Arc::new(r) })
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let r = &slf.get().inner;
        let params: Vec<f64> = match r.shape {
            Shape::FigureEight {
                center,
                amplitude,
                period,
            } => vec![center[0], center[1], amplitude[0], amplitude[1], period],
            Shape::Circle {
                center,
                radius,
                period,
            } => vec![center[0], center[1], radius, period],
            Shape::Line {
                start,
                heading,
                speed,
            } => vec![start[0], start[1], heading, speed],
            Shape::Samples => vec![],
        };
        let arrays = [&r.t, &r.x, &r.y, &r.theta, &r.v, &r.w].map(|a| PyArray1::from_slice(py, a));
        let ctor = slf.get_type().getattr("_from_state")?;
        let args = (r.kind(), params, r.ts, r.direction, arrays).into_pyobject(py)?;
        PyTuple::new(py, [ctor, args.into_any()])
    }

    /// Sampling step `Ts` [s].
    #[getter]
    fn ts(&self) -> f64 {
        self.inner.ts
    }
    /// Number of control steps `N` (there are `N + 1` samples).
    #[getter]
    fn steps(&self) -> usize {
        self.inner.steps()
    }
    /// Driving direction: 1 forward, -1 reverse.
    #[getter]
    fn direction(&self) -> i64 {
        self.inner.direction as i64
    }
    /// The family: "figure_eight", "circle", "line" or "samples".
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind()
    }
    /// The period [s] of a periodic family, else None.
    #[getter]
    fn period(&self) -> Option<f64> {
        self.inner.period()
    }
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.t)
    }
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.x)
    }
    #[getter]
    fn y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.y)
    }
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.theta)
    }
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.v)
    }
    #[getter]
    fn w<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.w)
    }
    /// The parameters of the family (empty for samples), as a dict.
    #[getter]
    fn params(&self) -> Vec<(&'static str, f64)> {
        match self.inner.shape {
            Shape::FigureEight {
                center,
                amplitude,
                period,
            } => vec![
                ("center_x", center[0]),
                ("center_y", center[1]),
                ("amplitude_x", amplitude[0]),
                ("amplitude_y", amplitude[1]),
                ("period", period),
            ],
            Shape::Circle {
                center,
                radius,
                period,
            } => vec![
                ("center_x", center[0]),
                ("center_y", center[1]),
                ("radius", radius),
                ("period", period),
            ],
            Shape::Line {
                start,
                heading,
                speed,
            } => vec![
                ("start_x", start[0]),
                ("start_y", start[1]),
                ("heading", heading),
                ("speed", speed),
            ],
            Shape::Samples => vec![],
        }
    }
    fn __len__(&self) -> usize {
        self.inner.t.len()
    }
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyReference>()
            .is_ok_and(|o| *o.get().inner == *self.inner)
    }
    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "Reference(kind={:?}, ts={}, steps={}, direction={}, duration={})",
            r.kind(),
            r.ts,
            r.steps(),
            r.direction,
            r.steps() as f64 * r.ts
        )
    }
}

#[pyclass(frozen, eq, name = "Robot", module = "wmr_fast._core")]
#[derive(PartialEq)]
pub struct PyRobot {
    pub(crate) inner: Robot,
}

#[pymethods]
impl PyRobot {
    #[new]
    #[pyo3(signature = (*, wheel_base=Robot::DEFAULT_WHEEL_BASE, v_max=f64::INFINITY, w_max=f64::INFINITY, a_max=f64::INFINITY))]
    fn new(wheel_base: f64, v_max: f64, w_max: f64, a_max: f64) -> PyResult<Self> {
        Ok(Self {
            inner: Robot::new(wheel_base, v_max, w_max, a_max)?,
        })
    }

    #[staticmethod]
    #[pyo3(signature = (*, wheel_radius, wheel_speed_max, wheel_base, a_max=f64::INFINITY))]
    fn from_wheels(
        wheel_radius: f64,
        wheel_speed_max: f64,
        wheel_base: f64,
        a_max: f64,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: Robot::from_wheels(wheel_radius, wheel_speed_max, wheel_base, a_max)?,
        })
    }

    #[staticmethod]
    fn small() -> Self {
        Self {
            inner: Robot::small(),
        }
    }

    #[staticmethod]
    fn _from_tuple(state: (f64, f64, f64, f64)) -> PyResult<Self> {
        Self::new(state.0, state.1, state.2, state.3)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let r = slf.get().inner;
        let ctor = slf.get_type().getattr("_from_tuple")?;
        let args = ((r.wheel_base, r.v_max, r.w_max, r.a_max),).into_pyobject(py)?;
        PyTuple::new(py, [ctor, args.into_any()])
    }

    #[getter]
    fn wheel_base(&self) -> f64 {
        self.inner.wheel_base
    }
    #[getter]
    fn v_max(&self) -> f64 {
        self.inner.v_max
    }
    #[getter]
    fn w_max(&self) -> f64 {
        self.inner.w_max
    }
    #[getter]
    fn a_max(&self) -> f64 {
        self.inner.a_max
    }
    fn __repr__(&self) -> String {
        let r = self.inner;
        format!(
            "Robot(wheel_base={}, v_max={}, w_max={}, a_max={})",
            r.wheel_base, r.v_max, r.w_max, r.a_max
        )
        .replace("inf", "math.inf")
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyReference>()?;
    m.add_class::<PyRobot>()?;
    Ok(())
}
