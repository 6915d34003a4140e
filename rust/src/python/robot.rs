//! `Robot` as a frozen Python class wrapping the core's geometry and limits.

use super::convert::Real;
use crate::robot::Robot;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

/// A differential-drive robot's geometry and limits; ``math.inf`` means no limit.
///
/// The controller's ``(v, w)`` is scaled by ``sigma = max(1, |v|/v_max, |w|/w_max)``
/// (curvature-preserving saturation), then each wheel's speed ``v_R = v + w L/2``,
/// ``v_L = v - w L/2`` may change by at most ``a_max Ts`` per step.
///
/// Parameters
/// ----------
/// wheel_base : float
///     Distance ``L`` between the wheels [m] (default 0.16).
/// v_max : float
///     Largest tangential speed [m/s] (default inf).
/// w_max : float
///     Largest angular speed [rad/s] (default inf).
/// a_max : float
///     Largest wheel acceleration [m/s^2], per wheel against its previous command
///     (default inf).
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

    /// Limits from the wheels: ``v_max = w_M R``, ``w_max = 2 w_M R / L``.
    ///
    /// Parameters
    /// ----------
    /// wheel_radius : float
    ///     ``R`` [m].
    /// wheel_speed_max : float
    ///     ``w_M``, the wheels' largest angular speed [rad/s] (not rpm).
    /// wheel_base : float
    ///     ``L`` [m].
    /// a_max : float
    ///     Largest wheel acceleration [m/s^2] (default inf).
    ///
    /// Returns
    /// -------
    /// Robot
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

    /// The default sweep robot (``Robot.from_wheels`` of a small two-wheeled robot).
    ///
    /// ``L = 0.16 m``, ``R = 0.033 m``, ``w_M = 15 rad/s``: ``v_max = 0.495 m/s``,
    /// ``w_max = 6.19 rad/s``, each wheel at most ``wheel_speed_max = 0.495 m/s``;
    /// ``a_max = 1 m/s^2``.
    ///
    /// Returns
    /// -------
    /// Robot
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

    /// Distance ``L`` between the wheels [m].
    #[getter]
    fn wheel_base(&self) -> f64 {
        self.inner.wheel_base
    }
    /// Largest tangential speed [m/s] (``inf``: none).
    #[getter]
    fn v_max(&self) -> f64 {
        self.inner.v_max
    }
    /// Largest angular speed [rad/s] (``inf``: none).
    #[getter]
    fn w_max(&self) -> f64 {
        self.inner.w_max
    }
    /// Largest wheel acceleration [m/s^2] (``inf``: none).
    #[getter]
    fn a_max(&self) -> f64 {
        self.inner.a_max
    }
    /// Largest wheel speed [m/s]: the saturation keeps ``|v| + |w| L/2`` within it
    /// (``inf``: none).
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
    m.add_class::<PyRobot>()
}
