"""Datagram layouts of the motion server: telemetry decoders (in) and command encoders (out).

Every decoder turns one UDP payload into a :class:`Sample` (specific force and body rates in the
toolkit's head axes, SI units) or raises :class:`PacketError` with a short drop reason. Decoders
never raise anything else on any input: a malformed packet is a counted drop, never a crash.

Input layouts
-------------
``fg-native``: FlightGear's native-fdm packet (``FGNetFDM``, ``src/Network/net_fdm.hxx``),
version 24, 408 bytes, big-endian (network byte order), as JSBSim's ``FLIGHTGEAR`` output sends
it. Offsets used here (bytes)::

      0 uint32 version (= 24)        4 uint32 padding
      8 double longitude [rad]      16 double latitude [rad]     24 double altitude [m]
     32 float agl [m]               36 float phi [rad]           40 float theta [rad]
     44 float psi [rad]             48 float alpha [rad]         52 float beta [rad]
     56 float phidot [rad/s]        60 float thetadot [rad/s]    64 float psidot [rad/s]
     68 vcas, climb_rate, v_north, v_east, v_down, v_body_u, v_body_v, v_body_w (floats)
    100 float A_X_pilot [ft/s^2]   104 float A_Y_pilot          108 float A_Z_pilot
    112 stall_warning, slip_deg; 120 uint32 num_engines, eng_state[4], rpm[4], fuel_flow[4], ...
    356 uint32 cur_time  360 int32 warp  364 float visibility  368 ten control-surface floats

Checked against JSBSim 1.3.3 (``tests/test_server_protocols.py``, ``tests/data/README.md``): the
packet is 408 bytes with version 24 big-endian; phi, theta, psi, the Euler rates and
``A_{X,Y,Z}_pilot`` equal JSBSim's ``attitude/*-rad``, ``velocities/*dot-rad_sec`` and
``accelerations/a-pilot-*-ft_sec2`` (to float32). ``A_*_pilot`` is already a specific force
(f = a - g) in body axes x forward, y right, z down: level flight gives A_Z ~ -32.2 ft/s^2, so the
conversion is ft -> m with no sign change. The packet carries **Euler-angle rates**; the body rates
are ``p = phidot - psidot sin(theta)``, ``q = thetadot cos(phi) + psidot sin(phi) cos(theta)``,
``r = -thetadot sin(phi) + psidot cos(phi) cos(theta)``. It carries no simulation time
(JSBSim writes a constant ``cur_time``), so its time is its arrival time.

``xplane``: X-Plane's UDP output, either ``DATA`` rows (``b"DATA"`` + one byte + n x 36 bytes:
int32 row index + 8 float32, little-endian; rows 4 "Mach, VVI, g-load" (g normal/axial/side in
fields 4, 5, 6) and 16 "angular velocities": Q, P, R [rad/s] in fields 0, 1, 2 up to X-Plane 11,
P, Q, R [deg/s] in X-Plane 12 (``xplane://HOST:PORT?version=11`` for X-Plane 10 and 11, 12 the
default) or ``RREF`` answers (``b"RREF"`` + one byte + n x (int32 index, float32 value)) to the
subscriptions of :func:`xplane_rref_requests` (indices 0-5: g_nrml, g_axil, g_side [g], P, Q, R
[deg/s]; the same in every version, so RREF is the safer path). Specific force f = g0 (-g_axial,
g_side, -g_normal), from X-Plane's axes (x right, y up, z aft). **Not checked against a running
X-Plane** (none here). Checked against public code that reads X-Plane (December 2026): the framing
of both, the row numbers and fields (NASA XPlaneConnect's row table, QGroundControl, ArduPilot,
whose X-Plane 12 branch reads row 16 as P, Q, R in deg/s), the RREF request (413 bytes) and the
dataref units (X-Plane 12 ``DataRefs.txt``); g_nrml = +1 in level flight, g_axil positive aft
(four plugins agree). Not settled: the sign of g_side (plugins disagree; X-Plane's "positive pushes
the airplane right" side axis supports the one here), and the sign of the DATA row's axial column
(taken as g_axil's, as XPlaneConnect fills it; QGroundControl and ArduPilot read it with the
opposite sign). See the module constants to adapt them.

``native`` (this toolkit's own, for teams to emit from any simulator), 72 bytes little-endian::

      0 char[4] magic "CUEI"   4 uint16 version (= 1)   6 uint16 flags (0)
      8 uint32 sequence        12 uint32 reserved (0)
     16 double t [s] (simulation time, strictly increasing)
     24 double specific force x, y, z [m/s^2] (head axes x forward, y right, z down; at rest 0, 0, -9.80665)
     48 double body rates p, q, r [rad/s]

Output layouts
--------------
``legs`` / ``pose`` JSON, one object per datagram: ``{"t": s, "legs_m": [six]}`` or
``{"t": s, "pose": [x, y, z, roll, pitch, yaw]}`` (m, rad). ``legs-bin`` / ``pose-bin``, 80 bytes
little-endian::

      0 char[4] magic "CUEO"   4 uint16 version (= 1)   6 uint16 kind (1 legs, 2 pose)
      8 uint32 command sequence    12 uint32 sequence of the last native input incorporated
     16 uint32 flags (1 limited, 2 engaged, 4 telemetry lost, 8 stopping)   20 uint32 reserved
     24 double t [s] (session time)   32 six doubles (legs [m] or pose [m, rad])

``template:SPEC``: a byte template in the style of common motion software, e.g.
``template:<255><255>{leg1:16}{leg2:16}{leg3:16}{leg4:16}{leg5:16}{leg6:16}<10><13>``: ``<N>``
is a literal byte, ``{axis:BITS}`` an unsigned big-endian integer of 8, 16, 24 or 32 bits (append
``le`` for little-endian, ``{x:16le}``) scaling the axis's range linearly onto ``0 .. 2^BITS - 1``
(clamped). Axes ``leg1``..``leg6`` range over ``[leg_min, leg_max]``; ``x, y, z, roll, pitch,
yaw`` over what the safety limiter's commands can reach on each (:func:`template_ranges`: the range
over the whole leg box, widened by 5 % and rounded out to mm and mrad; ``cueing serve`` prints the
ranges of its template at the start and writes them in session.json; the single-axis excursion
limits, used before, clamped reachable poses, and the platform decoded legs up to 4.5 mm out of the
stroke). A template's
datagram is at most 65507 bytes (:data:`MAX_UDP_PAYLOAD`); what its rounding can move a leg by is
``Encoder.leg_quantum_m``.
"""

from __future__ import annotations

import json
import math
import re
import struct
from dataclasses import dataclass
from urllib.parse import parse_qs, urlsplit

from cueing.errors import InputError
# A component beyond these (50 g, 50 rad/s) is garbage, not motion: the packet is dropped ("range").
from cueing.motion import MAX_ANGULAR_VELOCITY, MAX_SPECIFIC_FORCE, STANDARD_GRAVITY
from cueing.washout.limiter import pose_reach

FOOT = 0.3048

#: Drop reasons, in the order the statistics print them.
DROP_REASONS = ("source", "size", "format", "version", "nonfinite", "range", "stale", "future", "duplicate")


class PacketError(Exception):
    """A datagram that is not a usable sample; ``reason`` is one of :data:`DROP_REASONS`."""

    def __init__(self, reason: str, detail: str = ""):
        super().__init__(detail or reason)
        self.reason = reason


@dataclass(frozen=True)
class Sample:
    """One decoded telemetry sample: ``t`` [s] simulation time or None (use the arrival time),
    ``force`` (fx, fy, fz) [m/s^2] and ``rates`` (p, q, r) [rad/s] in head axes, ``seq`` the
    sender's sequence number or None."""

    t: float | None
    force: tuple
    rates: tuple
    seq: int | None = None


def _checked(t, force, rates, seq=None) -> Sample:
    values = (*force, *rates) if t is None else (t, *force, *rates)
    if not all(math.isfinite(v) for v in values):
        raise PacketError("nonfinite")
    if any(abs(v) > MAX_SPECIFIC_FORCE for v in force) or any(abs(v) > MAX_ANGULAR_VELOCITY for v in rates):
        raise PacketError("range")
    return Sample(t, tuple(force), tuple(rates), seq)


def body_rates(phi: float, theta: float, phidot: float, thetadot: float, psidot: float) -> tuple:
    """Body rates (p, q, r) [rad/s] from ZYX Euler angles and their rates (the map of
    :func:`cueing.felt_motion.felt_motion`)."""
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    return (phidot - psidot * st, thetadot * cf + psidot * sf * ct, -thetadot * sf + psidot * cf * ct)


# ------------------------------------------------------------------ FlightGear native-fdm v24

FG_NET_FDM_VERSION = 24
FG_NET_FDM_SIZE = 408
_FG_HEAD = struct.Struct(">I")
_FG_ATTITUDE = struct.Struct(">3f")   # phi, theta, psi at 36
_FG_RATES = struct.Struct(">3f")      # phidot, thetadot, psidot at 56
_FG_ACCEL = struct.Struct(">3f")      # A_X_pilot, A_Y_pilot, A_Z_pilot at 100
_FG_FULL = struct.Struct(">II3d22f")  # the first 120 bytes, for encoding test packets


def decode_fg_native(data: bytes) -> Sample:
    """A FlightGear native-fdm v24 packet -> Sample (no time: the arrival time is used)."""
    if len(data) < 4:
        raise PacketError("size", f"{len(data)} bytes")
    if _FG_HEAD.unpack_from(data)[0] != FG_NET_FDM_VERSION:
        raise PacketError("version")
    if len(data) != FG_NET_FDM_SIZE:
        raise PacketError("size", f"{len(data)} bytes")
    phi, theta, _ = _FG_ATTITUDE.unpack_from(data, 36)
    phidot, thetadot, psidot = _FG_RATES.unpack_from(data, 56)
    ax, ay, az = _FG_ACCEL.unpack_from(data, 100)
    values = (phi, theta, phidot, thetadot, psidot, ax, ay, az)
    if not all(math.isfinite(v) for v in values):
        raise PacketError("nonfinite")
    if abs(theta) > 0.5 * math.pi + 1e-3:
        raise PacketError("range")
    return _checked(None, (ax * FOOT, ay * FOOT, az * FOOT), body_rates(phi, theta, phidot, thetadot, psidot))


def encode_fg_native(phi=0.0, theta=0.0, psi=0.0, phidot=0.0, thetadot=0.0, psidot=0.0,
                     a_pilot_ft_s2=(0.0, 0.0, -32.174), version=FG_NET_FDM_VERSION) -> bytes:
    """A native-fdm packet with the fields the decoder reads (the rest zero): for tests and tools."""
    floats = [0.0] * 22
    floats[1:4] = (phi, theta, psi)
    floats[6:9] = (phidot, thetadot, psidot)
    floats[17:20] = a_pilot_ft_s2
    head = _FG_FULL.pack(version, 0, 0.0, 0.0, 0.0, *floats)
    return head + bytes(FG_NET_FDM_SIZE - len(head))


# ------------------------------------------------------------------ X-Plane

#: DATA rows and the field positions read from them.
XPLANE_ROW_G = 4            # fields 4, 5, 6: g normal, axial, side
XPLANE_ROW_RATES = 16
#: X-Plane version -> (fields of P, Q, R in row 16, scale to rad/s).
XPLANE_RATE_FIELDS = {10: ((1, 0, 2), 1.0), 11: ((1, 0, 2), 1.0), 12: ((0, 1, 2), math.pi / 180.0)}
#: RREF subscriptions: (index, dataref, scale to SI).
XPLANE_RREF = (
    (0, "sim/flightmodel/forces/g_nrml", 1.0),
    (1, "sim/flightmodel/forces/g_axil", 1.0),
    (2, "sim/flightmodel/forces/g_side", 1.0),
    (3, "sim/flightmodel/position/P", math.pi / 180.0),
    (4, "sim/flightmodel/position/Q", math.pi / 180.0),
    (5, "sim/flightmodel/position/R", math.pi / 180.0),
)
_XP_ROW = struct.Struct("<i8f")
_XP_RREF = struct.Struct("<if")


def _xplane_force(g_normal, g_axial, g_side):
    return (-STANDARD_GRAVITY * g_axial, STANDARD_GRAVITY * g_side, -STANDARD_GRAVITY * g_normal)


class XPlaneDecoder:
    """X-Plane ``DATA`` or ``RREF`` datagrams -> Sample. Stateful: values from earlier packets are
    kept, and a sample comes out once every needed value has been seen (RREF answers and DATA rows
    may be split over several datagrams). A packet that is dropped (``nonfinite``, ``range``) keeps
    none of its values: the decoder's values stay those of the packets before it.

    Parameters
    ----------
    version : int
        X-Plane's major version, 10, 11 or 12 (default): where ``DATA`` row 16 has the body rates
        and in what unit (see the module docstring). RREF answers read the same in every version.
    """

    def __init__(self, version: int = 12):
        if isinstance(version, bool) or version not in XPLANE_RATE_FIELDS:
            raise InputError(f"version: expected an X-Plane version out of "
                             f"{', '.join(map(str, XPLANE_RATE_FIELDS))}, got {version!r}")
        self.version = int(version)
        self._rate_fields, self._rate_scale = XPLANE_RATE_FIELDS[self.version]
        self.values = [None] * 6  # g_normal, g_axial, g_side, p, q, r

    def __call__(self, data: bytes) -> Sample:
        head = bytes(data[:4])
        if head == b"DATA":
            body = len(data) - 5
            if body <= 0 or body % _XP_ROW.size:
                raise PacketError("size", f"{len(data)} bytes")
            update = {}
            for k in range(body // _XP_ROW.size):
                index, *f = _XP_ROW.unpack_from(data, 5 + k * _XP_ROW.size)
                if index == XPLANE_ROW_G:
                    update.update({0: f[4], 1: f[5], 2: f[6]})
                elif index == XPLANE_ROW_RATES:
                    ip, iq, ir = self._rate_fields
                    scale = self._rate_scale
                    update.update({3: f[ip] * scale, 4: f[iq] * scale, 5: f[ir] * scale})
        elif head == b"RREF":
            body = len(data) - 5
            if body <= 0 or body % _XP_RREF.size:
                raise PacketError("size", f"{len(data)} bytes")
            scale = {i: s for i, _, s in XPLANE_RREF}
            update = {}
            for k in range(body // _XP_RREF.size):
                index, value = _XP_RREF.unpack_from(data, 5 + k * _XP_RREF.size)
                if index in scale:
                    update[index] = value * scale[index]
        else:
            raise PacketError("format")
        if not update:
            raise PacketError("format", "no known row or index")
        if not all(math.isfinite(v) for v in update.values()):
            raise PacketError("nonfinite")
        values = list(self.values)
        for i, v in update.items():
            values[i] = v
        # Checked before it is kept: a refused value stored would refuse every later sample, and
        # one not yet seen is checked as 0 so that an incomplete packet is checked too.
        gn, ga, gs, p, q, r = (0.0 if v is None else v for v in values)
        sample = _checked(None, _xplane_force(gn, ga, gs), (p, q, r))
        self.values = values
        if any(v is None for v in values):
            raise PacketError("format", "incomplete (waiting for the other values)")
        return sample


def xplane_rref_requests(rate_hz: int) -> list[bytes]:
    """The ``RREF`` subscription datagrams (send to X-Plane's port 49000); ``rate_hz`` 0 unsubscribes."""
    out = []
    for index, dataref, _ in XPLANE_RREF:
        out.append(b"RREF\x00" + struct.pack("<ii400s", int(rate_hz), index, dataref.encode()))
    return out


def encode_xplane_data(g_normal=1.0, g_axial=0.0, g_side=0.0, p=0.0, q=0.0, r=0.0, version: int = 12) -> bytes:
    """A ``DATA`` datagram with rows 4 and 16 as X-Plane ``version`` lays them out (for tests and
    tools); rates [rad/s]."""
    fields, scale = XPLANE_RATE_FIELDS[version]
    rates = [0.0] * 8
    for field_index, value in zip(fields, (p, q, r)):
        rates[field_index] = value / scale
    row4 = _XP_ROW.pack(XPLANE_ROW_G, 0.0, 0.0, 0.0, 0.0, g_normal, g_axial, g_side, 0.0)
    row16 = _XP_ROW.pack(XPLANE_ROW_RATES, *rates)
    return b"DATA*" + row4 + row16


# ------------------------------------------------------------------ native

NATIVE_MAGIC = b"CUEI"
NATIVE_VERSION = 1
NATIVE = struct.Struct("<4sHHIId3d3d")
assert NATIVE.size == 72


def decode_native(data: bytes) -> Sample:
    """The toolkit's own 72-byte datagram -> Sample (with its time and sequence number)."""
    if len(data) != NATIVE.size:
        if len(data) >= 6 and bytes(data[:4]) == NATIVE_MAGIC and \
                struct.unpack_from("<H", data, 4)[0] != NATIVE_VERSION:
            raise PacketError("version")
        raise PacketError("size", f"{len(data)} bytes")
    magic, version, flags, seq, _, t, fx, fy, fz, p, q, r = NATIVE.unpack(data)
    if magic != NATIVE_MAGIC:
        raise PacketError("format", "bad magic")
    if version != NATIVE_VERSION:
        raise PacketError("version")
    if flags:
        raise PacketError("format", "unknown flags")
    return _checked(t, (fx, fy, fz), (p, q, r), seq)


def encode_native(t: float, force, rates, seq: int = 0) -> bytes:
    """The toolkit's own input datagram (see the module docstring)."""
    return NATIVE.pack(NATIVE_MAGIC, NATIVE_VERSION, 0, seq & 0xFFFFFFFF, 0, t, *force, *rates)


def _xplane_decoder(query: dict) -> XPlaneDecoder:
    version = query.get("version", "12")
    return XPlaneDecoder(int(version) if version.strip().isdigit() else version)


#: Input scheme -> decoder factory, given the endpoint's query (``xplane://...?version=N``).
DECODERS = {"fg-native": lambda query: decode_fg_native, "xplane": _xplane_decoder,
            "native": lambda query: decode_native}


# ------------------------------------------------------------------ output

OUTPUT_MAGIC = b"CUEO"
OUTPUT = struct.Struct("<4sHHIIII d6d")
assert OUTPUT.size == 80
FLAG_LIMITED, FLAG_ENGAGED, FLAG_LOST, FLAG_STOPPING = 1, 2, 4, 8
POSE_AXES = ("x", "y", "z", "roll", "pitch", "yaw")
LEG_AXES = tuple(f"leg{k}" for k in range(1, 7))
#: Largest UDP payload over IPv4 [bytes]: 65535 less the IPv4 (20) and UDP (8) headers.
MAX_UDP_PAYLOAD = 65507


def decode_output(data: bytes) -> dict:
    """A binary command datagram -> dict (t, kind, seq, input_seq, flags, values)."""
    magic, version, kind, seq, input_seq, flags, _, t, *values = OUTPUT.unpack(data)
    if magic != OUTPUT_MAGIC or version != 1:
        raise PacketError("format")
    return {"t": t, "kind": "legs" if kind == 1 else "pose", "seq": seq, "input_seq": input_seq,
            "flags": flags, "values": values}


class Encoder:
    """Encodes one command (session time, pose, legs, flags) as the datagram of a ``--format``.

    Parameters
    ----------
    spec : str
        ``legs``, ``pose`` (JSON), ``legs-bin``, ``pose-bin`` or ``template:...``.
    platform : StewartPlatform
        For the template's axis ranges.

    Attributes
    ----------
    ranges : dict
        A template's fields: axis -> (low, high) [m or rad] it scales onto its integers
        (:func:`template_ranges`); empty for the other formats.
    leg_quantum_m : float
        Read-only. A bound [m] on how far the encoding's rounding can move any leg of what a
        platform decodes from the leg length the command was made for: the headroom the server's
        safety limiter leaves for it. 0.0 for ``legs``, ``pose``, ``legs-bin`` and ``pose-bin``
        (doubles, and JSON's ``repr`` floats, read back bit for bit). For a template, the larger
        of the bound of its leg fields and the bound of its pose fields:

        - leg field of ``b`` bits: half its step, ``(leg_max - leg_min) / (2^b - 1) / 2``;
        - pose fields: a leg is ``L = |R(roll, pitch, yaw) p + c + (x, y, z)|`` with ``p`` a
          platform joint, so ``|dL/dx| <= 1`` for each translation and ``|dL/dtheta| <= max |p|``
          (the largest platform-joint distance from the platform frame's origin, [m/rad]) for each
          rotation (a rotation about a unit axis); by the mean value theorem the leg error is at
          most the sum over the pose fields present of half the field's step times that factor
          (an axis in two fields counts once, with its coarser field).

        It bounds rounding only: a pose beyond a template axis's range would be clamped to it, by
        more than this; the ranges cover every pose the limiter commands (:func:`pose_reach`).

    Raises
    ------
    InputError
        ``format``: an unknown format, a malformed template, a template axis of infinite range,
        or a template datagram longer than :data:`MAX_UDP_PAYLOAD`.
    """

    def __init__(self, spec: str, platform):
        self.spec = spec
        self._leg_quantum_m = 0.0
        if spec in ("legs", "pose", "legs-bin", "pose-bin"):
            self.kind = spec.split("-")[0]
            self._template = None
            self.ranges = {}
        elif spec.startswith("template:"):
            self.kind = "template"
            self._template = _parse_template(spec[len("template:"):], platform)
            self._leg_quantum_m = _template_leg_quantum(self._template, platform)
            axes = POSE_AXES + LEG_AXES
            self.ranges = {axes[item[0]]: (item[1], item[2]) for item in self._template if type(item) is not bytes}
        else:
            raise InputError(f"format: expected 'legs', 'pose', 'legs-bin', 'pose-bin' or 'template:...', got {spec!r}")
        self.binary = spec.endswith("-bin")

    @property
    def leg_quantum_m(self) -> float:
        return self._leg_quantum_m

    def __call__(self, t: float, pose, legs, seq: int = 0, input_seq: int = 0, flags: int = 0) -> bytes:
        if self._template is not None:
            return _render_template(self._template, pose, legs)
        values = legs if self.kind == "legs" else pose
        if self.binary:
            return OUTPUT.pack(OUTPUT_MAGIC, 1, 1 if self.kind == "legs" else 2, seq & 0xFFFFFFFF,
                               input_seq & 0xFFFFFFFF, flags, 0, t, *values)
        key = "legs_m" if self.kind == "legs" else "pose"
        return json.dumps({"t": round(t, 6), key: [float(v) for v in values]}).encode()


_TOKEN = re.compile(r"<(\d+)>|\{(\w+):(\d+)(le)?\}")


def template_ranges(platform) -> dict:
    """Axis -> (low, high) [m or rad] a template field of that axis scales onto ``0 .. 2^BITS - 1``:
    legs over their stroke; pose axes over :func:`~cueing.washout.limiter.pose_reach`, rounded
    out to whole millimetres and milliradians (numbers a receiver can be configured with; ``cueing
    serve`` prints them and writes them in its session.json)."""
    low, high = pose_reach(platform)
    ranges = {a: (math.floor(1e3 * low[k]) / 1e3, math.ceil(1e3 * high[k]) / 1e3) for k, a in enumerate(POSE_AXES)}
    ranges.update({a: (float(platform.leg_min), float(platform.leg_max)) for a in LEG_AXES})
    return ranges


def _parse_template(text: str, platform) -> list:
    ranges = template_ranges(platform)
    items, pos = [], 0
    for m in _TOKEN.finditer(text):
        if m.start() != pos:
            raise InputError(f"format: template: expected <BYTE> or {{axis:BITS}} at character {pos}, got "
                             f"{text[pos:m.start()]!r}")
        pos = m.end()
        if m.group(1) is not None:
            b = int(m.group(1))
            if b > 255:
                raise InputError(f"format: template: expected a byte 0-255, got <{b}>")
            items.append(bytes([b]))
        else:
            axis, bits, little = m.group(2), int(m.group(3)), bool(m.group(4))
            if axis not in ranges:
                raise InputError(f"format: template: expected an axis out of {', '.join(ranges)}, got {axis!r}")
            if bits not in (8, 16, 24, 32):
                raise InputError(f"format: template: expected 8, 16, 24 or 32 bits, got {bits}")
            lo, hi = ranges[axis]
            if not (math.isfinite(lo) and math.isfinite(hi)):  # no leg limits the platform on this axis
                raise InputError(f"format: template: expected an axis of finite range, got {axis!r} over "
                                 f"[{lo:g}, {hi:g}] on this platform")
            items.append((POSE_AXES.index(axis) if axis in POSE_AXES else 6 + LEG_AXES.index(axis),
                          lo, hi, bits, "little" if little else "big"))
    if pos != len(text) or not items:
        raise InputError(f"format: template: expected <BYTE> and {{axis:BITS}} items, got {text!r}")
    size = sum(len(item) if type(item) is bytes else item[3] // 8 for item in items)
    if size > MAX_UDP_PAYLOAD:  # every send would fail, counted only as a send error
        raise InputError(f"format: template: expected a datagram of at most {MAX_UDP_PAYLOAD} bytes (the largest "
                         f"UDP payload over IPv4), got {size} bytes")
    return items


def _template_leg_quantum(items, platform) -> float:
    """``Encoder.leg_quantum_m`` of a parsed template [m] (see :class:`Encoder`)."""
    half = {}  # field index -> half its coarsest step [m or rad]
    for item in items:
        if type(item) is not bytes:
            k, lo, hi, bits, _ = item
            half[k] = max(half.get(k, 0.0), (hi - lo) / ((1 << bits) - 1) / 2)
    radius = float(max(math.hypot(*p) for p in platform.platform_joints))  # max |p| [m]: |dL/dtheta| <= |p|
    legs = max((h for k, h in half.items() if k >= 6), default=0.0)
    pose = sum(h * (1.0 if k < 3 else radius) for k, h in half.items() if k < 6)
    return max(legs, pose)


def _render_template(items, pose, legs) -> bytes:
    out = bytearray()
    for item in items:
        if type(item) is bytes:
            out += item
            continue
        k, lo, hi, bits, order = item
        v = pose[k] if k < 6 else legs[k - 6]
        top = (1 << bits) - 1
        x = (v - lo) / (hi - lo) * top
        n = 0 if not x > 0 else (top if x >= top else int(round(x)))
        out += n.to_bytes(bits // 8, order)
    return bytes(out)


# ------------------------------------------------------------------ URLs

@dataclass(frozen=True)
class Endpoint:
    scheme: str
    host: str
    port: int
    query: dict


#: Schemes whose URL may carry a query (``xplane://...?version=N``); on any other, one would be ignored.
QUERY_SCHEMES = ("xplane",)


def parse_url(url: str, schemes, name: str, default_host: str = "127.0.0.1") -> Endpoint:
    """``scheme://host:port[?k=v]``; the host defaults to 127.0.0.1 (``scheme://:port``).

    A query only for :data:`QUERY_SCHEMES`; nothing else (a path, a fragment, a user): none would
    be read, so a destination written ``udp://HOST:PORT/path`` would be sent to without its path.
    """
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError as exc:
        raise InputError(f"{name}: expected SCHEME://HOST:PORT, got {url!r} ({exc})") from None
    if parts.scheme not in schemes:
        raise InputError(f"{name}: expected a URL scheme out of {', '.join(schemes)}, got {url!r}")
    if port is None:
        raise InputError(f"{name}: expected SCHEME://HOST:PORT with a port, got {url!r}")
    takes_query = parts.scheme in QUERY_SCHEMES
    extra = [what for what, there in (("a user", "@" in parts.netloc), ("a path", parts.path not in ("", "/")),
                                      ("a query", parts.query and not takes_query), ("a fragment", "#" in url))
             if there]
    if extra:
        raise InputError(f"{name}: expected {parts.scheme}://HOST:PORT{'[?KEY=VALUE]' if takes_query else ''} and "
                         f"nothing more, got {url!r}, with {' and '.join(extra)} that would be ignored")
    query = {k: v[-1] for k, v in parse_qs(parts.query).items()}
    return Endpoint(parts.scheme, parts.hostname or default_host, port, query)
