"""Faults during a sweep: a Dask worker killed mid-sweep, a full disk, an unwritable folder."""

from __future__ import annotations

import contextlib
import errno
import importlib
import os
import signal
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import wmr_fast as w
from wmr_fast import checkpoint, cli
from wmr_fast.sweep import sweep

REF = w.Reference.figure_eight()
# The module, not the function `wmr_fast.sweep` re-exported over its name.
sweep_module = importlib.import_module("wmr_fast.sweep")
K11 = np.geomspace(0.5, 40.0, 8)
K23 = np.geomspace(0.5, 40.0, 5)


def test_a_killed_dask_worker_changes_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    distributed = pytest.importorskip("dask.distributed")
    args: dict[str, Any] = dict(samples=256, base_gains=[[0, 0, 0], [0, 5, 0]], tile_cells=1)
    want = sweep(REF, K11, K23, **args)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        victim = sorted(client.run(os.getpid).values())[0]
        killed: list[int] = []

        # The worker dies when the first tile comes back, so that the sweep surely loses it
        # mid-run with tiles still queued on it (a timer could fire after a fast sweep ended).
        @contextlib.contextmanager
        def kill_on_first_tile(*_: Any) -> Iterator[Callable[[], None]]:
            def advance() -> None:
                if not killed:
                    os.kill(victim, signal.SIGKILL)
                    killed.append(victim)

            yield advance

        monkeypatch.setattr(sweep_module, "_progress", kill_on_first_tile)
        got = sweep(REF, K11, K23, executor=client, **args)
        assert killed == [victim]
        # The scheduler notices the death in its own time; until then it still lists the worker.
        deadline = time.monotonic() + 30
        while any(i.get("pid") == victim for i in client.scheduler_info()["workers"].values()):
            assert time.monotonic() < deadline, "the scheduler never dropped the killed worker"
            time.sleep(0.1)
    for name in want.data_vars:
        np.testing.assert_array_equal(want[name].values, got[name].values, err_msg=name)


def test_full_disk_gives_one_clear_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    real = checkpoint.atomic_write_bytes

    def full(path: Path, data: bytes) -> None:
        if path.name.startswith("tile-"):
            raise OSError(errno.ENOSPC, "No space left on device")
        real(path, data)

    monkeypatch.setattr(checkpoint, "atomic_write_bytes", full)
    rc = cli.main(["sweep", "--out", str(tmp_path), "--k11", "1:2:2", "--k23", "1:2:2",
                   "--samples", "2", "--duration", "1"])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "No space left on device" in err, err


def test_unwritable_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "file"
    target.write_text("not a folder")
    rc = cli.main(["sweep", "--out", str(target / "sub"), "--samples", "2"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "out:" in err, err


def test_atomic_write_leaves_no_partial_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "x.bin"
    checkpoint.atomic_write_bytes(target, b"old")

    def boom(fd: int) -> None:
        raise OSError(errno.EIO, "I/O error")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(OSError):
        checkpoint.atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.bin"]
