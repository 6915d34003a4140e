"""Maps over a law's own parameters (issue 13): RAMSETE's ``b`` and ``zeta``, the LTV/LQR
tolerances; each cell is the law with those constants, run on the map's scenarios."""

from __future__ import annotations

import numpy as np
import pytest

import wmr_fast as w
from wmr_fast import Law


@pytest.fixture(scope="module")
def ref() -> w.Reference:
    return w.Reference.figure_eight(duration=12.0)


@pytest.mark.parametrize(
    ("law", "axes"),
    [
        (Law.ramsete(), {"b": [0.5, 2.0, 9.0], "zeta": [0.2, 0.7]}),
        (Law.ltv(), {"q2": [0.05, 0.5], "r2": [0.5, 2.0, 8.0]}),
        (Law.lqr(), {"q1": [0.05, 0.5], "q3": [0.5, 4.0]}),
        (Law("nonlinear"), {"g": [10.0, 85.0], "k23": [1.0, 6.0]}),
    ],
)
def test_each_cell_is_the_law_with_its_constants(ref, law: Law, axes) -> None:
    robot = w.Robot.small()
    ds = w.sweep(ref, axes=axes, law=law, robot=robot, samples=12, seed=4)
    (xn, xs), (yn, ys) = axes.items()
    assert ds.converged_fraction.dims == (xn, yn)
    assert ds[xn].attrs["units"] and ds[yn].attrs["units"]
    poses = ds.initial_pose.values
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            cell_law, gains = law, np.zeros(6)
            for name, value in ((xn, x), (yn, y)):
                if name.startswith("k"):
                    gains[["k11", "k12", "k13", "k21", "k22", "k23"].index(name)] = value
                else:
                    cell_law = cell_law.with_param(name, value)
            r = w.simulate(ref, gains.reshape(2, 3), poses, law=cell_law, robot=robot, seed=4)
            ise = np.where(r.diverged, np.inf, r.ise)
            assert ds.converged_fraction.values[i, j] == r.converged.mean()
            assert ds.ise_median.values[i, j] == np.median(ise)
            lin = w.analysis.sampled_spectral_radius(gains, ref, law=cell_law)
            assert ds.sampled_spectral_radius.values[i, j] == lin


def test_law_axes_refuse_what_means_nothing(ref) -> None:
    with pytest.raises(ValueError, match="'b' is a parameter of the 'ramsete'"):
        w.sweep(ref, axes={"b": [1, 2], "k11": [1, 2]}, samples=2)
    with pytest.raises(ValueError, match="not of 'ltv'"):
        w.sweep(ref, axes={"q1": [1, 2], "zeta": [0.1, 0.2]}, law=Law.ltv(), samples=2)
    with pytest.raises(ValueError, match="did you mean b"):
        w.sweep(ref, axes={"bb": [1, 2], "zeta": [0.1, 0.2]}, law=Law.ramsete(), samples=2)
    with pytest.raises(ValueError, match=r"unknown law 'ramset' \(did you mean ramsete\?\)"):
        w.simulate(ref, [[1, 0, 0], [0, 5, 5]], [0, 0, 0], law="ramset")
    with pytest.raises(ValueError, match=r"'zetta' \(did you mean zeta\?\) is not a parameter"):
        Law.ramsete().with_param("zetta", 0.5)
    with pytest.raises(ValueError, match="sets its own gains"):
        w.sweep(ref, axes={"b": [1, 2], "k11": [1, 2]}, law=Law.ramsete(), samples=2)
    with pytest.raises(ValueError, match="sets its own gains"):
        w.sweep(ref, [1, 2], [1, 2], law="ltv", samples=2)
    # A value outside the law's domain is refused by the law, naming it.
    with pytest.raises(ValueError, match="zeta"):
        w.sweep(ref, axes={"b": [1, 2], "zeta": [0.5, 1.0]}, law=Law.ramsete(), samples=2)


def test_an_edge_at_the_end_of_a_constant_s_range_suggests_nothing_beyond_it(ref) -> None:
    from wmr_fast.maps import best_cell_warnings

    ds = w.sweep(ref, axes={"b": [1.0, 2.0], "zeta": [0.5, 0.99]}, law=Law.ramsete(), samples=2)
    # RAMSETE's zeta must stay below 1: no wider range past it, the bound named instead.
    (text,) = [t for t in best_cell_warnings(ds, {"b": 1.0, "zeta": 0.99}) if "zeta" in t]
    assert "zeta = 0.99" in text and "must be in (0, 1)" in text and "--axis" not in text
    # Inside the range the usual suggestion, which the law takes.
    ds = w.sweep(ref, axes={"b": [1.0, 2.0], "zeta": [0.2, 0.3, 0.4]}, law=Law.ramsete(),
                 samples=2)  # fmt: skip
    (text,) = [t for t in best_cell_warnings(ds, {"b": 1.5, "zeta": 0.4}) if "zeta" in t]
    top = float(text.split("--axis zeta=")[1].split(":")[1])
    assert 0.4 < top < 1.0 and Law.ramsete(zeta=top).zeta == top
    # b's suggestion toward 0 stays positive, as the law needs.
    (text,) = [t for t in best_cell_warnings(ds, {"b": 1.0, "zeta": 0.3}) if "b = 1" in t]
    assert Law.ramsete(b=float(text.split("--axis b=")[1].split(":")[0])).b > 0


def test_the_report_reruns_and_pastes_the_best_cell_s_constants(tmp_path) -> None:
    # The map's law attribute holds the base constants (b = 2, zeta = 0.7); the report's
    # rollouts and pasted lines must be the best cell's, which lies elsewhere on this grid.
    import json

    from wmr_fast import cli
    from wmr_fast.report import build_report

    out = tmp_path / "m"
    argv = ["sweep", "--law", "ramsete", "--axis", "b=0.5:20:4", "--axis", "zeta=0.1:0.9:3:lin",
            "--samples", "8", "--duration", "8", "--out", str(out)]  # fmt: skip
    assert cli.main(argv) == 0
    best = json.loads((out / "summary.json").read_text())["best"]
    assert (best["b"], best["zeta"]) != (2.0, 0.7)
    page = build_report(out)
    assert f"--law-param b={best['b']!r} --law-param zeta={best['zeta']!r}" in page, page[:2000]
    assert f"zeta={best['zeta']!r}, g=85.0, b={best['b']!r}" in page
