"""The pictures say what they show: the best cell marked on the map, a subtitle with the
reference, robot, fixed gains, law and scenarios, readable colour-bar ticks, the paper's rule
explained; rollout start dots in their lines' colours, and the window that decides convergence."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.colors import to_rgba

import wmr_fast as w
from wmr_fast.maps import best_cell
from wmr_fast.plot import map_figure, map_subtitle, plot_map, rollout_figure

REF = w.Reference.figure_eight(duration=6.0)
BASE = [[0.0, 0.0, 0.0], [0.0, 5.0, 0.0]]


def _map() -> w.MapData:
    return w.run_sweep(
        REF, np.geomspace(0.5, 40, 5), np.geomspace(0.5, 40, 4), samples=6, seed=2,
        base_gains=BASE, robot=w.Robot.small(),
    )  # fmt: skip


def _texts(fig: Any) -> str:
    from matplotlib.text import Text

    return " ".join(t.get_text() for t in fig.findobj(Text))


def test_the_map_marks_the_best_cell_in_every_panel() -> None:
    ds = _map()
    best = best_cell(ds)
    fig = map_figure(ds)
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(panels) == 3
    for ax in panels:
        stars = [ln for ln in ax.get_lines() if ln.get_marker() == "*"]
        assert len(stars) == 1, ax.get_title()
        x, y = stars[0].get_data()
        assert (float(x[0]), float(y[0])) == (best["k11"], best["k23"])
    assert f"k11 = {best['k11']:.3g}" in _texts(fig)


def test_the_subtitle_says_reference_robot_fixed_gains_law_and_scenarios() -> None:
    ds = _map()
    text = _texts(map_figure(ds))
    sub = map_subtitle(ds.attrs)
    assert sub in text
    speed = float(np.abs(REF.v).max())
    for part in (f"reference figure_eight (Ts 0.033 s, 6.01 s, |v_r| ≤ {speed:.3g} m/s)",
                 "v_max 0.495 m/s",
                 "w_max 6.19 rad/s", "a_max 1 m/s²", "k12=0 k13=0 k21=0 k22=5", "law linear",
                 "6 scenarios per cell", "±0.2 m, ±0.2 m, ±0.5 rad", "seed 2"):  # fmt: skip
        assert part in sub, (part, sub)
    no_limits = w.run_sweep(REF, [1.0, 2.0], [1.0, 2.0], samples=2, law="nonlinear",
                            noise=w.Noise(slip_std=0.1))  # fmt: skip
    sub = map_subtitle(no_limits.attrs)
    assert "robot without limits" in sub and "law nonlinear (g=85)" in sub
    assert "noise slip_std 0.1" in sub and "converged:" not in sub  # the default criteria
    loose = w.sweep(REF, [1.0, 2.0], [1.0, 2.0], samples=2,
                    criteria=w.Criteria(position_tol=0.08, window=0.5))  # fmt: skip
    assert "converged: within 0.08 m, 0.05 rad over the last 0.5 s" in map_subtitle(loose.attrs)


def test_colour_bars_read_as_percent_and_as_the_radius_itself() -> None:
    fig = map_figure(_map())
    bars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert len(bars) == 3
    fig.canvas.draw()
    conv = [t.get_text() for t in bars[0].get_yticklabels()]
    assert "100%" in conv and "0%" in conv
    rho = [t.get_text() for t in bars[2].get_yticklabels() if t.get_text()]
    assert "1" in rho and all(not t.startswith("-") for t in rho), rho  # radii, not log10


def test_the_legend_explains_the_paper_s_rule() -> None:
    text = _texts(map_figure(_map()))
    assert (
        "the paper's k11 rule (eqs. 15-17 as printed, k23 taken as 0; not a stability verdict)"
        in text
    )
    assert "k11·Ts = 2" in text and "best cell:" in text
    # A map of another law (RAMSETE's constants): the linear law's rule has no place on it.
    ram = w.sweep(REF, axes={"b": [1.0, 4.0], "zeta": [0.3, 0.7]}, law=w.Law.ramsete(),
                  samples=2)  # fmt: skip
    text = _texts(map_figure(ram))
    assert "the paper's k11 rule" not in text and "best cell:" in text


def test_plot_map_writes_a_png(tmp_path: Path) -> None:
    plot_map(_map(), tmp_path / "m.png")
    assert (tmp_path / "m.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_rollout_start_dots_match_their_lines() -> None:
    poses = [[1.1, 0.8, 0.0], [1.0, 0.9, 0.5], [1.4, 0.7, -1.0]]
    r = w.simulate(REF, [[2.0, 0, 0], [0, 5.0, 5.0]], poses, robot=w.Robot.small(), record=True)
    assert r.poses is not None and r.inputs is not None
    fig = rollout_figure(REF, r.poses, r.inputs, w.Robot.small())
    ax = fig.axes[0]
    lines = [ln for ln in ax.get_lines() if ln.get_label().startswith("rollout")]
    dots = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
    assert len(lines) == len(dots) == 3
    for line, dot, p in zip(lines, dots, poses, strict=True):
        assert to_rgba(dot.get_color()) == to_rgba(line.get_color())
        assert (float(dot.get_xdata()[0]), float(dot.get_ydata()[0])) == (p[0], p[1])
    assert len({to_rgba(ln.get_color()) for ln in lines}) == 3


def test_the_error_panel_shades_the_window_that_decides_convergence() -> None:
    r = w.simulate(REF, [[2.0, 0, 0], [0, 5.0, 5.0]], [1.1, 0.8, 0.0], record=True)
    assert r.poses is not None and r.inputs is not None
    criteria = w.Criteria(position_tol=0.05, heading_tol=0.1, window=0.5)
    ax = rollout_figure(REF, r.poses, r.inputs, None, criteria=criteria).axes[1]
    (span,) = ax.patches
    x = span.get_x()  # an axvspan is a Rectangle over the window's times
    assert (x, x + span.get_width()) == pytest.approx((REF.t[-1] - 0.5, REF.t[-1]))
    label = span.get_label()
    assert "last 0.5 s" in label and "0.05 m" in label and "0.1 rad" in label
    # The whole run when the window is longer; nothing without criteria.
    ax = rollout_figure(REF, r.poses, r.inputs, None, criteria=w.Criteria(window=1e3)).axes[1]
    assert ax.patches[0].get_x() == REF.t[0]
    assert not rollout_figure(REF, r.poses, r.inputs, None).axes[1].patches


def _limit_lines(fig: Any) -> list[tuple[float, str, Any, Any]]:
    """The wheel-speed panel's horizontal limit lines above zero: (level, label, colour, style)."""
    ax = fig.axes[2]
    out = []
    for ln in ax.get_lines():
        y = np.asarray(ln.get_ydata(), dtype=float)
        if ln.get_label().startswith("right") or ln.get_label().startswith("left"):
            continue
        if y.size == 2 and y[0] == y[1] and y[0] > 0:
            out.append((float(y[0]), ln.get_label(), to_rgba(ln.get_color()), ln.get_linestyle()))
    return out


def test_rollout_limit_lines_are_labelled_and_never_hide_each_other() -> None:
    """v_max and wheel_speed_max each have a labelled line of their own style, or, equal or
    within 3 %, one line naming both (Robot.small() has both 0.495 m/s)."""
    gains = [[2.0, 0, 0], [0, 5.0, 5.0]]
    for robot, want in [
        (w.Robot.small(), [(0.495, "±v_max, ±wheel_speed_max = 0.495 m/s")]),
        (
            w.Robot(0.16, v_max=0.495, w_max=6.19, a_max=1.0, wheel_speed_max=0.49),
            [(0.49, "±v_max, ±wheel_speed_max 0.495 ≈ 0.49 m/s")],
        ),
        (
            w.Robot(0.16, v_max=0.495, w_max=6.19, a_max=1.0, wheel_speed_max=0.4),
            [(0.495, "±v_max 0.495 m/s"), (0.4, "±wheel_speed_max 0.4 m/s")],
        ),
        (w.Robot(0.16, v_max=0.495), [(0.495, "±v_max 0.495 m/s")]),
    ]:
        r = w.simulate(REF, gains, [1.1, 0.8, 0.0], robot=robot, record=True)
        assert r.poses is not None and r.inputs is not None
        fig = rollout_figure(REF, r.poses, r.inputs, robot)
        lines = _limit_lines(fig)
        assert [(level, label) for level, label, _, _ in lines] == want, lines
        assert len({(c, s) for _, _, c, s in lines}) == len(lines)  # told apart by style
        legend = [t.get_text() for t in fig.axes[2].get_legend().get_texts()]
        assert all(label in legend for _, label in want), legend


def test_rollout_wheel_speeds_are_the_ground_speeds_on_the_real_wheel_base() -> None:
    # No slip, lag or wheel scale: the wheels drive their limited commands, so on the real wheel
    # base (s_B L) the panel's speeds stay within wheel_speed_max; on the controller's L they
    # would not (the body turns at (v_R - v_L) / (s_B L)).
    robot, plant = w.Robot.small(), w.Plant(wheel_base_scale=0.7)
    r = w.simulate(REF, [[2.0, 0, 0], [0, 5.0, 5.0]], [1.1, 0.8, 0.0], robot=robot, record=True,
                   plant=plant)  # fmt: skip
    assert r.poses is not None and r.inputs is not None

    def top(scale: float) -> float:
        fig = rollout_figure(REF, r.poses, r.inputs, robot, wheel_base_scale=scale)
        ax = fig.axes[2]
        wheels = [ln for ln in ax.get_lines() if ln.get_label().endswith(("v_R", "v_L"))]
        assert len(wheels) == 2
        return max(float(np.abs(ln.get_ydata()).max()) for ln in wheels)

    limit = robot.wheel_speed_max
    assert 0.99 * limit <= top(0.7) <= limit * (1 + 1e-12)
    assert top(1.0) > 1.05 * limit
