"""Writes that a kill cannot cut in half, and one writer per run directory.

    atomic_write_text(out / "results.json", text)    # temp file + rename: old or new, never half
    atomic_torch_save(state, out / "best.pt")
    with atomic_path(out / "model_5.pt") as tmp:     # for writers that take a file name
        torch.save(state, tmp)
    with RunDirLock(out):                            # a second writer gets one line naming the first
        ...

A file is written beside its destination under a temporary name, flushed and fsynced,
then renamed over it (`os.replace`, atomic on POSIX): a reader, or a run killed at any
point, sees the old file or the new one. The lock is an `fcntl.flock` on `out/.lock`,
which holds the owner's PID; the kernel releases it when the process dies, however it
dies, so a killed run never leaves a stale lock behind.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from robots.errors import UserError


@contextlib.contextmanager
def _atomic(path: Path, mode: str) -> Iterator[IO[Any]]:
    with atomic_path(path) as tmp, open(tmp, mode) as f:
        yield f


def atomic_write_text(path: Path, text: str) -> None:
    with _atomic(path, "w") as f:
        f.write(text)


def jsonable(x: Any) -> Any:
    """x with numpy values as Python ones and NaN/inf as None (JSON has no such numbers)."""
    import math

    import numpy as np

    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def write_json(path: Path, obj: Any, indent: int | None = 2) -> None:
    """obj as strict JSON (see `jsonable`), atomically."""
    atomic_write_text(path, json.dumps(jsonable(obj), indent=indent, allow_nan=False) + "\n")


def atomic_write_bytes(path: Path, data: bytes) -> None:
    with _atomic(path, "wb") as f:
        f.write(data)


def atomic_torch_save(obj: Any, path: Path) -> None:
    import torch

    with _atomic(path, "wb") as f:
        torch.save(obj, f)


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside `path` for a writer that takes a file name; renamed over `path` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


class RunDirLock:
    """Hold `out/.lock` for the lifetime of a run; a second holder gets a UserError naming the first."""

    def __init__(self, out: Path):
        self.path = Path(out) / ".lock"
        self._fd: int | None = None

    def acquire(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            if err.errno not in (errno.EAGAIN, errno.EACCES):
                raise
            owner = os.read(fd, 64).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise UserError(f"{self.path.parent} is in use by another run (PID {owner}); wait for it to end, "
                            f"or give this run another run_dir") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing drops the flock; the file stays, unlocked
            self._fd = None

    def __enter__(self) -> RunDirLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


PROVENANCE_PACKAGES = ("mujoco", "torch", "rsl-rl-lib", "pin", "hydra-core", "mcap", "numpy", "scipy", "tensordict")


def provenance(root: Path | None = None) -> dict[str, Any]:
    """What a run ran on: the code revision (and whether the tree had changes) and the key packages' versions."""
    import subprocess
    import sys
    from importlib.metadata import PackageNotFoundError, version

    root = Path(__file__).resolve().parents[1] if root is None else root
    revision: dict[str, Any] = {"commit": None, "dirty": None}
    try:
        run = lambda *a: subprocess.run(["git", *a], cwd=root, capture_output=True, text=True, timeout=5)  # noqa: E731
        head = run("rev-parse", "HEAD")
        if head.returncode == 0:
            revision = {"commit": head.stdout.strip(), "dirty": bool(run("status", "--porcelain").stdout.strip())}
    except (OSError, subprocess.SubprocessError):
        pass  # not a git checkout (an installed package): the versions below still say what ran
    versions: dict[str, str | None] = {}
    for name in ("sim2real-transfer", *PROVENANCE_PACKAGES):
        try:
            versions[name] = version(name)
        except PackageNotFoundError:
            versions[name] = None
    return {"revision": revision, "python": sys.version.split()[0], "packages": versions}
