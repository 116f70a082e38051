"""JSBSim as a real telemetry client: its FLIGHTGEAR output (native-fdm v24) over UDP loopback.

Used by tests/test_server.py and tests/test_server_protocols.py (see tests/data/README.md).
Only 127.0.0.1 is ever used. Nothing is left behind: the output directive and JSBSim's scratch
files live in a temporary directory removed on close; input sockets are disabled.
"""

from __future__ import annotations

import os
import tempfile
import time

FOOT = 0.3048
PROPERTIES = ("attitude/phi-rad", "attitude/theta-rad", "attitude/psi-rad",
              "velocities/phidot-rad_sec", "velocities/thetadot-rad_sec", "velocities/psidot-rad_sec",
              "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec",
              "accelerations/a-pilot-x-ft_sec2", "accelerations/a-pilot-y-ft_sec2", "accelerations/a-pilot-z-ft_sec2")


class FlightGearClient:
    """A trimmed c172x (1,220 m, 55 m/s) whose FLIGHTGEAR output goes to 127.0.0.1:``port`` at ``rate_hz``."""

    def __init__(self, port: int, rate_hz: int = 100, aircraft: str = "c172x"):
        import jsbsim
        self._scratch = tempfile.TemporaryDirectory(prefix="cueing-fg-client-")
        directive = os.path.join(self._scratch.name, "fg_output.xml")
        with open(directive, "w") as f:
            f.write('<?xml version="1.0"?>\n'
                    f'<output name="127.0.0.1" type="FLIGHTGEAR" port="{int(port)}" protocol="UDP" rate="{int(rate_hz)}"/>\n')
        base = jsbsim.FGJSBBase()
        self._debug = base.debug_lvl
        base.debug_lvl = 0
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        fdm.set_output_path(self._scratch.name)
        if not fdm.load_model(aircraft):
            raise RuntimeError(f"could not load {aircraft}")
        fdm.disable_input()
        fdm.disable_output()
        if not fdm.set_output_directive(directive):
            raise RuntimeError("set_output_directive failed")
        fdm.set_dt(0.01)
        fdm["ic/h-sl-ft"] = 4000.0
        fdm["ic/vt-fps"] = 180.0
        fdm["ic/gamma-deg"] = 0.0
        fdm["ic/phi-deg"] = 0.0
        fdm["ic/psi-true-deg"] = 0.0
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm.run()
        fdm["simulation/do_simple_trim"] = 1
        self.rudder_trim = fdm["fcs/rudder-cmd-norm"]
        fdm.enable_output()
        self.fdm = fdm
        self.dt = 0.01

    def read(self) -> dict:
        return {p: self.fdm[p] for p in PROPERTIES}

    def step(self, rudder_offset: float = 0.0) -> dict:
        """One 10-ms frame (sends one packet at 100 Hz); the properties after it."""
        self.fdm["fcs/rudder-cmd-norm"] = min(max(self.rudder_trim + rudder_offset, -1.0), 1.0)
        self.fdm.run()
        return self.read()

    def fly_doublet(self, seconds: float, start_s: float = 0.5, half_s: float = 1.0, amplitude: float = 0.3,
                    realtime: bool = True, record=None) -> None:
        """A rudder doublet, paced in real time; ``record(perf_counter, properties)`` after each frame."""
        n = int(round(seconds / self.dt))
        t0 = time.perf_counter()
        for k in range(n):
            t = k * self.dt
            u = amplitude if start_s <= t < start_s + half_s else (-amplitude if start_s + half_s <= t < start_s + 2 * half_s else 0.0)
            props = self.step(u)
            if record is not None:
                record(time.perf_counter(), props)
            if realtime:
                delay = t0 + (k + 1) * self.dt - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)

    def close(self) -> None:
        import jsbsim
        del self.fdm
        jsbsim.FGJSBBase().debug_lvl = self._debug
        self._scratch.cleanup()
