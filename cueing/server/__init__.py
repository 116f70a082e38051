"""Real-time motion server: simulator telemetry in over UDP, platform commands out over UDP.

``cueing serve`` (:func:`cueing.server.cli.serve_command`) runs a :class:`MotionServer`; the
datagram layouts are in :mod:`cueing.server.protocols`, the session logs in
:mod:`cueing.server.logs`, the safety design in :mod:`cueing.server.server`.
"""

from cueing.server.logs import SessionLog
from cueing.server.protocols import (DROP_REASONS, Encoder, PacketError, Sample, XPlaneDecoder, body_rates,
                                     decode_fg_native, decode_native, decode_output, encode_fg_native,
                                     encode_native, encode_xplane_data, xplane_rref_requests)
from cueing.server.server import MotionServer, ServerConfig, ServerStats, build_washout

__all__ = ["DROP_REASONS", "Encoder", "MotionServer", "PacketError", "Sample", "ServerConfig", "ServerStats",
           "SessionLog", "XPlaneDecoder", "body_rates", "build_washout", "decode_fg_native", "decode_native",
           "decode_output", "encode_fg_native", "encode_native", "encode_xplane_data", "xplane_rref_requests"]
