"""Faults during a sweep: a Dask worker killed mid-sweep, a full disk, an unwritable folder."""

from __future__ import annotations

import errno
import os
import signal
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import wmr_fast as w
from wmr_fast import checkpoint, cli
from wmr_fast.sweep import sweep

REF = w.Reference.figure_eight()
K11 = np.geomspace(0.5, 40.0, 8)
K23 = np.geomspace(0.5, 40.0, 5)


def test_a_killed_dask_worker_changes_nothing() -> None:
    distributed = pytest.importorskip("dask.distributed")
    args: dict[str, Any] = dict(samples=256, base_gains=[[0, 0, 0], [0, 5, 0]], tile_cells=1)
    want = sweep(REF, K11, K23, **args)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        pids = client.run(os.getpid)
        victim = sorted(pids.values())[0]
        killed = threading.Event()

        def kill_soon() -> None:
            time.sleep(0.3)
            os.kill(victim, signal.SIGKILL)
            killed.set()

        threading.Thread(target=kill_soon, daemon=True).start()
        got = sweep(REF, K11, K23, executor=client, **args)
        assert killed.wait(5)
        assert victim not in client.run(os.getpid).values()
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
