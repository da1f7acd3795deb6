"""What a batch did: :class:`JobResult` (one job: done, failed with its reason, or skipped) and
:class:`BatchReport` (every job, the wall time, the previews), written as a JSON or CSV manifest.
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lineart.batch.jobs import Job
from lineart.core.errors import OptionError, OutputError
from lineart.core.version import __version__


@dataclass
class JobResult:
    """What became of one job.

    ``status``: ``done``, ``failed`` (``reason``: one line) or ``skipped`` (resume: the output
    already holds this job's hash). ``camera``: the camera used (``CAMERA.md`` dict).
    ``seconds``: per-view stage timings of ``drawing.stats['seconds']`` plus ``svg`` (serialize),
    ``write``, ``total`` (this job's wall time) and ``cpu`` (CPU time of its worker process, all
    threads, during the job). ``mesh_seconds``: the once-per-mesh stages
    (load, clean, Embree scene, intersections) when this job paid for them, else empty.
    ``counts``: polylines per layer. ``svg``: the document (SVG text, or the bytes of other
    formats), only while streaming.
    """

    index: int
    job: Job
    status: str
    reason: str = ""
    job_hash: str = ""
    camera: dict[str, Any] | None = None
    seconds: dict[str, float] = field(default_factory=dict)
    mesh_seconds: dict[str, float] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    svg: str | bytes | None = None

    def row(self) -> dict[str, Any]:
        """The manifest entry (plain JSON types)."""
        st = self.job
        return {
            "index": self.index,
            "status": self.status,
            "reason": self.reason,
            "input": self.job.mesh,
            "output": self.job.output,
            "view": self.job.view.label,
            "style": st.style,
            "style_settings": st.options.changed(),
            "job_hash": self.job_hash,
            "camera": self.camera,
            "seconds": self.seconds,
            "mesh_seconds": self.mesh_seconds,
            "lines": self.counts,
            "lines_total": int(sum(self.counts.values())),
            "warnings": self.warnings,
        }


@dataclass
class BatchReport:
    """Every job's :class:`JobResult` in job order, the wall time (s) and the previews written
    (``previews``: path -> error message or "")."""

    results: list[JobResult]
    seconds: float = 0.0
    workers: int = 1
    backend: str = "local"
    previews: dict[str, str] = field(default_factory=dict)

    def _with(self, status: str) -> list[JobResult]:
        return [r for r in self.results if r.status == status]

    @property
    def done(self) -> list[JobResult]:
        return self._with("done")

    @property
    def failed(self) -> list[JobResult]:
        return self._with("failed")

    @property
    def skipped(self) -> list[JobResult]:
        return self._with("skipped")

    def summary(self) -> str:
        """One line: counts, wall time and throughput."""
        rate = len(self.done) / self.seconds if self.seconds > 0 else 0.0
        return (
            f"{len(self.done)} done, {len(self.failed)} failed, {len(self.skipped)} skipped "
            f"in {self.seconds:.1f} s ({rate:.2f} drawings/s, {self.workers} {self.backend} workers)"
        )

    def manifest(self) -> list[dict[str, Any]]:
        """One entry per job (see :meth:`JobResult.row`)."""
        return [r.row() for r in self.results]

    def write_manifest(self, path: str | os.PathLike[str]) -> None:
        """Write the manifest atomically: JSON (``.json``) or CSV (``.csv``, nested fields as JSON)."""
        from lineart.core.atomic import atomic_write_text

        p = Path(path)
        rows = self.manifest()
        if p.suffix.lower() == ".json":
            text = json.dumps({"lineart": __version__, "summary": self.summary(), "jobs": rows}, indent=2) + "\n"
        elif p.suffix.lower() == ".csv":
            cols = [
                "index",
                "status",
                "reason",
                "input",
                "output",
                "view",
                "style",
                "job_hash",
                "lines_total",
                "lines",
                "seconds",
                "mesh_seconds",
                "camera",
                "style_settings",
                "warnings",
            ]
            buf = io.StringIO()
            w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
            w.writeheader()
            for r in rows:
                w.writerow(
                    {
                        c: (
                            json.dumps(r[c], sort_keys=True) if isinstance(r[c], (dict, list)) or r[c] is None else r[c]
                        )
                        for c in cols
                    }
                )
            text = buf.getvalue()
        else:
            raise OptionError(f"manifest must be a .json or .csv file, got {p.name!r}")
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create the folder of {p}: {exc.strerror or exc}") from None
        atomic_write_text(p, text)
