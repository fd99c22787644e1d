"""`python -m seater_bench`: the command line (seater_bench.cli.main)."""

from .cli import main

main()
