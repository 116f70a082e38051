#!/usr/bin/env python3
"""A small external cueing filter: the test double of a team's own program for the black-box wrappers.

Plain Python, standard library only (it does not import cueing or numpy), so it behaves like a
program written by someone else. It reads the vehicle motion in the cueing motion CSV layout
(``cueing.io``) and writes the platform pose in the pose CSV layout
(``time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad``).

The filter (a fixed, known recursion stepped with the constant ``--dt``, default 0.01 s)::

    surge, sway:  u = K_T * f            (f_x, f_y) [m/s^2]
                  a = u - 2 ZETA OMEGA v - OMEGA^2 p;  v += a dt;  p += v dt     -> x, y [m]
    heave:        the same on u = K_T * (f_z + G)                                -> z [m]
    roll:         r += (K_R * alpha_x - LEAK * r) dt;  phi += (r - LEAK * phi) dt -> roll [rad]
    pitch:        theta += (K_R * omega_y - LEAK * theta) dt                       -> pitch [rad]
    yaw:          0

i.e. a 2nd-order high-pass followed by a double integrator (semi-implicit Euler) in translation, a
leaky integrator of the pitch rate and a doubly leaky integrator of the roll acceleration. Each
sample is processed in exactly this order of float operations, so a Python re-implementation gives
the same numbers bit for bit (the numbers are read and written with ``float``/``repr``).

Usage::

    external_filter.py [--input PATH] [--output PATH]     batch: all samples in, all poses out
    external_filter.py --stream                            one pose line per sample line

Batch mode reads the whole motion CSV from stdin (or ``--input``) and writes a comment line, the
pose header and one pose row per sample to stdout (or ``--output``).

Stream mode (the cueing stream protocol, see ``cueing.scoring.blackbox``): comment lines (``#``)
and blank lines are ignored; the first other line is the motion header, answered with the pose
header; every following line is one sample, answered with one pose line, flushed. End of input:
exit 0.

Misbehaviour, for the error tests:

``--nan-at K``     the pose of sample K (0-based) has x = nan
``--exit-code N``  batch: write everything, then exit with status N; stream: exit with status N on
                   the first sample, without answering; a message goes to stderr first
``--short``        batch: drop the last pose row
``--sleep S``      sleep S seconds before writing (batch) or before each answer (stream)
``--bad-header``   write ``time_s,x_m,y_m,z_m,roll_deg,pitch_rad,yaw_rad`` as the pose header
``--linger S``     stream: at the end of input, sleep S seconds before exiting
``--start-delay S`` stream: sleep S seconds before answering the motion header (a slow start-up)
``--starts PATH``  append a line to PATH at each start (to count them)
"""

import argparse
import sys
import time

G = 9.80665
K_T = 0.5
OMEGA = 2.0
ZETA = 1.0
K_R = 0.5
LEAK = 0.5

POSE_HEADER = "time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad"
BAD_POSE_HEADER = "time_s,x_m,y_m,z_m,roll_deg,pitch_rad,yaw_rad"
COLUMNS = ("time_s", "specific_force_x_m_s2", "specific_force_y_m_s2", "specific_force_z_m_s2",
           "angular_velocity_x_rad_s", "angular_velocity_y_rad_s", "angular_velocity_z_rad_s",
           "angular_acceleration_x_rad_s2", "angular_acceleration_y_rad_s2", "angular_acceleration_z_rad_s2")


class Filter:
    """The recursion of the module docstring; ``step(values)`` takes one sample in COLUMNS order."""

    def __init__(self, dt):
        self.dt = dt
        self.p = [0.0, 0.0, 0.0]
        self.v = [0.0, 0.0, 0.0]
        self.r = 0.0
        self.phi = 0.0
        self.theta = 0.0

    def step(self, values):
        t, fx, fy, fz, wx, wy, wz, ax, ay, az = values
        dt = self.dt
        out = []
        for i, u in enumerate((K_T * fx, K_T * fy, K_T * (fz + G))):
            a = u - 2.0 * ZETA * OMEGA * self.v[i] - OMEGA * OMEGA * self.p[i]
            self.v[i] += a * dt
            self.p[i] += self.v[i] * dt
            out.append(self.p[i])
        self.r += (K_R * ax - LEAK * self.r) * dt
        self.phi += (self.r - LEAK * self.phi) * dt
        self.theta += (K_R * wy - LEAK * self.theta) * dt
        return [t] + out + [self.phi, self.theta, 0.0]


def _content(line):
    line = line.strip()
    return line if line and not line.startswith("#") else None


def _header(line):
    names = [c.strip() for c in line.split(",")]
    missing = [c for c in COLUMNS if c not in names]
    if missing:
        sys.stderr.write(f"external_filter: input header lacks {', '.join(missing)}\n")
        sys.exit(2)
    return [names.index(c) for c in COLUMNS]


def _values(line, order):
    cells = line.split(",")
    return [float(cells[k]) for k in order]


def _format(pose, k, nan_at):
    if k == nan_at:
        pose = [pose[0], float("nan")] + pose[2:]
    return ",".join(map(repr, pose))


def batch(args):
    text = open(args.input, encoding="utf-8").read() if args.input else sys.stdin.read()
    lines = [c for c in map(_content, text.splitlines()) if c is not None]
    order = _header(lines[0])
    f = Filter(args.dt)
    out = ["# external_filter.py: surge/sway/heave high-pass + double integrator, leaky pitch and roll",
           BAD_POSE_HEADER if args.bad_header else POSE_HEADER]
    for k, line in enumerate(lines[1:]):
        out.append(_format(f.step(_values(line, order)), k, args.nan_at))
    if args.short:
        out.pop()
    if args.sleep:
        time.sleep(args.sleep)
    text = "\n".join(out) + "\n"
    if args.output:
        with open(args.output, "w", encoding="utf-8") as handle:
            handle.write(text)
    else:
        sys.stdout.write(text)
        sys.stdout.flush()
    if args.exit_code:
        sys.stderr.write(f"external_filter: failing on purpose with exit code {args.exit_code}\n")
        sys.exit(args.exit_code)


def stream(args):
    order = None
    f = Filter(args.dt)
    k = 0
    for raw in sys.stdin:
        line = _content(raw)
        if line is None:
            continue
        if order is None:
            order = _header(line)
            if args.start_delay:
                time.sleep(args.start_delay)
            sys.stdout.write((BAD_POSE_HEADER if args.bad_header else POSE_HEADER) + "\n")
            sys.stdout.flush()
            continue
        if args.exit_code:
            sys.stderr.write(f"external_filter: failing on purpose with exit code {args.exit_code}\n")
            sys.stderr.flush()
            sys.exit(args.exit_code)
        if args.sleep:
            time.sleep(args.sleep)
        sys.stdout.write(_format(f.step(_values(line, order)), k, args.nan_at) + "\n")
        sys.stdout.flush()
        k += 1
    if args.linger:
        time.sleep(args.linger)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stream", action="store_true")
    parser.add_argument("--input")
    parser.add_argument("--output")
    parser.add_argument("--dt", type=float, default=0.01)
    parser.add_argument("--nan-at", type=int, default=-1)
    parser.add_argument("--exit-code", type=int, default=0)
    parser.add_argument("--short", action="store_true")
    parser.add_argument("--sleep", type=float, default=0.0)
    parser.add_argument("--bad-header", action="store_true")
    parser.add_argument("--linger", type=float, default=0.0)
    parser.add_argument("--start-delay", type=float, default=0.0)
    parser.add_argument("--starts")
    args = parser.parse_args()
    if args.starts:
        with open(args.starts, "a", encoding="utf-8") as handle:
            handle.write("started\n")
    (stream if args.stream else batch)(args)


if __name__ == "__main__":
    main()
