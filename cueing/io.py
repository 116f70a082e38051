"""Motion CSV logs: the file form of :class:`~cueing.motion.HeadMotion`.

Layout
------
A plain comma-separated text file, one sample per line, SI units named in the header::

    # cueing motion log: head axes x forward, y right, z down; specific force f = a - g
    time_s,specific_force_x_m_s2,specific_force_y_m_s2,specific_force_z_m_s2,angular_velocity_x_rad_s,angular_velocity_y_rad_s,angular_velocity_z_rad_s,angular_acceleration_x_rad_s2,angular_acceleration_y_rad_s2,angular_acceleration_z_rad_s2
    0.0,0.0,0.0,-9.80665,0.0,0.0,0.0,0.0,0.0,0.0
    0.01,0.0,0.0,-9.80665,0.0,0.0,0.0,0.0,0.0,0.0

- Lines starting with ``#`` and blank lines are comments, anywhere in the file.
- The first other line is the header. It names every column; columns may come in any order.
  Required: ``time_s`` [s], ``specific_force_{x,y,z}_m_s2`` [m/s^2] (sitting still upright,
  f = (0, 0, -9.80665)), ``angular_velocity_{x,y,z}_rad_s`` [rad/s] (roll, pitch, yaw rates about
  head x, y, z). Optional, all three or none: ``angular_acceleration_{x,y,z}_rad_s2`` [rad/s^2];
  when absent, :class:`HeadMotion` derives it from the angular velocity. Any other column name is
  an error (a column in g or deg/s would otherwise be read as SI).
- Every following line is one sample: one finite decimal number per column. Time is strictly
  increasing and uniform (the spacing of ``HeadMotion``'s check,
  :data:`cueing.validation.UNIFORM_TIME_RTOL`); at least two samples.

:func:`write_motion` prints every number with ``repr`` (the shortest decimal that reads back to
the same float), so ``read_motion(write_motion(path, m))`` gives back ``m``'s arrays bit for bit.

Platform logs
-------------
:func:`write_trajectory` writes a platform pose log (``time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad``:
the pose of the platform relative to neutral in the base frame, ZYX Euler angles) and
:func:`write_legs` a leg-length log (``time_s,leg1_m,...,leg6_m``), with the same comment,
header and number conventions.

Seat logs
---------
:func:`write_seat_log` writes a sustained-force seat command log (``time_s,load_g,lateral_g``: the
sustained load and lateral specific force the seat is to present [g], those of
:class:`~cueing.washout.classical.SeatCommand`), with the same conventions; :func:`read_seat_log`
reads it back. Time is uniform, as in a motion log; each command is at most
:data:`MAX_SEAT_COMMAND_G` in size.

Errors
------
A malformed file raises :class:`~cueing.errors.InputError` naming the file, the line (1-based,
counting comment lines) and the column (1-based, with its name), what was expected and what came,
e.g. ``"run.csv, line 7, column 4 (specific_force_z_m_s2): expected a finite number, got 'nan'"``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cueing import validation
from cueing.errors import InputError
from cueing.motion import (MAX_ANGULAR_ACCELERATION, MAX_ANGULAR_VELOCITY, MAX_SPECIFIC_FORCE, STANDARD_GRAVITY,
                           HeadMotion)

if TYPE_CHECKING:
    from cueing.washout.classical import SeatCommand

#: Time column [s].
TIME_COLUMN = "time_s"
#: Specific force columns [m/s^2].
SPECIFIC_FORCE_COLUMNS = tuple(f"specific_force_{a}_m_s2" for a in "xyz")
#: Angular velocity columns [rad/s].
ANGULAR_VELOCITY_COLUMNS = tuple(f"angular_velocity_{a}_rad_s" for a in "xyz")
#: Optional angular acceleration columns [rad/s^2].
ANGULAR_ACCELERATION_COLUMNS = tuple(f"angular_acceleration_{a}_rad_s2" for a in "xyz")
#: Columns every file has.
REQUIRED_COLUMNS = (TIME_COLUMN,) + SPECIFIC_FORCE_COLUMNS + ANGULAR_VELOCITY_COLUMNS
#: Every column :func:`write_motion` writes, in its order.
ALL_COLUMNS = REQUIRED_COLUMNS + ANGULAR_ACCELERATION_COLUMNS
#: Columns of a platform pose log.
POSE_COLUMNS = ("time_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")
#: Largest translation [m] a pose log may hold: motion platforms move a metre or less from neutral,
#: so more is a log in mm (or a corrupt sample), not a pose.
MAX_POSE_TRANSLATION = 10.0
#: An angular-acceleration column is held to the rate of change of its angular velocity: over
#: windows of :data:`ALPHA_WINDOW_S`, the column's integral against the angular velocity's change
#: (a least-squares ratio; increments, not a derivative of the logged rate, so noise on it averages
#: out) must be within :data:`ALPHA_RATIO_BAND`, on every axis whose change has an rms of at least
#: :data:`ALPHA_CHECK_MIN_CHANGE` [rad/s] (one that hardly turns is not judged), and whose rate
#: has a derivative to compare with: ``numpy.gradient`` of it (what a motion without the columns
#: gets) is itself within the band. The ratio is 0.98-1.01 on every built-in maneuver, and 1.00 with
#: 5 mrad/s of noise on a logged rate; a column in deg/s^2 gives 57.3, one of the wrong sign -1, of
#: another axis or all zero about 0. (A white-noise rate has no such derivative: ``gradient``'s ratio
#: is 0.46 there, and such a log, even one this module wrote, is not judged.)
ALPHA_WINDOW_S = 1.0
ALPHA_CHECK_MIN_CHANGE = 0.02
ALPHA_RATIO_BAND = (0.5, 2.0)
#: A motion log's specific force must look like a vehicle's in gravity, in m/s^2 with z down: its
#: median magnitude at least :data:`MIN_MEDIAN_FORCE_G` g (a vehicle sits, drives and on average
#: flies at about 1 g: 0.95-1.12 g on every built-in maneuver, the F-16's pull-up 1.00 g;
#: a log in g reads about 0.1 "m/s^2", one of the change from rest about 0; see also
#: :data:`MAX_MEDIAN_FORCE_G`), and its median f_z at
#: most :data:`MAX_MEDIAN_FORCE_Z_G` g (-1 g sitting still; a log with z up reads +1 g, as only
#: flight inverted for most of the log would). The checked header names the unit, not the values.
MIN_MEDIAN_FORCE_G = 0.25
MAX_MEDIAN_FORCE_Z_G = 0.5
#: And its median magnitude at most this [g]: a log in ft/s^2 (FlightGear's pilot accelerations) reads
#: 3.3 g sitting still. A log that holds more g for most of its length is a sustained turn.
MAX_MEDIAN_FORCE_G = 2.5
#: The comment line that takes a motion log's specific force as it is (a log of free fall, of
#: flight inverted or at sustained high g for most of its length), for every command that reads it.
GRAVITY_CHECK_OFF = "# cueing: no gravity check"
#: Columns of a leg-length log.
LEG_COLUMNS = ("time_s",) + tuple(f"leg{k}_m" for k in range(1, 7))
#: Columns of a seat command log.
SEAT_COLUMNS = ("time_s", "load_g", "lateral_g")
#: Largest seat command [g] a seat log may hold: the seed's seat allocates 0 to 3.1 g and a pilot
#: sustains 9 g at most, while a log in m/s^2 reads 9.8 at 1 g.
MAX_SEAT_COMMAND_G = 9.0
#: First line written by :func:`write_motion`.
COMMENT = "# cueing motion log: head axes x forward, y right, z down; specific force f = a - g"


def write_motion(path, motion: HeadMotion, angular_acceleration: bool = True) -> Path:
    """Write ``motion`` to ``path`` in the layout of this module.

    Parameters
    ----------
    path : str or os.PathLike
        File to create or overwrite.
    motion : HeadMotion
    angular_acceleration : bool
        Also write the angular acceleration columns (default). Without them, reading the file
        back derives the angular acceleration by central differences.

    Returns
    -------
    Path
        ``path``.
    """
    if not isinstance(motion, HeadMotion):
        raise InputError(f"motion: expected HeadMotion, got {type(motion).__name__}")
    path = Path(os.fspath(path))
    blocks = [motion.t[:, None], motion.specific_force, motion.angular_velocity]
    columns = REQUIRED_COLUMNS
    if angular_acceleration:
        blocks.append(motion.angular_acceleration)
        columns = ALL_COLUMNS
    return _write_table(path, COMMENT, columns, np.hstack(blocks))


def _write_table(path, comment: str, columns, data: np.ndarray) -> Path:
    path = Path(os.fspath(path))
    lines = [comment, ",".join(columns)]
    lines.extend(",".join(map(repr, row)) for row in data.tolist())
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def write_trajectory(path, t, pose) -> Path:
    """Write a platform pose log: ``t`` (T,) [s] and ``pose`` (T, 6) [m, rad] (layout above)."""
    t = np.asarray(t, dtype=float)
    pose = validation.signal(pose, t.size, 6, "pose")
    return _write_table(path, "# cueing platform pose log: pose relative to neutral, base frame x forward, "
                        "y right, z down; ZYX Euler angles", POSE_COLUMNS, np.column_stack([t, pose]))


def write_legs(path, t, legs) -> Path:
    """Write a leg-length log: ``t`` (T,) [s] and ``legs`` (T, 6) [m] (layout above)."""
    t = np.asarray(t, dtype=float)
    legs = validation.signal(legs, t.size, 6, "legs")
    return _write_table(path, "# cueing leg-length log: actuator lengths joint to joint [m]", LEG_COLUMNS,
                        np.column_stack([t, legs]))


def write_seat_log(path, t, load_g, lateral_g) -> Path:
    """Write a seat command log (layout above).

    Parameters
    ----------
    path : str or os.PathLike
        File to create or overwrite.
    t : array_like, shape (T,)
        Sample times [s], uniform (as :func:`read_seat_log` requires).
    load_g, lateral_g : array_like, shape (T,)
        The sustained load and lateral specific force commanded [g], each at most
        :data:`MAX_SEAT_COMMAND_G` in size.

    Returns
    -------
    Path
        ``path``.
    """
    t, _ = validation.time_base(t, "t")
    columns = [t]
    for name, x in (("load_g", load_g), ("lateral_g", lateral_g)):
        x = validation.signal(x, t.size, None, name)
        # Refused here as read_seat_log would refuse it: a file that cannot be read back is no log.
        beyond = np.abs(x) > MAX_SEAT_COMMAND_G
        if beyond.any():
            k = int(np.argmax(beyond))
            raise InputError(f"{name}: expected at most {MAX_SEAT_COMMAND_G:g} g in size (beyond is a unit error, "
                             f"m/s^2 say, or a corrupt sample), got {x[k]:g} at sample {k}")
        columns.append(x)
    return _write_table(path, "# cueing seat command log: sustained load and lateral specific force [g]",
                        SEAT_COLUMNS, np.column_stack(columns))


def read_seat_log(path) -> SeatCommand:
    """Read a seat command log (layout above).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    SeatCommand
        ``t`` [s], ``load_g`` and ``lateral_g`` [g].

    Raises
    ------
    InputError
        The file is missing or malformed, its time is not uniform, or a command is beyond
        :data:`MAX_SEAT_COMMAND_G` (a log in m/s^2): the message names the file, the line and the column.
    """
    # Imported here: cueing.washout loads every filter (the MPC's solver, the compiled loops), which
    # reading a log does not need.
    from cueing.washout.classical import SeatCommand

    table = _read_table(path, "seat", SEAT_COLUMNS, SEAT_COLUMNS, lambda name, number, cells: None)
    t = table.column(TIME_COLUMN)
    _check_time(table.name, t, table.line_numbers, table.index[TIME_COLUMN] + 1, uniform=True)
    table.check_size(SEAT_COLUMNS[1:], MAX_SEAT_COMMAND_G, "g")
    return SeatCommand(t, table.column("load_g"), table.column("lateral_g"))


def read_motion(path, check_gravity: bool = True) -> HeadMotion:
    """Read a motion CSV log (layout in the module docstring).

    Parameters
    ----------
    path : str or os.PathLike
    check_gravity : bool
        Refuse a specific force that does not look like a vehicle's in gravity in m/s^2 with z
        down (:data:`MIN_MEDIAN_FORCE_G`, :data:`MAX_MEDIAN_FORCE_G`, :data:`MAX_MEDIAN_FORCE_Z_G`:
        a log in g or ft/s^2, with z up, or of the change from rest). False, or the comment line
        :data:`GRAVITY_CHECK_OFF` in the file (which every command reads), takes it as it is.

    Returns
    -------
    HeadMotion

    Raises
    ------
    InputError
        The file is missing or malformed, or a specific force or angular velocity is beyond the
        plausible (:data:`cueing.motion.MAX_SPECIFIC_FORCE`, 50 g, and
        :data:`~cueing.motion.MAX_ANGULAR_VELOCITY`, 50 rad/s, and the optional angular
        acceleration :data:`~cueing.motion.MAX_ANGULAR_ACCELERATION`, 1000 rad/s^2: a log in
        mm/s^2 or deg/s, say), or its sample time below :data:`cueing.validation.MIN_SAMPLE_TIME`:
        the message names the file, the line and the column. An angular acceleration that is not
        the rate of change of the angular velocity (:data:`ALPHA_RATIO_BAND`: a column in deg/s^2,
        of the wrong sign or axis, or all zero) names the file and the column; so does a specific
        force that is no vehicle's in gravity in m/s^2 with z down (``check_gravity``).
    """
    table = _read_table(path, "motion", ALL_COLUMNS, REQUIRED_COLUMNS, _motion_header_rules)
    t = table.column(TIME_COLUMN)
    _check_time(table.name, t, table.line_numbers, table.index[TIME_COLUMN] + 1, uniform=True)
    table.check_size(SPECIFIC_FORCE_COLUMNS, MAX_SPECIFIC_FORCE, "m/s^2")
    table.check_size(ANGULAR_VELOCITY_COLUMNS, MAX_ANGULAR_VELOCITY, "rad/s")
    f = table.columns(SPECIFIC_FORCE_COLUMNS)
    w = table.columns(ANGULAR_VELOCITY_COLUMNS)
    alpha = None
    if ANGULAR_ACCELERATION_COLUMNS[0] in table.index:
        table.check_size(ANGULAR_ACCELERATION_COLUMNS, MAX_ANGULAR_ACCELERATION, "rad/s^2")
        alpha = table.columns(ANGULAR_ACCELERATION_COLUMNS)
    if check_gravity and GRAVITY_CHECK_OFF not in table.comments:
        _check_gravity(table.name, f)
    motion = HeadMotion(t, f, w, alpha)
    if alpha is not None:
        _check_angular_acceleration(table.name, motion)
    return motion


def _check_gravity(name: str, f: np.ndarray) -> None:
    """InputError when the specific force ``f`` (T, 3) [m/s^2] is not a vehicle's in gravity with z
    down (see :data:`MIN_MEDIAN_FORCE_G`)."""
    g = STANDARD_GRAVITY
    size = float(np.median(np.linalg.norm(f, axis=1)))
    columns = ", ".join(SPECIFIC_FORCE_COLUMNS)
    escape = f"if it is a log of {{}}, add the line {GRAVITY_CHECK_OFF!r} to the file"
    if size < MIN_MEDIAN_FORCE_G * g:
        raise InputError(f"{name}: columns {columns}: expected a vehicle's specific force f = a - g in m/s^2 (sitting "
                         f"still f = (0, 0, -{g:g}); about 1 g in a car or an aircraft), got a median |f| of "
                         f"{size:.3g} m/s^2 ({size / g:.2g} g): a log in g, or of the change from rest? "
                         f"({escape.format('free fall')})")
    if size > MAX_MEDIAN_FORCE_G * g:
        raise InputError(f"{name}: columns {columns}: expected a vehicle's specific force in m/s^2 (sitting still "
                         f"{g:g}), got a median |f| of {size:.3g} m/s^2 ({size / g:.2g} g): a log in ft/s^2 (32.2 "
                         f"sitting still)? ({escape.format('sustained high g')})")
    up = float(np.median(f[:, 2]))
    if up > MAX_MEDIAN_FORCE_Z_G * g:
        raise InputError(f"{name}: column {SPECIFIC_FORCE_COLUMNS[2]}: expected z down (sitting still f_z = -{g:g} "
                         f"m/s^2), got a median f_z of +{up:.3g} m/s^2: z up? "
                         f"({escape.format('flight inverted for most of its length')})")


def _check_angular_acceleration(name: str, motion: HeadMotion) -> None:
    """InputError when an axis's angular acceleration is not its angular velocity's rate of change
    (see :data:`ALPHA_RATIO_BAND`); the pilot's neck model takes it as given."""
    w, alpha, dt = motion.angular_velocity, motion.angular_acceleration, motion.dt
    n = max(2, min(int(round(ALPHA_WINDOW_S / dt)), len(w) // 4))
    starts = np.arange(0, len(w) - n, n)
    if starts.size < 2:
        return  # too short to judge
    change = w[starts + n] - w[starts]

    def ratios(rate_of_change):  # per axis: window integrals against the changes, least squares
        cumulative = np.cumsum(0.5 * (rate_of_change[1:] + rate_of_change[:-1]) * dt, axis=0)
        integral = np.concatenate([np.zeros((1, 3)), cumulative])
        integral = integral[starts + n] - integral[starts]
        return (integral * change).sum(axis=0) / np.maximum((change * change).sum(axis=0), 1e-300)

    low, high = ALPHA_RATIO_BAND
    column, derived = ratios(alpha), ratios(np.gradient(w, dt, axis=0))
    for i in range(3):
        if float(change[:, i] @ change[:, i]) < ALPHA_CHECK_MIN_CHANGE ** 2 * starts.size:
            continue
        ratio = float(column[i])
        if low <= derived[i] <= high and not low <= ratio <= high:
            raise InputError(f"{name}: column {ANGULAR_ACCELERATION_COLUMNS[i]}: expected the rate of change of "
                             f"{ANGULAR_VELOCITY_COLUMNS[i]}, got {ratio:.3g} times it (least squares over "
                             f"{n * dt:g}-s windows; a column in deg/s^2 is 57.3 times it); leave the three columns "
                             f"out to have them derived")


class PlatformLog:
    """A platform log as read: ``t`` (T,) [s], strictly increasing but not necessarily uniform
    (a simulator's log may have dropped samples or another rate), and either ``pose`` (T, 6)
    [m, rad] or ``legs`` (T, 6) [m]; ``kind`` is ``"pose"`` or ``"legs"``."""

    def __init__(self, name: str, kind: str, t: np.ndarray, values: np.ndarray):
        self.name, self.kind, self.t = name, kind, t
        self.pose = values if kind == "pose" else None
        self.legs = values if kind == "legs" else None


def read_platform_log(path) -> PlatformLog:
    """Read a platform pose log or leg-length log (told apart by the header; layouts above).

    Time must be strictly increasing; it need not be uniform (resample explicitly afterwards).
    A pose's translation is at most :data:`MAX_POSE_TRANSLATION` in size and its angles at most
    pi (a log in mm or degrees is an InputError naming the cell); legs are checked against the
    platform's stroke where they are used.
    """
    table = _read_table(path, "platform", POSE_COLUMNS + LEG_COLUMNS[1:], (TIME_COLUMN,), _platform_header_rules)
    t = table.column(TIME_COLUMN)
    _check_time(table.name, t, table.line_numbers, table.index[TIME_COLUMN] + 1, uniform=False)
    kind = "pose" if POSE_COLUMNS[1] in table.index else "legs"
    columns = POSE_COLUMNS[1:] if kind == "pose" else LEG_COLUMNS[1:]
    if kind == "pose":
        table.check_size(POSE_COLUMNS[1:4], MAX_POSE_TRANSLATION, "m")
        table.check_size(POSE_COLUMNS[4:], math.pi, "rad")
    return PlatformLog(table.name, kind, t, table.columns(columns))


class _Table:
    def __init__(self, name, header, data, line_numbers, comments=()):
        self.name, self.header, self.data, self.line_numbers = name, header, data, line_numbers
        self.comments = tuple(comments)  # the comment lines, stripped
        self.index = {label: k for k, label in enumerate(header)}

    def column(self, label):
        return self.data[:, self.index[label]]

    def columns(self, labels):
        return self.data[:, [self.index[c] for c in labels]]

    def check_size(self, labels, bound: float, unit: str) -> None:
        """InputError naming the first cell of the columns ``labels`` beyond ``+/-bound``: beyond
        the plausible, a log in other units (mm, deg, mm/s^2) or a corrupt sample."""
        beyond = np.abs(self.columns(labels)) > bound
        if beyond.any():
            row, k = np.argwhere(beyond)[0]
            column = self.index[labels[k]]
            raise InputError(f"{self.name}, line {self.line_numbers[row]}, column {column + 1} ({labels[k]}): expected "
                             f"at most {bound:g} {unit} in size (beyond is a unit error or a corrupt sample), got "
                             f"{self.data[row, column]:g}")


def _read_table(path, what: str, known, required, header_rules) -> _Table:
    """Parse a CSV log: comments, one header naming known columns, finite numbers; errors name
    the file, the line and the column."""
    path = Path(os.fspath(path))
    name = str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # -sig: the byte-order mark Excel writes, if any
    except FileNotFoundError:
        raise InputError(f"{name}: expected a {what} CSV file, got no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{name}: expected a readable UTF-8 {what} CSV file, got {exc}") from None

    header = None
    header_line = 0
    rows: list[list[float]] = []
    line_numbers: list[int] = []
    comments: list[str] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if line.startswith("#"):
            comments.append(line)
        if not line or line.startswith("#"):
            continue
        cells = [c.strip() for c in line.split(",")]
        if header is None:
            try:
                header, header_line = check_header(name, number, cells, known, required), number
            except InputError as error:
                other = _kind_of(cells)
                if other is None or other == what:
                    raise
                raise InputError(f"{error}; its header is that of a {other} log, not of a {what} log") from None
            header_rules(name, number, cells)
            continue
        if len(cells) != len(header):
            raise InputError(f"{name}, line {number}: expected {len(header)} cells (as the header on line "
                             f"{header_line}), got {len(cells)}")
        row = []
        for column, (cell, label) in enumerate(zip(cells, header), start=1):
            try:
                value = float(cell)
            except ValueError:
                value = None
            if value is None or not np.isfinite(value):
                raise InputError(f"{name}, line {number}, column {column} ({label}): expected a finite "
                                 f"number, got {cell!r}")
            row.append(value)
        rows.append(row)
        line_numbers.append(number)

    if header is None:
        raise InputError(f"{name}: expected a header line naming the columns {', '.join(required)}, "
                         f"got an empty file")
    if len(rows) < 2:
        raise InputError(f"{name}: expected at least 2 samples after the header, got {len(rows)}")
    return _Table(name, header, np.array(rows), line_numbers, comments)


def _kind_of(cells: list[str]) -> str | None:
    """The kind of log ("motion", "platform", "seat") whose columns a header names beyond the time, if
    one; None otherwise."""
    labels = set(cells) - {TIME_COLUMN}
    kinds = (("motion", ALL_COLUMNS), ("platform", POSE_COLUMNS + LEG_COLUMNS), ("seat", SEAT_COLUMNS))
    matches = [kind for kind, columns in kinds if labels and labels <= set(columns)]
    return matches[0] if len(matches) == 1 else None


def check_header(name: str, number: int, cells: list[str], known, required) -> list[str]:
    """``cells``, a CSV header's labels, if each is one of ``known``, none repeats and all of
    ``required`` are there; else an InputError naming ``name``, the line ``number`` and the column."""
    known_set = set(known)
    for column, label in enumerate(cells, start=1):
        if label not in known_set:
            raise InputError(f"{name}, line {number}, column {column}: expected a column name out of "
                             f"{', '.join(known)}, got {label!r}")
        if cells.index(label) != column - 1:
            raise InputError(f"{name}, line {number}, column {column}: expected each column once, got "
                             f"{label!r} again (first in column {cells.index(label) + 1})")
    missing = [c for c in required if c not in cells]
    if missing:
        raise InputError(f"{name}, line {number}: expected the column(s) {', '.join(missing)}, got only "
                         f"{', '.join(cells)}")
    return cells


def _motion_header_rules(name: str, number: int, cells: list[str]) -> None:
    present = [c for c in ANGULAR_ACCELERATION_COLUMNS if c in cells]
    if present and len(present) != 3:
        absent = [c for c in ANGULAR_ACCELERATION_COLUMNS if c not in cells]
        raise InputError(f"{name}, line {number}: expected all three angular acceleration columns or none, "
                         f"got {', '.join(present)} without {', '.join(absent)}")


def _platform_header_rules(name: str, number: int, cells: list[str]) -> None:
    for columns, kind in ((POSE_COLUMNS, "pose"), (LEG_COLUMNS, "leg-length")):
        if set(cells) == set(columns):
            return
    has_pose = any(c in cells for c in POSE_COLUMNS[1:])
    columns = POSE_COLUMNS if has_pose else LEG_COLUMNS
    missing = [c for c in columns if c not in cells]
    extra = [c for c in cells if c not in columns]
    detail = f"missing {', '.join(missing)}" if missing else f"mixed with {', '.join(extra)}"
    raise InputError(f"{name}, line {number}: expected the columns of a {'pose' if has_pose else 'leg-length'} "
                     f"log ({', '.join(columns)}), {detail}")


def _check_time(name: str, t: np.ndarray, line_numbers: list[int], column: int, uniform: bool = True) -> None:
    """Strictly increasing (and, if ``uniform``, uniform) time, with the same tolerance as ``HeadMotion``."""
    label = f"column {column} ({TIME_COLUMN})"
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0)) + 1
        raise InputError(f"{name}, line {line_numbers[k]}, {label}: expected a time after {float(t[k - 1])!r} s "
                         f"(line {line_numbers[k - 1]}), got {float(t[k])!r} s")
    if not uniform:
        return
    dt = float((t[-1] - t[0]) / (t.size - 1))
    if dt < validation.MIN_SAMPLE_TIME:
        raise InputError(f"{name}, {label}: expected samples at least {validation.MIN_SAMPLE_TIME:g} s apart "
                         f"(100 kHz), got a sample time of {dt:.6g} s")
    off = np.abs(steps - dt) > validation.uniform_tolerance(dt, t)
    if off.any():  # refused as HeadMotion refuses it (the mean step); located against the median step:
        # one dropped or doubled sample moves the mean off every step, and the first step was named,
        # while the median is still the sample time of all the others.
        median = float(np.median(steps))
        off_median = np.abs(steps - median) > validation.uniform_tolerance(median, t)
        if off_median.any():
            dt, off = median, off_median
        k = int(np.argmax(off)) + 1
        raise InputError(f"{name}, line {line_numbers[k]}, {label}: expected uniform sampling "
                         f"(dt = {dt:.6g} s), got a step of {steps[k - 1]:.6g} s from line "
                         f"{line_numbers[k - 1]}; resample explicitly")
