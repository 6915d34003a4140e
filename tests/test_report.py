"""``wmr-fast report DIR``: one self-contained HTML page from a sweep's output, rendered in a
headless browser (skipped where none is installed)."""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import wmr_fast as w
from wmr_fast import cli
from wmr_fast.maps import MapData
from wmr_fast.report import _inputs, build_report

SWEEP = ["--k11", "0.5:20:4", "--k23", "1:40:3", "--samples", "6", "--duration", "6",
         "--threads", "1"]  # fmt: skip


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sweep")
    assert cli.main(["sweep", "--out", str(out), *SWEEP, "--slip", "0.02"]) == 0
    return out


def test_the_page_is_self_contained(sweep_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["report", str(sweep_dir)]) == 0
    assert f"wrote {sweep_dir / 'report.html'}" in capsys.readouterr().out
    page = (sweep_dir / "report.html").read_text()
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', page)
    assert len(images) == 2  # the map and the worst scenarios' rollouts
    for b64 in images:
        assert base64.b64decode(b64)[:8] == b"\x89PNG\r\n\x1a\n"
    # Nothing is fetched from elsewhere.
    assert not re.search(r'(src|href)="(?!data:)', page)
    assert "<h2>Best gains</h2>" in page and "K = [[" in page
    assert "wmr-fast simulate --gains " in page and "w.simulate(ref, K" in page
    assert "The 10 best cells" in page and "worst scenarios" in page
    assert page.count("<tr") >= 10


def test_the_map_png_is_inlined_as_written(sweep_dir: Path, tmp_path: Path) -> None:
    page = build_report(sweep_dir)
    png = base64.b64encode((sweep_dir / "map.png").read_bytes()).decode()
    assert png in page
    # Without map.png the page draws the map itself.
    for name in ("map.nc", "summary.json"):
        shutil.copy(sweep_dir / name, tmp_path / name)
    assert page.count("data:image/png") == build_report(tmp_path).count("data:image/png")


def test_the_rollouts_are_the_map_s_own(sweep_dir: Path) -> None:
    """The report re-runs the best cell from the map's inputs (noise included): its statistics
    are the cell's."""
    import json

    m = MapData.from_netcdf(sweep_dir / "map.nc")
    best = json.loads((sweep_dir / "summary.json").read_text())["best"]
    inp = _inputs(m)
    assert inp["noise"].slip_std == 0.02
    r = w.simulate(
        inp["reference"], best["gains"], m.initial_pose, robot=inp["robot"], law=inp["law"],
        criteria=inp["criteria"], noise=inp["noise"], seed=inp["seed"],
    )  # fmt: skip
    assert np.median(r.ise) == best["ise_median"]
    assert r.converged.mean() == best["converged_fraction"]


def test_a_folder_without_a_sweep_is_a_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wmr-fast: error: report:") and err.count("\n") == 1, err


def _browser() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        if path := shutil.which(name):
            return path
    return None


def test_the_page_renders_in_a_headless_browser(sweep_dir: Path, tmp_path: Path) -> None:
    browser = _browser()
    if browser is None:
        pytest.skip("no chromium installed (apt-get install chromium) to render the report")
    from PIL import Image

    page = sweep_dir / "report.html"
    if not page.exists():
        page.write_text(build_report(sweep_dir))
    shot = tmp_path / "shot.png"
    subprocess.run(
        [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
         "--window-size=1280,2400", f"--screenshot={shot}", page.resolve().as_uri()],
        capture_output=True, timeout=180, check=False,
    )  # fmt: skip
    assert shot.exists(), "the browser wrote no screenshot"
    img = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    assert img.shape[0] >= 2000 and img.shape[1] >= 1200
    # Not blank: dark text and the map's colours over much of the page.
    ink = (img.sum(axis=2) < 600).mean()
    colours = len(np.unique(img[::4, ::4].reshape(-1, 3), axis=0))
    assert ink > 0.02, ink
    assert colours > 500, colours
    assert img.std() > 20
    # The map (viridis yellow of converged cells) is drawn, in the upper part of the page.
    yellow = (img[..., 0] > 200) & (img[..., 1] > 200) & (img[..., 2] < 80)
    assert yellow.sum() > 1000


def _snippets(page: str) -> list[str]:
    import html

    return [html.unescape(s) for s in re.findall(r"<pre>(.*?)</pre>", page, re.S)]


def test_the_pasted_lines_rerun_the_worst_scenario(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The report's Python lines and its command line (with its reference.toml) run the map's
    own case: a waypoint path timed for the map's robot, the worst scenario's pose, to the bit.
    Before, the command line ran the figure-eight on the small robot whatever the map was."""
    import shlex

    toml = tmp_path / "aisle.toml"
    toml.write_text(
        "[reference]\nwaypoints = [[0, 0, 0], [4, 0, 0], [6, 1.5, 1.5708], [4, 3, 3.1416]]\n"
        "v_max = 1.5\na_max = 1.0\ncentripetal_max = 0.8\nts = 0.02\nuse_robot = true\n"
        "continuous_curvature = true\n"
    )
    robot = ["--wheel-base", "0.43", "--wheel-speed-max", "2", "--w-max", "4", "--a-max", "2"]
    noisy = ["--pose-noise", "0.01,0.01,0.01", "--slip", "0.02", "--lag", "0.05", "--delay", "0:1",
             "--seed", "7", "--position-tol", "0.05", "--window", "0.5"]  # fmt: skip
    out = tmp_path / "o"
    grid = ["--k11", "0.5:20:3", "--k23", "1:20:3", "--samples", "6", "--threads", "1"]
    argv = ["sweep", "--reference", str(toml), *robot, *noisy, *grid, "--out", str(out),
            "--no-progress"]  # fmt: skip
    assert cli.main(argv) == 0
    page = build_report(out)
    snippets = _snippets(page)
    py = next(s for s in snippets if s.startswith("import wmr_fast"))
    ref_toml = next(s for s in snippets if s.startswith("[reference]"))
    line = next(s for s in snippets if s.startswith("wmr-fast simulate"))
    assert "--reference reference.toml" in line and "# add" not in line
    assert "--position-tol 0.05 --window 0.5" in line and "--heading-tol" not in line
    # The Python lines, run as pasted.
    space: dict[str, object] = {}
    exec(py, space)  # noqa: S102 (the report's own text)
    r = space["r"]
    m = MapData.from_netcdf(out / "map.nc")
    inp = _inputs(m)
    assert space["ref"] == inp["reference"] and space["robot"] == inp["robot"]
    worst = re.search(r"<tr><td>(\d+)</td><td>([^<]*)</td><td>([^<]*)</td>", page)
    assert worst is not None
    # The scenario as the map ran it, every scenario in one call: its noise streams, its robot.
    s = int(worst.group(1))
    cell = w.simulate(
        inp["reference"], space["K"], m.initial_pose, robot=inp["robot"], noise=inp["noise"],
        seed=inp["seed"], plant=w.Plant.from_table(m.plant),
    )  # fmt: skip
    assert r.ise[0] == cell.ise[s] and f"{cell.ise[s]:.4g}" == worst.group(3)  # type: ignore[attr-defined]
    # The command line, run where reference.toml was saved.
    monkeypatch.chdir(tmp_path)
    (tmp_path / "reference.toml").write_text(ref_toml)
    capsys.readouterr()
    assert cli.main(shlex.split(line)[1:]) == 0
    printed = capsys.readouterr().out
    assert f"ise={r.ise[0]:.6g} " in printed, printed  # type: ignore[attr-defined]
    # ... with the map's criteria: its settling time and verdict.
    assert f"settling={r.settling_time[0]:.3f} s" in printed  # type: ignore[attr-defined]
    assert f"converged={bool(r.converged[0])}" in printed  # type: ignore[attr-defined]


def test_a_built_in_shape_and_noise_are_in_the_pasted_lines(sweep_dir: Path) -> None:
    snippets = _snippets(build_report(sweep_dir))
    line = next(s for s in snippets if s.startswith("wmr-fast simulate"))
    assert "--reference figure-eight" in line and "--duration 6" in line and "# add" not in line
    assert "--slip 0.02 --seed 0" in line and "--wheel-base 0.16" in line
    py = next(s for s in snippets if s.startswith("import wmr_fast"))
    assert "w.Reference.figure_eight(" in py and "noise=w.Noise(" in py


def test_a_resumed_sweep_s_page_says_what_it_ran(sweep_dir: Path, tmp_path: Path) -> None:
    """A sweep whose tiles came from its checkpoint: the page says how many robot-steps this run
    computed, not only the map's."""
    out = tmp_path / "o"
    assert cli.main(["sweep", "--out", str(out), *SWEEP, "--slip", "0.02"]) == 0
    assert "of them in this run" not in build_report(out)
    assert cli.main(["sweep", "--out", str(out), *SWEEP, "--slip", "0.02", "--resume"]) == 0
    page = build_report(out)
    assert re.search(r"Sweep: [\d.e+]+ robot-steps \(0 of them in this run, the rest from its "
                     r"checkpoint\)", page), page[-600:]  # fmt: skip


def test_a_tune_s_folder_is_named_as_such(tmp_path: Path) -> None:
    from wmr_fast.report import ReportError

    (tmp_path / "tuned.json").write_text("{}")
    with pytest.raises(ReportError, match="holds a tune's results .* wmr-fast sweep --out"):
        build_report(tmp_path)
    with pytest.raises(ReportError, match="no readable summary.json"):
        build_report(tmp_path / "nowhere")
