"""``wmr-fast report DIR``: one self-contained HTML page from a sweep's output folder.

The page holds the map (``map.png``, inlined), the best gains ready to paste (Python and the
command line), the warnings, rollouts of the best cell's worst scenarios (re-run from the map's
own scenarios, so they are the rollouts the statistics came from), and a table of the best cells.
Every image is inlined as base64: the page is one file that can be mailed or archived.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ._format import percent
from .maps import map_attr

__all__ = ["ReportError", "build_report", "write_report", "TOP_CELLS", "WORST_SCENARIOS"]

#: Rows of the table of the best cells.
TOP_CELLS = 10
#: Scenarios of the best cell drawn in the rollout picture.
WORST_SCENARIOS = 3


class ReportError(ValueError):
    """The folder is not a sweep's output (a file is missing or unreadable)."""


def _inputs(m: Any) -> dict[str, Any]:
    """The reference, robot, law, criteria, noise and seed a map was made with."""
    from . import _core
    from .config import Criteria, Law, Noise

    a = m.attrs
    ref = map_attr(a, "reference")
    arrays = tuple(
        np.ascontiguousarray(x, dtype=float)
        for x in (m.time, *(m.reference[k] for k in ("reference_x", "reference_y",
                  "reference_theta", "reference_v", "reference_w")))
    )  # fmt: skip
    # The pickling constructor: the very samples the sweep ran, bit for bit.
    reference = _core.Reference._from_state(
        ref["kind"], [float(v) for v in ref["params"].values()], float(ref["ts"]),
        float(ref["direction"]), arrays,  # type: ignore[arg-type]
        None if ref.get("origin") is None else json.dumps(ref["origin"]),
    )  # fmt: skip
    robot = map_attr(a, "robot")
    noise = map_attr(a, "noise")
    return {
        "reference": reference,
        "robot": None if robot is None else _core.Robot(**robot),
        "law": Law(**map_attr(a, "law")),
        "criteria": Criteria(**map_attr(a, "criteria")),
        "noise": Noise(**{**noise, "pose_std": tuple(noise["pose_std"])}),
        "seed": int(map_attr(a, "seed")),
    }


def _png(fig: Any) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return base64.b64encode(buf.getvalue()).decode()


def _num(x: Any, digits: int = 4) -> str:
    x = float(x)
    if math.isnan(x):
        return "–"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    return f"{x:.{digits}g}"


def _table(headers: list[str], rows: list[list[str]], cls: str = "") -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _top_cells(m: Any, n: int, effort_weight: float | None = None) -> list[list[str]]:
    from .maps import ranked_cells, scores

    order = ranked_cells(m, effort_weight)[:n]
    score = scores(m, effort_weight)
    rows = []
    for rank, flat in enumerate(order, 1):
        i, j = np.unravel_index(int(flat), (m.x.size, m.y.size))
        c = {k: v[i, j] for k, v in m.cells.items()}
        rows.append(
            [
                str(rank),
                _num(m.x[i]),
                _num(m.y[j]),
                percent(c["converged_fraction"]),
                percent(c["diverged_fraction"]),
                _num(c["ise_median"]),
                _num(c["ise_p95"]),
                _num(c["settling_time_median"]),
                percent(c["saturated_fraction_mean"]),
                _num(score[flat]),
                _num(c.get("sampled_spectral_radius", np.nan)),
            ]
        )
    return rows


def _star_noun(xn: str, yn: str) -> str:
    """What the map's star is, as the subject of a sentence."""
    from .maps import robot_axes

    robot = robot_axes((xn, yn))
    if len(robot) == 2:
        return "At the robot they fare worst on, these gains"
    return "At its worst robot, the best cell" if robot else "The best cell"


def _top_title(n: int, xn: str, yn: str) -> str:
    """The heading of the table of :func:`~wmr_fast.maps.ranked_cells`."""
    from .maps import robot_axes

    robot = robot_axes((xn, yn))
    if len(robot) == 2:
        return f"The {n} robots these gains fare worst on"
    if robot:
        choice = xn if yn in robot else yn
        return f"The {n} best values of {choice}, each at its worst robot"
    return f"The {n} best cells"


def _python_snippet(
    inputs: dict[str, Any], gains: list[list[float]], pose: Any, plant: Any, sample: int
) -> str:
    from .config import Criteria
    from .recipe import law_python, reference_python, robot_python

    ref = reference_python(inputs["reference"])
    k = "[" + ", ".join("[" + ", ".join(repr(float(x)) for x in row) + "]" for row in gains) + "]"
    noise, criteria = inputs["noise"], inputs["criteria"]
    extra = "" if plant is None else ", plant=plant"
    if not noise.is_off:  # the scenario's own noise streams: sample `sample`
        extra += f", noise=w.{noise!r}, seed={inputs['seed']}, first_sample={sample}"
    if criteria != Criteria():
        extra += f", criteria=w.{criteria!r}"
    lines = [
        "import wmr_fast as w",
        "",
        f"K = {k}",
        f"ref = {ref}" if ref else "ref = ...  # the sweep's reference (no recipe rebuilds it)",
        f"robot = {robot_python(inputs['robot'])}",
        f"r = w.simulate(ref, K, [{', '.join(repr(float(x)) for x in pose)}], robot=robot, "
        f"law={law_python(inputs['law'])}, record=True{extra})",
    ]
    if plant is not None:  # the scenario's robot (delay, wheel-base and wheel scales)
        lines.insert(
            -1,
            f"plant = w.Plant(delay_steps={int(plant[0])}, wheel_base_scale={float(plant[1])!r}, "
            f"wheel_scale=({float(plant[2])!r}, {float(plant[3])!r}))",
        )
    return "\n".join(lines).replace("math.inf", "float('inf')")


def _plant_flags(row: Any) -> list[str]:
    """The simulate flags of one scenario's robot, a row ``(delay, wheel-base scale, right and
    left wheel scales)`` of a map's plant table (the Python lines' ``plant``)."""
    if row is None:
        return []
    out = []
    if int(row[0]) != 0:
        out.append(f"--delay {int(row[0])}")
    if float(row[1]) != 1.0:
        out.append(f"--wheel-base-scale {float(row[1])!r}")
    if (float(row[2]), float(row[3])) != (1.0, 1.0):
        out.append(f"--wheel-scale {float(row[2])!r},{float(row[3])!r}")
    return out


def _cli_snippet(
    inputs: dict[str, Any], gains: list[list[float]], pose: Any, plant: Any, sample: int
) -> tuple[str, str | None]:
    """The ``wmr-fast simulate`` line of the worst scenario, and the ``reference.toml`` it
    names (or None); the reference and robot flags only where they rebuild the map's own."""
    from .recipe import law_flags, reference_cli, robot_flags

    k = ", ".join("[" + ", ".join(f"{float(x)!r}" for x in row) + "]" for row in gains)
    parts = ["wmr-fast simulate", f'--gains "[{k}]"']
    recipe = reference_cli(inputs["reference"], inputs["robot"])
    toml = None
    if recipe is not None:
        parts += recipe[0]
        toml = recipe[1]
    parts += robot_flags(inputs["robot"]) or []
    parts.append(f"--pose={','.join(repr(float(x)) for x in pose)}")
    parts += law_flags(inputs["law"])
    noise = inputs["noise"]
    if not noise.is_off:
        if any(noise.pose_std):
            parts.append(f"--pose-noise {','.join(repr(float(x)) for x in noise.pose_std)}")
        if noise.slip_std:
            parts.append(f"--slip {noise.slip_std!r}")
        if noise.lag_tau:
            parts.append(f"--lag {noise.lag_tau!r}")
        parts.append(f"--seed {inputs['seed']} --first-sample {sample}")
    parts += _plant_flags(plant)
    from dataclasses import fields

    from .config import Criteria

    for f in fields(Criteria):  # what counts as converged, where not the default
        value = getattr(inputs["criteria"], f.name)
        if value != f.default:
            parts.append(f"--{f.name.replace('_', '-')} {float(value)!r}")
    line = " ".join(parts) + " --out run"
    if recipe is None:
        line += "  # add the sweep's --reference and robot flags: no flags rebuild this map's"
    return line, toml


_CSS = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; margin: 2em auto;
       max-width: 1200px; padding: 0 1em; color: #1d1d1f; background: #fff; }
h1 { font-size: 1.6em; margin-bottom: .2em; } h2 { margin-top: 1.6em; font-size: 1.25em; }
.sub { color: #555; white-space: pre-line; }
img { max-width: 100%; border: 1px solid #ddd; }
pre { background: #f4f5f7; padding: .8em 1em; overflow-x: auto; border-radius: 4px; }
table { border-collapse: collapse; margin: .5em 0; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: right; }
th { background: #eef1f5; } tr.best td { font-weight: bold; }
.warn { background: #fff4d6; border-left: 4px solid #e0a800; padding: .5em 1em; margin: .4em 0; }
.ok { background: #e7f6ea; border-left: 4px solid #2e9d47; padding: .5em 1em; }
"""


def build_report(folder: str | os.PathLike[str]) -> str:
    """The HTML page of the sweep written to ``folder`` (``map.nc`` and ``summary.json``;
    ``map.png`` if present, else it is drawn)."""
    from .maps import MapData, best_gains, best_law, cell_plant, gain_unit, holds_text
    from .plot import map_figure, map_subtitle, rollout_figure
    from .simulate import simulate

    folder = Path(folder)
    if (folder / "tuned.json").is_file() and not (folder / "summary.json").exists():
        raise ReportError(
            f"report: {str(folder)!r} holds a tune's results (tuned.json, tune.png, "
            "margins.png), not a sweep's: report reads the folder of wmr-fast sweep --out"
        )
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError) as exc:
        raise ReportError(f"report: {str(folder)!r} has no readable summary.json ({exc})") from None
    try:
        m = MapData.from_netcdf(folder / "map.nc")
    except (OSError, KeyError, ValueError) as exc:
        raise ReportError(f"report: {str(folder)!r} has no readable map.nc ({exc})") from None
    if (folder / "map.png").is_file():
        map_png = base64.b64encode((folder / "map.png").read_bytes()).decode()
    else:
        map_png = _png(map_figure(m))
    best = summary["best"]
    inputs = _inputs(m)
    gains = best.get("gains")
    if gains is None:  # a summary from before best.gains
        gains = best_gains(m, best)
    xn, yn = m.names
    weight = float(summary.get("effort_weight", m.attrs.get("effort_weight", 0.0)))

    # The best cell's scenarios, re-run: the worst by ISE (diverged first), then by final error.
    from .plant import Plant

    poses = m.initial_pose
    table = cell_plant(m, best)  # on a map over the robot: the best cell's robot
    plant = None if table is None else Plant.from_table(table)

    def plant_of(sample: int) -> Any:  # a scenario's row: its own, or the one shared
        return None if table is None else table[min(sample, len(table) - 1)]

    inputs = {**inputs, "law": best_law(m, best)}
    r = simulate(
        inputs["reference"], gains, poses, robot=inputs["robot"], law=inputs["law"],
        record=True, criteria=inputs["criteria"], noise=inputs["noise"], seed=inputs["seed"],
        plant=plant,
    )  # fmt: skip
    final = np.hypot(r.final_error[:, 0], r.final_error[:, 1])
    worst = np.lexsort((-final, -np.nan_to_num(r.ise, posinf=np.finfo(float).max)))
    worst = worst[: min(WORST_SCENARIOS, len(r))]
    assert r.poses is not None and r.inputs is not None
    fig = rollout_figure(
        inputs["reference"], r.poses[worst], r.inputs[worst], inputs["robot"],
        labels=[f"scenario {s} (ISE {_num(r.ise[s], 3)})" for s in worst],
        wheel_base_scale=1.0 if table is None else float(plant_of(int(worst[0]))[1]),
        criteria=inputs["criteria"],
    )  # fmt: skip
    rollout_png = _png(fig)
    scen_rows = [
        [
            str(int(s)),
            ", ".join(_num(x, 3) for x in poses[s]),
            _num(r.ise[s]),
            _num(final[s], 3),
            "yes" if r.converged[s] else ("diverged" if r.diverged[s] else "no"),
            _num(r.settling_time[s], 3),
            percent(r.saturated_fraction[s]),
        ]
        for s in worst
    ]
    warnings = summary.get("warnings", [])
    warn_html = (
        "".join(f'<div class="warn">⚠ {html.escape(w)}</div>' for w in warnings)
        if warnings
        else '<div class="ok">The best cell converged in every scenario and lies inside the '
        "grid.</div>"
    )
    # The worst scenario: its pose, its robot when the map has a plant, its noise streams.
    sample0 = int(worst[0]) if len(worst) else 0
    pose0 = poses[sample0]
    plant0 = plant_of(sample0)
    k_text = "[" + ", ".join("[" + ", ".join(f"{x:.6g}" for x in row) + "]" for row in gains) + "]"
    cli_line, toml = _cli_snippet(inputs, gains, pose0, plant0, sample0)
    cli_html = (
        [
            "<p>or the command line, with this saved as <code>reference.toml</code>:</p>",
            f"<pre>{html.escape(toml)}</pre>",
        ]
        if toml
        else ["<p>or the command line:</p>"]
    ) + [f"<pre>{html.escape(cli_line)}</pre>"]
    timings = summary.get("timings", {})
    title = "wmr_fast stability map report"
    top = _top_cells(m, TOP_CELLS, weight)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{title}</title><style>{_CSS}</style></head><body>",
        f"<h1>{title}</h1>",
        f'<p class="sub">{html.escape(map_subtitle(m.attrs))}<br>'
        f"{m.x.size} × {m.y.size} cells over {xn} ∈ [{_num(m.x[0])}, {_num(m.x[-1])}] "
        f"{html.escape(gain_unit(xn))}, {yn} ∈ [{_num(m.y[0])}, {_num(m.y[-1])}] "
        f"{html.escape(gain_unit(yn))} · from {html.escape(str(folder))}</p>",
        "<h2>Best gains</h2>",
        # The summary's score reads "lexicographic: max converged_fraction, then ...".
        f"<p>Score, {html.escape(summary.get('score', ''))}. {_star_noun(xn, yn)} "
        f"converged in <b>{percent(best['converged_fraction'])}</b> of its scenarios "
        f"(ISE median {_num(best['ise_median'])}, p95 {_num(best['ise_p95'])} m² s; settling "
        f"median {_num(best['settling_time_median'])} s; saturated in "
        f"{percent(best['saturated_fraction_mean'])} of the steps on average; effort weight "
        f"{weight:g}), law "
        f"<b>{html.escape(inputs['law'].name)}</b>.</p>",
        f"<pre>K = {k_text}</pre>",
        *(
            [f"<p>{html.escape(held[0].upper() + held[1:])}.</p>"]
            if (held := holds_text(m, best))
            else []
        ),  # fmt: skip
        warn_html,
        f"<p>Ready to paste (Python): the worst scenario, {sample0}, as the map ran it.</p>",
        f"<pre>{html.escape(_python_snippet(inputs, gains, pose0, plant0, sample0))}</pre>",
        *cli_html,
        "<h2>The map</h2>",
        f'<img alt="stability map" src="data:image/png;base64,{map_png}">',
        "<h2>The best cell's worst scenarios</h2>",
        f"<p>The {len(worst)} of {len(r)} scenarios with the largest ISE for the best gains, "
        "re-run from the map's own initial poses.</p>",
        _table(
            [
                "scenario",
                "initial pose x, y, θ",
                "ISE [m² s]",
                "final |e| [m]",
                "converged",
                "settling [s]",
                "saturated",
            ],
            scen_rows,
        ),  # fmt: skip
        f'<img alt="rollouts of the worst scenarios" src="data:image/png;base64,{rollout_png}">',
        f"<h2>{html.escape(_top_title(len(top), xn, yn))}</h2>",
        _table(
            [
                "rank",
                *(f"{n} [{gain_unit(n)}]" if gain_unit(n) else n for n in (xn, yn)),
                "converged",
                "diverged",
                "ISE median",
                "ISE p95",
                "settling median [s]",
                "saturated",
                f"score (ISE p95 + {weight:g} × saturated)" if weight else "score (ISE p95)",
                "sampled radius",
            ],
            top,
            "cells",
        ),  # fmt: skip
        "<p>Medians are <code>numpy.median</code> and p95 <code>numpy.quantile</code> over the "
        "cell's scenarios; a diverged scenario counts as ∞. The sampled radius is the spectral "
        "radius of the linearised sampled loop over the run (below 1: it contracts). The model "
        "and its conventions: <code>docs/MODEL.md</code>.</p>",
    ]
    if timings:
        parts.append(
            f'<p class="sub">Sweep: {_num(timings.get("robot_steps", 0))} robot-steps'
            + (
                f" ({_num(ran)} of them in this run, the rest from its checkpoint)"
                if (ran := timings.get("robot_steps_run")) is not None
                and ran != timings.get("robot_steps")
                else ""
            )
            + f" in {_num(timings.get('tiles_s', 0), 3)} s; wmr_fast "
            f"{html.escape(str(map_attr(m.attrs, 'version')))}.</p>"
        )
    parts.append("</body></html>")
    return "\n".join(parts).replace("<tr><td>1</td>", '<tr class="best"><td>1</td>', 1)


def write_report(folder: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> Path:
    """Writes :func:`build_report`'s page to ``out`` (default ``folder/report.html``)."""
    from .checkpoint import atomic_write_bytes

    path = Path(out) if out is not None else Path(folder) / "report.html"
    atomic_write_bytes(path, build_report(folder).encode())
    return path
