"""The SQLite file of a study: schema, writer lock, transactions and the rows it holds.

Durability: the database is in WAL mode with ``synchronous=FULL`` and every change is one
transaction, so a process killed at any moment leaves either the whole change or none of it.
One writer at a time: a writer holds an exclusive ``flock`` on the sidecar file ``<store>.lock``
(the kernel drops it when the process dies, so a crashed writer never leaves a stale lock);
another process that opens the study for writing is refused with the holder's pid. Readers take
no lock and may run while a writer works.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import sqlite3
from collections.abc import Iterator, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from vantage.errors import VantageError
from vantage.study.records import MANUAL, StudyConfig, Trial, ViewResult
from vantage.viewpoints import Viewpoint

FORMAT = "vantage-study"
#: 2 added view_observations, 3 suggestion_context; an older file is read as it is and upgraded when written
SCHEMA_VERSION = 3
READABLE_SCHEMAS = ("1", "2", "3")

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
_VIEW_OBSERVATIONS = """
CREATE TABLE IF NOT EXISTS view_observations (
    suggestion_id INTEGER NOT NULL REFERENCES suggestions(id),
    h REAL NOT NULL,
    v REAL NOT NULL,
    successes INTEGER NOT NULL CHECK (successes >= 0),
    trials INTEGER NOT NULL CHECK (trials >= 1 AND successes <= trials),
    PRIMARY KEY (suggestion_id, h, v)
);
"""

_SUGGESTION_CONTEXT = """
CREATE TABLE IF NOT EXISTS suggestion_context (
    suggestion_id INTEGER NOT NULL REFERENCES suggestions(id),
    position INTEGER NOT NULL,
    h REAL NOT NULL,
    v REAL NOT NULL,
    PRIMARY KEY (suggestion_id, position)
);
"""


def now() -> str:
    """The time stamp the store writes (UTC, milliseconds)."""
    return datetime.now(UTC).isoformat(timespec="milliseconds")


class StudyLock:
    """Exclusive, crash-safe writer lock: ``flock`` on ``<store>.lock``, holding the writer's pid."""

    def __init__(self, store: Path) -> None:
        self.path = store.with_name(store.name + ".lock")
        self._fd: int | None = None

    def acquire(self) -> None:
        """Take the lock, or raise a one-line VantageError naming the process that holds it."""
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
        """Release the lock (a no-op when not held)."""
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


class StudyStore:
    """One study file: its config and rows, read and written one transaction at a time."""

    def __init__(self, path: Path, conn: sqlite3.Connection, config: StudyConfig, lock: StudyLock | None) -> None:
        self.path, self.config = path, config
        self._conn, self._lock = conn, lock

    @classmethod
    def create(cls, path: Path, config: StudyConfig) -> StudyStore:
        """A new file holding ``config`` (refuses to overwrite anything), opened for writing."""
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
            for statement in _split(_SCHEMA + _VIEW_OBSERVATIONS + _SUGGESTION_CONTEXT):
                conn.execute(statement)
            meta = {
                "format": FORMAT,
                "schema_version": str(SCHEMA_VERSION),
                "config": config.model_dump_json(),
                "created_at": now(),
            }
            conn.executemany("INSERT INTO meta (key, value) VALUES (?, ?)", meta.items())
            conn.execute("COMMIT")
        except BaseException:
            lock.release()
            raise
        return cls(path, conn, config, lock)

    @classmethod
    def open(cls, path: Path, write: bool) -> StudyStore:
        """An existing study file, for writing (exclusive) or read-only."""
        if not path.is_file():
            raise VantageError(f"no study at {path}: create one with `vantage study create --store {path}`")
        config = read_config(path)  # validates before anything is written (not even a lock file)
        lock = None
        if write:
            if not os.access(path, os.W_OK):
                raise VantageError(f"{path} is read-only: make it writable, or use status/best/export to read it")
            lock = StudyLock(path)
            lock.acquire()
        try:
            conn = _connect(path, readonly=not write)
            if write:
                _upgrade(conn)
        except BaseException:
            if lock:
                lock.release()
            raise
        return cls(path, conn, config, lock)

    def close(self) -> None:
        """Close the connection and release the writer lock (if held)."""
        self._conn.close()
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    @property
    def writable(self) -> bool:
        """Whether this store holds the writer lock."""
        return self._lock is not None

    def require_writer(self) -> None:
        """Raise a one-line VantageError unless the store was opened for writing."""
        if self._lock is None:
            raise VantageError("this study was opened read-only: open it with write=True to change it")

    @contextlib.contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """One ``BEGIN IMMEDIATE`` … ``COMMIT`` (rolled back on any exception): all of a change or none."""
        self.require_writer()
        self._conn.execute("BEGIN IMMEDIATE")
        try:
            yield self._conn
            self._conn.execute("COMMIT")
        except BaseException:
            self._conn.execute("ROLLBACK")
            raise

    # ------------------------------------------------------------------ reading

    def trials(self) -> list[Trial]:
        """Every suggestion with its observation (and its per-view results, if told), by id."""
        rows = self._conn.execute(
            "SELECT s.*, o.successes, o.trials FROM suggestions s "
            "LEFT JOIN observations o ON o.suggestion_id = s.id ORDER BY s.id"
        ).fetchall()
        per_view, context = self._per_view(), self._context()
        return [
            Trial(r["id"], Viewpoint(r["h"], r["v"]), r["strategy"], r["round"], r["grp"], r["state"],
                  r["successes"], r["trials"], per_view.get(r["id"], ()), context.get(r["id"], ()))
            for r in rows
        ]  # fmt: skip

    def _context(self) -> dict[int, tuple[Viewpoint, ...]]:
        """Each suggestion's context views (a set study's S when it was suggested), by id."""
        if not _has_table(self._conn, "suggestion_context"):
            return {}
        out: dict[int, list[Viewpoint]] = {}
        for r in self._conn.execute("SELECT * FROM suggestion_context ORDER BY suggestion_id, position"):
            out.setdefault(r["suggestion_id"], []).append(Viewpoint(r["h"], r["v"]))
        return {k: tuple(v) for k, v in out.items()}

    def _per_view(self) -> dict[int, tuple[ViewResult, ...]]:
        """Per-view results by suggestion id, in the order they were told (none in a version-1 file)."""
        if not _has_table(self._conn, "view_observations"):
            return {}
        out: dict[int, list[ViewResult]] = {}
        for r in self._conn.execute("SELECT * FROM view_observations ORDER BY suggestion_id, rowid"):
            out.setdefault(r["suggestion_id"], []).append(ViewResult(Viewpoint(r["h"], r["v"]), r["successes"],
                                                                     r["trials"]))  # fmt: skip
        return {k: tuple(v) for k, v in out.items()}

    def snapshots(self) -> list[dict[str, Any]]:
        """The GP snapshots stored per BO round, oldest first."""
        rows = self._conn.execute("SELECT round, n_obs, data, created_at FROM snapshots ORDER BY id").fetchall()
        return [{"round": r["round"], "n_obs": r["n_obs"], **json.loads(r["data"])} for r in rows]

    # ------------------------------------------------------------------ writing

    def add_round(self, views: Sequence[Viewpoint], strategy: str, grouped: bool, snapshot: dict[str, Any] | None,
                  contexts: Sequence[Sequence[Viewpoint]] | None = None) -> list[int]:  # fmt: skip
        """Store ``views`` as the pending suggestions of a new round (one group if ``grouped``), each with
        the views its fine-tune also trains on (``contexts``, one per view; none by default); their ids."""
        contexts = [()] * len(views) if contexts is None else contexts
        if len(contexts) != len(views):
            raise ValueError(f"{len(contexts)} contexts for {len(views)} views: give one per view")
        stamp = now()
        with self.transaction() as conn:
            rnd = conn.execute("SELECT COALESCE(MAX(round), 0) + 1 FROM suggestions").fetchone()[0]
            first = conn.execute("SELECT COALESCE(MAX(id), 0) + 1 FROM suggestions").fetchone()[0]
            ids = []
            for i, view in enumerate(views):
                cur = conn.execute(
                    "INSERT INTO suggestions (id, h, v, strategy, round, grp, state, created_at, updated_at) "
                    "VALUES (?, ?, ?, ?, ?, ?, 'pending', ?, ?)",
                    (first + i, view.h, view.v, strategy, rnd, first if grouped else first + i, stamp, stamp),
                )
                ids.append(int(cur.lastrowid))
                conn.executemany(
                    "INSERT INTO suggestion_context (suggestion_id, position, h, v) VALUES (?, ?, ?, ?)",
                    [(first + i, k, c.h, c.v) for k, c in enumerate(contexts[i])],
                )
            if snapshot is not None:
                conn.execute(
                    "INSERT INTO snapshots (round, n_obs, data, created_at) VALUES (?, ?, ?, ?)",
                    (rnd, snapshot["n_obs"], json.dumps(snapshot), stamp),
                )
        return ids

    def add_observations(self, planned: dict[int, tuple[int, int]],
                         manual: Sequence[tuple[Viewpoint, int, int]],
                         per_view: dict[int, Sequence[ViewResult]] | None = None) -> list[int]:  # fmt: skip
        """Write results per suggestion id (with their per-view results, if any) and observations at the
        user's own views; the ids changed."""
        stamp = now()
        per_view = per_view or {}
        with self.transaction() as conn:
            for tid, (s, n) in planned.items():
                conn.execute("UPDATE suggestions SET state = 'done', updated_at = ? WHERE id = ?", (stamp, tid))
                conn.execute(
                    "INSERT INTO observations (suggestion_id, successes, trials, created_at) VALUES (?, ?, ?, ?)",
                    (tid, s, n, stamp),
                )
                conn.executemany(
                    "INSERT INTO view_observations (suggestion_id, h, v, successes, trials) VALUES (?, ?, ?, ?, ?)",
                    [(tid, r.view.h, r.view.v, r.successes, r.trials) for r in per_view.get(tid, ())],
                )
            changed = list(planned)
            for view, s, n in manual:
                nid = conn.execute("SELECT COALESCE(MAX(id), 0) + 1 FROM suggestions").fetchone()[0]
                conn.execute(
                    "INSERT INTO suggestions (id, h, v, strategy, round, grp, state, created_at, updated_at) "
                    "VALUES (?, ?, ?, ?, 0, ?, 'done', ?, ?)",
                    (nid, view.h, view.v, MANUAL, nid, stamp, stamp),
                )
                conn.execute(
                    "INSERT INTO observations (suggestion_id, successes, trials, created_at) VALUES (?, ?, ?, ?)",
                    (nid, s, n, stamp),
                )
                changed.append(nid)
        return changed

    def fail_group(self, group: int) -> None:
        """Mark the pending suggestions of ``group`` failed."""
        with self.transaction() as conn:
            conn.execute(
                "UPDATE suggestions SET state = 'failed', updated_at = ? WHERE grp = ? AND state = 'pending'",
                (now(), group),
            )


def _split(script: str) -> list[str]:
    return [s.strip() for s in script.split(";") if s.strip()]


def _has_table(conn: sqlite3.Connection, name: str) -> bool:
    return conn.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?", (name,)).fetchone() is not None


def _upgrade(conn: sqlite3.Connection) -> None:
    """Bring an older file to the current schema in one transaction (it gains the tables it lacks)."""
    version = conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()[0]
    if version == str(SCHEMA_VERSION):
        return
    conn.execute("BEGIN IMMEDIATE")
    try:
        conn.execute(_VIEW_OBSERVATIONS)
        conn.execute(_SUGGESTION_CONTEXT)
        conn.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),))
        conn.execute("COMMIT")
    except BaseException:
        conn.execute("ROLLBACK")
        raise


def read_config(path: Path) -> StudyConfig:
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
    if rows.get("schema_version") not in READABLE_SCHEMAS:
        raise VantageError(
            f"{path} has study schema {rows.get('schema_version')}, this vantage reads {SCHEMA_VERSION}: "
            "upgrade vantage"
        )
    try:
        return StudyConfig.model_validate_json(rows["config"])
    except (KeyError, ValidationError):
        raise VantageError(f"{path} has a damaged study config: restore it from a backup or export") from None
