"""tests/slow_tests.txt from a measured run: `make slow-list` pipes pytest's --durations=0 report
of the test-fast selection in here; every test whose setup + call took at least SECONDS joins
the list (tests/conftest.py marks the listed tests `slow`: they run in `make test` only).

    pytest -m "..." --durations=0 | python benchmarks/slow_tests.py 0.5 tests/slow_tests.txt

Tests already listed stay listed (a test that became fast is taken off by hand)."""

from __future__ import annotations

import os
import platform
import re
import sys
from collections import defaultdict
from pathlib import Path

from seater_bench.runs.machine import cpu_model

LINE = re.compile(r"^\s*([0-9.]+)s (setup|call|teardown)\s+(.+?)\s*$")  # ids may hold spaces


def measured(report: str) -> dict[str, float]:
    """Seconds of setup + call + teardown per test node id, from pytest's durations report."""
    seconds: dict[str, float] = defaultdict(float)
    for line in report.splitlines():
        match = LINE.match(line)
        if match:
            seconds[match.group(3)] += float(match.group(1))
    return dict(seconds)


def main() -> int:
    try:
        threshold, path = float(sys.argv[1]), Path(sys.argv[2])
    except (IndexError, ValueError):
        usage = "usage: pytest ... --durations=0 | python benchmarks/slow_tests.py SECONDS LIST_FILE"
        print(usage, file=sys.stderr)
        return 2
    report = sys.stdin.read()
    old = (
        [line for line in path.read_text().splitlines() if line and not line.startswith("#")]
        if path.exists()
        else []
    )
    times = measured(report)
    slow = sorted(set(old) | {node for node, s in times.items() if s >= threshold})
    total = sum(times.values())
    fast = sum(s for node, s in times.items() if node not in slow)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    cpu = cpu_model() or platform.machine()
    header = [
        f"# Tests of make test-fast that took >= {threshold:g} s (setup + call) on {cpu},",
        f"# {os.cpu_count()} CPUs, load {load} at the end. `make slow-list` adds to the list;",
        "# tests/conftest.py marks the listed tests slow (they run in make test).",
        f"# That run: {total:.1f} s of tests in all, {fast:.1f} s in those left in test-fast.",
    ]
    path.write_text("\n".join(header + slow) + "\n")
    print(f"{len(slow)} tests listed slow; test-fast keeps {fast:.1f} of {total:.1f} s measured")
    return 0


if __name__ == "__main__":
    sys.exit(main())
