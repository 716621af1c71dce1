"""Where a sweep's rows go: :class:`ResultStore`, and :class:`JsonlStore`, one fsync'ed JSON
line per finished run, so a sweep killed at any moment resumes where it stopped (finished keys
are skipped) and never stores a run twice."""

from __future__ import annotations

import abc
import json
import os
import threading
from pathlib import Path
from typing import Any, Mapping, Optional, Union

__all__ = ["ResultStore", "JsonlStore"]


class ResultStore(abc.ABC):
    """Where finished rows go. ``add`` must make the row durable before it returns."""

    @abc.abstractmethod
    def done_keys(self) -> set[str]:
        """Keys of the rows stored so far."""

    @abc.abstractmethod
    def add(self, row: dict) -> None:
        """Store one row (a row whose key is already stored is ignored)."""

    @abc.abstractmethod
    def rows(self) -> list[dict]:
        """Every stored row, in the order stored."""


class JsonlStore(ResultStore):
    """One JSON object per line, appended and fsync'ed per row: a crash loses at most the row
    being written.

    On opening, a *torn* last line (no newline and not valid JSON: the process died while
    writing it) is ignored and cut off before the next append; an invalid line anywhere else
    is an error naming its line number. A key is never stored twice (also when the file
    already holds a duplicate: the first copy counts). ``header``, when given, is written as a
    ``{"_header": {...}}`` line — each invocation that writes to the file adds one, so the file
    records every command that wrote to it. One writer at a time.
    """

    def __init__(self, path: Union[str, os.PathLike], header: Optional[Mapping] = None):
        self.path = Path(path)
        self._lock = threading.Lock()
        self._rows: dict[str, dict] = {}
        self._headers: list[dict] = []
        self._valid_size = 0       # bytes up to the end of the last complete line
        self._needs_newline = False
        self._load()
        if header is not None:
            self._append({"_header": dict(header)})
            self._headers.append(dict(header))

    def _load(self) -> None:
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        tail = lines.pop()             # b"" when the file ends with a newline
        offset = 0
        for number, line in enumerate(lines, start=1):
            offset += len(line) + 1
            if not line.strip():
                continue
            try:
                obj = json.loads(line)
            except ValueError:
                raise ValueError(f"{self.path}:{number}: not a JSON line (the store is damaged; "
                                 f"only a torn last line is repaired automatically)") from None
            self._take(obj, number)
        self._valid_size = offset
        if tail.strip():
            try:
                obj = json.loads(tail)
            except ValueError:
                return                 # torn: dropped, cut off before the next append
            self._take(obj, len(lines) + 1)
            self._valid_size = len(data)
            self._needs_newline = True

    def _take(self, obj: Any, number: int) -> None:
        if isinstance(obj, dict) and "_header" in obj:
            self._headers.append(obj["_header"])
        elif isinstance(obj, dict) and isinstance(obj.get("key"), str):
            self._rows.setdefault(obj["key"], obj)
        else:
            raise ValueError(f"{self.path}:{number}: neither a row (with a 'key') nor a header")

    def _append(self, obj: Mapping) -> None:
        line = json.dumps(obj, separators=(",", ":"), allow_nan=False).encode() + b"\n"
        with self._lock:
            created = not self.path.exists()
            if created:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            elif self.path.stat().st_size > self._valid_size:
                os.truncate(self.path, self._valid_size)   # drop a torn last line
            if self._needs_newline:
                line = b"\n" + line
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                view = memoryview(line)
                while view:
                    view = view[os.write(fd, view):]
                os.fsync(fd)
            finally:
                os.close(fd)
            if created:
                _fsync_dir(self.path.parent)
            self._valid_size += len(line)
            self._needs_newline = False

    def done_keys(self) -> set[str]:
        return set(self._rows)

    def add(self, row: dict) -> None:
        if not isinstance(row, Mapping) or not isinstance(row.get("key"), str):
            raise ValueError("row: must be a mapping with a string 'key'")
        if row["key"] in self._rows:
            return
        self._append(row)
        self._rows[row["key"]] = dict(row)

    def rows(self) -> list[dict]:
        return list(self._rows.values())

    def headers(self) -> list[dict]:
        """The ``_header`` records, oldest first."""
        return list(self._headers)

    def __len__(self) -> int:
        return len(self._rows)

    def __contains__(self, key: object) -> bool:
        return key in self._rows


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


