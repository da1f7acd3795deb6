"""Helpers shared by the benchmark scripts (standard library only: the parents stay small)."""

from __future__ import annotations

import hashlib
import importlib.metadata
import subprocess
from pathlib import Path

#: The repository root (``bench/..``).
ROOT = Path(__file__).resolve().parent.parent


def lineart_version() -> str:
    """Which lineart is measured: version, git commit, uncommitted changes in ``lineart/`` and
    a fingerprint of its sources (so results taken while the code moves can be told apart)."""
    text = f"lineart {importlib.metadata.version('lineart')}"
    src = sorted((ROOT / "lineart").glob("**/*.py"))
    if src:
        digest = hashlib.sha1()
        for f in src:
            digest.update(f.relative_to(ROOT).as_posix().encode() + b"\0" + f.read_bytes())
        text += f" (sources {digest.hexdigest()[:10]})"
    try:
        head = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(ROOT), "status", "--porcelain", "--", "lineart"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.splitlines()
    except (OSError, subprocess.CalledProcessError):
        return text
    return text + f" at {head}" + (f" + uncommitted changes in {len(dirty)} file(s) of lineart/" if dirty else "")


def host_probe(tries: int = 3) -> float:
    """Seconds a fixed single-threaded workload takes on this host now (the least of ``tries``).

    Printed beside benchmark rounds: when it moves between rounds, the host's speed moved (a
    shared or throttled machine), and the rounds' times are not comparable as they stand."""
    import time

    best = float("inf")
    for _ in range(tries):
        t = time.perf_counter()
        acc = 0
        for i in range(400_000):
            acc = (acc + i * i) % 1_000_003
        best = min(best, time.perf_counter() - t)
    return best


def allow_bytecode(*trees: Path) -> None:
    """Let the measured child processes use compiled bytecode, as an installed lineart does
    (pip compiles every module when it installs a package), and compile ``trees`` (default: this
    checkout's ``lineart/``) now, untimed.

    Where ``PYTHONDONTWRITEBYTECODE`` is set (some containers and CI images set it), every
    process would otherwise compile lineart's sources again: about 0.17 s per process on the
    machine of ``bench/README.md``, charged to whatever stage imports a module first, while the
    floor's libraries come precompiled from their wheels. The cache goes to
    ``bench/results/pycache`` (``PYTHONPYCACHEPREFIX``), never into the source tree."""
    import os
    import sys

    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    os.environ["PYTHONPYCACHEPREFIX"] = str(ROOT / "bench" / "results" / "pycache")
    for tree in trees or (ROOT,):
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(Path(tree) / "lineart")], check=False)
