"""The worked examples of docs/extending.md, run as written so the guide cannot rot.

Every ```python block of the page runs in order in one namespace, as a reader would paste them,
with its own line numbers in tracebacks; the test_ functions the page defines are collected as
this module's tests.
"""

import re
from pathlib import Path

GUIDE = Path(__file__).resolve().parent.parent / "docs" / "extending.md"
PYTHON_BLOCK = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)


def guide_namespace() -> dict:
    text = GUIDE.read_text(encoding="utf-8")
    namespace: dict = {"__name__": "docs_extending"}
    for block in PYTHON_BLOCK.finditer(text):
        first_line = text.count("\n", 0, block.start(1))
        # Blank lines in front keep the page's line numbers in tracebacks.
        exec(compile("\n" * first_line + block.group(1), str(GUIDE), "exec"), namespace)
    return namespace


GUIDE_NAMESPACE = guide_namespace()
GUIDE_TESTS = {name: value for name, value in GUIDE_NAMESPACE.items() if name.startswith("test_")}
globals().update(GUIDE_TESTS)


def test_the_guide_has_a_tested_example_of_each_extension():
    text = GUIDE.read_text(encoding="utf-8")
    parts = re.split(r"^## (.+)$", text, flags=re.MULTILINE)[1:]
    sections = dict(zip(parts[::2], parts[1::2]))
    assert list(sections) == ["A controller", "A plant", "A metric", "A scenario kind", "A report section"]
    for title, body in sections.items():
        tests = [
            name
            for block in PYTHON_BLOCK.findall(body)
            for name in re.findall(r"^def (test_\w+)", block, re.MULTILINE)
        ]
        assert tests and all(name in GUIDE_TESTS for name in tests), title
    for example in ("GoToGoal", "SlippingPlant", "path_length", "RingScenario", "steps_section"):
        assert example in GUIDE_NAMESPACE, example
