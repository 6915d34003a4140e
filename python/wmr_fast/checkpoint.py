"""A sweep's checkpoint: one file per finished tile, written atomically, so that an interrupted or
killed run loses nothing it had finished and never leaves a partial file under a final name."""

from __future__ import annotations

import json
import os
import tempfile
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from ._arrays import F64

__all__ = ["Checkpoint", "atomic_write_bytes"]

# The process's umask, read once (reading it means setting it).
_UMASK = os.umask(0o022)
os.umask(_UMASK)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder, fsync'd, then
    renamed over ``path``: readers see the old file or the whole new one, never a part."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)  # mkstemp makes 0600; give what open() would
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


class Checkpoint:
    """Finished tiles of one sweep under a folder.

    The folder holds ``manifest.json`` (the sweep's fingerprint) and ``tile-NNNNNN.npz`` per
    finished tile. A folder that holds another sweep's tiles is refused rather than mixed in.
    """

    def __init__(self, folder: str | os.PathLike[str], fingerprint: str, *, resume: bool) -> None:
        self.folder = Path(folder)
        self.fingerprint = fingerprint
        self._writer: ThreadPoolExecutor | None = None
        self._writes: deque[Future[None]] = deque()
        manifest = self.folder / "manifest.json"
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ValueError(f"checkpoint: cannot create {str(self.folder)!r}: {exc}") from None
        if manifest.exists():
            try:
                old = json.loads(manifest.read_text()).get("fingerprint")
            except (OSError, ValueError) as exc:
                raise ValueError(f"checkpoint: unreadable {str(manifest)!r}: {exc}") from None
            if old != fingerprint:
                if resume:
                    raise ValueError(
                        f"checkpoint: {str(self.folder)!r} holds a different sweep "
                        "(other inputs); use another folder or run without resume"
                    )
                self.clear()
            elif not resume:
                self.clear()
        for stale in self.folder.glob(".tile-*.tmp"):
            stale.unlink(missing_ok=True)  # left by a killed writer; never a finished tile
        if not os.access(self.folder, os.W_OK):
            raise ValueError(f"checkpoint: {str(self.folder)!r} is not writable")
        atomic_write_bytes(manifest, json.dumps({"fingerprint": fingerprint}).encode())

    def clear(self) -> None:
        for p in self.folder.glob("tile-*.npz"):
            p.unlink()

    def _path(self, tile: int) -> Path:
        return self.folder / f"tile-{tile:06d}.npz"

    def load(self, tile: int) -> dict[str, F64] | None:
        """The tile's arrays, or None when it is not finished (or its file is unreadable)."""
        p = self._path(tile)
        if not p.exists():
            return None
        try:
            with np.load(p, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except (OSError, ValueError, EOFError):
            return None  # not ours to trust: the tile runs again

    def save_later(self, tile: int, arrays: dict[str, Any]) -> None:
        """Queues the tile for :meth:`save` on this checkpoint's writer thread, so that its write
        and fsync overlap the caller's next tile; raises what an earlier write raised."""
        if self._writer is None:
            self._writer = ThreadPoolExecutor(1, "wmr-fast-checkpoint")
        self._writes.append(self._writer.submit(self.save, tile, arrays))
        while self._writes and self._writes[0].done():  # one writer: they finish in order
            self._writes.popleft().result()

    def flush(self, *, check: bool = True) -> None:
        """Waits until every queued tile is on disk; then raises what a write raised, if
        ``check``."""
        if self._writer is not None:
            self._writer.shutdown(wait=True)
            self._writer = None
        writes, self._writes = self._writes, deque()
        for f in writes:
            if check:
                f.result()

    def save(self, tile: int, arrays: dict[str, Any]) -> None:
        import io

        buf = io.BytesIO()
        np.savez(buf, **arrays)
        try:
            atomic_write_bytes(self._path(tile), buf.getvalue())
        except OSError as exc:
            raise OSError(
                f"checkpoint: cannot write tile {tile} to {str(self.folder)!r}: {exc}"
            ) from exc
