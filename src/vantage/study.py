"""Durable viewpoint studies: one SQLite file per study, ask/tell that survives ``kill -9``.

A study holds its config, every suggestion (id, view, strategy, round, state pending/done/failed),
every observation (successes out of trials) and GP snapshots for plots. The optimizer is
stateless between calls: each ``suggest`` rebuilds the strategy from the stored records and asks
it, so a reopened study continues exactly where it stopped (every random choice is seeded by the
config seed and the number of views suggested so far).

Durability: the database is in WAL mode with ``synchronous=FULL`` and every change is one
transaction, so a process killed at any moment leaves either the whole change or none of it.
One writer at a time: a writer holds an exclusive ``flock`` on the sidecar file ``<store>.lock``
(the kernel drops it when the process dies, so a crashed writer never leaves a stale lock);
another process that opens the study for writing is refused with the holder's pid. Readers
(status, best, export) take no lock and may run while a writer works.
"""

from __future__ import annotations

import csv
import fcntl
import io
import json
import math
import os
import sqlite3
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from vantage.errors import VantageError
from vantage.optim.stopping import StopState, strategy_stopping
from vantage.optim.strategies import Observation, Strategy, StrategyConfig, make_strategy, strategy_class
from vantage.viewpoints import CameraPose, CameraRig, Viewpoint

FORMAT = "vantage-study"
SCHEMA_VERSION = 1
MANUAL = "manual"  # strategy name of observations at views the user chose

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE suggestions (
    id INTEGER PRIMARY KEY,
    h REAL NOT NULL,
    v REAL NOT NULL,
    strategy TEXT NOT NULL,
    round INTEGER NOT NULL,
    grp INTEGER NOT NULL,
    state TEXT NOT NULL CHECK (state IN ('pending', 'done', 'failed')),
    created_at TEXT NOT NULL,
    updated_at TEXT NOT NULL
);
CREATE TABLE observations (
    suggestion_id INTEGER PRIMARY KEY REFERENCES suggestions(id),
    successes INTEGER NOT NULL CHECK (successes >= 0),
    trials INTEGER NOT NULL CHECK (trials >= 1 AND successes <= trials),
    created_at TEXT NOT NULL
);
CREATE TABLE snapshots (
    id INTEGER PRIMARY KEY,
    round INTEGER NOT NULL,
    n_obs INTEGER NOT NULL,
    data TEXT NOT NULL,
    created_at TEXT NOT NULL
);
"""


class RigConfig(BaseModel):
    """The camera rig of a study: default pose and the two pivots of Θ (world frame)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    pos: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]
    pivot_v: tuple[float, float, float] = (0.0, 0.0, 0.85)
    pivot_h: tuple[float, float, float] = (0.0, 0.0, 1.35)

    @classmethod
    def from_rig(cls, rig: CameraRig) -> RigConfig:
        return cls(pos=rig.default.pos, quat_wxyz=rig.default.quat_wxyz, pivot_v=rig.pivot_v, pivot_h=rig.pivot_h)

    def rig(self) -> CameraRig:
        return CameraRig(CameraPose(self.pos, self.quat_wxyz), pivot_v=self.pivot_v, pivot_h=self.pivot_h)


class StudyConfig(BaseModel):
    """What a study stores as its config (validated; unknown keys are an error)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    task: str | None = None
    rig: RigConfig
    optimizer: StrategyConfig = Field(default_factory=StrategyConfig)


@dataclass(frozen=True)
class Trial:
    """One suggestion with its outcome (if any)."""

    id: int
    view: Viewpoint
    strategy: str
    round: int
    group: int
    state: str
    successes: int | None
    trials: int | None

    @property
    def success_rate(self) -> float | None:
        return None if self.trials is None or self.successes is None else self.successes / self.trials

    def as_dict(self, rig: CameraRig | None = None) -> dict[str, object]:
        out: dict[str, object] = {
            "id": self.id,
            "view": self.view.as_list(),
            "state": self.state,
            "strategy": self.strategy,
            "round": self.round,
            "group": self.group,
            "successes": self.successes,
            "trials": self.trials,
            "success_rate": self.success_rate,
        }
        if rig is not None:
            out["camera"] = rig.pose_for(self.view).as_dict()
        return out


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def parse_count(value: object, what: str) -> int:
    """A non-negative whole number from user input (int, integral float or string), else VantageError."""
    if isinstance(value, bool):
        raise VantageError(f"{what} = {value!r} is not a count: give a whole number ≥ 0")
    try:
        number = float(value) if not isinstance(value, int) else value
    except (TypeError, ValueError):
        raise VantageError(f"{what} = {value!r} is not a number: give a whole number ≥ 0") from None
    if isinstance(number, float) and (not math.isfinite(number) or not number.is_integer()):
        raise VantageError(f"{what} = {value!r} is not a whole number: give a count like 22")
    number = int(number)
    if number < 0:
        raise VantageError(f"{what} = {number} is negative: give a whole number ≥ 0")
    return number


def validate_result(successes: object, trials: object) -> tuple[int, int]:
    s, n = parse_count(successes, "successes"), parse_count(trials, "trials")
    if n < 1:
        raise VantageError("trials = 0: an observation needs at least one trial")
    if s > n:
        raise VantageError(f"successes = {s} > trials = {n}: successes count the successful trials")
    return s, n


class StudyLock:
    """Exclusive, crash-safe writer lock: ``flock`` on ``<store>.lock``, holding the writer's pid."""

    def __init__(self, store: Path) -> None:
        self.path = store.with_name(store.name + ".lock")
        self._fd: int | None = None

    def acquire(self) -> None:
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise VantageError(
                f"cannot create the lock file {self.path.name} ({exc.strerror}): make the study's folder writable"
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise VantageError(
                f"study {self.path.name[:-5]} is open for writing by another process (pid {holder}): "
                "wait for it to finish or stop it, then retry"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


def _connect(path: Path, readonly: bool) -> sqlite3.Connection:
    mode = "ro" if readonly else "rw"
    conn = sqlite3.connect(f"file:{path}?mode={mode}", uri=True, isolation_level=None, timeout=30.0)
    conn.row_factory = sqlite3.Row
    conn.execute("PRAGMA busy_timeout = 30000")
    if not readonly:
        conn.execute("PRAGMA synchronous = FULL")
        conn.execute("PRAGMA foreign_keys = ON")
    return conn


class Study:
    """A durable ask/tell study stored in one SQLite file. Use :meth:`create` or :meth:`open`."""

    def __init__(self, path: Path, conn: sqlite3.Connection, config: StudyConfig, lock: StudyLock | None) -> None:
        self.path = path
        self._conn = conn
        self.config = config
        self._lock = lock
        self.rig = config.rig.rig()

    # ------------------------------------------------------------------ open / create / close

    @classmethod
    def create(cls, path: str | Path, config: StudyConfig) -> Study:
        """Create a new study file (refuses to overwrite anything)."""
        path = Path(path)
        if path.exists():
            raise VantageError(f"{path} already exists: choose a new --store path or use the existing study")
        if not path.parent.is_dir():
            raise VantageError(f"folder {path.parent} does not exist: create it first")
        lock = StudyLock(path)
        lock.acquire()
        try:
            conn = sqlite3.connect(str(path), isolation_level=None)
            conn.row_factory = sqlite3.Row
            conn.execute("PRAGMA journal_mode = WAL")
            conn.execute("PRAGMA synchronous = FULL")
            conn.execute("BEGIN IMMEDIATE")
            for statement in _split(_SCHEMA):
                conn.execute(statement)
            meta = {
                "format": FORMAT,
                "schema_version": str(SCHEMA_VERSION),
                "config": config.model_dump_json(),
                "created_at": _now(),
            }
            conn.executemany("INSERT INTO meta (key, value) VALUES (?, ?)", meta.items())
            conn.execute("COMMIT")
        except BaseException:
            lock.release()
            raise
        return cls(path, conn, config, lock)

    @classmethod
    def open(cls, path: str | Path, write: bool = True) -> Study:
        """Open an existing study, for writing (exclusive) or read-only."""
        path = Path(path)
        if not path.is_file():
            raise VantageError(f"no study at {path}: create one with `vantage study create --store {path}`")
        config = _read_config(path)  # validates before anything is written (not even a lock file)
        lock = None
        if write:
            if not os.access(path, os.W_OK):
                raise VantageError(f"{path} is read-only: make it writable, or use status/best/export to read it")
            lock = StudyLock(path)
            lock.acquire()
        try:
            conn = _connect(path, readonly=not write)
        except BaseException:
            if lock:
                lock.release()
            raise
        return cls(path, conn, config, lock)

    def close(self) -> None:
        self._conn.close()
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def __enter__(self) -> Study:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _require_writer(self) -> None:
        if self._lock is None:
            raise VantageError("this study was opened read-only: open it with write=True to change it")

    # ------------------------------------------------------------------ reading

    def trials(self) -> list[Trial]:
        rows = self._conn.execute(
            "SELECT s.*, o.successes, o.trials FROM suggestions s "
            "LEFT JOIN observations o ON o.suggestion_id = s.id ORDER BY s.id"
        ).fetchall()
        return [
            Trial(r["id"], Viewpoint(r["h"], r["v"]), r["strategy"], r["round"], r["grp"], r["state"],
                  r["successes"], r["trials"])
            for r in rows
        ]  # fmt: skip

    def trial(self, trial_id: int) -> Trial:
        for t in self.trials():
            if t.id == trial_id:
                return t
        raise VantageError(f"unknown suggestion id {trial_id} in {self.path.name}: see `vantage study status`")

    def snapshots(self) -> list[dict[str, object]]:
        rows = self._conn.execute("SELECT round, n_obs, data, created_at FROM snapshots ORDER BY id").fetchall()
        return [{"round": r["round"], "n_obs": r["n_obs"], **json.loads(r["data"])} for r in rows]

    @property
    def strategy_class(self) -> type[Strategy]:
        """The registered class of the study's strategy (its facts: grouped, single_round, …)."""
        return strategy_class(self.config.optimizer.strategy)

    def strategy(self) -> Strategy:
        """The study's strategy with its state rebuilt from the stored records."""
        strat = make_strategy(self.config.optimizer)
        trials = self.trials()
        observations = [
            Observation(t.view, t.successes, t.trials)
            for t in trials
            if t.state == "done" and t.successes is not None and t.trials is not None
        ]
        pending = [t.view for t in trials if t.state == "pending"]
        n_suggested = sum(1 for t in trials if t.strategy != MANUAL)
        strat.restore(observations, pending, n_suggested)
        return strat

    def best(self) -> Trial | None:
        """The done trial with the highest success rate (ties: more trials, then the earlier id)."""
        done = [t for t in self.trials() if t.state == "done"]
        if not done:
            return None
        return max(done, key=lambda t: (t.success_rate, t.trials, -t.id))

    def stopping(self) -> StopState:
        """The stopping rules' state over the completed rounds."""
        trials = [t for t in self.trials() if t.strategy != MANUAL]
        rounds: dict[int, list[Trial]] = {}
        for t in trials:
            rounds.setdefault(t.round, []).append(t)
        completed = []
        for r in sorted(rounds):
            if any(t.state == "pending" for t in rounds[r]):
                break
            completed.append([t.success_rate for t in rounds[r] if t.state == "done"])
        return strategy_stopping(completed, self.strategy())

    # ------------------------------------------------------------------ writing

    def suggest(self, q: int | None = None) -> list[Trial]:
        """Ask the strategy for the next views and store them as pending suggestions of a new round."""
        self._require_writer()
        strat = self.strategy()
        views = strat.ask(q)
        if not views:
            return []
        now = _now()
        conn = self._conn
        conn.execute("BEGIN IMMEDIATE")
        try:
            rnd = conn.execute("SELECT COALESCE(MAX(round), 0) + 1 FROM suggestions").fetchone()[0]
            first = conn.execute("SELECT COALESCE(MAX(id), 0) + 1 FROM suggestions").fetchone()[0]
            grouped = strat.grouped  # one group id for all the views: one fine-tune on them together
            ids = []
            for i, view in enumerate(views):
                cur = conn.execute(
                    "INSERT INTO suggestions (id, h, v, strategy, round, grp, state, created_at, updated_at) "
                    "VALUES (?, ?, ?, ?, ?, ?, 'pending', ?, ?)",
                    (first + i, view.h, view.v, strat.name, rnd, first if grouped else first + i, now, now),
                )
                ids.append(cur.lastrowid)
            if strat.last_fit is not None:
                conn.execute(
                    "INSERT INTO snapshots (round, n_obs, data, created_at) VALUES (?, ?, ?, ?)",
                    (rnd, strat.last_fit["n_obs"], json.dumps(strat.last_fit), now),
                )
            conn.execute("COMMIT")
        except BaseException:
            conn.execute("ROLLBACK")
            raise
        return [t for t in self.trials() if t.id in set(ids)]

    def observe(self, trial_id: int, successes: object, trials: object) -> list[Trial]:
        """Record one result; see :meth:`observe_many`."""
        return self.observe_many([{"id": trial_id, "successes": successes, "trials": trials}])

    def observe_many(self, rows: Iterable[dict[str, object]]) -> list[Trial]:
        """Record results ``{"id", "successes", "trials"}`` (or ``{"view": [h, v], …}`` for a view of your own).

        All rows are validated first and written in one transaction: a bad row writes nothing.
        Repeating an identical observation is a no-op (so a retried upload is safe); a second
        observation of the same id with other numbers is an error. For ``vr`` studies a result
        applies to the whole group (one fine-tune on all of its views).
        """
        self._require_writer()
        by_id = {t.id: t for t in self.trials()}
        planned: dict[int, tuple[int, int]] = {}
        manual: list[tuple[Viewpoint, int, int]] = []
        for row in rows:
            if not isinstance(row, dict):
                raise VantageError(f"observation {row!r} is not an object: give id, successes and trials")
            unknown = set(row) - {"id", "view", "successes", "trials"}
            if unknown:
                raise VantageError(f"unknown field(s) {', '.join(sorted(unknown))}: use id, successes, trials")
            s, n = validate_result(row.get("successes"), row.get("trials"))
            if row.get("id") in (None, "") and row.get("view") is not None:
                view = row["view"]
                view = Viewpoint.parse(view) if isinstance(view, str) else Viewpoint(*view)
                manual.append((view, s, n))
                continue
            tid = parse_count(row.get("id"), "id")
            if tid not in by_id:
                raise VantageError(f"unknown suggestion id {tid} in {self.path.name}: see `vantage study status`")
            trial = by_id[tid]
            if trial.state == "failed":
                raise VantageError(f"suggestion {tid} was marked failed: it takes no observation")
            members = [t for t in by_id.values() if t.group == trial.group]
            for m in members:
                prev = planned.get(m.id) or ((m.successes, m.trials) if m.state == "done" else None)
                if prev is not None and prev != (s, n):
                    raise VantageError(
                        f"suggestion {m.id} already has {prev[0]}/{prev[1]}, not {s}/{n}: "
                        "an observation cannot be changed (create a new suggestion instead)"
                    )
                if m.state != "done":
                    planned[m.id] = (s, n)
        now = _now()
        conn = self._conn
        conn.execute("BEGIN IMMEDIATE")
        try:
            for tid, (s, n) in planned.items():
                conn.execute("UPDATE suggestions SET state = 'done', updated_at = ? WHERE id = ?", (now, tid))
                conn.execute(
                    "INSERT INTO observations (suggestion_id, successes, trials, created_at) VALUES (?, ?, ?, ?)",
                    (tid, s, n, now),
                )
            changed = list(planned)
            for view, s, n in manual:
                nid = conn.execute("SELECT COALESCE(MAX(id), 0) + 1 FROM suggestions").fetchone()[0]
                conn.execute(
                    "INSERT INTO suggestions (id, h, v, strategy, round, grp, state, created_at, updated_at) "
                    "VALUES (?, ?, ?, ?, 0, ?, 'done', ?, ?)",
                    (nid, view.h, view.v, MANUAL, nid, now, now),
                )
                conn.execute(
                    "INSERT INTO observations (suggestion_id, successes, trials, created_at) VALUES (?, ?, ?, ?)",
                    (nid, s, n, now),
                )
                changed.append(nid)
            conn.execute("COMMIT")
        except BaseException:
            conn.execute("ROLLBACK")
            raise
        return [t for t in self.trials() if t.id in set(changed)]

    def fail(self, trial_id: int) -> Trial:
        """Mark a pending suggestion failed (it could not be evaluated); it stops being pending."""
        self._require_writer()
        trial = self.trial(trial_id)
        if trial.state == "done":
            raise VantageError(f"suggestion {trial_id} already has an observation: it cannot fail")
        if trial.state == "pending":
            now = _now()
            self._conn.execute("BEGIN IMMEDIATE")
            self._conn.execute(
                "UPDATE suggestions SET state = 'failed', updated_at = ? WHERE grp = ? AND state = 'pending'",
                (now, trial.group),
            )
            self._conn.execute("COMMIT")
        return self.trial(trial_id)

    # ------------------------------------------------------------------ export

    def summary(self) -> dict[str, object]:
        """Everything a person needs: config, every trial, the best one and the stopping rules' state."""
        best = self.best()
        trials = self.trials()
        return {
            "store": self.path.name,
            "config": json.loads(self.config.model_dump_json()),
            "counts": {s: sum(t.state == s for t in trials) for s in ("pending", "done", "failed")},
            "trials": [t.as_dict() for t in trials],
            "best": best.as_dict(self.rig) if best else None,
            "stopping": self.stopping().as_dict(),
        }

    def export(self, out: str | Path, fmt: str | None = None) -> Path:
        """Write the study to JSON (summary + GP snapshots) or CSV (one row per trial)."""
        out = Path(out)
        fmt = (fmt or out.suffix.lstrip(".")).lower()
        if fmt == "json":
            data = {**self.summary(), "snapshots": self.snapshots()}
            out.write_text(json.dumps(data, indent=1) + "\n")
        elif fmt == "csv":
            out.write_text(trials_csv(self.trials(), self.rig))
        else:
            raise VantageError(f"cannot export to {out.name!r}: use a .json or .csv file (or --format json|csv)")
        return out


CSV_COLUMNS = ("id", "h", "v", "state", "strategy", "round", "group", "successes", "trials", "success_rate")


def trials_csv(trials: Sequence[Trial], rig: CameraRig) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([*CSV_COLUMNS, "pos_x", "pos_y", "pos_z", "quat_w", "quat_x", "quat_y", "quat_z"])
    for t in trials:
        d = t.as_dict(rig)
        cam = d["camera"]
        row = [t.id, t.view.h, t.view.v, t.state, t.strategy, t.round, t.group, t.successes, t.trials]
        writer.writerow([*row, t.success_rate, *cam["pos"], *cam["quat_wxyz"]])  # type: ignore[index]
    return buf.getvalue()


def _split(script: str) -> list[str]:
    return [s.strip() for s in script.split(";") if s.strip()]


def _read_config(path: Path) -> StudyConfig:
    """The stored config, or VantageError if ``path`` is not a (readable, current) Vantage study."""
    not_study = f"{path} is not a Vantage study: give the --store file that `vantage study create` made"
    try:
        conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            rows = dict(conn.execute("SELECT key, value FROM meta").fetchall())
        finally:
            conn.close()
    except sqlite3.DatabaseError:
        raise VantageError(not_study) from None
    if rows.get("format") != FORMAT:
        raise VantageError(not_study)
    if rows.get("schema_version") != str(SCHEMA_VERSION):
        raise VantageError(
            f"{path} has study schema {rows.get('schema_version')}, this vantage reads {SCHEMA_VERSION}: "
            "upgrade vantage"
        )
    try:
        return StudyConfig.model_validate_json(rows["config"])
    except (KeyError, ValidationError):
        raise VantageError(f"{path} has a damaged study config: restore it from a backup or export") from None
