"""What an actuator did: commanded and actual TCP poses with timestamps, and how it ended.

Decoding depends on timing, so every executed session can be written as a CSV (``--log``)
holding, per control period, the session time, the controller's timestamp, the commanded TCP
pose and the actual TCP pose read back from the robot. A recording can then be checked
against what was sent.
"""

from __future__ import annotations

import csv
import dataclasses
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

log = logging.getLogger(__name__)

POSE_FIELDS = ("x", "y", "z", "rx", "ry", "rz")
LOG_HEADER = (
    ["t", "robot_timestamp"] + [f"cmd_{f}" for f in POSE_FIELDS] + [f"act_{f}" for f in POSE_FIELDS]
)


class SessionStopped(RuntimeError):
    """A session that had started moving was stopped before its end (see the message)."""


class PoseLog:
    """Preallocated per-period rows; appending in the servo loop does not allocate."""

    def __init__(self, capacity: int) -> None:
        self._rows = np.full((max(int(capacity), 1), len(LOG_HEADER)), np.nan)
        self._n = 0

    def add(self, t: float, robot_ts: float, cmd: Any, act: Any) -> None:
        if self._n >= self._rows.shape[0]:
            self._rows = np.concatenate([self._rows, np.full_like(self._rows, np.nan)])
        row = self._rows[self._n]
        row[0] = t
        row[1] = robot_ts
        row[2:8] = cmd
        row[8:14] = act
        self._n += 1

    @classmethod
    def from_arrays(
        cls, t: np.ndarray, robot_ts: np.ndarray, cmd: np.ndarray, act: np.ndarray
    ) -> PoseLog:
        """A whole log at once (the simulated actuator knows every row up front)."""
        out = cls(len(t))
        out._rows[:, 0], out._rows[:, 1] = t, robot_ts
        out._rows[:, 2:8], out._rows[:, 8:14] = cmd, act
        out._n = len(t)
        return out

    def __len__(self) -> int:
        return self._n

    @property
    def rows(self) -> np.ndarray:
        return self._rows[: self._n]

    def write_csv(self, path: str | Path) -> Path:
        path = Path(path)
        with path.open("w", newline="") as fh:
            self.write_to(fh)
        return path

    def write_to(self, fh: TextIO) -> None:
        """The CSV (header, then one line per row; NaN as an empty field) into an open file."""
        w = csv.writer(fh)
        w.writerow(LOG_HEADER)
        for row in self.rows:
            w.writerow([f"{v:.6f}" if np.isfinite(v) else "" for v in row])


class LogFile:
    """A ``--log`` file opened before anything moves, so an unwritable path is refused first.

    ``LogFile(path)`` opens it for appending (nothing is truncated yet) and raises
    ``ValueError`` with one line if it cannot be written; :meth:`write` replaces its content
    with a :class:`PoseLog`; :meth:`close` without a write removes the file if this object
    created it (a refused session leaves no empty log behind).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        existed = self.path.exists()
        try:
            self._fh: TextIO | None = self.path.open("a", newline="")
        except OSError as exc:
            raise ValueError(f"--log {path}: cannot write it ({exc.strerror or exc})") from None
        self._created = not existed
        self.written = False

    def write(self, plog: PoseLog) -> None:
        fh = self._fh
        if fh is None:
            raise ValueError(f"--log {self.path}: already closed")
        fh.seek(0)
        fh.truncate()
        plog.write_to(fh)
        fh.flush()
        self.written = True
        log.info("wrote pose log %s (%d rows)", self.path, len(plog))

    def close(self) -> None:
        fh, self._fh = self._fh, None
        if fh is None:
            return
        fh.close()
        if self._created and not self.written:
            self.path.unlink(missing_ok=True)


def read_log_csv(path: str | Path) -> np.ndarray:
    """Read a ``--log`` CSV back as an (N, 14) array (columns as :data:`LOG_HEADER`)."""
    with Path(path).open(newline="") as fh:
        r = csv.reader(fh)
        header = next(r, None)
        if header != LOG_HEADER:
            raise ValueError(f"{path}: not a vbc_ur pose log (header {header})")
        rows = [[float(v) if v else np.nan for v in row] for row in r]
    return np.asarray(rows, dtype=float).reshape(-1, len(LOG_HEADER))


@dataclass
class ExecutionResult:
    """The outcome of ``execute``: the executed TCP path in the window plane and how it ended.

    ``t``/``xy`` are the actual path (what a camera sees); ``completed`` is False when the
    session was stopped, with ``stopped_at`` the session time and ``stop_reason`` why.
    """

    t: np.ndarray
    xy: np.ndarray
    commanded_t: np.ndarray
    commanded_xy: np.ndarray
    completed: bool
    stopped_at: float | None = None
    stop_reason: str | None = None
    log: PoseLog | None = None
    info: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        """A JSON-ready summary (what ``vbc send`` prints)."""
        span = float(self.commanded_t[-1] - self.commanded_t[0]) if len(self.commanded_t) else 0.0
        return {
            "completed": self.completed,
            "stopped_at_s": self.stopped_at,
            "stop_reason": self.stop_reason,
            "duration_s": span,
            "log_rows": len(self.log) if self.log is not None else 0,
            **{k: v for k, v in self.info.items() if isinstance(v, int | float | str | tuple)},
        }

    def raise_for_stop(self) -> None:
        """Raise :class:`SessionStopped` if the session did not run to its end."""
        if not self.completed:
            total = (
                float(self.commanded_t[-1] - self.commanded_t[0]) if len(self.commanded_t) else 0.0
            )
            raise SessionStopped(
                f"session stopped at t={self.stopped_at or 0.0:.3f} s of {total:.3f} s:"
                f" {self.stop_reason}"
            )

    def as_trajectory(self, template: Any = None) -> Any:
        """The executed path as the encoder's ``Trajectory`` (a copy of ``template`` with the
        executed ``t``/``xy``) so the camera simulator can render it; without a template, self.
        """
        if template is not None and dataclasses.is_dataclass(template):
            return dataclasses.replace(template, t=self.t, xy=self.xy)
        return self
