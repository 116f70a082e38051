"""Session logs of the motion server: every input and output, flushed at least once per second.

A session directory holds four CSV files (numbers printed with ``repr``, so they read back
bit for bit):

- ``vehicle.csv``: the vehicle motion the filter ran on, in the :mod:`cueing.io` motion layout
  (``io.read_motion``), one row per filter step on the filter's uniform time base (session time
  [s]); the input samples interpolated onto that base. A step the loop skipped (it fell behind)
  has its row too, with the sample held at that time, so the base stays uniform. While telemetry is lost the vehicle is
  unknown and the row is the rest sample (0, 0, -9.80665, 0, 0, 0); ``inputs.csv`` says when.
- ``pose.csv`` and ``legs.csv``: every command sent, in the :mod:`cueing.io` pose and leg-length
  layouts (``io.read_platform_log``), at the output ticks (session time [s]; a tick the loop
  missed, or whose send failed, is absent, so the time base may have gaps).
- ``inputs.csv``: every datagram received: arrival (session time [s]), source address, size,
  verdict (``ok`` or a drop reason), the packet's own time and the decoded values (empty when
  dropped).

A write that fails (a full disk) is kept in :attr:`SessionLog.error` and ends the writing (the
files hold what was written before it); the server then stops the session.

``cueing score --vehicle DIR/vehicle.csv --simulator DIR/pose.csv --platform-at-rest`` scores the session
(the platform was at rest at neutral when the session began, so the simulator's pilot starts there).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from cueing import io
from cueing.errors import InputError

INPUT_COLUMNS = ("arrival_s", "source", "bytes", "verdict", "packet_time_s", "fx_m_s2", "fy_m_s2", "fz_m_s2",
                 "p_rad_s", "q_rad_s", "r_rad_s")


class SessionLog:
    """Writes the session files of a directory (created if missing).

    Raises
    ------
    InputError
        The directory holds an earlier session's files: a session never overwrites another's.
    """

    def __init__(self, directory):
        self.directory = Path(os.fspath(directory))
        self.directory.mkdir(parents=True, exist_ok=True)
        self.vehicle_path = self.directory / "vehicle.csv"
        self.pose_path = self.directory / "pose.csv"
        self.legs_path = self.directory / "legs.csv"
        self.inputs_path = self.directory / "inputs.csv"
        session = self.directory / "session.json"  # what the server writes at its close
        earlier = [p.name for p in (self.vehicle_path, self.pose_path, self.legs_path, self.inputs_path, session)
                   if p.exists()]
        if earlier:
            raise InputError(f"log: expected a directory without an earlier session's logs, got {str(self.directory)!r} "
                             f"holding {', '.join(earlier)}; choose another --log directory or move them")
        self._vehicle = self._open(self.vehicle_path, io.COMMENT + " (cueing serve: session time)",
                                   io.REQUIRED_COLUMNS)
        self._pose = self._open(self.pose_path, "# cueing platform pose log: pose relative to neutral, base frame "
                                "x forward, y right, z down; ZYX Euler angles (cueing serve: commands sent)",
                                io.POSE_COLUMNS)
        self._legs = self._open(self.legs_path, "# cueing leg-length log: actuator lengths joint to joint [m] "
                                "(cueing serve: commands sent)", io.LEG_COLUMNS)
        self._inputs = self._open(self.inputs_path, "# cueing serve input log: every datagram received",
                                  INPUT_COLUMNS)
        self._files = (self._vehicle, self._pose, self._legs, self._inputs)
        self.error: OSError | None = None  #: the first write that failed; nothing is written after it

    @staticmethod
    def _open(path: Path, comment: str, columns):
        f = open(path, "w", encoding="utf-8", buffering=1 << 16)
        f.write(comment + "\n" + ",".join(columns) + "\n")
        f.flush()
        return f

    def vehicle(self, t: float, x) -> None:
        self._write(self._vehicle, f"{t!r},{x[0]!r},{x[1]!r},{x[2]!r},{x[3]!r},{x[4]!r},{x[5]!r}\n")

    def command(self, t: float, pose, legs) -> None:
        self._write(self._pose, f"{t!r},{pose[0]!r},{pose[1]!r},{pose[2]!r},{pose[3]!r},{pose[4]!r},{pose[5]!r}\n")
        self._write(self._legs, f"{t!r},{legs[0]!r},{legs[1]!r},{legs[2]!r},{legs[3]!r},{legs[4]!r},{legs[5]!r}\n")

    def packet(self, arrival: float, source: str, size: int, verdict: str, sample=None) -> None:
        if sample is None:
            self._write(self._inputs, f"{arrival!r},{source},{size},{verdict},,,,,,,\n")
        else:
            t = "" if sample.t is None else repr(sample.t)
            f, w = sample.force, sample.rates
            self._write(self._inputs, f"{arrival!r},{source},{size},{verdict},{t},{f[0]!r},{f[1]!r},{f[2]!r},"
                                      f"{w[0]!r},{w[1]!r},{w[2]!r}\n")

    def _write(self, file, line: str) -> None:
        if self.error is None:
            try:
                file.write(line)
            except OSError as error:
                self._failed(error)

    def _failed(self, error: OSError) -> None:
        """Keep the first failure and close the files (what they could take is on disk)."""
        if self.error is None:
            self.error = error
        for f in self._files:
            try:
                f.close()
            except OSError:
                pass

    def flush(self) -> None:
        if self.error is None:
            try:
                for f in self._files:
                    f.flush()
            except OSError as error:
                self._failed(error)

    def close(self) -> None:
        self.flush()
        for f in self._files:
            try:
                f.close()
            except OSError as error:
                self._failed(error)

    def write_summary(self, summary: dict) -> None:
        """``session.json``: the server's figures of the session, also after a failed write (it
        says what happened); a failure here is kept in :attr:`error` too."""
        if self.error is not None:
            summary = {**summary, "log_error": str(self.error)}
        try:
            (self.directory / "session.json").write_text(json.dumps(summary, indent=2))
        except OSError as error:
            if self.error is None:
                self.error = error
