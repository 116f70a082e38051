"""Tuning (issue 6): the default ``cueing tune`` end to end, its time (<= 120 s on two cores) and figures.

Runs the command in a fresh process (imports, JSBSim flights, the pool, the search, the report),
then reads ``result.json``:

- wall time of the whole command (target 120 s);
- perception error after / before, mean over the tuning maneuvers (target <= 0.70, a 30 % cut)
  and over the held-out ones (target <= 0.80, a 20 % cut); the raw-total ratios beside them;
- envelope violations of the tuned filter before the limiter, and limiter samples (target 0).
"""

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from timing import Result


def run() -> list[Result]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cueing-tune"
        start = time.perf_counter()
        cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        proc = subprocess.run([sys.executable, "-m", "cueing.tuning.cli", "--out", str(out), "--quiet"],
                              capture_output=True, text=True)
        wall = time.perf_counter() - start
        cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        # CPU of the command and its pool workers: on idle cores the wall time is about cpu / cores.
        cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
        load = os.getloadavg()[0]
        if proc.returncode != 0:
            return [Result("cueing tune (default) FAILED", wall, "s", 120.0, proc.stderr.strip()[-300:])]
        result = json.loads((out / "result.json").read_text())
    f = result["figures"]
    tuning, held = f["tuning"], f.get("held_out", {})
    rows = [Result("cueing tune (default), wall time", wall, "s", 120.0,
                   f"{result['evaluations']} evaluations, {result['generations']} generations, "
                   f"{result['options']['backend']}; CPU {cpu:.0f} s in all, load average {load:.1f} at the end "
                   "(other work on the machine stretches the wall time)")]
    rows.append(Result("tuning maneuvers: cost after / before (mean)", 1 - tuning["mean_cut"], "", 0.70,
                       f"raw total {tuning['raw_total_before']:.4g} -> {tuning['raw_total_after']:.4g} "
                       f"({1 - tuning['raw_total_cut']:.3f}), {tuning['maneuvers']} maneuvers"))
    if held:
        rows.append(Result("held-out maneuvers: cost after / before (mean)", 1 - held["mean_cut"], "", 0.80,
                           f"raw total {held['raw_total_before']:.4g} -> {held['raw_total_after']:.4g} "
                           f"({1 - held['raw_total_cut']:.3f}), {held['maneuvers']} maneuvers"))
    violations = tuning["violations_after"] + held.get("violations_after", 0)
    limited = tuning["limited_samples_after"] + held.get("limited_samples_after", 0)
    rows.append(Result("envelope violations after (before the limiter)", violations, "", 0.0,
                       f"limiter samples {limited}; before: {tuning['violations_before']} + "
                       f"{held.get('violations_before', 0)}"))
    return rows


if __name__ == "__main__":
    for r in run():
        print(f"{r.name:<50} {r.value:>10.4g} {r.unit:<3} target {r.target}  {r.detail}")
