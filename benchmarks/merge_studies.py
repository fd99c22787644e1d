"""Merge the tables of sweeps once run one folder per controller into one study folder.

    python benchmarks/merge_studies.py configs/table1.yaml:baselines --out results/baselines-table1 \
        results/baselines-table1-nmpc-fast results/baselines-table1-mppi ...

Every run of each folder must be a run of the config (same run id), and every run of the config
in one of the folders: seater_bench/runs/merge.py. Nothing is recomputed.
"""

from __future__ import annotations

import argparse
import sys

from seater_bench.errors import SeaterBenchError
from seater_bench.runs.merge import merge_studies
from seater_bench.scenario.loading import load_scenario


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config")
    parser.add_argument("sources", nargs="+")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    try:
        runs = merge_studies(load_scenario(args.config), args.config, args.sources, args.out)
    except SeaterBenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.out}: {runs} runs from {len(args.sources)} folders")
    return 0


if __name__ == "__main__":
    sys.exit(main())
