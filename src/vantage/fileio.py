"""Crash-safe file writing, and artifacts that can prove they are whole.

Writing goes to a temporary path beside the target, then renames: a reader never sees a
half-written file, either the old file (or none) or the new one; a full disk is one line naming the
file, and leaves nothing behind. An artifact that is reused later
records its digest when written (a ``<name>.sha256`` file beside it, or a ``sha256`` field inside
a JSON record), and reuse checks it: a file truncated or edited since is recomputed, never used.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from vantage.errors import VantageError

#: errno values that mean the *writing* side failed (not the data being read)
_WRITE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG}


def is_write_failure(exc: BaseException) -> bool:
    """Whether ``exc`` says the disk refused a write (full, over quota, read-only, file too large).

    h5py reports a failed write as an ``OSError`` without ``errno`` but with the C library's message.
    """
    return isinstance(exc, OSError) and (
        exc.errno in _WRITE_ERRNOS or any(os.strerror(e) in str(exc) for e in _WRITE_ERRNOS)
    )


class DiskRefused(VantageError):
    """A write the disk refused (full, over quota, read-only), as one line naming the file."""


def write_failure(target: str | os.PathLike[str], exc: BaseException) -> DiskRefused:
    """The one-line error for a write of ``target`` the disk refused."""
    reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc).splitlines()[0][:120]
    return DiskRefused(f"cannot write {target}: {reason}: free some space or write somewhere else (nothing was kept)")


@contextlib.contextmanager
def disk_refusals_named(target: str | os.PathLike[str]) -> Iterator[None]:
    """Within the block, a write the disk refuses (:func:`is_write_failure`) is one line naming ``target``."""
    try:
        yield
    except OSError as exc:
        if is_write_failure(exc):
            raise write_failure(target, exc) from None
        raise


def make_parent(target: Path) -> None:
    """Create ``target``'s folder (and its parents); a refusal is one line."""
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise VantageError(f"cannot create folder {target.parent}: {exc.strerror}") from None


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str], suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path in the target's folder; on success rename it onto ``target``.

    ``suffix`` ends the temporary name, for writers that pick a format by it (imageio).

    On an exception the temporary file is removed and the target is left untouched.
    """
    target = Path(target)
    make_parent(target)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix, dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        with disk_refusals_named(target):
            yield tmp
            tmp.chmod(0o666 & ~_umask())  # mkstemp makes 0600; give the file the permissions open() would
            os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


@contextlib.contextmanager
def atomic_dir(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary folder beside ``target``; on success rename it to ``target``.

    ``target`` must not exist yet (a folder is not replaced: it may hold someone's work). On an
    exception the temporary folder is removed and nothing is left at ``target``.
    """
    target = Path(target)
    if target.exists():
        raise VantageError(f"{target}: already exists: write to a new folder or remove it first")
    make_parent(target)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    try:
        with disk_refusals_named(target):
            yield tmp
            tmp.chmod(0o777 & ~_umask())  # mkdtemp makes 0700; give the folder the permissions mkdir would
            os.rename(tmp, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


@contextlib.contextmanager
def work_folder(out: str | os.PathLike[str], key: str, *, keep: Callable[[Path], bool]) -> Iterator[Path]:
    """``.<out name>.partial/`` beside ``out``: where a long job that writes ``out`` keeps what it has done.

    The folder is the job ``key``'s (a ``key`` file inside says so); one left by another job towards
    ``out`` cannot be gone on from and is cleared first. When the block stops early (an error, Ctrl-C)
    the folder is kept if ``keep(folder)`` says it holds something worth going on from, so that the same
    job started again goes on from there; a kill keeps it as it is. A write the disk refused clears it
    whatever it holds: the space it takes is what the disk lacks, and the error says nothing was kept.
    After the block ends normally (the job has written ``out``) it is removed.
    """
    out = Path(out)
    make_parent(out)
    folder = out.parent / f".{out.name}.partial"
    marker = folder / "key"
    if folder.exists() and (not marker.is_file() or marker.read_text().strip() != key):
        shutil.rmtree(folder, ignore_errors=True)
    with disk_refusals_named(folder):
        folder.mkdir(exist_ok=True)
        marker.write_text(key)
    try:
        yield folder
    except BaseException as exc:
        if isinstance(exc, DiskRefused) or not keep(folder):
            shutil.rmtree(folder, ignore_errors=True)
        raise
    shutil.rmtree(folder, ignore_errors=True)


def json_digest(value: Any, length: int | None = None, *, sort_keys: bool = True) -> str:
    """SHA-256 (hex, its first ``length`` digits) of ``value`` as JSON; the one hash of every key and record.

    Keys sort by default; ``sort_keys=False`` keeps insertion order, for keys first made that way.
    """
    text = json.dumps(value, sort_keys=sort_keys, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:length]


def file_digest(path: str | os.PathLike[str]) -> str:
    """SHA-256 of a file's bytes (the identity of a dataset for caching)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_json(target: str | os.PathLike[str], payload: Any) -> Path:
    """Write ``payload`` as indented JSON, atomically."""
    with atomic_path(target) as tmp:
        tmp.write_text(json.dumps(payload, indent=2) + "\n")
    return Path(target)


DIGEST_SUFFIX = ".sha256"


def digest_path(path: str | os.PathLike[str]) -> Path:
    """Where the digest of the artifact ``path`` is recorded: ``<name>.sha256`` beside it."""
    path = Path(path)
    return path.with_name(path.name + DIGEST_SUFFIX)


def seal(path: str | os.PathLike[str]) -> Path:
    """Record the SHA-256 of the finished file ``path`` beside it (atomically), for :func:`verified`."""
    with atomic_path(digest_path(path)) as tmp:
        tmp.write_text(file_digest(path) + "\n")
    return Path(path)


def verified(path: str | os.PathLike[str], unsealed_ok: Callable[[Path], bool] | None = None) -> bool:
    """Whether the artifact ``path`` is whole: present, and matching the digest recorded when it was written.

    A file without a recorded digest (made before digests were, or by a process killed between the
    rename and the seal: complete either way, since writes are atomic) is accepted when
    ``unsealed_ok(path)`` says it is readable, and sealed now. A mismatch prints one line and gives
    False: the caller recomputes the artifact.
    """
    path = Path(path)
    if not path.is_file():
        return False
    try:
        recorded = digest_path(path).read_text().strip()
    except FileNotFoundError:
        if unsealed_ok is not None and unsealed_ok(path):
            seal(path)
            return True
        return False
    if file_digest(path) == recorded:
        return True
    print(f"note: {path.name} does not match the digest recorded when it was written: recomputing it", file=sys.stderr)
    return False


def record_digest(record: dict[str, Any]) -> str:
    """SHA-256 of a JSON record without its ``sha256`` field (keys sorted)."""
    return json_digest({k: v for k, v in record.items() if k != "sha256"})


def write_sealed_json(target: str | os.PathLike[str], record: dict[str, Any]) -> Path:
    """Write ``record`` atomically with its own digest in the field ``sha256``."""
    return write_json(target, {**record, "sha256": record_digest(record)})


def read_sealed_json(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The record at ``path`` (without its ``sha256`` field) if it is whole; None when missing, unreadable or edited.

    A record without a ``sha256`` field (written before records carried one) is accepted as read.
    """
    path = Path(path)
    try:
        record = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        print(f"note: {path.name} is not readable JSON (truncated?): recomputing it", file=sys.stderr)
        return None
    if not isinstance(record, dict):
        return None
    if "sha256" in record and record["sha256"] != record_digest(record):
        print(f"note: {path.name} does not match the digest recorded when it was written: recomputing it",
              file=sys.stderr)  # fmt: skip
        return None
    return {k: v for k, v in record.items() if k != "sha256"}
