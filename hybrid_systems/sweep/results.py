"""The sweep folder: journal, results table, code version and content hashes.

Files of a sweep folder:

- ``runs.jsonl``: the journal, one JSON line per finished point, appended and
  flushed as each point finishes (the record ``--resume`` reads);
- ``runs.parquet`` and ``runs.csv``: the results table, one row per point
  (columns in docs/sweeps.md), rewritten atomically (temporary file, then
  ``os.replace``) while the sweep runs and at its end, so an interrupted
  sweep leaves a valid table of what finished;
- ``sweep_resolved.yaml``: the sweep with every point's overrides;
- ``points/NNNN/``: a point's run folder (signals.csv, metrics.json, ...),
  only with ``keep_signals``;
- ``.sweep.lock``: the lock a running sweep holds on the folder
  (:func:`folder_lock`).
"""

import collections
import contextlib
import fcntl
import functools
import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hybrid_systems.sweep.spec import SweepError
import hybrid_systems

__all__ = [
    "JOURNAL",
    "TABLE_PARQUET",
    "TABLE_CSV",
    "RESOLVED",
    "LOCK",
    "SweepFolderBusyError",
    "folder_lock",
    "TIMING_COLUMNS",
    "timing_columns",
    "code_version",
    "content_hash",
    "file_digest",
    "flatten",
    "Journal",
    "read_journal",
    "results_frame",
    "write_table",
    "SweepSummary",
    "failure_kind",
]

JOURNAL = "runs.jsonl"
TABLE_PARQUET = "runs.parquet"
TABLE_CSV = "runs.csv"
RESOLVED = "sweep_resolved.yaml"
LOCK = ".sweep.lock"

#: Columns that differ between two runs of the same sweep (timing, placement);
#: every other column is reproducible. Any metric named ``*wall_time_s``,
#: ``*cpu_time_s`` or ``*realtime_rate`` counts too (:func:`timing_columns`).
TIMING_COLUMNS = ("point_wall_time_s", "point_cpu_time_s", "worker", "wall_time_s",
                  "realtime_rate")
_TIMING_SUFFIXES = ("wall_time_s", "cpu_time_s", "realtime_rate")


def timing_columns(columns):
    """The timing and placement columns among ``columns`` (of a results table)."""
    return [c for c in columns if c in TIMING_COLUMNS or str(c).endswith(_TIMING_SUFFIXES)]

_SOURCE_SUFFIXES = (".py", ".urdf", ".sdf", ".yaml", ".c", ".h")


@functools.lru_cache(maxsize=None)
def _package_digest(root):
    digest = hashlib.sha256()
    for path in sorted(Path(root).rglob("*")):
        if path.suffix in _SOURCE_SUFFIXES and "__pycache__" not in path.parts \
                and path.is_file():
            digest.update(str(path.relative_to(root)).encode())
            digest.update(b"\0")
            digest.update(path.read_bytes())
            digest.update(b"\0")
    return digest.hexdigest()


def code_version():
    """``<package version>+<hash of the package's source files>`` (16 hex digits)."""
    root = Path(hybrid_systems.__file__).resolve().parent
    return f"{hybrid_systems.__version__}+{_package_digest(str(root))[:16]}"


def file_digest(path):
    """SHA-256 of a file's bytes (hex)."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def content_hash(resolved_text, name, version, extra=""):
    """Identity of a point's result: resolved scenario, its name, code version, FMU digest."""
    digest = hashlib.sha256()
    for part in (resolved_text, name, version, extra):
        digest.update(part.encode())
        digest.update(b"\0")
    return digest.hexdigest()


def flatten(value, prefix="", out=None):
    """Nested dicts and lists as one mapping: ``{"a": {"b": [1, 2]}}`` ->
    ``{"a.b[0]": 1, "a.b[1]": 2}`` (the validator's dotted-path notation)."""
    out = {} if out is None else out
    if isinstance(value, dict):
        if not value and prefix:
            out[prefix] = None
        for key, item in value.items():
            flatten(item, f"{prefix}.{key}" if prefix else str(key), out)
    elif isinstance(value, (list, tuple)):
        if not value and prefix:
            out[prefix] = None
        for i, item in enumerate(value):
            flatten(item, f"{prefix}[{i}]", out)
    else:
        out[prefix] = value
    return out


def failure_kind(reason):
    """A failure reason's kind for counting: the text before the first ':'."""
    if not reason:
        return "unknown"
    return reason.split(":", 1)[0].strip()[:80] or "unknown"


# ---------------------------------------------------------------------------
# The folder's lock


class SweepFolderBusyError(SweepError):
    """Another process is running a sweep into the folder."""


@contextlib.contextmanager
def folder_lock(out_dir):
    """Holds an exclusive lock on a sweep folder; SweepFolderBusyError if another process does.

    The lock is ``flock`` on ``out_dir/.sweep.lock`` (which records the
    holder's pid for the message): the kernel releases it when the holder's
    file descriptor closes, so also when the process dies (killed, OOM), and
    a lock file left by a dead sweep never blocks the next one. The file
    itself stays; its existence means nothing. The descriptor is not
    inherited by the worker processes (Python opens files non-inheritable),
    so a worker that outlives its sweep does not hold the folder.
    """
    path = Path(out_dir) / LOCK
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
            raise SweepFolderBusyError(
                f"another sweep is running into {out_dir} (process {holder} holds its lock "
                f"{path.name}); wait for it to finish, or choose another --out",
                field="--out", value=str(out_dir)) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        os.close(fd)  # releases the flock


# ---------------------------------------------------------------------------
# Journal


class Journal:
    """Append-only record of finished points (``runs.jsonl``), flushed per line."""

    def __init__(self, path):
        self.path = Path(path)
        cut = False
        if self.path.is_file() and self.path.stat().st_size:
            with open(self.path, "rb") as f:
                f.seek(-1, os.SEEK_END)
                cut = f.read(1) != b"\n"
        self._file = open(self.path, "a", encoding="utf-8")
        if cut:  # a line cut by an interruption: end it, so the next one stays whole
            self._file.write("\n")

    def append(self, outcome):
        self._file.write(json.dumps(_json_clean(outcome)) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self):
        self._file.close()


def read_journal(path):
    """Outcomes by content hash (the last one of a hash wins); a cut last line is skipped."""
    out = {}
    path = Path(path)
    if not path.is_file():
        return out
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(record, dict) and "content_hash" in record:
            out[record["content_hash"]] = record
    return out


def _json_clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {str(k): _json_clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_clean(x) for x in v]
    if hasattr(v, "item") and callable(v.item):  # numpy scalars
        return _json_clean(v.item())
    return v


# ---------------------------------------------------------------------------
# Table


def _cell(value):
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(_json_clean(value))
    return value


def _normalize(column):
    """A column pyarrow can store: numbers, booleans or strings (mixed: strings)."""
    values = [v for v in column if v is not None and not (isinstance(v, float) and math.isnan(v))]
    if not values:
        return column.astype("float64")
    if all(isinstance(v, bool) for v in values):
        return column.astype("boolean")
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        if all(isinstance(v, int) for v in values) and len(values) == len(column):
            return column.astype("int64")
        return column.astype("float64")
    if all(isinstance(v, str) for v in values):
        return column.astype("object")
    return column.map(lambda v: None if v is None else (v if isinstance(v, str) else
                                                         json.dumps(_json_clean(v))))


def results_frame(points, outcomes, value_columns):
    """The results table: one row per point of ``points`` that has an outcome.

    ``outcomes`` maps point indices to outcomes (journal records); only
    those points are looked up in ``points`` (a SweepPoints or a sequence of
    SweepPoint by index). Rows are in point order; metric columns in their order of first appearance (health
    checks first), so the table does not depend on completion order.
    """
    rows = []
    metric_keys = {}
    for index in sorted(outcomes):
        outcome = outcomes[index]
        values, point_hash = _point_row(points, index)
        metrics = dict(outcome.get("metrics") or {})
        metrics.pop("status", None)
        metrics.pop("reason", None)
        flat = flatten(metrics)
        for key in flat:
            metric_keys.setdefault(key, None)
        row = {"point": index, "status": outcome["status"],
               "reason": outcome.get("reason")}
        for col in value_columns:
            row[col] = _cell(values.get(col))
        row["_metrics"] = flat
        row["point_wall_time_s"] = outcome.get("point_wall_time_s")
        row["point_cpu_time_s"] = outcome.get("point_cpu_time_s")
        row["worker"] = outcome.get("worker")
        row["content_hash"] = point_hash or outcome.get("content_hash")
        rows.append(row)
    reserved = {"point", "status", "reason", "point_wall_time_s", "point_cpu_time_s", "worker",
                "content_hash", *value_columns}
    keys = sorted(metric_keys, key=lambda k: 0 if k.startswith("health.") else 1)
    names = {k: (f"metrics.{k}" if k in reserved else k) for k in keys}
    ordered = (["point", "status", "reason", *value_columns] + [names[k] for k in keys]
               + ["point_wall_time_s", "point_cpu_time_s", "worker", "content_hash"])
    records = []
    for row in rows:
        flat = row.pop("_metrics")
        for k in keys:
            row[names[k]] = flat.get(k)
        records.append(row)
    frame = pd.DataFrame.from_records(records, columns=ordered)
    for col in frame.columns:
        column = frame[col].astype("object").where(frame[col].notna(), None)
        frame[col] = column if col in _TEXT_COLUMNS else _normalize(column)
    return frame


_TEXT_COLUMNS = ("status", "reason", "worker", "content_hash")


def _point_row(points, index):
    """(values, content hash) of a point: from a SweepPoints without resolving it
    again, or from a plain sequence of SweepPoint."""
    row = getattr(points, "row", None)
    if row is not None:
        return row(index)
    point = points[index]
    return point.values, point.content_hash


def _atomic(path, write):
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    os.replace(tmp, path)


def write_table(frame, out_dir):
    """Writes runs.parquet and runs.csv atomically; returns their paths."""
    out_dir = Path(out_dir)
    parquet, csv = out_dir / TABLE_PARQUET, out_dir / TABLE_CSV
    _atomic(parquet, lambda p: frame.to_parquet(p, engine="pyarrow", index=False))
    _atomic(csv, lambda p: frame.to_csv(p, index=False))
    return parquet, csv


# ---------------------------------------------------------------------------
# Summary


@dataclass
class SweepSummary:
    """What a sweep did."""

    name: str
    out_dir: Path
    total: int
    skipped: int = 0
    ok: int = 0
    failed: int = 0
    interrupted: bool = False
    reasons: collections.Counter = field(default_factory=collections.Counter)
    wall_time_s: float = 0.0

    @property
    def finished(self):
        return self.ok + self.failed

    def __str__(self):
        done = self.finished
        head = (f"sweep {self.name}: {done}/{self.total} points, {self.ok} ok, "
                f"{self.failed} failed")
        if self.skipped:
            head += f" ({self.skipped} from an earlier run, skipped)"
        head += f" in {self.wall_time_s:.1f} s"
        if self.interrupted:
            head += f"; interrupted, {self.total - done} not run (continue with --resume)"
        lines = [head]
        for kind, count in self.reasons.most_common():
            lines.append(f"  failed x{count}: {kind}")
        lines.append(f"results in {self.out_dir}/ ({TABLE_PARQUET}, {TABLE_CSV}, {RESOLVED})")
        return "\n".join(lines)
