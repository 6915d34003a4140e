//! `Reference` and `Robot` as frozen Python classes wrapping the core's values.

use super::InputError;
use crate::reference::{Reference, Shape};
use crate::robot::Robot;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use pyo3::Borrowed;
use std::sync::Arc;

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

/// A 1-D array of real numbers (ints or floats; not bools, strings, objects or complex) as
/// float64, any layout; the errors name the argument.
fn real_vec(name: &str, ob: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let np = ob.py().import("numpy")?;
    let arr = np
        .call_method1("asarray", (ob,))
        .map_err(|e| PyTypeError::new_err(format!("{name}: cannot be read as an array ({e})")))?;
    let dtype = arr.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected real numbers, got dtype {dtype}"
        )));
    }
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
    #[pyo3(
        signature = (ts=Real(0.033), duration=Real(30.0), center=(Real(1.1), Real(0.9)), amplitude=(Real(0.7), Real(0.7)), period=Real(30.0), direction=Direction(1)),
        text_signature = "(ts=0.033, duration=30.0, center=..., amplitude=..., period=30.0, direction=1)"
    )]
    fn figure_eight(
        ts: Real,
        duration: Real,
        center: (Real, Real),
        amplitude: (Real, Real),
        period: Real,
        direction: Direction,
    ) -> PyResult<Self> {
        wrap(Reference::figure_eight(
            ts.0,
            duration.0,
            [center.0 .0, center.1 .0],
            [amplitude.0 .0, amplitude.1 .0],
            period.0,
            direction.0,
        ))
    }

    #[staticmethod]
    #[pyo3(
        signature = (ts=Real(0.033), duration=Real(20.0), center=(Real(0.0), Real(0.0)), radius=Real(1.0), period=Real(20.0), direction=Direction(1)),
        text_signature = "(ts=0.033, duration=20.0, center=..., radius=1.0, period=20.0, direction=1)"
    )]
    fn circle(
        ts: Real,
        duration: Real,
        center: (Real, Real),
        radius: Real,
        period: Real,
        direction: Direction,
    ) -> PyResult<Self> {
        wrap(Reference::circle(
            ts.0,
            duration.0,
            [center.0 .0, center.1 .0],
            radius.0,
            period.0,
            direction.0,
        ))
    }

    #[staticmethod]
    #[pyo3(
        signature = (ts=Real(0.033), duration=Real(10.0), start=(Real(0.0), Real(0.0)), heading=Real(0.0), speed=Real(0.3), direction=Direction(1)),
        text_signature = "(ts=0.033, duration=10.0, start=..., heading=0.0, speed=0.3, direction=1)"
    )]
    fn line(
        ts: Real,
        duration: Real,
        start: (Real, Real),
        heading: Real,
        speed: Real,
        direction: Direction,
    ) -> PyResult<Self> {
        wrap(Reference::line(
            ts.0,
            duration.0,
            [start.0 .0, start.1 .0],
            heading.0,
            speed.0,
            direction.0,
        ))
    }

    /// A reference from uniformly spaced samples (see the stub for the derivative rule).
    #[staticmethod]
    #[pyo3(signature = (t, x, y, theta=None, direction=Direction(1)), text_signature = "(t, x, y, theta=None, direction=1)")]
    fn from_samples(
        t: &Bound<'_, PyAny>,
        x: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        theta: Option<&Bound<'_, PyAny>>,
        direction: Direction,
    ) -> PyResult<Self> {
        let th = theta.map(|a| real_vec("theta", a)).transpose()?;
        wrap(Reference::from_samples(
            &real_vec("t", t)?,
            &real_vec("x", x)?,
            &real_vec("y", y)?,
            th.as_deref(),
            direction.0,
        ))
    }

    /// A reference from explicit poses and feedforward.
    #[staticmethod]
    fn from_arrays(
        t: &Bound<'_, PyAny>,
        x: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        theta: &Bound<'_, PyAny>,
        v: &Bound<'_, PyAny>,
        w: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        wrap(Reference::from_arrays(
            &real_vec("t", t)?,
            &real_vec("x", x)?,
            &real_vec("y", y)?,
            &real_vec("theta", theta)?,
            &real_vec("v", v)?,
            &real_vec("w", w)?,
        ))
    }

    /// Rebuilds a pickled reference bit for bit.
    #[staticmethod]
    fn _from_state(
        kind: &str,
        params: Vec<f64>,
        ts: f64,
        direction: f64,
        arrays: [Bound<'_, PyAny>; 6],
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
        // Any layout: pickles that travel (Dask) may come back as views.
        let names = ["t", "x", "y", "theta", "v", "w"];
        let mut cols: Vec<Vec<f64>> = Vec::with_capacity(6);
        for (a, n) in arrays.iter().zip(names) {
            cols.push(real_vec(n, a)?);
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
    /// `wmr_fast.feasibility(self, robot)`: what this reference needs of `robot`, per limit.
    fn feasibility<'py>(
        slf: &Bound<'py, Self>,
        robot: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        slf.py()
            .import("wmr_fast.feasibility")?
            .getattr("feasibility")?
            .call1((slf, robot))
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
    #[pyo3(signature = (wheel_base=Real(Robot::DEFAULT_WHEEL_BASE), *, v_max=Real(f64::INFINITY), w_max=Real(f64::INFINITY), a_max=Real(f64::INFINITY), wheel_speed_max=Real(f64::INFINITY)))]
    fn new(
        wheel_base: Real,
        v_max: Real,
        w_max: Real,
        a_max: Real,
        wheel_speed_max: Real,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: Robot::new(wheel_base.0, v_max.0, w_max.0, a_max.0)?
                .with_wheel_speed_max(wheel_speed_max.0)?,
        })
    }

    #[staticmethod]
    #[pyo3(signature = (*, wheel_radius, wheel_speed_max, wheel_base, a_max=Real(f64::INFINITY)))]
    fn from_wheels(
        wheel_radius: Real,
        wheel_speed_max: Real,
        wheel_base: Real,
        a_max: Real,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: Robot::from_wheels(wheel_radius.0, wheel_speed_max.0, wheel_base.0, a_max.0)?,
        })
    }

    #[staticmethod]
    fn small() -> Self {
        Self {
            inner: Robot::small(),
        }
    }

    /// From `__reduce__`'s state; a pickle of four fields (before `wheel_speed_max`) has none.
    #[staticmethod]
    fn _from_tuple(state: &Bound<'_, PyTuple>) -> PyResult<Self> {
        let (l, v, w, a, s) = match state.len() {
            4 => {
                let (l, v, w, a): (Real, Real, Real, Real) = state.extract()?;
                (l, v, w, a, Real(f64::INFINITY))
            }
            _ => state.extract()?,
        };
        Self::new(l, v, w, a, s)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let r = slf.get().inner;
        let ctor = slf.get_type().getattr("_from_tuple")?;
        let args =
            ((r.wheel_base, r.v_max, r.w_max, r.a_max, r.wheel_speed_max),).into_pyobject(py)?;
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
    #[getter]
    fn wheel_speed_max(&self) -> f64 {
        self.inner.wheel_speed_max
    }
    fn __repr__(&self) -> String {
        let r = self.inner;
        format!(
            "Robot(wheel_base={}, v_max={}, w_max={}, a_max={}, wheel_speed_max={})",
            r.wheel_base, r.v_max, r.w_max, r.a_max, r.wheel_speed_max
        )
        .replace("inf", "math.inf")
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyReference>()?;
    m.add_class::<PyRobot>()?;
    Ok(())
}
