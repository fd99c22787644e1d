"""Build tf2_msgs (its TFMessage, what /tf carries) into a ROS 2 environment made of PyPI's
ros-jazzy-* wheels, which do not include it. rosidl's own generators (C, Python, and the C, Fast
DDS and introspection type supports; all in the wheels) write the sources, the system C/C++
compiler builds the libraries and extension modules a colcon build would install, laid out as
the wheels lay out theirs (<prefix>/lib, site-packages/tf2_msgs). `make ros2-deps` runs it:

    .venv-ros2/bin/python ros/ros2/build_tf2_msgs.py .venv-ros2

The IDL is written by hand (tf2_msgs/msg/TFMessage.idl names the upstream file and commit):
rosidl_adapter's .msg translation needs catkin_pkg, which the wheels do not bring."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

PACKAGE = "tf2_msgs"
HERE = Path(__file__).resolve().parent
DEPENDENCIES = ("geometry_msgs", "std_msgs", "builtin_interfaces")
GENERATORS = ("c", "py", "typesupport_c", "fastrtps_c", "introspection_c")


def run(command: list[str]) -> None:
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode:
        sys.exit(
            f"build_tf2_msgs: {command[0]} -o {command[command.index('-o') + 1]} failed:\n"
            f"{done.stderr[-3000:]}"
        )


def generate(prefix: Path, out: Path) -> None:
    from rosidl_generator_c.cli import GenerateC
    from rosidl_generator_py.cli import GeneratePython
    from rosidl_typesupport_c.cli import GenerateCTypesupport
    from rosidl_typesupport_fastrtps_c.cli import GenerateFastRTPSCTypesupport
    from rosidl_typesupport_introspection_c.cli import GenerateIntrospectionCTypesupport

    files = [f"{HERE / PACKAGE}:msg/TFMessage.idl"]
    extensions = (
        GenerateC,
        GeneratePython,
        GenerateCTypesupport,
        GenerateFastRTPSCTypesupport,
        GenerateIntrospectionCTypesupport,
    )
    for name, extension in zip(GENERATORS, extensions):
        extension(name).generate(PACKAGE, files, [str(prefix / "share")], output_path=out / name)
    # One include tree of every generated header, as <package>/msg/...
    for name in GENERATORS:
        for header in (out / name).rglob("*.h*"):
            target = out / "include" / PACKAGE / header.relative_to(out / name)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(header, target)


def build(prefix: Path) -> None:
    import numpy

    site = Path(sysconfig.get_paths()["purelib"])
    out = Path(tempfile.mkdtemp(prefix="seater-tf2-msgs-"))
    generate(prefix, out)
    lib = prefix / "lib"
    includes = [out / "include", prefix / "include"] + sorted(
        p for p in (prefix / "include").iterdir() if p.is_dir()
    )
    includes += [Path(sysconfig.get_paths()["include"]), Path(numpy.get_include())]
    flags = ["-shared", "-fPIC", "-O2", *(f"-I{p}" for p in includes), f"-L{lib}"]

    def deps(suffix: str) -> list[str]:
        return [f"{d}__{suffix}" for d in DEPENDENCIES]

    def compile_(target: Path, folder: str, links: list[str]) -> None:
        sources = sorted(str(p) for p in (out / folder).rglob("*.c*") if p.suffix in (".c", ".cpp"))
        compiler = "g++" if any(s.endswith(".cpp") for s in sources) else "gcc"
        run([compiler, *flags, *sources, "-o", str(target), *(f"-l{x}" for x in links)])

    name = f"lib{PACKAGE}__"
    compile_(
        lib / f"{name}rosidl_generator_c.so",
        "c",
        [*deps("rosidl_generator_c"), "rosidl_runtime_c", "rcutils"],
    )
    generator_c = [f"{PACKAGE}__rosidl_generator_c", "rosidl_runtime_c", "rcutils"]
    compile_(
        lib / f"{name}rosidl_typesupport_fastrtps_c.so",
        "fastrtps_c",
        [
            *generator_c,
            *deps("rosidl_typesupport_fastrtps_c"),
            *deps("rosidl_generator_c"),
            "rosidl_typesupport_fastrtps_c",
            "rosidl_typesupport_fastrtps_cpp",
            "fastcdr",
        ],
    )
    compile_(
        lib / f"{name}rosidl_typesupport_introspection_c.so",
        "introspection_c",
        [*generator_c, *deps("rosidl_typesupport_introspection_c"), "rosidl_typesupport_introspection_c"],
    )
    compile_(
        lib / f"{name}rosidl_typesupport_c.so",
        "typesupport_c",
        [*generator_c, *deps("rosidl_typesupport_c"), "rosidl_typesupport_c"],
    )
    # The Python side: the message's C conversions, then one extension module per type support.
    py = out / "py"
    run(
        [
            "gcc",
            *flags,
            *map(str, sorted((py / "msg").glob("*_s.c"))),
            "-o",
            str(lib / f"{name}rosidl_generator_py.so"),
            *(f"-l{x}" for x in [*generator_c, *deps("rosidl_generator_py"), *deps("rosidl_generator_c")]),
        ]
    )
    package = site / PACKAGE
    shutil.rmtree(package, ignore_errors=True)
    (package / "msg").mkdir(parents=True)
    for source in (py / "msg").glob("*.py"):
        shutil.copy(source, package / "msg" / source.name)
    (package / "__init__.py").write_text("")
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    for entry in sorted(py.glob(f"_{PACKAGE}_s.ep.*.c")):
        support = entry.name.split(".")[2]
        links = [f"{PACKAGE}__rosidl_generator_py", f"{PACKAGE}__{support}", *generator_c]
        target = package / f"{PACKAGE}_s__{support}{suffix}"
        run(["gcc", *flags, str(entry), "-o", str(target), *(f"-l{x}" for x in links)])
    # ament's index: the package and its interfaces, as a colcon install registers them.
    index = prefix / "share" / "ament_index" / "resource_index"
    for kind, text in (("packages", ""), ("rosidl_interfaces", "msg/TFMessage.idl\n")):
        (index / kind).mkdir(parents=True, exist_ok=True)
        (index / kind / PACKAGE).write_text(text)
    share = prefix / "share" / PACKAGE / "msg"
    share.mkdir(parents=True, exist_ok=True)
    shutil.copy(HERE / PACKAGE / "msg" / "TFMessage.idl", share)
    shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    import logging

    # The wheels register rosidl's entry points twice (dist-info and egg-info): harmless, and
    # rosidl_cli warns of each duplicate.
    logging.getLogger("rosidl_cli.entry_points").setLevel(logging.ERROR)
    os.environ.setdefault("AMENT_PREFIX_PATH", str(Path(sys.argv[1]).resolve()))
    build(Path(sys.argv[1]).resolve())
