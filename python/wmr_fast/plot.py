"""matplotlib pictures: a stability map, and one rollout's paths, errors and wheel speeds."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

from ._arrays import F64
from ._format import percent
from ._keywords import suggest_keywords
from .config import BOOK_LAWS
from .maps import map_attr

if TYPE_CHECKING:
    import xarray as xr

    from .config import Criteria
    from .maps import MapData
    from .tune import TuneResult

__all__ = [
    "compare_figure",
    "map_figure",
    "map_subtitle",
    "plant_text",
    "plot_compare",
    "plot_map",
    "plot_rollout",
    "plot_tune",
    "rollout_figure",
    "tune_figure",
]


def _save(fig: Any, path: str | os.PathLike[str], **kwargs: Any) -> None:
    """``fig`` to ``path`` (its format from the suffix, PNG without one) written atomically:
    an interrupted run leaves the old picture or the whole new one, never a part."""
    import io
    from pathlib import Path

    from .checkpoint import atomic_write_bytes

    target = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=target.suffix.lstrip(".") or "png", dpi=110, **kwargs)
    atomic_write_bytes(target, buf.getvalue())


def _figure(nrows: int, ncols: int, **kwargs: Any) -> tuple[Any, Any]:
    # A bare Figure, not pyplot: files only, no global figure state, and pyplot's import
    # (backend selection and its machinery) is a third of matplotlib's.
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    return fig, fig.subplots(nrows, ncols)


def _plain_log_ticks(axis: Any) -> None:
    """Ticks at 1, 2, 5 per decade with plain labels, no minor ticks, on a log axis: mathtext
    labels and minor ticks were most of the drawing time."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    if axis.get_scale() != "log":
        return
    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_locator(NullLocator())


def _edges(c: F64, log: bool) -> F64:
    """Cell edges around centres, geometric on a log axis."""
    if c.size == 1:
        return np.array([c[0] * 0.9, c[0] * 1.1]) if log else np.array([c[0] - 0.5, c[0] + 0.5])
    x = np.log(c) if log else c
    mid = (x[1:] + x[:-1]) / 2
    e = np.concatenate([[x[0] - (mid[0] - x[0])], mid, [x[-1] + (x[-1] - mid[-1])]])
    return np.exp(e) if log else e


def _is_log(c: F64) -> bool:
    if c.size < 3 or (c <= 0).any():
        return False
    r = c[1:] / c[:-1]
    return bool(np.allclose(r, r[0], rtol=1e-6)) and not np.allclose(np.diff(c), c[1] - c[0])


def _g(x: Any) -> str:
    return f"{float(x):.3g}"


def _range(x: Any, unit: str = "") -> str:
    if isinstance(x, list) and len(x) == 2 and x[0] != x[1]:
        return f"{_g(x[0])}–{_g(x[1])}{unit}"
    return f"{_g(x[0] if isinstance(x, list) else x)}{unit}"


def plant_text(attrs: Any) -> str:
    """The plant of a map in a few words (``""`` for the ideal robot), with the delay the linear
    panel was computed with; on a map over the robot, which of its parameters are the axes."""
    from .maps import robot_axes

    axes = map_attr(attrs, "axes")
    on_axes = robot_axes(axes) if isinstance(axes, list) else []
    plant = map_attr(attrs, "plant")
    words = _plant_words(plant) if isinstance(plant, dict) else ""
    lin = map_attr(attrs, "linear_delay_steps")
    lin_text = ""
    if "delay_steps" in on_axes:
        lin_text = "; linear panel with each cell's delay"
    elif words and isinstance(lin, int) and lin > 0:
        kind, d = plant.get("kind"), plant.get("delay_steps")
        varies = kind not in ("fixed", "spread") or (isinstance(d, list) and d[0] != d[1])
        worst = " (the largest of the scenarios': the worst case)" if varies else ""
        lin_text = f"; linear panel with {lin} step{'' if lin == 1 else 's'} of delay{worst}"
    if on_axes:
        axes_text = f"the robot's {' and '.join(on_axes)} on the axes"
        return axes_text + (f"; otherwise {words}" if words else "") + lin_text
    return words + lin_text


def _plant_words(plant: dict[str, Any]) -> str:
    """A map's ``plant`` attribute (fixed, a spread, or per scenario) in a few words."""
    kind = plant.get("kind")
    if kind not in ("fixed", "spread"):
        return "plant per scenario"
    bits = []
    d = plant.get("delay_steps", 0)
    if d not in (0, [0, 0]):
        one = d in (1, [1, 1])
        bits.append(f"delay {_range(d)} step{'' if one else 's'}")
    b = plant.get("wheel_base_scale", 1.0)
    if b not in (1.0, [1.0, 1.0]):
        bits.append(f"wheel base ×{_range(b)}")
    ws = plant.get("wheel_scale", [1.0, 1.0])
    if ws != [1.0, 1.0]:
        if kind == "spread":
            bits.append(f"each wheel ×{_range(ws)}")
        else:
            bits.append(f"wheels ×{_g(ws[0])} (R), ×{_g(ws[1])} (L)")
    return ("robots drawn per scenario: " if kind == "spread" else "plant ") + (
        ", ".join(bits) or "ideal"
    )


def reference_text(ref: dict[str, Any], speed: float | None = None) -> str:
    """``reference KIND (Ts .. s, .. s[, |v_r| ≤ .. m/s][, reverse])`` from a reference's state
    (``sweep._reference_state``); ``speed`` its peak ``|v_r|``, if given."""
    dur = ref.get("steps", 0) * ref.get("ts", 0.0)
    fast = f", |v_r| ≤ {_g(speed)} m/s" if speed is not None else ""
    rev = ", reverse" if ref.get("direction") == -1 else ""
    return f"reference {ref.get('kind', '?')} (Ts {_g(ref.get('ts', 0))} s, {_g(dur)} s{fast}{rev})"


def robot_text(robot: Any) -> str:
    """``robot L .. m, v_max .. m/s, .., wheel ≤ .. m/s`` (its finite limits) from a robot's state
    (``sweep._robot_state``), or ``robot without limits``."""
    if not isinstance(robot, dict):
        return "robot without limits"
    lim = [
        f"{name} {_g(robot[key])} {unit}"
        for key, name, unit in (
            ("wheel_base", "L", "m"),
            ("v_max", "v_max", "m/s"),
            ("w_max", "w_max", "rad/s"),
            ("a_max", "a_max", "m/s²"),
            ("wheel_speed_max", "wheel ≤", "m/s"),
        )
        if key in robot and np.isfinite(robot[key])
    ]
    return "robot " + ", ".join(lim) if lim else "robot without limits"


def map_subtitle(attrs: Any) -> str:
    """What a map shows, in one or two lines: the reference (with its peak speed), the robot's
    limits, the fixed gains, the law and the scenarios (from the map's attributes; missing ones
    are left out)."""
    parts = []
    ref = map_attr(attrs, "reference")
    if isinstance(ref, dict):
        speed = map_attr(attrs, "reference_speed")  # absent in maps of earlier versions
        parts.append(reference_text(ref, speed if isinstance(speed, (int, float)) else None))
    if "robot" in attrs:
        parts.append(robot_text(map_attr(attrs, "robot")))
    plant = plant_text(attrs)  # a line of its own: it can be long
    base = map_attr(attrs, "base_gains")
    law = map_attr(attrs, "law")
    reads_gains = not isinstance(law, dict) or law.get("name") in (None, "linear", "nonlinear")
    if isinstance(base, list) and len(base) == 2 and reads_gains:
        axes = map_attr(attrs, "axes")
        swept = axes if isinstance(axes, list) else ["k11", "k23"]
        all_names = ("k11", "k12", "k13", "k21", "k22", "k23")
        flat = [v for row in base for v in row]
        parts.append(
            "fixed gains "
            + " ".join(
                f"{n}={_g(v)}" for n, v in zip(all_names, flat, strict=True) if n not in swept
            )
        )
    if isinstance(law, dict):
        # The law's own constants, but those on an axis.
        try:
            from .config import Law

            own = Law(**law).params()
        except (TypeError, ValueError):
            own = {}
        axes = map_attr(attrs, "axes")
        fixed = {k: v for k, v in own.items() if not (isinstance(axes, list) and k in axes)}
        extra = f" ({', '.join(f'{k}={_g(v)}' for k, v in fixed.items())})" if fixed else ""
        parts.append(f"law {law.get('name')}{extra}")
    per_cell = f"{int(attrs['samples'])} scenarios per cell" if "samples" in attrs else ""
    scen = ", ".join(x for x in (per_cell, scenario_text(attrs)) if x)
    return "\n".join(line for line in (" · ".join(parts), plant, scen) if line)


def scenario_text(attrs: Any) -> str:
    """``initial errors within ±.., noise .., seed ..`` from a map's (or a tune's) attributes
    ``init_spread``, ``noise`` and ``seed``; the noise only where some of it is on."""
    scen = []
    spread = map_attr(attrs, "init_spread")
    if isinstance(spread, list) and len(spread) == 3:
        scen.append(f"initial errors within ±{_g(spread[0])} m, ±{_g(spread[1])} m, "
                    f"±{_g(spread[2])} rad")  # fmt: skip
    noise = map_attr(attrs, "noise")
    if isinstance(noise, dict):
        # Lists from a map's JSON, tuples from a Noise's asdict (tune).
        on = [
            f"{k} {v if not isinstance(v, (list, tuple)) else ','.join(_g(x) for x in v)}"
            for k, v in noise.items()
            if (any(v) if isinstance(v, (list, tuple)) else v)
        ]
        if on:
            scen.append("noise " + ", ".join(on))
    if "seed" in attrs:
        scen.append(f"seed {attrs['seed']}")
    criteria = map_attr(attrs, "criteria")
    if isinstance(criteria, dict):  # what "converged" means, where it is not the default
        from .config import Criteria

        if Criteria(**criteria) != Criteria():
            c = criteria
            scen.append(
                f"converged: within {_g(c['position_tol'])} m, {_g(c['heading_tol'])} rad over "
                f"the last {_g(c['window'])} s (diverged past {_g(c['divergence_bound'])} m)"
            )
    return ", ".join(scen)


@suggest_keywords
def plot_map(
    ds: xr.Dataset | MapData,
    path: str | os.PathLike[str],
    *,
    best: dict[str, Any] | None = None,
) -> None:
    """Heatmaps of converged fraction, median ISE and the sampled spectral radius over the map's
    two axes (``(k11, k23)`` by default), with the paper's k11 rule (dashed), the sampled-loop
    line ``k11 Ts = 2`` (dotted; only when an axis is k11) and the best cell (a star,
    :func:`wmr_fast.maps.best_cell` unless ``best`` is given) on top; the subtitle says which
    reference, robot, fixed gains, law and scenarios."""
    # zlib's fastest level: a fifth of the encoding time for a somewhat larger file.
    _save(map_figure(ds, best=best), path, pil_kwargs={"compress_level": 1})


def _delay_crossings(
    ax: Any,
    rho: F64,
    values: tuple[F64, F64],
    edges: tuple[F64, F64],
    logs: tuple[bool, bool],
    delay_first: bool,
) -> None:
    """The sampled radius = 1 line on a map with a delay axis: for each delay, a segment across
    its row at every crossing along the other axis (interpolated in log radius, on that axis's
    scale), and the edges between neighbouring delays where the radius crosses 1."""
    d = 0 if delay_first else 1
    o = 1 - d
    other, log = values[o], logs[o]
    pos = np.log(other) if log else other
    lr = np.log(np.clip(np.nan_to_num(rho, nan=np.inf), 1e-300, 1e300))
    for j, (lo, hi) in enumerate(zip(edges[d][:-1], edges[d][1:], strict=True)):
        row = lr[j, :] if delay_first else lr[:, j]
        for i in np.flatnonzero(np.sign(row[:-1]) * np.sign(row[1:]) < 0):
            t = row[i] / (row[i] - row[i + 1])
            at = pos[i] + t * (pos[i + 1] - pos[i])
            at = float(np.exp(at)) if log else float(at)
            xs, ys = ([lo, hi], [at, at]) if delay_first else ([at, at], [lo, hi])
            ax.plot(xs, ys, color="c", lw=1.0)
    # And between neighbouring delays, on the edge of the cells whose sides differ.
    for j in range(len(edges[d]) - 2):
        a, b = (lr[j, :], lr[j + 1, :]) if delay_first else (lr[:, j], lr[:, j + 1])
        at = float(edges[d][j + 1])
        for i in np.flatnonzero(np.sign(a) * np.sign(b) < 0):
            span = [float(edges[o][i]), float(edges[o][i + 1])]
            xs, ys = ([at, at], span) if delay_first else (span, [at, at])
            ax.plot(xs, ys, color="c", lw=1.0)


def _e1_bound(delay: int) -> float:
    """The e1 channel's sampled bound on ``k11 Ts`` under ``delay`` steps of actuation delay,
    ``2 sin(pi / (2 (2d + 1)))`` (docs/MODEL.md): 2, 1, 0.618, 0.445, ..."""
    return float(2.0 * np.sin(np.pi / (2 * (2 * delay + 1))))


def map_figure(ds: xr.Dataset | MapData, *, best: dict[str, Any] | None = None) -> Any:
    """The :class:`matplotlib.figure.Figure` that :func:`plot_map` saves."""
    from matplotlib.colors import LogNorm, TwoSlopeNorm
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FuncFormatter, MaxNLocator, PercentFormatter

    from .maps import axis_names, best_cell, gain_unit, robot_axes

    best = best_cell(ds) if best is None else best

    xn, yn = axis_names(ds)
    k11 = np.asarray(ds[xn])  # the first axis (k11 on the classic map), then the second
    k23 = np.asarray(ds[yn])
    log11, log23 = _is_log(k11), _is_log(k23)
    e11, e23 = _edges(k11, log11), _edges(k23, log23)
    ts = float(ds.attrs.get("ts", np.nan))
    # The e1 channel's sampled bound k11 Ts < 2 sin(pi / (2 (2d + 1))) under d steps of delay
    # (SPEC §9): 2 for d = 0, 1 for d = 1, 0.618, 0.445, ...
    delay = map_attr(ds.attrs, "linear_delay_steps")
    delay = delay if isinstance(delay, int) and delay > 0 else 0
    bound = _e1_bound(delay)
    bound_text = f"k11·Ts = {bound:.3g}"
    # A fixed layout: constrained layout and tight bounding boxes cost most of the drawing time.
    fig, axes = _figure(1, 3, figsize=(17, 6.4))
    fig.subplots_adjust(left=0.045, right=0.975, bottom=0.2, top=0.8, wspace=0.28)
    ise = np.asarray(ds["ise_median"]).T
    finite = ise[np.isfinite(ise) & (ise > 0)]
    panels: list[tuple[str, F64, dict[str, Any]]] = [
        (
            "converged fraction",
            np.asarray(ds["converged_fraction"]).T,
            {"cmap": "viridis", "vmin": 0.0, "vmax": 1.0},
        ),
        (
            "median ISE [m² s] (white: diverged)",
            np.where(np.isfinite(ise), ise, np.nan),
            {
                "cmap": "magma_r",
                "norm": LogNorm(finite.min(), max(finite.max(), finite.min() * 1.01))
                if finite.size
                else None,
            },
        ),
    ]
    if "sampled_spectral_radius" in ds:
        rho = np.asarray(ds["sampled_spectral_radius"]).T
        # Clipped to 1e-4..1e4: beyond, the colour says no more than "very (un)stable".
        lr = np.clip(np.log10(np.clip(rho, 1e-300, None)), -4.0, 4.0)
        lo, hi = float(np.nanmin(lr)), float(np.nanmax(lr))
        panels.append(
            (
                "sampled spectral radius over the run (log colour, clipped)",
                lr,
                {
                    "cmap": "RdBu_r",
                    "norm": TwoSlopeNorm(0.0, min(lo, -1e-6), max(hi, 1e-6)),
                },
            )
        )
    # The paper's rule is about the k11 of the laws that take the book's gains: on a map of a
    # peer law (RAMSETE's b and zeta, LTV's or LQR's weights) it says nothing.
    law = map_attr(ds.attrs, "law")
    book = not isinstance(law, dict) or law.get("name", "linear") in BOOK_LAWS
    paper = np.asarray(ds["paper_ok"]).T.astype(bool) if "paper_ok" in ds and book else None
    rule = "the paper's k11 rule (eqs. 15-17 as printed, k23 taken as 0; not a stability verdict)"
    paper_label = f"{rule}: its boundary"
    if paper is not None and not paper.any():
        paper_label = f"{rule}: holds nowhere on this grid"
    elif paper is not None and paper.all():
        paper_label = f"{rule}: holds everywhere on this grid"
    for n, (ax, (title, z, kw)) in enumerate(zip(axes, panels, strict=False)):
        mesh = ax.pcolormesh(e11, e23, z, shading="flat", **kw)
        bar = fig.colorbar(mesh, ax=ax)
        if n == 0:
            bar.ax.yaxis.set_major_formatter(PercentFormatter(1.0, decimals=0))
        elif n == 2:
            # The colour is log10(radius): label the radius itself, 1e-4 ... 1e4.
            lo, hi = mesh.norm.vmin, mesh.norm.vmax
            bar.set_ticks([t for t in range(-4, 5) if lo - 1e-9 <= t <= hi + 1e-9])
            bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{10.0**v:g}"))
        else:
            _plain_log_ticks(bar.ax.yaxis)
        ax.set_title(title, y=1.0)  # a fixed place: no search for overlapping tick labels
        ax.set_xlabel(f"{xn} [{gain_unit(xn)}]" if gain_unit(xn) else xn)
        ax.set_ylabel(f"{yn} [{gain_unit(yn)}]" if gain_unit(yn) else yn)
        if log11:
            ax.set_xscale("log")
            _plain_log_ticks(ax.xaxis)
        if log23:
            ax.set_yscale("log")
            _plain_log_ticks(ax.yaxis)
        for name, axis in ((xn, ax.xaxis), (yn, ax.yaxis)):
            if name == "delay_steps":  # whole steps: no tick between two delays
                axis.set_major_locator(MaxNLocator(integer=True))
        # The e1 channel's bound is a line of k11 alone: drawn only on a k11 axis; against a
        # delay axis, a step at each delay's own bound.
        if "k11" in (xn, yn) and "delay_steps" in (xn, yn) and np.isfinite(ts):
            k_first = xn == "k11"
            (d_axis, d_edges), k_edges = ((k23, e23), e11) if k_first else ((k11, e11), e23)
            for d, lo, hi in zip(d_axis, d_edges[:-1], d_edges[1:], strict=True):
                at = _e1_bound(int(d)) / ts
                if k_edges[0] < at < k_edges[-1]:  # as the single line: only within the grid
                    xs, ys = ([at, at], [lo, hi]) if k_first else ([lo, hi], [at, at])
                    ax.plot(xs, ys, color="k", ls=":", lw=1.5)
        elif xn == "k11" and np.isfinite(ts) and e11[0] < bound / ts < e11[-1]:
            ax.axvline(bound / ts, color="k", ls=":", lw=1.5, label=bound_text)
        elif yn == "k11" and np.isfinite(ts) and e23[0] < bound / ts < e23[-1]:
            ax.axhline(bound / ts, color="k", ls=":", lw=1.5, label=bound_text)
        if paper is not None and k11.size > 1 and k23.size > 1 and 0 < paper.sum() < paper.size:
            ax.contour(
                k11,
                k23,
                paper.astype(float),
                levels=[0.5],
                colors="gray",
                linestyles="--",
                linewidths=1.5,
            )
        if "sampled_spectral_radius" in ds and "delay_steps" in (xn, yn):
            # Across whole delays a contour would interpolate between robots that do not
            # exist: each delay's own crossings of radius 1, as steps.
            rho = np.asarray(ds["sampled_spectral_radius"], dtype=float)
            _delay_crossings(ax, rho, (k11, k23), (e11, e23), (log11, log23), xn == "delay_steps")
        elif "sampled_spectral_radius" in ds and k11.size > 1 and k23.size > 1:
            ax.contour(
                k11,
                k23,
                np.asarray(ds["sampled_spectral_radius"]).T,
                levels=[1.0],
                colors="c",
                linewidths=1.0,
            )
        ax.plot([best[xn]], [best[yn]], marker="*", ms=15, mfc="w", mec="k", mew=1.2, ls="none")
    lines = []
    if "k11" in (xn, yn) and "delay_steps" in (xn, yn):
        lines.append(
            ("k", ":", "k11·Ts = 2 sin(π / (2 (2d + 1))) (sampled-loop bound of the e1 channel "
             "at each delay d: 2, 1, 0.618, 0.445, ...)")
        )  # fmt: skip
    elif "k11" in (xn, yn):
        lines.append(
            (
                "k",
                ":",
                f"{bound_text} (sampled-loop bound of the e1 channel"
                + (f", {delay} step{'s' if delay > 1 else ''} of delay)" if delay else ")"),
            )
        )
    handles = [
        Line2D([], [], color=c, ls=s, label=lbl)
        for c, s, lbl in (
            *lines,
            (
                "c",
                "-",
                "sampled spectral radius = 1 (blue side: the linearised loop contracts)",
            ),
            *([("gray", "--", paper_label)] if paper is not None else []),
        )
    ]
    weight = float(ds.attrs.get("effort_weight", 0.0))
    effort = (
        f"; saturated {percent(best['saturated_fraction_mean'])}, effort weight {weight:g}"
        if weight and "saturated_fraction_mean" in best
        else ""
    )

    def named(n: str) -> str:
        return f"{n} = {best[n]:.3g} {gain_unit(n)}".rstrip()

    robot = robot_axes((xn, yn))
    choice = [n for n in (xn, yn) if n not in robot]
    star = (
        f"best cell: {named(xn)}, {named(yn)}"
        if not robot
        else (f"best {named(choice[0])} at its worst robot, " if choice else "the worst robot, ")
        + ", ".join(named(n) for n in robot)
    )
    handles.append(
        Line2D(
            [], [], marker="*", ms=12, mfc="w", mec="k", ls="none",
            label=f"{star} (converged {percent(best['converged_fraction'])}, ISE p95 "
            f"{best['ise_p95']:.3g} m² s{effort})",
        )
    )  # fmt: skip
    fig.legend(handles=handles, loc="lower center", ncol=2, bbox_to_anchor=(0.5, 0.005),
               fontsize=9, frameon=False)  # fmt: skip
    samples = np.asarray(ds["initial_pose"]).shape[0]
    attrs = dict(ds.attrs)
    attrs.setdefault("samples", samples)
    fig.suptitle(f"{ds.attrs.get('title', 'stability map')}", y=0.985, fontsize=13)
    fig.text(0.5, 0.905, map_subtitle(attrs), ha="center", va="center", fontsize=9.5)
    return fig


#: Two wheel-speed limits closer than this (relative to the larger) share one line: drawn apart,
#: the second would hide under the first.
_SAME_LIMIT = 0.03


def _wheel_limit_lines(robot: Any) -> list[tuple[float, str, dict[str, Any]]]:
    """The wheel-speed panel's limit lines ``(level, label, style)``: ``±v_max`` (a wheel reaches
    it driving straight) and ``±wheel_speed_max``, or one line naming both when they (nearly)
    coincide."""
    if robot is None:
        return []
    v, ws = float(robot.v_max), float(robot.wheel_speed_max)
    red = {"color": "r", "ls": ":"}
    magenta = {"color": "m", "ls": "--"}
    if np.isfinite(v) and np.isfinite(ws) and abs(v - ws) <= _SAME_LIMIT * max(v, ws):
        both = f"= {_g(v)} m/s" if v == ws else f"{_g(v)} ≈ {_g(ws)} m/s"
        return [(min(v, ws), f"±v_max, ±wheel_speed_max {both}", {"color": "m", "ls": "-."})]
    lines = []
    if np.isfinite(v):
        lines.append((v, f"±v_max {_g(v)} m/s", red))
    if np.isfinite(ws):
        lines.append((ws, f"±wheel_speed_max {_g(ws)} m/s", magenta))
    return lines


def plot_rollout(
    reference: Any,
    poses: F64,
    inputs: F64,
    robot: Any,
    path: str | os.PathLike[str],
    *,
    labels: list[str] | None = None,
    wheel_base_scale: float = 1.0,
    criteria: Criteria | None = None,
) -> None:
    """Reference and robot paths, the errors over time, and the wheels' ground speeds against
    the limits, for one or a few recorded rollouts (``poses (B, N+1, 3)``, ``inputs (B, N, 2)``).
    ``wheel_base_scale`` is the first rollout's real wheel base over the robot's (a
    :class:`~wmr_fast.Plant`'s ``s_B``), so that its wheels' speeds are the ones driven. With
    ``criteria`` the error panel shades the last window, where "converged" is decided."""
    fig = rollout_figure(
        reference, poses, inputs, robot, labels=labels, wheel_base_scale=wheel_base_scale,
        criteria=criteria,
    )  # fmt: skip
    _save(fig, path)


def rollout_figure(
    reference: Any,
    poses: F64,
    inputs: F64,
    robot: Any,
    *,
    labels: list[str] | None = None,
    wheel_base_scale: float = 1.0,
    criteria: Criteria | None = None,
) -> Any:
    """The :class:`matplotlib.figure.Figure` that :func:`plot_rollout` saves."""
    from ._core import Robot
    from .tracking import tracking_errors

    t = reference.t
    fig, ax = _figure(2, 2, figsize=(12, 9), layout="constrained")
    a = ax[0, 0]
    a.plot(reference.x, reference.y, "k--", lw=1.2, label="reference")
    for b in range(poses.shape[0]):
        name = labels[b] if labels else f"rollout {b}"
        (line,) = a.plot(poses[b, :, 0], poses[b, :, 1], lw=1.2, label=name)
        # The start dot in its line's colour.
        a.plot(poses[b, 0, 0], poses[b, 0, 1], "o", ms=5, color=line.get_color())
    a.set_aspect("equal", adjustable="datalim")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.set_title("paths")
    a.legend(fontsize=8)
    e = tracking_errors(reference, poses)
    for i, (label, unit) in enumerate((("e1", "m"), ("e2", "m"), ("e3", "rad"))):
        ax[0, 1].plot(t, e[0, :, i], label=f"{label} [{unit}]")
    if criteria is not None:
        start = max(float(t[0]), float(t[-1]) - criteria.window)
        ax[0, 1].axvspan(
            start, float(t[-1]), color="0.85", zorder=0,
            label=f"last {_g(float(t[-1]) - start)} s: converged if |(e1, e2)| ≤ "
            f"{_g(criteria.position_tol)} m\nand |e3| ≤ {_g(criteria.heading_tol)} rad throughout",
        )  # fmt: skip
    ax[0, 1].set_xlabel("t [s]")
    ax[0, 1].set_title("tracking error in the robot's frame (first rollout)")
    ax[0, 1].legend(fontsize=8)
    # The ground speeds the wheels drove (after the lag, the slip and a plant's scales), on the
    # real wheel base: the limits act on the commands, so slip may carry a wheel past them.
    L = (robot.wheel_base if robot is not None else Robot().wheel_base) * wheel_base_scale
    vr = inputs[0, :, 0] + inputs[0, :, 1] * L / 2
    vl = inputs[0, :, 0] - inputs[0, :, 1] * L / 2
    ax[1, 0].step(t[:-1], vr, where="post", label="right wheel v_R")
    ax[1, 0].step(t[:-1], vl, where="post", label="left wheel v_L")
    for level, label, style in _wheel_limit_lines(robot):
        for s in (1, -1):
            ax[1, 0].axhline(s * level, lw=1, label=label if s > 0 else None, **style)
    ax[1, 0].set_xlabel("t [s]")
    ax[1, 0].set_ylabel("wheel speed [m/s]")
    ax[1, 0].set_title("wheels' ground speeds as driven (the limits act on the commands)")
    ax[1, 0].legend()
    ax[1, 1].step(t[:-1], inputs[0, :, 0], where="post", label="v [m/s]")
    ax[1, 1].step(t[:-1], inputs[0, :, 1], where="post", label="w [rad/s]")
    ax[1, 1].plot(t, reference.v, "k--", lw=0.8, label="v_r")
    ax[1, 1].plot(t, reference.w, "k:", lw=0.8, label="w_r")
    ax[1, 1].set_xlabel("t [s]")
    ax[1, 1].set_title("driven inputs after the limits")
    ax[1, 1].legend()
    return fig


def plot_tune(result: TuneResult, path: str | os.PathLike[str], *, subtitle: str = "") -> None:
    """The search's progress and the held-out comparison of :func:`wmr_fast.tune`."""
    _save(tune_figure(result, subtitle=subtitle), path)


def tune_figure(result: TuneResult, *, subtitle: str = "") -> Any:
    """The :class:`matplotlib.figure.Figure` that :func:`plot_tune` saves: left, the best
    training tail ISE per generation (and the scenarios not converged, if any); right, each
    table row's held-out ISE per scenario (box: quartiles, whiskers 5-95 %, the p95 marked)."""
    fig, (a, b) = _figure(1, 2, figsize=(13, 5.2), layout="constrained")
    h = result.history
    n = [g.evaluations for g in h]
    a.plot(n, [g.tail_ise for g in h], color="C0", lw=1.5)
    a.set_xlabel("candidates evaluated")
    a.set_ylabel("best tail ISE so far [m² s] (mean of the worst 10 %)", color="C0")
    a.set_title(
        f"CMA-ES over {', '.join(result.params)}: {len(h)} generations, "
        f"{result.samples} training scenarios"
    )
    a.grid(alpha=0.3)
    if any(g.unconverged for g in h):
        t = a.twinx()
        t.step(n, [g.unconverged for g in h], where="post", color="C3", lw=1)
        t.set_ylabel("training scenarios not converged", color="C3")
    _table_panel(
        b, result.table, "held-out scenario",
        f"{result.validation_samples} held-out scenarios (seed {result.validation_seed}); red: p95",
    )  # fmt: skip
    if subtitle:
        fig.suptitle(subtitle, fontsize=9)
    return fig


def _table_panel(ax: Any, rows: list[Any], per: str, title: str) -> None:
    """Each table row's ISE per scenario (box: quartiles, whiskers 5-95 %, the p95 marked),
    with its converged share and p95 under its box."""
    data = [np.where(np.isfinite(r.ise), r.ise, np.nan) for r in rows]
    data = [d[np.isfinite(d)] if np.isfinite(d).any() else np.array([np.nan]) for d in data]
    ax.boxplot(data, whis=(5, 95), showfliers=False)
    for i, r in enumerate(rows, start=1):
        if np.isfinite(r.ise_p95):
            ax.plot(i, r.ise_p95, "v", color="C3", ms=7)
        ax.annotate(
            f"{percent(r.converged_fraction)} conv.\np95 {r.ise_p95:.3g}",
            (i, 0.0), xycoords=("data", "axes fraction"), xytext=(0, 4),
            textcoords="offset points", ha="center", va="bottom", fontsize=8,
        )  # fmt: skip
    ax.set_xticks(range(1, len(rows) + 1), [r.name for r in rows], rotation=15)
    ax.set_yscale("log")
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo / 2.5, hi)  # room for the labels under the boxes
    ax.set_ylabel(f"ISE per {per} [m² s]")
    ax.set_title(title)
    ax.grid(alpha=0.3, axis="y")


def plot_compare(
    rows: list[Any], path: str | os.PathLike[str], *, title: str, subtitle: str = ""
) -> None:
    """:func:`compare_figure` saved to ``path``."""
    _save(compare_figure(rows, title=title, subtitle=subtitle), path)


def compare_figure(rows: list[Any], *, title: str, subtitle: str = "") -> Any:
    """The :class:`matplotlib.figure.Figure` of :func:`wmr_fast.compare.against_peers`'s rows:
    each row's ISE per scenario, as the right panel of :func:`tune_figure`."""
    fig, ax = _figure(1, 1, figsize=(11.5, 5.2), layout="constrained")  # the subtitle's width
    _table_panel(ax, rows, "scenario", title)
    if subtitle:
        fig.suptitle(subtitle, fontsize=9)
    return fig
