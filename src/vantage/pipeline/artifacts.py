"""Where a run keeps its artifacts, and the keys that address them by what produced them.

A run folder::

    config.yaml            the config the run was started with (checked on --resume)
    run.json               state of the run (phase, started, finished)
    data/<demos key>/      demos.hdf5 and one view_<h>_<v>.hdf5 per rendered view
    policies/pi0-<key>/    π0 checkpoint
    policies/ft-<key>/     one fine-tune per candidate (views), restarted from π0
    evals/<key>.json       one camera's evaluation of one policy (static view or moving path)
    studies/<name>-<key>.sqlite   one study store per strategy
    work.jsonl             one line per piece of work actually done (never for a reuse)
    results.json, report/  the summary and the report

Every key hashes the inputs of its artifact, chained (a fine-tune's key includes π0's key and
its views), so a resume or a rerun with a larger budget finds every finished artifact, and a
changed input (another seed, more epochs) gets a new one instead of a stale one. The keys also
carry the protocol version of their kind (:mod:`vantage.protocols`), which ``run.json`` records,
and each artifact its digest (:mod:`vantage.fileio`), checked when it is found again.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from vantage.fileio import json_digest
from vantage.pipeline.run_results import RESULTS_FILE
from vantage.viewpoints import CameraPath, Viewpoint

Camera = Viewpoint | CameraPath


def content_key(*parts: Any) -> str:
    """A 16-hex-digit SHA-256 of JSON-encoded ``parts`` (stable across runs and machines)."""
    return json_digest(parts, 16)


def view_name(view: Viewpoint) -> str:
    """The file stem of a view's render, e.g. ``view_30_m15`` for (30, −15)."""
    return f"view_{view.h:g}_{view.v:g}".replace("-", "m")


def camera_spec(camera: Camera) -> dict[str, Any]:
    """What identifies a camera in a key: the static view, or the path's start and step."""
    if isinstance(camera, Viewpoint):
        return {"view": camera.as_list()}
    return {"path": [camera.dv, camera.dh], "start": camera.start.as_list(), "name": camera.label()}


class RunDir:
    """Paths inside one run folder (nothing here does work)."""

    #: what content-addressed jobs write, with or without a run around them (a landscape's jobs, say)
    ARTIFACTS = frozenset({"data", "policies", "evals", "studies", "work.jsonl"})

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root).resolve()

    def holds_only_artifacts(self) -> bool:
        """Whether everything in the folder is a job's artifact (found again by key), and no run's state."""
        return all(entry.name in self.ARTIFACTS for entry in self.root.iterdir())

    @property
    def config(self) -> Path:
        """The config the run was started with."""
        return self.root / "config.yaml"

    @property
    def state(self) -> Path:
        """The run's state file (phase, sittings, protocols)."""
        return self.root / "run.json"

    @property
    def results(self) -> Path:
        """The results file."""
        return self.root / RESULTS_FILE

    @property
    def report(self) -> Path:
        """The report folder."""
        return self.root / "report"

    @property
    def work_log(self) -> Path:
        """The log of work actually done."""
        return self.root / "work.jsonl"

    def data(self, demos_key: str) -> Path:
        """The folder of the demos with key ``demos_key`` and their renders."""
        return self.root / "data" / demos_key

    def demos(self, demos_key: str) -> Path:
        """The recorded (or imported) demonstrations of ``demos_key``."""
        return self.data(demos_key) / "demos.hdf5"

    def render(self, demos_key: str, view: Viewpoint, demos: int | None = None, looks: str = "") -> Path:
        """The demos of ``demos_key`` rendered from ``view`` (only the first ``demos`` of them, if given; in
        the scenery named ``looks``, if not the fixed arena)."""
        subset = "" if demos is None else f"_first{demos}"
        scenery = f"_{looks}" if looks else ""
        return self.data(demos_key) / f"{view_name(view)}{subset}{scenery}.hdf5"

    def policy(self, kind: str, key: str) -> Path:
        """The checkpoint folder of a policy: ``kind`` pi0 or ft, and its key."""
        return self.root / "policies" / f"{kind}-{key}"

    def evaluation(self, key: str) -> Path:
        """The record of one camera's evaluation with key ``key``."""
        return self.root / "evals" / f"{key}.json"

    def study(self, name: str, key: str) -> Path:
        """The study store of the strategy entry ``name`` with key ``key``."""
        return self.root / "studies" / f"{name}-{key}.sqlite"

    def relative(self, path: str | os.PathLike[str]) -> str:
        """``path`` relative to the run folder (how results name artifacts)."""
        return os.path.relpath(Path(path), self.root)

    def log_work(self, kind: str, key: str, seconds: float, **extra: Any) -> None:
        """Append one line to the work log: one ``write`` of an ``O_APPEND`` file, so lines of
        concurrent jobs never interleave."""
        line = json.dumps({"kind": kind, "key": key, "seconds": round(seconds, 2), "pid": os.getpid(), **extra})
        self.root.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.work_log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, (line + "\n").encode())
        finally:
            os.close(fd)

    def work(self) -> list[dict[str, Any]]:
        """Every logged piece of work, oldest first."""
        if not self.work_log.exists():
            return []
        return [json.loads(line) for line in self.work_log.read_text().splitlines() if line.strip()]


@contextmanager
def timed_work(run: RunDir, kind: str, key: str, **extra: Any) -> Iterator[None]:
    """Log ``kind``/``key`` to the work log once the block has finished without an exception."""
    started = time.perf_counter()
    yield
    run.log_work(kind, key, time.perf_counter() - started, **extra)


def sorted_views(views: Sequence[Viewpoint]) -> list[Viewpoint]:
    """The distinct views of ``views`` in (h, v) order (a fine-tune's key does not depend on order)."""
    return sorted(set(views), key=lambda v: (v.h, v.v))
