"""The engine's signature keys a sweep's checkpoint and every Dask tile: results of builds whose
numbers differ (a new noise stream under the same version) are never mixed."""

from __future__ import annotations

import dataclasses
import importlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wmr_fast as w
from wmr_fast import _core, signature

sweep_module = importlib.import_module("wmr_fast.sweep")  # the package's `sweep` is the function

REF = w.Reference.circle(ts=0.05, duration=4.0)
K11, K23 = np.array([1.0, 4.0]), np.array([2.0, 9.0])


def small_map(**kw: object):
    args: dict[str, object] = dict(samples=6, seed=3, robot=w.Robot.small(), tile_cells=2)
    args.update(kw)
    return w.sweep(REF, K11, K23, **args)  # type: ignore[arg-type]


def test_the_signature_is_the_same_in_another_process() -> None:
    here = signature.engine_signature()
    assert len(here) == 16 and int(here, 16) >= 0
    code = "from wmr_fast.signature import engine_signature as e; print(e())"
    there = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.strip()
    assert there == here


def test_the_signature_follows_the_numbers(monkeypatch: pytest.MonkeyPatch) -> None:
    # One rollout statistic one ulp away: another signature.
    real = _core.grid_stats

    def nudged(*args: object, **kw: object) -> dict[str, np.ndarray]:
        out = real(*args, **kw)  # type: ignore[arg-type]
        out["ise_median"] = np.nextafter(out["ise_median"], np.inf)
        return out

    before = signature.engine_signature()
    signature.engine_signature.cache_clear()
    monkeypatch.setattr(_core, "grid_stats", nudged)
    try:
        assert signature.engine_signature() != before
    finally:
        monkeypatch.undo()
        signature.engine_signature.cache_clear()
    assert signature.engine_signature() == before


def test_a_checkpoint_of_another_engine_is_not_resumed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    c = str(tmp_path / "c")
    first = small_map(checkpoint=c)
    assert first.attrs["engine"] == f'"{signature.engine_signature()}"'
    again = small_map(checkpoint=c)
    assert '"tiles_run": 0' in again.attrs["timings"]
    monkeypatch.setattr(sweep_module, "engine_signature", lambda: "0" * 16)
    with pytest.raises(ValueError, match="checkpoint"):
        small_map(checkpoint=c)


def test_a_worker_with_another_engine_refuses_its_tile_and_population() -> None:
    job = sweep_module.TileJob(
        reference=REF,
        poses=_core.initial_poses(REF, (0.1, 0.1, 0.2), 0, 4),
        options={},
        threads=1,
        engine=signature.engine_signature(),
    )
    gains = np.array([[1.0, 0.0, 0.0, 0.0, 2.0, 1.5]])
    assert sweep_module.run_tile(job, gains)["ise_median"].shape == (1,)
    other = dataclasses.replace(job, engine="0123456789abcdef")
    with pytest.raises(
        RuntimeError,
        match=r"signature [0-9a-f]{16}\) than the one that started the sweep \(0123456789abcdef",
    ):
        sweep_module.run_tile(other, gains)
    # tune's populations as well.
    tune_module = importlib.import_module("wmr_fast.tune")
    assert tune_module.run_population(job, gains)["ise"].shape == (1, 4)
    with pytest.raises(RuntimeError, match="0123456789abcdef"):
        tune_module.run_population(other, gains)
