//! `Reference` as a frozen Python class wrapping the core's value: its constructors (shapes,
//! logs, waypoints, WPILib trajectories), arrays, feasibility and pickling.

use super::convert::{real_rows, real_vec, Direction, Real};
use super::robot::PyRobot;
use super::InputError;
use crate::error::WmrError;
use crate::reference::{LogOptions, PathLimits, Reference, Shape};
use numpy::PyArray1;
use pyo3::exceptions::PyUserWarning;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::sync::Arc;

/// A reference trajectory sampled at ``t_k = t_0 + k Ts``, ``k = 0..N``.
///
/// Every reference has ``ts`` and float64 arrays ``t, x, y, theta, v, w`` of length ``N + 1``:
/// the reference poses ``q_r = (x_r, y_r, theta_r)`` [m, m, rad] and the feedforward
/// ``(v_r, w_r)`` [m/s, rad/s]. Build one with the static constructors :meth:`figure_eight`,
/// :meth:`circle`, :meth:`line`, :meth:`from_samples` or :meth:`from_arrays`;
/// ``direction=-1`` drives the path in reverse (``v_r < 0``, heading flipped). Frozen,
/// picklable, compared by value. See ``docs/MODEL.md`` for the conventions.
#[pyclass(frozen, name = "Reference", module = "wmr_fast._core")]
pub struct PyReference {
    pub(crate) inner: Arc<Reference>,
    /// Where the reference came from, as JSON (see the `origin` getter); not part of its value.
    pub(crate) origin: Option<String>,
}

/// A periodic shape run for `duration`, or for one period where none is given; then a period
/// that makes no run is named as the period, not as the duration the user did not give.
fn periodic(
    duration: Option<Real>,
    period: f64,
    make: impl FnOnce(f64) -> crate::Result<Reference>,
) -> PyResult<PyReference> {
    let Some(duration) = duration else {
        return wrap(make(period).map_err(|e| match e {
            WmrError::Invalid {
                name: "duration",
                detail,
            } => WmrError::Invalid {
                name: "period",
                detail: format!("{detail} (the run is one period when no duration is given)"),
            },
            e => e,
        }));
    };
    wrap(make(duration.0))
}

fn wrap(r: crate::Result<Reference>) -> PyResult<PyReference> {
    Ok(PyReference {
        inner: Arc::new(r?),
        origin: None,
    })
}

/// `json.dumps(obj)`.
fn to_json(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<String> {
    py.import("json")?.call_method1("dumps", (obj,))?.extract()
}

/// A UserWarning with `msg`, pointing at the caller's line.
fn warn_user(py: Python<'_>, msg: String) -> PyResult<()> {
    // The messages are the crate's own formatting of numbers: a NUL cannot occur, but would
    // be a ValueError rather than a panic.
    let msg = std::ffi::CString::new(msg)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    PyErr::warn(py, &py.get_type::<PyUserWarning>(), &msg, 1)
}

/// A UserWarning for each pose whose direction of travel points back against its chords
/// ([`crate::reference::backward_poses`]): the spline loops there, silently otherwise.
fn warn_backward_poses(py: Python<'_>, flat: &[f64], cols: usize, reversed: bool) -> PyResult<()> {
    for msg in backward_messages(flat, cols, reversed) {
        warn_user(py, format!("waypoints: {msg}"))?;
    }
    Ok(())
}

/// What [`warn_backward_poses`] says, one sentence a pose.
fn backward_messages(flat: &[f64], cols: usize, reversed: bool) -> Vec<String> {
    let why = if reversed {
        "; with reversed=True a heading is the robot's, which faces away from its motion"
    } else {
        "; a path driven backwards takes reversed=True"
    };
    crate::reference::backward_poses(flat, cols, reversed)
        .into_iter()
        .map(|(i, ang, along)| {
            format!(
                "waypoint {i}'s heading {:.4} rad{} points {:.0} degrees away from the path \
                 beside it, so the spline turns back in a loop there{why} (a heading of \
                 {along:.4} rad follows the path)",
                flat[3 * i + 2],
                if reversed {
                    " (driving backwards: its travel is heading + pi)"
                } else {
                    ""
                },
                ang.to_degrees(),
            )
        })
        .collect()
}

/// A reader written in Python (``wmr_fast._paths``: files and robotpy objects), called with
/// the method's own arguments.
fn python_reader<'py>(
    py: Python<'py>,
    name: &str,
    args: &Bound<'py, PyTuple>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    py.import("wmr_fast._paths")?
        .getattr(name)?
        .call(args, kwargs)
}

#[pymethods]
impl PyReference {
    /// The book's figure-eight, with analytic derivatives.
    ///
    /// ``x_r = cx + ax sin(2 pi t / P)``, ``y_r = cy + ay sin(4 pi t / P)``.
    ///
    /// Parameters
    /// ----------
    /// ts : float
    ///     Sampling step ``Ts`` [s] (default 0.033).
    /// duration : float or None
    ///     Length of the run [s]; ``N = round(duration / Ts)`` steps (default: one period).
    /// center, amplitude : (float, float)
    ///     ``(cx, cy)`` and ``(ax, ay)`` [m] (default ``(1.1, 0.9)`` and ``(0.7, 0.7)``).
    /// period : float
    ///     ``P`` [s] (default 30).
    /// direction : int
    ///     1 forward, -1 reverse.
    ///
    /// Returns
    /// -------
    /// Reference
    #[staticmethod]
    #[pyo3(
        signature = (ts=Real(0.033), duration=None, center=(Real(1.1), Real(0.9)), amplitude=(Real(0.7), Real(0.7)), period=Real(30.0), direction=Direction(1)),
        text_signature = "(ts=0.033, duration=None, center=..., amplitude=..., period=30.0, direction=1)"
    )]
    fn figure_eight(
        ts: Real,
        duration: Option<Real>,
        center: (Real, Real),
        amplitude: (Real, Real),
        period: Real,
        direction: Direction,
    ) -> PyResult<Self> {
        periodic(duration, period.0, |duration| {
            Reference::figure_eight(
                ts.0,
                duration,
                [center.0 .0, center.1 .0],
                [amplitude.0 .0, amplitude.1 .0],
                period.0,
                direction.0,
            )
        })
    }

    /// A counter-clockwise circle from ``(cx + r, cy)``, with analytic derivatives.
    ///
    /// ``v_r = 2 pi r / P`` [m/s] and ``w_r = 2 pi / P`` [rad/s], both constant.
    ///
    /// Parameters
    /// ----------
    /// ts : float
    ///     Sampling step ``Ts`` [s] (default 0.033).
    /// duration : float or None
    ///     Length of the run [s] (default: one period).
    /// center : (float, float)
    ///     ``(cx, cy)`` [m] (default the origin).
    /// radius : float
    ///     ``r`` [m] (default 1).
    /// period : float
    ///     Time of one lap ``P`` [s] (default 20).
    /// direction : int
    ///     1 forward, -1 reverse.
    ///
    /// Returns
    /// -------
    /// Reference
    #[staticmethod]
    #[pyo3(
        signature = (ts=Real(0.033), duration=None, center=(Real(0.0), Real(0.0)), radius=Real(1.0), period=Real(20.0), direction=Direction(1)),
        text_signature = "(ts=0.033, duration=None, center=..., radius=1.0, period=20.0, direction=1)"
    )]
    fn circle(
        ts: Real,
        duration: Option<Real>,
        center: (Real, Real),
        radius: Real,
        period: Real,
        direction: Direction,
    ) -> PyResult<Self> {
        periodic(duration, period.0, |duration| {
            Reference::circle(
                ts.0,
                duration,
                [center.0 .0, center.1 .0],
                radius.0,
                period.0,
                direction.0,
            )
        })
    }

    /// A straight line from ``start`` along ``heading`` at a constant ``speed``.
    ///
    /// Parameters
    /// ----------
    /// ts : float
    ///     Sampling step ``Ts`` [s] (default 0.033).
    /// duration : float
    ///     Length of the run [s] (default 10).
    /// start : (float, float)
    ///     Start point [m] (default the origin).
    /// heading : float
    ///     Direction of travel [rad] (default 0, along +x).
    /// speed : float
    ///     ``v_r >= 0`` [m/s] (default 0.3); 0 stands still with the given heading.
    /// direction : int
    ///     1 forward, -1 reverse.
    ///
    /// Returns
    /// -------
    /// Reference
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

    /// A reference from samples ``(t, x, y[, theta])`` or a recorded log.
    ///
    /// Times are shifted to start at 0. Uniformly spaced samples with ``smooth=0`` take
    /// derivatives by ``numpy.gradient(., ts, edge_order=2)`` (second-order central inside,
    /// one-sided at the ends; the second derivative applies the rule twice). Jittered or
    /// non-uniform times need ``ts``: the log is resampled to it by a local cubic fit (tricube
    /// weights over ``smooth`` seconds either side), which also smooths noisy positions. With
    /// ``theta``, the heading is ``theta``, the driving direction follows it (``v_r < 0`` where
    /// the robot drives backwards) and ``w_r`` is its derivative. Without it, where the log
    /// starts or ends at rest (slower than 2 % of its top speed) the heading of the nearest
    /// moving sample is held, with ``w_r = 0``; a stop between moving samples, or a log that
    /// never moves, raises :class:`ReferenceStopError`.
    ///
    /// Parameters
    /// ----------
    /// t : array_like
    ///     Sample times [s], strictly increasing.
    /// x, y : array_like
    ///     Positions [m].
    /// theta : array_like, optional
    ///     Headings [rad]; required where the reference stops between moving samples.
    /// direction : int
    ///     1 forward, -1 reverse (used when ``theta`` is not given).
    /// ts : float, optional
    ///     The step to resample to [s].
    /// smooth : float
    ///     Half-width of the local fit [s]; 0 for none.
    ///
    /// Returns
    /// -------
    /// Reference
    #[staticmethod]
    #[pyo3(
        signature = (t, x, y, theta=None, direction=Direction(1), *, ts=None, smooth=Real(0.0)),
        text_signature = "(t, x, y, theta=None, direction=1, *, ts=None, smooth=0.0)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn from_samples(
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        x: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        theta: Option<&Bound<'_, PyAny>>,
        direction: Direction,
        ts: Option<Real>,
        smooth: Real,
    ) -> PyResult<Self> {
        let th = theta.map(|a| real_vec("theta", a)).transpose()?;
        let opts = LogOptions {
            ts: ts.map(|x| x.0),
            smooth: smooth.0,
        };
        let t = real_vec("t", t)?;
        let r = Reference::from_log(
            &t,
            &real_vec("x", x)?,
            &real_vec("y", y)?,
            th.as_deref(),
            direction.0,
            opts,
        )?;
        // Only a resampled log can have a gap (a log read as it is must be uniform).
        if let Some((k, gap, median)) = crate::reference::largest_gap(&t, opts.smooth) {
            let msg = format!(
                "t: the log has no sample for {gap:.2} s ({:.0} median steps) after sample {k} \
                 (t = {:.2} s from its start); the reference bridges the gap with one cubic fit, \
                 which need not be the path driven there",
                gap / median,
                t[k] - t[0]
            );
            warn_user(py, msg)?;
        }
        if r.ts > 1.0 && opts.ts.is_none() {
            let msg = format!(
                "t: the sampling step is {} s; if t is in milliseconds, pass t / 1000",
                r.ts
            );
            warn_user(py, msg)?;
        }
        Ok(Self {
            inner: Arc::new(r),
            origin: None,
        })
    }

    /// A reference from a CSV log with a header line, read by :meth:`from_samples`.
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     The file; blank lines and lines starting with ``#`` are skipped.
    /// t, x, y, theta : str
    ///     Column names of the time, positions and (optional) heading.
    /// time_unit, length_unit, angle_unit : str
    ///     The columns' units: ``"s"`` (default), ``"ms"``, ``"us"``, ``"ns"``; ``"m"``
    ///     (default), ``"cm"``, ``"mm"``; ``"rad"`` (default), ``"deg"``. ``ts`` and ``smooth``
    ///     stay in seconds.
    /// quaternion : (str, str) or (str, str, str, str), optional
    ///     Instead of ``theta``: the columns of an orientation quaternion, ``(z, w)`` or
    ///     ``(x, y, z, w)`` (ROS's ``orientation``); the heading is its yaw.
    /// ts : float, optional
    ///     Output step [s]; None: the log's own step, or, for a jittered log, its median step.
    /// smooth : float
    ///     Half-width [s] of the local cubic regression (default 0.2 s; 0: none on a uniform
    ///     log).
    /// direction, delimiter
    ///     As :meth:`from_samples`; the field separator.
    ///
    /// Raises
    /// ------
    /// InputError
    ///     A missing column, a malformed or short row, or a non-increasing time, naming the
    ///     file's line.
    #[staticmethod]
    #[pyo3(
        signature = (*args, **kwargs),
        text_signature = "(path, *, t='t', x='x', y='y', theta=None, ts=None, smooth=0.2, direction=1, delimiter=',', time_unit='s', length_unit='m', angle_unit='rad', quaternion=None)"
    )]
    fn from_csv<'py>(
        py: Python<'py>,
        args: &Bound<'py, PyTuple>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        python_reader(py, "from_csv", args, kwargs)
    }

    /// A WPILib trajectory saved as JSON (PathWeaver's ``*.wpilib.json``, or
    /// ``TrajectoryUtil.toPathweaverJson``), sampled at ``t_k = k ts`` as WPILib's
    /// ``Trajectory.sample`` interpolates its states (the last held past its end): ``v_r`` its
    /// velocity, ``w_r = velocity x curvature``, as :meth:`from_wpilib`. Needs no robotpy.
    ///
    /// Raises
    /// ------
    /// InputError
    ///     A file that is not such a list of states, naming the state.
    #[staticmethod]
    #[pyo3(signature = (*args, **kwargs), text_signature = "(path, ts=0.033)")]
    fn from_wpilib_json<'py>(
        py: Python<'py>,
        args: &Bound<'py, PyTuple>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        python_reader(py, "from_wpilib_json", args, kwargs)
    }

    /// Samples a robotpy-wpimath ``Trajectory`` at ``t_k = k ts`` (its ``sample``; the last
    /// state held past its end): ``v_r`` its velocity, ``w_r = velocity x curvature``. Needs
    /// ``robotpy-wpimath`` (an ImportError naming it otherwise).
    #[staticmethod]
    #[pyo3(signature = (*args, **kwargs), text_signature = "(trajectory, ts=0.033)")]
    fn from_wpilib<'py>(
        py: Python<'py>,
        args: &Bound<'py, PyTuple>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        python_reader(py, "from_wpilib", args, kwargs)
    }

    /// A time-parameterised path through waypoints, as WPILib's ``TrajectoryGenerator``.
    ///
    /// Parameters
    /// ----------
    /// waypoints : array_like
    ///     ``(M, 3)`` poses ``(x, y, theta)``: one quintic Hermite segment per pair, tangent
    ///     magnitude 1.2 x the chord, then WPILib's curvature pass at the knots. ``(M, 2)``
    ///     points: a clamped cubic through them, end headings along the first and last chords.
    /// ts : float
    ///     Sampling step [s].
    /// v_max, a_max : float
    ///     Largest speed [m/s] and along-path acceleration [m/s^2].
    /// centripetal_max : float
    ///     Largest centripetal acceleration ``v^2 |kappa|`` [m/s^2] (default: none).
    /// robot : Robot, optional
    ///     Adds the robot's speed, turn-rate, wheel-speed and wheel-acceleration limits.
    /// wheel_speed_max : float, optional
    ///     Largest wheel speed [m/s] (needs ``robot`` for the wheel base); the smaller of this
    ///     and ``robot.wheel_speed_max`` applies.
    /// start_speed, end_speed : float
    ///     Speeds at the ends [m/s].
    /// reversed : bool
    ///     Drive the path backwards: ``v_r < 0``, ``theta_r`` the robot's heading.
    /// continuous_curvature : bool
    ///     Poses: join the segments with continuous curvature instead of WPILib's pass, which
    ///     leaves a step of ``w_r`` at each interior waypoint.
    ///
    /// Returns
    /// -------
    /// Reference
    #[staticmethod]
    #[pyo3(
        signature = (waypoints, *, ts=Real(0.033), v_max, a_max, centripetal_max=Real(f64::INFINITY), robot=None, wheel_speed_max=None, start_speed=Real(0.0), end_speed=Real(0.0), reversed=false, continuous_curvature=false),
        text_signature = "(waypoints, *, ts=0.033, v_max, a_max, centripetal_max=inf, robot=None, wheel_speed_max=None, start_speed=0.0, end_speed=0.0, reversed=False, continuous_curvature=False)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn from_waypoints(
        py: Python<'_>,
        waypoints: &Bound<'_, PyAny>,
        ts: Real,
        v_max: Real,
        a_max: Real,
        centripetal_max: Real,
        robot: Option<PyRef<'_, PyRobot>>,
        wheel_speed_max: Option<Real>,
        start_speed: Real,
        end_speed: Real,
        reversed: bool,
        continuous_curvature: bool,
    ) -> PyResult<Self> {
        let (flat, cols) = real_rows("waypoints", waypoints)?;
        let mut lim = PathLimits::new(v_max.0, a_max.0);
        lim.centripetal_max = centripetal_max.0;
        lim.start_speed = start_speed.0;
        lim.end_speed = end_speed.0;
        lim.reversed = reversed;
        lim.continuous_curvature = continuous_curvature;
        match &robot {
            Some(r) => lim = lim.with_robot(&r.inner, wheel_speed_max.map(|x| x.0))?,
            None if wheel_speed_max.is_some() => return Err(InputError::new_err(
                "wheel_speed_max: needs robot= (its wheel base turns wheel speeds into v and w)",
            )),
            None => {}
        }
        let r = py.detach(|| Reference::from_waypoints(&flat, cols, ts.0, &lim));
        let mut r = match wrap(r) {
            Ok(r) => r,
            // A spline that cannot be sampled is most often one that turns back at a pose: the
            // error says so (a warning would be lost with the error on the command line).
            Err(e) => match backward_messages(&flat, cols, reversed).first() {
                Some(why) if e.is_instance_of::<InputError>(py) => {
                    return Err(InputError::new_err(format!(
                        "{} Most likely here: {why}",
                        e.value(py)
                    )));
                }
                _ => return Err(e),
            },
        };
        warn_backward_poses(py, &flat, cols, reversed)?;
        let o = PyDict::new(py);
        o.set_item("from", "waypoints")?;
        let rows: Vec<&[f64]> = flat.chunks(cols).collect();
        o.set_item("waypoints", rows)?;
        o.set_item("ts", ts.0)?;
        o.set_item("v_max", v_max.0)?;
        o.set_item("a_max", a_max.0)?;
        o.set_item("centripetal_max", centripetal_max.0)?;
        match &robot {
            Some(rb) => {
                let d = PyDict::new(py);
                let b = &rb.inner;
                d.set_item("wheel_base", b.wheel_base)?;
                d.set_item("v_max", b.v_max)?;
                d.set_item("w_max", b.w_max)?;
                d.set_item("a_max", b.a_max)?;
                d.set_item("wheel_speed_max", b.wheel_speed_max)?;
                o.set_item("robot", d)?;
            }
            None => o.set_item("robot", py.None())?,
        }
        o.set_item("wheel_speed_max", wheel_speed_max.map(|x| x.0))?;
        o.set_item("start_speed", start_speed.0)?;
        o.set_item("end_speed", end_speed.0)?;
        o.set_item("reversed", reversed)?;
        o.set_item("continuous_curvature", continuous_curvature)?;
        r.origin = Some(to_json(py, o.as_any())?);
        Ok(r)
    }

    /// A reference from explicit poses and feedforward, as a planner gives them.
    ///
    /// Parameters
    /// ----------
    /// t : array_like
    ///     Sample times [s], uniformly spaced.
    /// x, y, theta : array_like
    ///     Reference poses [m, m, rad].
    /// v, w : array_like
    ///     Feedforward speed [m/s] and turn rate [rad/s] at each sample.
    ///
    /// Returns
    /// -------
    /// Reference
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
    #[pyo3(signature = (kind, params, ts, direction, arrays, origin=None))]
    fn _from_state(
        kind: &str,
        params: Vec<f64>,
        ts: f64,
        direction: f64,
        arrays: [Bound<'_, PyAny>; 6],
        origin: Option<String>,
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
        Ok(Self {
            inner: Arc::new(r),
            origin,
        })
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
        let origin = slf.get().origin.clone();
        let args = (r.kind(), params, r.ts, r.direction, arrays, origin).into_pyobject(py)?;
        PyTuple::new(py, [ctor, args.into_any()])
    }

    /// Where the reference came from, or None: for ``from_waypoints`` the waypoints and every
    /// limit (``{"from": "waypoints", ...}``), for ``from_csv`` the file and its columns
    /// (``{"from": "csv", ...}``), for ``from_wpilib`` ``{"from": "wpilib", ...}``. Kept by pickles
    /// and recorded by ``sweep`` in ``map.nc``; not part of the reference's value (``==``).
    #[getter]
    fn origin<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        match &self.origin {
            None => Ok(None),
            Some(text) => Ok(Some(py.import("json")?.call_method1("loads", (text,))?)),
        }
    }

    /// This reference with ``origin`` set to the JSON text ``origin`` (for the Python readers).
    fn _with_origin(&self, origin: String) -> Self {
        Self {
            inner: Arc::clone(&self.inner),
            origin: Some(origin),
        }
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
    /// Sample times ``t_k`` [s], ``(N + 1,)``.
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.t)
    }
    /// Reference ``x_r`` [m] at each sample, ``(N + 1,)``.
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.x)
    }
    /// Reference ``y_r`` [m] at each sample, ``(N + 1,)``.
    #[getter]
    fn y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.y)
    }
    /// Reference heading ``theta_r`` [rad] at each sample, ``(N + 1,)``.
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.theta)
    }
    /// Feedforward speed ``v_r`` [m/s] at each sample, ``(N + 1,)``.
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.v)
    }
    /// Feedforward turn rate ``w_r`` [rad/s] at each sample, ``(N + 1,)``.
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

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyReference>()
}
