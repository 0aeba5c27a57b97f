"""Interpreter start-up cost of akkf-plugin's start-up hook (``akkf_plugin_startup.pth``).

Two measurements: (1) ``python -X importtime`` reports the cumulative import time of ``_akkf_plugin_startup``
(the only thing the hook runs at start: no torch, numpy or Ultralytics); (2) wall time of ``python -c pass`` with the
hook on and off (``AKKF_PLUGIN_AUTOLOAD=0``), interleaved, median of many runs. Target: under 5 ms added.
"""

from __future__ import annotations

import os
import re
import statistics
import subprocess
import sys
import time


def importtime_us(runs: int = 20) -> float:
    """Median cumulative import time (microseconds) of ``_akkf_plugin_startup`` reported by ``-X importtime``."""
    values = []
    for _ in range(runs):
        err = subprocess.run([sys.executable, "-X", "importtime", "-c", "pass"], capture_output=True, text=True).stderr
        match = re.search(r"import time:\s+\d+ \|\s+(\d+) \|\s+_akkf_plugin_startup\s*$", err, re.M)
        if match is None:
            raise SystemExit("_akkf_plugin_startup was not imported at start-up: is akkf-plugin installed?")
        values.append(int(match.group(1)))
    return statistics.median(values)


def wall_ms(runs: int = 40) -> tuple[float, float]:
    """Median wall time (ms) of ``python -c pass`` with the hook on and off."""
    on, off = [], []
    env_off = {**os.environ, "AKKF_PLUGIN_AUTOLOAD": "0"}
    env_on = {k: v for k, v in os.environ.items() if k != "AKKF_PLUGIN_AUTOLOAD"}
    for i in range(runs):
        for env, sink in ((env_on, on), (env_off, off)) if i % 2 else ((env_off, off), (env_on, on)):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", "pass"], env=env, check=True)
            sink.append(1e3 * (time.perf_counter() - t0))
    return statistics.median(on), statistics.median(off)


def main() -> None:
    print(f"python {sys.version.split()[0]} at {sys.executable}")
    print(f"_akkf_plugin_startup import (cumulative, -X importtime, median): {importtime_us() / 1e3:.3f} ms")
    on, off = wall_ms()
    print(f"python -c pass: hook on {on:.1f} ms, off {off:.1f} ms, added {on - off:+.1f} ms (median)")


if __name__ == "__main__":
    main()
