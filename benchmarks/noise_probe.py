"""The machine's own share of a tail latency: a fixed computation timed where the solvers are.

The probe runs the same arithmetic every time (a chain of multiply-adds on one stack variable: no
data in memory to miss in the caches, no branch that depends on data), so any spread in its wall
time is the machine's: timer interrupts, the hypervisor, other programs. make bench interleaves
it with the solver variants, calibrated to the per-solve median the compiled RTI aims at, so its
p99 says what the machine alone adds to a computation that long. On this project's VM every
kernel tick (250 per second and core) costs 20-130 us of wall time (see docs/rti.md, "The tail").
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from seater_bench.control.codegen import compiled_library

SOURCE = r"""
#include <time.h>
/* n multiply-adds in a dependency chain; returns the wall time they took (CLOCK_MONOTONIC). */
double noise_probe(long n) {
  struct timespec a, b;
  volatile double x = 1.0;
  long i;
  clock_gettime(CLOCK_MONOTONIC, &a);
  for (i = 0; i < n; ++i) x = x * 1.0000001 + 1e-9;
  clock_gettime(CLOCK_MONOTONIC, &b);
  return (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec);
}
"""


def _library() -> ctypes.CDLL:
    def generate(folder: Path) -> Path:
        source = folder / "noise_probe.c"
        source.write_text(SOURCE)
        return source

    path, _ = compiled_library("noise_probe", generate)
    library = ctypes.CDLL(str(path))
    library.noise_probe.restype = ctypes.c_double
    library.noise_probe.argtypes = [ctypes.c_long]
    return library


class NoiseProbe:
    """A stand-in for a variant in bench_cell's interleaving: solve() runs the probe and returns
    what bench_cell records of a plan (its wall time as solve_time_s)."""

    def __init__(self, length_s: float):
        self._probe = _library().noise_probe
        self.iterations = 1000
        # Grow the chain until its median over a few calls reaches the length (medians: a call
        # that an interrupt lengthens does not shorten the chain).
        while np.median([self._probe(self.iterations) for _ in range(21)]) < length_s:
            self.iterations = int(self.iterations * 1.03) + 1
        self.length_s = length_s

    def solve(self, measured, target, obstacles) -> SimpleNamespace:
        elapsed = self._probe(self.iterations)
        return SimpleNamespace(solve_time_s=elapsed, iterations=1, success=True, phases=None)


def main() -> None:
    """How long a computation may be for its p99 to stay under a bound on this machine: the
    probe alone at several lengths, a short sleep between samples as between control periods."""
    import argparse
    import time

    parser = argparse.ArgumentParser(description=main.__doc__.splitlines()[0])
    parser.add_argument("--lengths-us", default="10,20,30,40,50,100", help="probe lengths in microseconds")
    parser.add_argument("--samples", type=int, default=4000, help="samples per length")
    args = parser.parse_args()
    print("| length [ms] | median | p99 | p99.9 | max | share over 0.1 ms |")
    print("|---|---|---|---|---|---|")
    for length_us in (float(value) for value in args.lengths_us.split(",")):
        probe = NoiseProbe(length_us * 1e-6)
        times = []
        for _ in range(args.samples):
            times.append(probe.solve(None, None, None).solve_time_s)
            time.sleep(0.0002)
        t = np.asarray(times) * 1e3
        p99, p999 = np.percentile(t, [99, 99.9])
        print(
            f"| {length_us / 1e3:.3f} | {np.median(t):.3f} | {p99:.3f} | {p999:.3f} | {t.max():.3f} "
            f"| {np.mean(t > 0.1):.2%} |"
        )


if __name__ == "__main__":
    main()
