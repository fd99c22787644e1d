"""docs/scenario-reference.md, generated from the schema: every key of a scenario file with its
type, default and meaning, so the schema is the one source (`make docs` rewrites the page; a test
fails when the committed page is out of date)."""

from __future__ import annotations

import ast
import inspect
import json
import textwrap

from pydantic import BaseModel

from .loading import all_models
from .schema import Scenario

_HEADER = """# Scenario file reference

Every key of a scenario YAML file, generated from the schema (`seater_bench/scenario/schema.py`) by
`make docs`: do not edit by hand. How to write a scenario: [scenarios.md](scenarios.md).
A key missing from a file takes its default; an unknown key is an error naming its line.
Two more top-level keys belong to the loader, not the schema: `extends` (other files merged under
this one's keys) and `extends_root`: [scenarios.md](scenarios.md#pieces-extends).
"""


def _type_text(prop: dict, defs: dict) -> str:
    """A short, human type for a JSON-schema property (the model name for nested sections)."""
    if "$ref" in prop:
        return f"[{prop['$ref'].split('/')[-1]}](#{prop['$ref'].split('/')[-1].lower()})"
    if "oneOf" in prop:  # a discriminated union (controller.params): one model per kind
        return " or ".join(_type_text(p, defs) for p in prop["oneOf"])
    if "anyOf" in prop:
        options = [_type_text(p, defs) for p in prop["anyOf"] if p.get("type") != "null"]
        optional = any(p.get("type") == "null" for p in prop["anyOf"])
        return " or ".join(options) + (" or null" if optional else "")
    if "enum" in prop:
        return " \\| ".join(f"`{v}`" for v in prop["enum"])
    if "const" in prop:
        return f"`{prop['const']}`"
    kind = prop.get("type", "any")
    if kind == "array":
        if "prefixItems" in prop:
            return "[" + ", ".join(_type_text(p, defs) for p in prop["prefixItems"]) + "]"
        items = prop.get("items")
        return f"list of {_type_text(items, defs)}" if items else "list"
    bounds = [
        f"{symbol} {prop[key]}"
        for key, symbol in (("gt", ">"), ("exclusiveMinimum", ">"), ("minimum", ">="), ("ge", ">="))
        if key in prop
    ]
    bounds += [f"<= {prop[key]}" for key in ("maximum", "le") if key in prop]
    return kind + (f" ({', '.join(bounds)})" if bounds else "")


def _default_text(name: str, prop: dict, required: set[str]) -> str:
    if name in required:
        return "required"
    if "default" not in prop:  # a default_factory: an empty list, or the section's own defaults
        return "see section" if "$ref" in prop else "`[]`"
    return f"`{json.dumps(prop['default'])}`"


def _section(title: str, model: dict, defs: dict) -> list[str]:
    lines = [f"## {title}", ""]
    if model.get("description"):
        lines += [" ".join(model["description"].split()), ""]
    lines += ["| key | type | default | meaning |", "|---|---|---|---|"]
    required = set(model.get("required", []))
    for name, prop in model.get("properties", {}).items():
        meaning = " ".join(prop.get("description", "").split()).replace("|", "\\|")
        lines.append(
            f"| `{name}` | {_type_text(prop, defs)} | {_default_text(name, prop, required)} | {meaning} |"
        )
    return lines + [""]


def attribute_docstrings(model: type[BaseModel]) -> dict[str, str]:
    """The string right below each field in the class bodies of `model` and its bases (the
    nearest class first), by field name: what pydantic's use_attribute_docstrings would read."""
    found: dict[str, str] = {}
    for cls in model.__mro__:
        if not (isinstance(cls, type) and issubclass(cls, BaseModel)) or cls is BaseModel:
            continue
        try:
            body = ast.parse(textwrap.dedent(inspect.getsource(cls))).body[0]
        except (OSError, TypeError):
            continue  # no source (made at run time): no docstrings
        assert isinstance(body, ast.ClassDef)
        for field, after in zip(body.body, body.body[1:]):
            if (
                isinstance(field, ast.AnnAssign)
                and isinstance(field.target, ast.Name)
                and isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)
            ):
                found.setdefault(field.target.id, inspect.cleandoc(after.value.value))
    return found


def _describe_fields(model: dict, cls: type[BaseModel]) -> None:
    """Give each property of the JSON schema `model` of `cls` its field's docstring, where its
    field has no description of its own (Field(description=...) wins, as in pydantic)."""
    docs = attribute_docstrings(cls)
    for name, info in cls.model_fields.items():
        prop = model.get("properties", {}).get(info.alias or name)
        if prop is not None and info.description is None and name in docs:
            prop["description"] = docs[name]


def scenario_reference() -> str:
    """The reference page as Markdown: the top level, then each nested section."""
    schema = Scenario.model_json_schema()
    defs = schema.get("$defs", {})
    models = all_models()
    _describe_fields(schema, Scenario)
    for name, model in defs.items():
        if name in models:
            _describe_fields(model, models[name])
    lines = [_HEADER, *_section("Scenario (top level)", schema, defs)]
    for name in sorted(defs):
        lines += _section(name, defs[name], defs)
    return "\n".join(lines).rstrip() + "\n"
