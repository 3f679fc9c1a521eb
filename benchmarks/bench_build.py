"""Benchmark of the main job and the test suite, each beside a baseline measured in the same run.

A script, not a test (the machine is shared and noisy: no test ever fails on time). It
prints wall-clock times, and ratios against baselines run in the same invocation:

* ``yardstick``: a fixed pure-Python workload (10⁷ integer multiply-adds), the unit the
  other figures are also given in, so runs on machines of different speed or load compare;
* ``vdva build`` on the default (the paper's design and scenarios) with its independent
  stages in worker processes, beside the same build in one process (``VDVA_JOBS=0``: the
  baseline; same artifacts);
* ``vdva build --reference`` (what the committed artifacts are) and ``vdva report``;
* a cold simulate: a fresh process, the compiled loop in the disk cache, the time of its
  first ``simulate()`` of ``paper-1-disturbed`` (40 s, RK4 at 1 ms), imports excluded;
* with ``--suite``: the README's test command (``python3 -m pytest``) and the quick tier
  (``-m "not slow"``), with ``CI=true``.

Run: ``python3 benchmarks/bench_build.py [--suite] [--repeat N]`` (the least of N runs of
each figure is printed; default 1).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_COLD_SIMULATE = """
import time
from vdva_design.design import paper_design
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.simulate import simulate
design, scenario = paper_design(), get_scenario("paper-1-disturbed")
t0 = time.perf_counter()
simulate(design, scenario, "continuous")
print(time.perf_counter() - t0)
"""


def yardstick() -> float:
    """Seconds of a fixed pure-Python workload (10⁷ multiply-adds)."""
    t0 = time.perf_counter()
    acc = 0
    for i in range(10_000_000):
        acc += i * 3
    return time.perf_counter() - t0


def _timed(cmd: list[str], env: dict | None = None, cwd: Path | None = None) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env={**os.environ, **(env or {})}, cwd=cwd,
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    elapsed = time.perf_counter() - t0
    if proc.returncode not in (0, 1):          # 1: a verdict that fails is still a measured run
        sys.exit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return elapsed


def _vdva(*args: str) -> list[str]:
    return [sys.executable, "-m", "vdva_design", *args]


def _cold_simulate() -> float:
    out = subprocess.run([sys.executable, "-c", _COLD_SIMULATE], capture_output=True, text=True,
                         check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--suite", action="store_true", help="also time the test suite (long)")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each figure (least kept)")
    args = parser.parse_args()
    rows: list[tuple[str, float, str]] = []
    unit = min(yardstick() for _ in range(3))
    rows.append(("yardstick (10^7 multiply-adds)", unit, "1 unit"))
    with tempfile.TemporaryDirectory(prefix="vdva-bench-") as tmp:
        tmp = Path(tmp)

        def best(label, fn, base=None):
            t = min(fn() for _ in range(max(1, args.repeat)))
            note = f"{t / unit:.0f} units" + (f"; {t / base:.2f} x {rows[-1][0]}" if base else "")
            rows.append((label, t, note))
            return t

        _cold_simulate()                                    # fills the disk cache
        best("cold simulate, loop cached (s)", _cold_simulate)
        serial = best("vdva build, one process (VDVA_JOBS=0)",
                      lambda: _timed(_vdva("build", "-o", str(tmp / "a")), {"VDVA_JOBS": "0"}))
        best("vdva build, default", lambda: _timed(_vdva("build", "-o", str(tmp / "b"))), serial)
        build = rows[-1][1]
        best("vdva build --reference", lambda: _timed(_vdva("build", "--reference", "-o", str(tmp / "c"))))
        t = best("vdva report", lambda: _timed(_vdva("report", "-o", str(tmp / "d" / "reports"))))
        rows[-1] = (rows[-1][0], t, f"{t / unit:.0f} units; {t / build:.2f} x vdva build, default")
        if args.suite:
            env = {"CI": "true"}
            best("python3 -m pytest -m 'not slow'",
                 lambda: _timed([sys.executable, "-m", "pytest", "-q", "-m", "not slow",
                                 "-p", "no:cacheprovider"], env, ROOT))
            best("python3 -m pytest (the README's command)",
                 lambda: _timed([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"],
                                env, ROOT))
    width = max(len(r[0]) for r in rows)
    print(f"{os.cpu_count()} cores, Python {sys.version.split()[0]}")
    for label, t, note in rows:
        print(f"{label:<{width}}  {t:8.2f} s  ({note})")


if __name__ == "__main__":
    main()
