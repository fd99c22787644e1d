"""A PNG of an HTML report's first screen, from Debian's headless chromium (for docs/report.png).

    python benchmarks/report_screenshot.py results/index.html docs/report.png [--size 1400,1800]

Needs `chromium` (make browser-deps). Runs it with a fresh profile and no network services, bounded
to 120 s.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

FLAGS = (
    "--headless=new",
    "--no-sandbox",  # as root
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--hide-scrollbars",
)


def screenshot(page: Path, output: Path, size: str) -> Path:
    binary = shutil.which("chromium")
    if binary is None:
        raise SystemExit("chromium is not installed (make browser-deps)")
    output = output.resolve()
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="report-shot-") as profile:
        command = [
            binary,
            *FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={size}",
            f"--screenshot={output}",
            page.resolve().as_uri(),
        ]
        subprocess.run(command, check=True, timeout=120, capture_output=True)
    return output


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("page", type=Path)
    parser.add_argument("output", type=Path)
    parser.add_argument("--size", default="1400,1800", help="window width,height in pixels")
    args = parser.parse_args(argv)
    print(screenshot(args.page, args.output, args.size))
    return 0


if __name__ == "__main__":
    sys.exit(main())
