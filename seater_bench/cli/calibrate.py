"""`calibrate`: this computer's profile (analysis/calibrate.py) as JSON; and what `table
--target-profile` prints for a margin table: the predicted verdict on the profile's computer."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from ..errors import SeaterBenchError
from .app import app, user_errors, write_text

DEFAULT_PROFILE = Path("results/profiles/amd-epyc-2core.json")
MARGIN_COLUMNS = ("dt_s", "horizon", "margin", "failed_at", "label")


@app.command()
@user_errors
def calibrate(
    out: Annotated[Path, typer.Option(help="Profile JSON to write.")] = Path("profile.json"),
    repeats: Annotated[int, typer.Option(min=1, max=1000, help="Timed solves per case.")] = 30,
    label: Annotated[Optional[str], typer.Option(help="Name of this computer; default: CPU model.")] = None,
    emulate_slowdown: Annotated[
        Optional[float],
        typer.Option(
            min=1.0,
            max=64.0,
            help="Emulate a computer s x slower (each solve repeated, control/slowed.py); "
            'the profile says kind "emulated".',
        ),
    ] = None,
) -> None:
    """Time a fixed reference workload (Table 1 solves: IPOPT at dt 0.5 N 20, the compiled RTI
    at dt 0.1 N 20, from fixed states and warm starts) and write this computer's profile, for
    `table MARGIN --target-profile`."""
    from ..files import check_writable

    check_writable(out, "profile")  # before seconds of timing, not after
    from ..analysis.calibrate import calibrate as run_calibrate
    from ..analysis.calibrate import profile_json

    profile = run_calibrate(repeats, emulate_slowdown, label)
    write_text(out, profile_json(profile), "profile")
    paper, fast = (profile["workloads"][name]["cpu_median_s"] for name in ("paper", "fast"))
    load = (profile["machine"]["start"].get("load_average") or ["?"])[0]
    typer.echo(  # one line, however narrow the terminal
        f"{out}: {profile['kind']} profile of {profile['label']}: paper {paper * 1e3:.3g} ms, "
        f"fast {fast * 1e6:.3g} us per solve (median CPU), {profile['elapsed_s']:.1f} s, load {load}"
    )


def load_profile(path: Path) -> dict[str, Any]:
    from ..analysis.calibrate import parse_profile
    from ..files import read_text

    return parse_profile(read_text(path, "calibrate profile"), str(path))


def margin_table_rows(results: Path) -> tuple[Path, list[dict[str, str]]]:
    """margin.csv of a margin folder, or a margin CSV itself."""
    from ..files import read_text

    path = results / "margin.csv" if results.is_dir() else results
    rows = list(csv.DictReader(io.StringIO(read_text(path, "margin table"))))
    missing = [c for c in MARGIN_COLUMNS if not rows or c not in rows[0]]
    if missing:
        raise SeaterBenchError(f"{path}: column {missing[0]}: expected a margin.csv of seater-bench margin")
    for number, row in enumerate(rows, start=2):
        try:
            float(row["margin"]), float(row["failed_at"]), float(row["dt_s"]), float(row["horizon"])
        except (TypeError, ValueError):
            raise SeaterBenchError(
                f"{path}:{number}: margin, failed_at, dt_s, horizon: expected numbers"
            ) from None
        margin, failed_at = float(row["margin"]), float(row["failed_at"])
        if not (margin == 0.0 or 1.0 <= margin < math.inf):  # NaN would fall through to "marginal"
            raise SeaterBenchError(
                f"{path}:{number}: margin: expected a slowdown >= 1, or 0 (failed at 1), got {row['margin']}"
            )
        if math.isnan(failed_at) or failed_at <= margin:
            raise SeaterBenchError(
                f"{path}:{number}: failed_at: expected a slowdown above the margin ({margin:g}), "
                f"or inf (never failed), got {row['failed_at']}"
            )
        if row.get("tolerance") and not _is_tolerance(row["tolerance"]):
            raise SeaterBenchError(f"{path}:{number}: tolerance: expected a number in (0, 1]")
    return path, rows


def _is_tolerance(text: str) -> bool:
    try:
        return 0.0 < float(text) <= 1.0
    except ValueError:
        return False


def workload_of(results: Path) -> str | None:
    """paper or fast: the workload whose time a margin folder's controller scales with, from its
    manifest's config (IPOPT NMPC: paper; anything else compiled: fast); None if unreadable."""
    import json

    try:
        config = json.loads((results / "manifest.json").read_text()).get("config") or {}
    except (OSError, ValueError, AttributeError):
        return None
    controller = config.get("controller") or {}
    if not isinstance(controller, dict):
        return None
    return (
        "paper"
        if controller.get("solver", "ipopt") == "ipopt" and controller.get("kind", "nmpc") == "nmpc"
        else "fast"
    )


def prediction(
    results: Path,
    target_path: Path,
    reference_path: Path | None,
    workload: str | None,
    tolerance: float | None = None,
) -> tuple[str, list[dict[str, Any]], str, float, str]:
    """(head line, margin rows with "predicted", target name, slowdown, workload) of a margin
    table on the target profile's computer; workload None: from the margin folder's manifest."""
    from ..analysis.calibrate import WORKLOADS, predicted_rows, slowdown_of

    path, rows = margin_table_rows(results)
    if workload is None:  # the one margin.csv names (margin writes it), else the folder's manifest
        named = {row.get("workload") for row in rows} - {None, ""}
        workload = named.pop() if len(named) == 1 else workload_of(results) if results.is_dir() else None
    if workload not in WORKLOADS:
        raise SeaterBenchError(
            "--workload: expected paper (a margin of the IPOPT controller) or fast (jit/RTI) "
            "with --target-profile"
        )
    if reference_path is None:  # the profile measured beside the margins, else this VM's
        beside = path.parent / "profile.json"
        reference_path = beside if beside.is_file() else DEFAULT_PROFILE
    target, reference = load_profile(target_path), load_profile(reference_path)
    slowdown = slowdown_of(target, reference, workload)
    name = str(target.get("label") or target_path.stem)
    if target.get("kind", "measured") != "measured":
        name += f" ({target['kind']})"
    head = f"Margins: {path}; reference profile: {reference_path} ({reference.get('label')})."
    return head, predicted_rows(rows, slowdown, tolerance), name, slowdown, workload


def predicted_table(
    results: Path,
    target_path: Path,
    reference_path: Path | None,
    workload: str | None,
    tolerance: float | None = None,
) -> str:
    """What `table RESULTS --target-profile FILE` prints (docs/delay.md#calibrate)."""
    from ..analysis.calibrate import prediction_markdown

    head, rows, name, slowdown, workload = prediction(
        results, target_path, reference_path, workload, tolerance
    )
    return head + "\n" + prediction_markdown(rows, name, slowdown, workload)
