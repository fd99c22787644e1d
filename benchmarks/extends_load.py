"""What an `extends:` chain adds to loading a scenario: a 5-level chain against the same content
in one file.

The content is that of a shipped config merged (default configs/table1.yaml:fast). The chain is
the scenario file and five pieces, each extending the next, in a temporary folder: the file keeps
name, description and grid; the pieces hold, from the top, the targets and stop rule, noise,
thresholds, controller and vehicle (plus whatever else the config has, in the last piece). The
inline file holds the same merged mapping. Both are loaded with load_scenario (validation and
the load-time checks, not the solver checks) in alternating rounds, so that both see the same
machine load; the figure is the median of each, and their difference. Not a timed test: run it
on a quiet machine and read the load average it prints.

    python benchmarks/extends_load.py [--config configs/obstacles.yaml] [--rounds 300]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seater_bench import load_scenario  # noqa: E402
from seater_bench.runs.machine import cpu_model  # noqa: E402
from seater_bench.scenario.loading import compose_file  # noqa: E402

# Top-level keys of each piece, from the one the scenario file extends down to the last.
PIECES = [("targets", "start", "stop"), ("noise",), ("thresholds",), ("controller",), ("vehicle",)]
OWN = ("name", "description", "paper_table", "grid")


def write_chain(merged: dict, folder: Path) -> tuple[Path, Path]:
    """The scenario file of a 5-level chain and the inline file, both holding `merged`."""
    rest = {key: value for key, value in merged.items() if key not in OWN}
    for level, keys in enumerate(PIECES, start=1):
        piece = {key: rest.pop(key) for key in keys if key in rest}
        if level == len(PIECES):
            piece.update(rest)  # whatever the config has beyond these keys
        else:
            piece = {"extends": f"level{level + 1}.yaml", **piece}
        (folder / f"level{level}.yaml").write_text(yaml.safe_dump(piece, sort_keys=False))
    own = {"extends": "level1.yaml", **{key: merged[key] for key in OWN if key in merged}}
    chain, inline = folder / "chain.yaml", folder / "inline.yaml"
    chain.write_text(yaml.safe_dump(own, sort_keys=False))
    inline.write_text(yaml.safe_dump(merged, sort_keys=False))
    return chain, inline


def timed(path: Path) -> float:
    started = time.perf_counter()
    load_scenario(path)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=f"{ROOT}/configs/table1.yaml:fast")
    parser.add_argument("--rounds", type=int, default=300)
    args = parser.parse_args()
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as folder:
        chain, inline = write_chain(compose_file(args.config).data, Path(folder))
        assert load_scenario(chain) == load_scenario(inline)  # the same scenario, and warm caches
        assert len(compose_file(chain).layers) == 1 + len(PIECES)
        times: dict[Path, list[float]] = {chain: [], inline: []}
        for _ in range(args.rounds):
            for path in (inline, chain):
                times[path].append(timed(path))
    load_after = os.getloadavg()
    median = {path: statistics.median(values) * 1e3 for path, values in times.items()}
    p90 = {path: statistics.quantiles(values, n=10)[-1] * 1e3 for path, values in times.items()}
    print(f"load_scenario of {args.config.name}'s content, {args.rounds} alternating rounds each:")
    print(f"  one file:               median {median[inline]:.2f} ms, p90 {p90[inline]:.2f} ms")
    print(f"  file + 5-level extends: median {median[chain]:.2f} ms, p90 {p90[chain]:.2f} ms")
    print(f"  the chain adds:         {median[chain] - median[inline]:.2f} ms (median; target <= 20 ms)")
    print(
        f"CPU: {cpu_model()}, {os.cpu_count()} cores; load average {load_before[0]:.2f} before, "
        f"{load_after[0]:.2f} after"
    )


if __name__ == "__main__":
    main()
