"""Run every benchmark module (``benchmarks/bench_*.py``), print a table and write JSON.

Each module defines ``run() -> list[timing.Result]``. Usage::

    python benchmarks/run.py                 # all
    python benchmarks/run.py perception      # only bench_perception.py
    python benchmarks/run.py --json out.json

Benchmarks are not tests: they print figures against the issues' targets and never fail on time.
"""

from __future__ import annotations

import argparse
import importlib
import json
import platform as _platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("only", nargs="*", help="module names without the bench_ prefix")
    parser.add_argument("--json", type=Path, default=HERE / "results" / "latest.json")
    args = parser.parse_args(argv)

    names = sorted(p.stem[len("bench_"):] for p in HERE.glob("bench_*.py"))
    unknown = set(args.only) - set(names)
    if unknown:
        parser.error(f"unknown benchmark module(s) {sorted(unknown)}; known: {names}")
    selected = args.only or names

    rows = []
    for name in selected:
        module = importlib.import_module(f"bench_{name}")
        print(f"== {name}", flush=True)
        for result in module.run():
            verdict = {None: "", True: "ok", False: "MISSED"}[result.meets_target]
            target = "" if result.target is None else f"<= {result.target:g}"
            print(f"  {result.name:<55} {result.value:>10.4g} {result.unit:<4} {target:<10} {verdict:<6} {result.detail}",
                  flush=True)
            rows.append({"module": name, **result.__dict__, "meets_target": result.meets_target})

    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({
        "when": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "machine": {"python": sys.version.split()[0], "processor": _platform.processor(),
                    "machine": _platform.machine()},
        "results": rows,
    }, indent=2))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
