"""Hypothesis properties over the newer input surfaces, each command run whole in a child and
measured there (docs/hardening.md#fuzzing-every-input-surface): world sections, map files (PGM
and PNG bytes and their YAML), `loop:`, `vehicle:`, `search:` and controller `params`,
calibrate profiles and margin folders. Whatever the input: exit 0 or 2, at most 3 lines on
stderr and no traceback, within 5 s and 500 MB, the inputs left as they were, no process left.

Each example starts a Python process (about a second of imports): the counts are small in
`make test` (helpers.fuzz_settings) and `make fuzz` sets its own (FUZZ_EXAMPLES)."""

import hashlib
import json
from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

from tests.helpers import (
    MINIMAL_YAML,
    fuzz_settings,
    map_images,
    map_metas,
    measured_command,
    write_barn_world,
)

SECONDS, MEGABYTES, MAX_STDERR_LINES = 5.0, 500, 3
ROOM = Path(__file__).resolve().parent.parent / "configs" / "maps"


# Numbers a user may type, and the extremes validation must bound.
NUMBER = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1, 2, 1e-300, 1e300, 1e-9, 1e9, 0.5, 100_000]),
    st.integers(-(10**12), 10**12),
    st.sampled_from(["", "x", None, True, [], [1, 2], {"a": 1}]),
)
VALUE = st.one_of(NUMBER, st.lists(NUMBER, max_size=4))


def digests(folder: Path) -> dict[str, str]:
    return {
        str(path.relative_to(folder)): hashlib.sha256(path.read_bytes()).hexdigest()
        for path in sorted(folder.rglob("*"))
        if path.is_file() and not path.name.startswith(".measured")
    }


def assert_bounded(folder: Path, *arguments: str) -> None:
    """The property of every example: the command, in a child, within its bounds."""
    before = digests(folder)
    result = measured_command(folder, *arguments, timeout_s=4 * SECONDS)
    lines = result.stderr_lines()
    assert result.returncode in (0, 2), (result.returncode, result.stderr[-2000:])
    assert "Traceback" not in result.stderr + result.stdout, result.stderr[-2000:]
    assert len(lines) <= MAX_STDERR_LINES, lines
    assert result.returncode == 0 or (lines and lines[0].startswith("error: ")), lines
    assert result.elapsed_s <= SECONDS, (result.elapsed_s, arguments)
    assert result.peak_mb <= MEGABYTES, (result.peak_mb, arguments)
    assert not result.left_behind, arguments
    assert digests(folder) == before  # nothing it read was changed or lost


def scenario(folder: Path, extra: dict) -> str:
    (folder / "s.yaml").write_text(
        MINIMAL_YAML + "".join(f"{key}: {json.dumps(v)}\n" for key, v in extra.items())
    )
    return "s.yaml"


def fresh(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("surface")


# --- world sections ------------------------------------------------------------------------------

GENERATORS = ["random_discs", "corridor", "narrow_passage", "cellular", "map", "disc_list", "barn", "maze"]
WORLD_KEYS = st.sampled_from(
    (
        "size_m count density_per_m2 radius_m min_gap_m cell_m seed length_m width_m bends gap_m "
        "fill_ratio smoothing_passes automaton_cell_m visibility_range_m wall_disc_diameter_m "
        "max_redraws disc_cell_m guidance waypoint_spacing_m lookahead_m bogus"
    ).split()
)


@given(
    generator=st.sampled_from(GENERATORS),
    keys=st.dictionaries(WORLD_KEYS, VALUE, max_size=4),
    worlds=st.sampled_from([None, 1, 3, [0, 7], 0, 10**6]),
)
@fuzz_settings(8)
def test_any_world_section_validates_within_bounds(tmp_path_factory, generator, keys, worlds):
    import numpy as np

    folder = fresh(tmp_path_factory)
    section: dict = {"generator": generator, **keys}
    if generator == "map":
        (folder / "room.pgm").write_bytes((ROOM / "room.pgm").read_bytes())
        (folder / "room.yaml").write_text((ROOM / "room.yaml").read_text())
        section.setdefault("map_file", "room.yaml")
    if generator == "disc_list":
        section.setdefault("discs", [{"x": 1.5, "y": 1.5, "diameter_m": 0.4}])
    if generator == "barn":
        write_barn_world(
            folder / "BARN", 0, np.pad(np.ones((2, 30), dtype=bool), ((0, 28), (0, 0))), [(15, 0)]
        )
        section.setdefault("dataset_dir", "BARN")
    grid = {"dt_s": [0.5], "horizon": [10], **({} if worlds is None else {"world": worlds})}
    assert_bounded(folder, "validate", scenario(folder, {"grid": grid, "world": section}))


# --- map files -----------------------------------------------------------------------------------


IMAGE = map_images()
META = map_metas(NUMBER)


@given(meta=META, image=IMAGE)
@fuzz_settings(8)
def test_any_map_file_validates_within_bounds(tmp_path_factory, meta, image):
    folder = fresh(tmp_path_factory)
    (folder / "m.pgm").write_bytes(image)
    (folder / "m.png").write_bytes(image)
    defaults = {
        "resolution": 0.05,
        "origin": [0, 0, 0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.2,
    }
    (folder / "m.yaml").write_text(json.dumps({**defaults, "image": "m.png", **meta}, default=str))
    world = {"generator": "map", "map_file": "m.yaml"}
    extra = {"world": world, "start": [0.5, 0.5, 0], "targets": [[1.0, 1.0, 0]]}
    text = MINIMAL_YAML.split("start:")[0] + "".join(f"{k}: {json.dumps(v)}\n" for k, v in extra.items())
    (folder / "s.yaml").write_text(text)
    assert_bounded(folder, "validate", "s.yaml")


# --- loop:, vehicle:, search: and controller params ----------------------------------------------

LOOP_KEYS = [
    "compute_delay",
    "delay_s",
    "slowdown",
    "actuation_delay_s",
    "odometry_rate_hz",
    "judge_deadline",
    "wheel_radius_scale",
    "track_width_scale",
    "velocity_limit_scale",
    "friction_scale",
]
LOOP = st.dictionaries(
    st.sampled_from(LOOP_KEYS),
    st.one_of(
        VALUE,
        st.sampled_from(["none", "fixed", "scaled"]),
        st.lists(st.floats(0.9, 1.1), min_size=50, max_size=100, unique=True),
    ),
    max_size=4,
)
VEHICLE = st.dictionaries(
    st.sampled_from(
        [
            "diameter_m",
            "v_min_mps",
            "v_max_mps",
            "omega_max_radps",
            "model",
            "wheelbase_m",
            "max_steering_rad",
            "max_steering_rate_radps",
            "colour",
        ]
    ),
    st.one_of(VALUE, st.sampled_from(["unicycle", "bicycle"])),
    max_size=4,
)
SEARCH = st.dictionaries(
    st.sampled_from(
        ["dt_s", "horizon", "safety_margin_m", "min_seeds", "max_seeds", "trials", "max_runs", "Q", "R"]
    ),
    st.one_of(
        VALUE,
        st.fixed_dictionaries(
            {"low": NUMBER, "high": NUMBER}, optional={"step": NUMBER, "log": st.booleans()}
        ),
    ),
    max_size=4,
)


def controller_of(kind: str, *keys: str):
    """Hypothesis: a controller section of `kind` with some of its params `keys` (odd values)."""
    params = st.dictionaries(st.sampled_from(keys), VALUE, max_size=3)
    return st.fixed_dictionaries({"kind": st.just(kind)}, optional={"params": params})


PARAMS = st.one_of(
    st.fixed_dictionaries(
        {"kind": st.just("nmpc")},
        optional={
            "max_obstacles": NUMBER,
            "transcription": st.sampled_from(["single_shooting", "multiple_shooting", "x"]),
        },
    ),
    controller_of("mppi", "samples", "horizon_steps", "model_dt_s", "temperature", "noise_sigma", "bogus"),
    controller_of("dwa", "v_samples", "omega_samples", "sim_time_s", "sim_steps", "clearance_cap_m"),
    controller_of("pure_pursuit", "lookahead_m", "speed_mps", "min_radius_m", "goal_radius_m", "regulated"),
)


@given(section=st.sampled_from(["loop", "vehicle", "search", "controller"]), data=st.data())
@fuzz_settings(12)
def test_any_loop_vehicle_search_or_params_section_validates_within_bounds(tmp_path_factory, section, data):
    strategy = {"loop": LOOP, "vehicle": VEHICLE, "search": SEARCH, "controller": PARAMS}[section]
    folder = fresh(tmp_path_factory)
    assert_bounded(folder, "validate", scenario(folder, {section: data.draw(strategy)}))


# --- calibrate profiles and margin folders -------------------------------------------------------

MARGINS = (
    "dt_s,horizon,runs,margin,failed_at,probes,label,deterministic\n"
    "0.1,5,15,22.6,24.2,8,22.6x,False\n0.5,5,15,64.0,inf,2,>=64x,False\n"
)


def a_profile(paper: object = 1e-2, fast: object = 4e-5, **extra: object) -> dict:
    from seater_bench.analysis.calibrate import PROFILE_SCHEMA, PROFILE_VERSION

    workloads = {
        "paper": {"cpu_median_s": paper, "cpu_min_s": paper},
        "fast": {"cpu_median_s": fast, "cpu_min_s": fast},
    }
    return {"schema": PROFILE_SCHEMA, "version": PROFILE_VERSION, "workloads": workloads, **extra}


PROFILE = st.one_of(
    st.builds(a_profile, NUMBER, NUMBER),
    st.builds(
        lambda d: {**a_profile(), **d},
        st.dictionaries(
            st.sampled_from(["schema", "version", "workloads", "label", "kind"]), VALUE, max_size=2
        ),
    ),
    st.binary(max_size=200).map(lambda b: b.decode("latin-1")),
)


@given(target=PROFILE, reference=PROFILE, workload=st.sampled_from(["paper", "fast", None]))
@fuzz_settings(8)
def test_any_profile_predicts_within_bounds(tmp_path_factory, target, reference, workload):
    folder = fresh(tmp_path_factory)
    (folder / "margin.csv").write_text(MARGINS)
    for name, content in (("target.json", target), ("profile.json", reference)):
        (folder / name).write_text(content if isinstance(content, str) else json.dumps(content, default=str))
    extra = [] if workload is None else ["--workload", workload]
    assert_bounded(folder, "table", ".", "--target-profile", "target.json", *extra)


CELL = st.one_of(NUMBER.map(str), st.text(max_size=5), st.just(""))


@given(
    rows=st.lists(st.lists(CELL, min_size=0, max_size=10), max_size=5),
    header=st.sampled_from(
        [MARGINS.splitlines()[0], MARGINS.splitlines()[0] + ",tolerance,workload", "dt_s,margin", ""]
    ),
    manifest=st.sampled_from([None, "{", "[]", '{"config": {"controller": {"solver": "ipopt"}}}']),
)
@fuzz_settings(8)
def test_any_margin_folder_predicts_within_bounds(tmp_path_factory, rows, header, manifest):
    folder = fresh(tmp_path_factory)
    body = "\n".join(",".join(c.replace(",", ";").replace("\n", " ") for c in row) for row in rows)
    (folder / "margin.csv").write_text(header + "\n" + body + "\n")
    (folder / "profile.json").write_text(json.dumps(a_profile()))
    if manifest is not None:
        (folder / "manifest.json").write_text(manifest)
    assert_bounded(folder, "table", ".", "--target-profile", "profile.json")
