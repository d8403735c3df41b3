"""Validation errors in the bench's words: one line naming the file and the field, from pydantic's
errors."""

from __future__ import annotations

import math
import re
import typing
from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel, ValidationError

from hil.errors import BadInputError

M = typing.TypeVar("M", bound=BaseModel)


class ScenarioError(BadInputError):
    """A scenario file that cannot be run; the message names the file and the field."""


def _where(loc: tuple, entry: bool = False) -> str:
    """A field's dotted name; an entry of a list of tables numbered from 1 (`timeline[2].arrival`; with
    `entry`, the last part is such an entry), a vector's component left out (its message says how many
    it must have)."""
    said = ""
    for k, part in enumerate(loc):
        if not isinstance(part, int):
            said += ("." if said else "") + str(part)
        elif entry or (k + 1 < len(loc) and not isinstance(loc[k + 1], int)):
            said += f"[{part + 1}]"
    return said


_BOUNDS = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}
_KINDS = {  # pydantic error type: what it means for a field, given the value it got
    **dict.fromkeys(("float_type", "float_parsing", "finite_number"), "must be a finite number, got {given!r}"),
    **dict.fromkeys(("int_type", "int_from_float", "int_parsing"), "must be int, got {given!r}"),
    **dict.fromkeys(("bool_type", "bool_parsing"), "must be bool, got {given!r}"),
    "string_type": "must be a string, got {given!r}",
    **dict.fromkeys(("tuple_type", "list_type"), "must be a list, got {given!r}"),
    **dict.fromkeys(("too_long", "too_short"), "must have {length} components, got {actual}"),
    "literal_error": "must be {expected}, got {given!r}",
}


def shown_bound(bound: float, upper: bool) -> str:
    """A bound as a message shows it: exact when 10 digits hold it, else at 7 digits rounded inwards, so a
    value the message allows is allowed (1 / 1.048575 s shows as >= 0.9536753, not 0.9536752)."""
    for digits in (".7g", ".10g"):
        if float(exact := format(bound, digits)) == bound:
            return exact
    scale = 10.0 ** (6 - math.floor(math.log10(abs(bound))))
    return format((math.floor if upper else math.ceil)(bound * scale) / scale, ".7g")


def _explain(error: dict, section: type[BaseModel], components: int = 3) -> str:
    """One pydantic error as one line in this bench's words."""
    loc, kind, given = tuple(error["loc"]), error["type"], error.get("input")
    field, ctx = _where(loc), error.get("ctx") or {}
    if kind == "missing":
        return f"{field} must have {components} components" if loc and isinstance(loc[-1], int) \
            else f"missing field {field}"
    if kind == "extra_forbidden":
        return f"unknown key {field} (expected one of: {', '.join(_fields_at(section, loc[:-1]))})"
    if kind in _BOUNDS:
        bound = next(iter(ctx.values()))
        shown = bound if isinstance(bound, int) else shown_bound(bound, upper=kind.startswith("less"))
        return f"{field} must be {_BOUNDS[kind]} {shown}, got {given!r}"
    if kind in _KINDS:
        return f"{field} " + _KINDS[kind].format(given=given, expected=ctx.get("expected"), actual=ctx.get(
            "actual_length"), length=ctx.get("max_length", ctx.get("min_length")))
    if kind == "value_error":
        field = _where(loc, entry=True)  # a table's own check: the entry it is of a list of tables
        text = str(ctx.get("error", error["msg"]))
        inner, colon, reason = text.partition(": ")
        if colon and re.fullmatch(r"[A-Za-z_]\w*(\.\w+)*", inner):
            return f"{'.'.join(filter(None, [field, inner]))} {reason}"
        return f"{field} {text}" if field else text
    return f"{field}: {error['msg']}"


def _fields_at(section: type[BaseModel], loc: tuple) -> list[str]:
    for part in loc:
        if isinstance(part, int):
            continue
        annotation = section.model_fields[str(part)].annotation
        options = [annotation, *getattr(annotation, "__args__", ())]
        models = [o for o in options if isinstance(o, type) and issubclass(o, BaseModel)]
        section = models[0] if models else section
    return sorted(section.model_fields)


def validated(model: type[M], data: Mapping[str, Any], source: str) -> M:
    """`data` as a `model` (a scenario, a campaign); ScenarioError naming `source` and the first bad field."""
    try:
        return model.model_validate(dict(data))
    except ValidationError as error:
        errors = typing.cast(list[dict], error.errors(include_url=False))
        first = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])  # a typo before what it hid
        # a short vector gives one "missing" error per absent component: say how many it must have
        components = 1 + max(e["loc"][-1] for e in errors if e["type"] == first["type"]
                             and e["loc"][:-1] == first["loc"][:-1] and isinstance(e["loc"][-1], int)) \
            if first["loc"] and isinstance(first["loc"][-1], int) else 0
        raise ScenarioError(f"{source}: {_explain(first, model, components)}") from None
