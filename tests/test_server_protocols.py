"""Datagram layouts of cueing.server: decoders against real JSBSim packets, drops, encoders."""

from __future__ import annotations

import json
import math
import re
import socket
import struct
import sys
from pathlib import Path

import numpy as np
import pytest

from cueing.errors import InputError
from cueing.server import protocols as P
from cueing.washout.limiter import pose_reach
from platforms import PoseTrajectory, load_platform

sys.path.insert(0, str(Path(__file__).parent / "data"))
from jsbsim_fg_client import FOOT, FlightGearClient  # noqa: E402


@pytest.fixture(scope="module")
def jsbsim_packets():
    """(packet, JSBSim properties of the frame that sent it) pairs captured over loopback."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(2.0)
    client = FlightGearClient(rx.getsockname()[1])
    pairs = []
    try:
        for k in range(200):
            props = client.step(0.3 if 20 <= k < 120 else -0.3)
            data, addr = rx.recvfrom(4096)
            assert addr[0] == "127.0.0.1"
            pairs.append((data, props))
    finally:
        client.close()
        rx.close()
    return pairs


def test_fg_native_layout_on_real_jsbsim_packets(jsbsim_packets):
    for data, props in jsbsim_packets:
        assert len(data) == P.FG_NET_FDM_SIZE == 408
        assert struct.unpack(">I", data[:4])[0] == 24
        phi, theta, psi = struct.unpack_from(">3f", data, 36)
        rates = struct.unpack_from(">3f", data, 56)
        acc = struct.unpack_from(">3f", data, 100)
        expected = [props[f"attitude/{a}-rad"] for a in ("phi", "theta", "psi")]
        np.testing.assert_allclose([phi, theta, psi], expected, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(rates, [props[f"velocities/{a}dot-rad_sec"] for a in ("phi", "theta", "psi")],
                                   rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(acc, [props[f"accelerations/a-pilot-{a}-ft_sec2"] for a in "xyz"], rtol=1e-6, atol=1e-6)
    # the doublet really moved the aircraft: the check above is not on zeros
    assert max(abs(p["velocities/r-rad_sec"]) for _, p in jsbsim_packets) > 0.05


def test_fg_native_decoder_gives_body_rates_and_specific_force(jsbsim_packets):
    for data, props in jsbsim_packets:
        s = P.decode_fg_native(data)
        assert s.t is None
        np.testing.assert_allclose(s.rates, [props[f"velocities/{a}-rad_sec"] for a in "pqr"], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(s.force, [FOOT * props[f"accelerations/a-pilot-{a}-ft_sec2"] for a in "xyz"],
                                   rtol=1e-6, atol=1e-6)
    # level-ish flight: specific force upward, about -g
    fz = [P.decode_fg_native(d).force[2] for d, _ in jsbsim_packets[:10]]
    assert all(-10.5 < f < -9.0 for f in fz)


def test_body_rates_inverts_euler_rates():
    from cueing.felt_motion import euler_rates
    rng = np.random.default_rng(1)
    for _ in range(20):
        ang = rng.uniform(-1.0, 1.0, 3)
        w = rng.uniform(-1.0, 1.0, 3)
        ed = euler_rates(ang[None], w[None])[0]
        np.testing.assert_allclose(P.body_rates(ang[0], ang[1], *ed), w, atol=1e-12)


@pytest.mark.parametrize("data, reason", [
    (b"", "size"),
    (b"\x00\x00", "size"),
    (P.encode_fg_native()[:407], "size"),
    (P.encode_fg_native() + b"\x00", "size"),
    (P.encode_fg_native(version=23), "version"),
    (P.encode_fg_native(phidot=math.nan), "nonfinite"),
    (P.encode_fg_native(a_pilot_ft_s2=(math.inf, 0.0, -32.0)), "nonfinite"),
    (P.encode_fg_native(a_pilot_ft_s2=(1e6, 0.0, -32.0)), "range"),
])
def test_fg_native_drops(data, reason):
    with pytest.raises(P.PacketError) as exc:
        P.decode_fg_native(data)
    assert exc.value.reason == reason


def test_native_round_trip_and_drops():
    data = P.encode_native(1.25, (0.5, -0.25, -9.8), (0.01, -0.02, 0.03), seq=7)
    assert len(data) == 72
    s = P.decode_native(data)
    assert (s.t, s.force, s.rates, s.seq) == (1.25, (0.5, -0.25, -9.8), (0.01, -0.02, 0.03), 7)
    bad = [(data[:-1], "size"), (data + b"x", "size"), (b"XXXX" + data[4:], "format"),
           (data[:4] + struct.pack("<H", 2) + data[6:], "version"),
           (P.encode_native(math.nan, (0, 0, -9.8), (0, 0, 0)), "nonfinite"),
           (P.encode_native(0.0, (0, 0, -9.8), (0, 1e9, 0)), "range")]
    for packet, reason in bad:
        with pytest.raises(P.PacketError) as exc:
            P.decode_native(packet)
        assert exc.value.reason == reason, packet


def test_xplane_data_and_rref():
    dec = P.XPlaneDecoder()
    s = dec(P.encode_xplane_data(g_normal=1.2, g_axial=-0.1, g_side=0.05, p=0.1, q=-0.2, r=0.3))
    np.testing.assert_allclose(s.force, [0.1 * P.STANDARD_GRAVITY, 0.05 * P.STANDARD_GRAVITY, -1.2 * P.STANDARD_GRAVITY],
                               rtol=1e-6)
    np.testing.assert_allclose(s.rates, [0.1, -0.2, 0.3], rtol=1e-6)
    rref = P.XPlaneDecoder()
    values = {0: 1.0, 1: 0.0, 2: 0.0, 3: 10.0, 4: 0.0, 5: -5.0}
    first = b"RREF," + b"".join(struct.pack("<if", i, values[i]) for i in (0, 1, 2))
    with pytest.raises(P.PacketError):  # rates not seen yet
        rref(first)
    s = rref(b"RREF," + b"".join(struct.pack("<if", i, values[i]) for i in (3, 4, 5)))
    np.testing.assert_allclose(s.rates, [math.radians(10), 0, math.radians(-5)], rtol=1e-6)
    assert s.force[2] == pytest.approx(-P.STANDARD_GRAVITY)
    for bad in (b"DATA*" + b"\x00" * 35, b"JUNK" + b"\x00" * 41, b"RREF,"):
        with pytest.raises(P.PacketError):
            P.XPlaneDecoder()(bad)
    requests = P.xplane_rref_requests(50)
    assert len(requests) == 6 and all(len(r) == 413 and r.startswith(b"RREF\x00") for r in requests)
    assert struct.unpack_from("<ii", requests[3], 5) == (50, 3)


def test_xplane_data_rates_by_version():
    """Row 16: Q, P, R [rad/s] in fields 0-2 up to X-Plane 11; P, Q, R [deg/s] in X-Plane 12 (as
    ArduPilot's X-Plane 12 branch reads it). Packed by hand, not by the encoder under test."""
    g_row = struct.pack("<i8f", 4, 0, 0, 0, 0, 1.0, 0.0, 0.0, 0)
    xp11 = b"DATA*" + g_row + struct.pack("<i8f", 16, -0.2, 0.1, 0.3, 0, 0, 0, 0, 0)   # Q, P, R rad/s
    xp12 = b"DATA*" + g_row + struct.pack("<i8f", 16, 5.0, -10.0, 15.0, 0, 0, 0, 0, 0)  # P, Q, R deg/s
    np.testing.assert_allclose(P.XPlaneDecoder(11)(xp11).rates, [0.1, -0.2, 0.3], rtol=1e-6)
    np.testing.assert_allclose(P.XPlaneDecoder(10)(xp11).rates, [0.1, -0.2, 0.3], rtol=1e-6)
    np.testing.assert_allclose(P.XPlaneDecoder()(xp12).rates, np.radians([5.0, -10.0, 15.0]), rtol=1e-6)
    for version in (11, 12):
        decoded = P.XPlaneDecoder(version)(P.encode_xplane_data(p=0.1, q=-0.2, r=0.3, version=version))
        np.testing.assert_allclose(decoded.rates, [0.1, -0.2, 0.3], rtol=1e-6)
    for bad in (9, 13, "twelve", True, None):
        with pytest.raises(InputError, match="version"):
            P.XPlaneDecoder(bad)


def test_encoders():
    platform = load_platform("hexapod-1.2m")
    pose = np.array([0.01, -0.02, 0.03, 0.01, 0.02, -0.03])
    legs = platform.leg_lengths(pose)
    assert json.loads(P.Encoder("legs", platform)(1.5, pose, legs)) == {"t": 1.5, "legs_m": legs.tolist()}
    assert json.loads(P.Encoder("pose", platform)(1.5, pose, legs)) == {"t": 1.5, "pose": pose.tolist()}
    out = P.decode_output(P.Encoder("legs-bin", platform)(2.0, pose, legs, seq=3, input_seq=9, flags=P.FLAG_ENGAGED))
    assert out["kind"] == "legs" and out["seq"] == 3 and out["input_seq"] == 9 and out["flags"] == P.FLAG_ENGAGED
    np.testing.assert_array_equal(out["values"], legs)
    spec = "template:<255><255>" + "".join(f"{{leg{k}:16}}" for k in range(1, 7)) + "<10><13>"
    data = P.Encoder(spec, platform)(0.0, pose, legs)
    assert len(data) == 16 and data[:2] == b"\xff\xff" and data[-2:] == b"\n\r"
    raw = struct.unpack(">6H", data[2:14])
    back = platform.leg_min + np.array(raw) / 65535 * platform.stroke
    np.testing.assert_allclose(back, legs, atol=platform.stroke / 65535)
    neutral = P.Encoder("template:{x:8}{yaw:32le}", platform)(0.0, np.zeros(6), platform.neutral_legs)
    assert len(neutral) == 5
    far = P.Encoder("template:{z:16}", platform)(0.0, np.array([0, 0, 9.0, 0, 0, 0]), legs)
    assert far == b"\xff\xff"  # clamped
    for bad in ("template:<256>", "template:{leg7:16}", "template:{x:12}", "template:abc", "json"):
        with pytest.raises(InputError):
            P.Encoder(bad, platform)


def test_urls():
    ep = P.parse_url("fg-native://:5502", ("fg-native",), "input")
    assert (ep.host, ep.port) == ("127.0.0.1", 5502)
    for bad in ("udp://127.0.0.1", "tcp://127.0.0.1:5", "fg-native://127.0.0.1:99999"):
        with pytest.raises(InputError):
            P.parse_url(bad, ("udp", "fg-native"), "input")


def _rref(pairs) -> bytes:
    """An RREF answer as X-Plane sends it: b"RREF," then (int32 index, float32 value) pairs."""
    return b"RREF," + b"".join(struct.pack("<if", i, v) for i, v in pairs)


def test_xplane_a_rejected_packet_leaves_the_decoders_values_as_they_were():
    # A packet with g_nrml = 80 g was stored before it was refused: every later packet of rates
    # alone (valid) was then dropped as "range" for ever.
    dec = P.XPlaneDecoder()
    level = dec(_rref([(0, 1.0), (1, 0.0), (2, 0.0), (3, 0.0), (4, 0.0), (5, 0.0)]))
    before = list(dec.values)
    with pytest.raises(P.PacketError) as exc:
        dec(_rref([(0, 80.0)]))
    assert exc.value.reason == "range"
    assert dec.values == before
    for k in range(3):
        s = dec(_rref([(3, 1.0 + k), (4, 2.0), (5, 3.0)]))
        assert s.force == level.force  # still the g of the packet before the glitch
        np.testing.assert_allclose(s.rates, np.radians([1.0 + k, 2.0, 3.0]), rtol=1e-6)
    # DATA rows: a glitch in row 4, then row 16 alone (packed by hand) still gives samples.
    data = P.XPlaneDecoder()
    data(P.encode_xplane_data(g_normal=1.0))
    with pytest.raises(P.PacketError) as exc:
        data(P.encode_xplane_data(g_normal=80.0, p=0.1))
    assert exc.value.reason == "range"
    s = data(b"DATA*" + struct.pack("<i8f", 16, 5.0, -10.0, 15.0, 0, 0, 0, 0, 0))
    np.testing.assert_allclose(s.rates, np.radians([5.0, -10.0, 15.0]), rtol=1e-6)
    assert s.force[2] == pytest.approx(-P.STANDARD_GRAVITY)


def test_xplane_an_out_of_range_value_is_refused_before_the_others_arrive():
    # Stored while incomplete, it would refuse every sample once the rest came.
    dec = P.XPlaneDecoder()
    with pytest.raises(P.PacketError) as exc:
        dec(_rref([(0, 80.0), (1, 0.0), (2, 0.0)]))
    assert exc.value.reason == "range"
    assert dec.values == [None] * 6
    with pytest.raises(P.PacketError) as exc:  # an incomplete packet of valid values is kept
        dec(_rref([(0, 1.0), (1, 0.0), (2, 0.0)]))
    assert exc.value.reason == "format"
    s = dec(_rref([(3, 0.0), (4, 0.0), (5, 1.0)]))
    assert s.force[2] == pytest.approx(-P.STANDARD_GRAVITY) and s.rates[2] == pytest.approx(math.radians(1.0))


def test_a_template_longer_than_a_udp_datagram_is_refused():
    # 68000 bytes were accepted; every send then failed, counted only as a send error.
    platform = load_platform("hexapod-1.2m")
    fits = "template:" + "{leg1:32}" * 16376 + "<0><1><2>"  # 65504 + 3 = 65507 bytes
    assert len(P.Encoder(fits, platform)(0.0, np.zeros(6), platform.neutral_legs)) == 65507
    for spec in (fits + "<3>", "template:" + "{leg1:32}" * 17000):
        with pytest.raises(InputError, match=r"^format: .*at most 65507 bytes.*got 6[58]\d{3} bytes"):
            P.Encoder(spec, platform)


_FIELD = re.compile(r"<(\d+)>|\{(\w+):(\d+)(le)?\}")


def _template_ranges(platform) -> dict:
    """Axis -> the (low, high) a template field scales onto 0 .. 2^BITS - 1 (the module docstring's:
    the reach, rounded out to mm and mrad)."""
    low, high = pose_reach(platform)
    ranges = {a: (math.floor(1e3 * low[k]) / 1e3, math.ceil(1e3 * high[k]) / 1e3) for k, a in enumerate(P.POSE_AXES)}
    ranges.update({a: (platform.leg_min, platform.leg_max) for a in P.LEG_AXES})
    assert ranges == P.template_ranges(platform)
    return ranges


def _decode_template(spec: str, data: bytes, ranges: dict):
    """What a platform reads from a template datagram (the inverse of the encoder's rendering):
    its pose and its legs, None where the template has no field."""
    values, pos = {}, 0
    for m in _FIELD.finditer(spec[len("template:"):]):
        if m.group(1) is not None:
            assert data[pos] == int(m.group(1))
            pos += 1
            continue
        axis, bits = m.group(2), int(m.group(3))
        n = int.from_bytes(data[pos:pos + bits // 8], "little" if m.group(4) else "big")
        pos += bits // 8
        lo, hi = ranges[axis]
        values[axis] = lo + n / (2**bits - 1) * (hi - lo)
    assert pos == len(data)
    return [values.get(a) for a in P.POSE_AXES], [values.get(a) for a in P.LEG_AXES]


@pytest.mark.parametrize("name", ["hexapod-1.2m", "hexapod-24in"])
def test_a_pose_template_covers_every_pose_the_limiter_commands(name):
    # Scaled onto the single-axis excursion limits, a pose template clamped reachable poses: a
    # smooth command inside the envelope decoded to legs 4.5 mm out of the stroke, and a surge
    # oscillation across the clamp to 26 m/s^2. Its ranges are the limiter box's reach now.
    from cueing.washout.limiter import SafetyLimiter

    platform = load_platform(name)
    limiter = SafetyLimiter(platform, 0.01)
    low, high = pose_reach(platform)
    rng = np.random.default_rng(3)
    legs = rng.uniform(limiter.length_min, limiter.length_max, (4000, 6))
    corners = np.where(rng.random((4000, 6)) < 0.5, limiter.length_min, limiter.length_max)
    for box in (legs, corners):
        poses = platform.forward_kinematics(box, max_iter=50)
        assert (poses > low).all() and (poses < high).all()
    # The review's command, through a 32-bit pose template and back: what the platform decodes is
    # what was sent, inside the envelope.
    spec = "template:<255>{x:32}{y:32}{z:32}{roll:32}{pitch:32}{yaw:32}"
    enc = P.Encoder(spec, platform)
    assert enc.ranges == {a: r for a, r in _template_ranges(platform).items() if a in P.POSE_AXES}
    t = 0.01 * np.arange(600)
    target = np.array([0.2747, 0.0429, 0.0863, 0.0182, 0.1533, -0.0735])
    sent = limiter.run(target * (0.5 - 0.5 * np.cos(np.pi * np.minimum(t / 4.0, 1.0)))[:, None])
    ranges = _template_ranges(platform)
    decoded = np.array([_decode_template(spec, enc(0.0, q, platform.leg_lengths(q)), ranges)[0] for q in sent])
    np.testing.assert_allclose(decoded, sent, atol=1e-8)
    assert platform.check(PoseTrajectory(t, decoded)).ok


def test_leg_quantum_bounds_the_leg_error_of_a_pose_template():
    # What the server's limiter leaves as headroom: the legs of the decoded pose are within it.
    platform = load_platform("hexapod-1.2m")
    ranges = _template_ranges(platform)
    low, high = (np.array([ranges[a][i] for a in P.POSE_AXES]) for i in (0, 1))
    rng = np.random.default_rng(7)
    poses = rng.uniform(low, high, (4000, 6))
    radius = np.linalg.norm(platform.platform_joints, axis=1).max()
    ranges = _template_ranges(platform)
    for spec, bits in (("template:<255>{x:8}{y:8}{z:8}{roll:8}{pitch:8}{yaw:8}", (8,) * 6),
                       ("template:{x:16}{y:16le}{z:8}{roll:16}{pitch:24}{yaw:8}", (16, 16, 8, 16, 24, 8))):
        enc = P.Encoder(spec, platform)
        half = (high - low) / (2.0 ** np.array(bits) - 1) / 2
        assert enc.leg_quantum_m == pytest.approx(half[:3].sum() + radius * half[3:].sum(), rel=1e-12)
        legs = platform.leg_lengths(poses)
        decoded = np.array([_decode_template(spec, enc(0.0, q, L), ranges)[0] for q, L in zip(poses, legs)])
        assert np.abs(decoded - poses).max(axis=0) == pytest.approx(half, rel=0.05)  # the rounding is undone
        error = np.abs(platform.leg_lengths(decoded) - legs).max()
        assert error <= enc.leg_quantum_m
        assert enc.leg_quantum_m < 20 * error, (enc.leg_quantum_m, error)  # not absurdly loose
    with pytest.raises(AttributeError):  # read-only
        enc.leg_quantum_m = 0.0


def test_leg_quantum_of_a_leg_template_is_half_a_step_and_of_a_float_format_zero():
    platform = load_platform("hexapod-1.2m")
    rng = np.random.default_rng(8)
    ranges = _template_ranges(platform)
    legs = rng.uniform(platform.leg_min, platform.leg_max, (2000, 6))  # every stroke, not only reachable legs
    for bits in (8, 16):
        spec = "template:<255>" + "".join(f"{{leg{k}:{bits}}}" for k in range(1, 7))
        enc = P.Encoder(spec, platform)
        assert enc.leg_quantum_m == platform.stroke / (2**bits - 1) / 2
        decoded = np.array([_decode_template(spec, enc(0.0, np.zeros(6), L), ranges)[1] for L in legs])
        error = np.abs(decoded - legs).max()
        assert enc.leg_quantum_m * 0.9 < error <= enc.leg_quantum_m * (1 + 1e-9)
    # Legs and pose fields together: the larger of the two bounds; an axis twice: its coarser field.
    (low, high) = _template_ranges(platform)["x"]
    half_x8, half_leg8 = (high - low) / 255 / 2, platform.stroke / 255 / 2
    quantum = {spec: P.Encoder("template:" + spec, platform).leg_quantum_m
               for spec in ("{leg1:8}{x:16}", "{leg1:32}{x:8}", "{x:16}{x:8}", "<1><2>")}
    assert quantum == {"{leg1:8}{x:16}": half_leg8, "{leg1:32}{x:8}": pytest.approx(half_x8, rel=1e-12),
                       "{x:16}{x:8}": pytest.approx(half_x8, rel=1e-12), "<1><2>": 0.0}
    # Full floats: JSON writes repr (it reads back bit for bit), binary writes doubles.
    values = rng.uniform(-2, 2, (50, 6))
    for fmt in ("legs", "pose", "legs-bin", "pose-bin"):
        enc = P.Encoder(fmt, platform)
        assert enc.leg_quantum_m == 0.0
        for v in values:
            data = enc(1.0, v, v)
            back = P.decode_output(data)["values"] if fmt.endswith("-bin") else \
                json.loads(data)["legs_m" if fmt == "legs" else "pose"]
            assert list(back) == v.tolist()


@pytest.mark.parametrize("url", ["udp://127.0.0.1:6000/x", "udp://127.0.0.1:6000?a=1", "udp://127.0.0.1:6000#x",
                                 "udp://me@127.0.0.1:6000"])
def test_an_output_url_with_more_than_host_and_port_is_refused(url):
    # The path was silently ignored: the commands went to 127.0.0.1:6000.
    with pytest.raises(InputError, match=r"^output: expected .*got " + re.escape(repr(url))):
        P.parse_url(url, ("udp",), "output")
    assert P.parse_url("udp://127.0.0.1:6000/", ("udp",), "output").port == 6000


def _serve(argv, capsys) -> str:
    """``cueing serve`` in-process with ``argv``: its error message (it must fail at start-up)."""
    from cueing.cli import main

    assert main(["serve", "--input", "native://127.0.0.1:0", "--duration", "0.1", "--quiet", *argv]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def test_serve_errors_about_a_path_name_the_option(tmp_path, capsys):
    a_file, earlier = tmp_path / "afile", tmp_path / "earlier"
    a_file.write_text("not = [toml")
    earlier.mkdir()
    (earlier / "vehicle.csv").write_text("")
    missing = tmp_path / "nonexist.toml"
    cases = [(["--log", str(a_file / "sub")], f"--log: expected a directory the session logs can be written in, got "
                                               f"{str(a_file / 'sub')!r}"),
             (["--log", str(a_file)], f"--log: expected a directory the session logs can be written in, got "
                                      f"{str(a_file)!r}"),
             (["--log", str(earlier)], "--log: expected a directory without an earlier session's logs"),
             (["--params", str(missing)], f"--params: {missing}: no such parameter file"),
             (["--params", str(a_file)], f"--params: {a_file}: not valid TOML"),
             (["--params", str(tmp_path)], f"--params: expected a readable parameter TOML file, got {str(tmp_path)!r}"),
             (["--params", "output"], "--params: output: no such parameter file"),  # not --output
             (["--platform", str(missing)], f"--platform: {missing}: cannot read the file"),
             (["--output", "udp://127.0.0.1:6000/x"], "--output: expected udp://HOST:PORT")]
    if Path("/proc/self").is_dir():  # the review's own case (Linux)
        cases.append((["--log", "/proc/x"], "--log: expected a directory the session logs can be written in, "
                                            "got '/proc/x'"))
    for argv, message in cases:
        err = _serve(argv, capsys)
        assert err.startswith(f"cueing: error: {message}"), (argv, err)
    assert a_file.read_text() == "not = [toml" and not (tmp_path / "output").exists()
