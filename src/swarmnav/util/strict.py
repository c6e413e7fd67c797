"""The strict pydantic base of every file schema, and its one translator of validation errors.

Unknown keys are errors (with a suggestion for close misspellings); the first problem pydantic
finds becomes a one-line :class:`~swarmnav.util.errors.ScenarioError` naming the file, the
field (``follower 3: k``, ``leader.segments[2].until``, ``axes."followers.*.k"``) and the rule.
"""

from __future__ import annotations

import difflib
import typing
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, ValidationError

from .errors import ScenarioError


class Strict(BaseModel):
    """Base of every schema table: unknown keys, implicit conversions and NaN/inf refused."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def validated(model: type[BaseModel], data: Any, source: str, prefix: tuple[Any, ...] = ()) -> Any:
    """``model`` validated from ``data``, or :class:`ScenarioError` for its first problem
    (located under ``prefix``, the keys that lead to ``data`` in the file)."""
    try:
        return model.model_validate(data)
    except ValidationError as error:
        raise validation_error(error, source, model, prefix) from None


def validation_error(
    error: ValidationError, source: str, model: type[BaseModel], prefix: tuple[Any, ...] = ()
) -> ScenarioError:
    """The first problem of ``error`` (an unknown key first) as a one-line error."""
    errors = error.errors()
    first = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    return ScenarioError(source, location((*prefix, *first["loc"])), _rule(first, model))


def unknown_key(name: str, allowed: list[str]) -> str:
    """``unknown key``, with the closest of ``allowed`` suggested when one is close."""
    close = difflib.get_close_matches(str(name), allowed, n=1)
    return "unknown key" + (f" (did you mean '{close[0]}'?)" if close else "")


def location(loc: tuple[Any, ...]) -> str:
    """A pydantic location in the words of a file: follower numbers and indices 1-based,
    dotted keys quoted."""
    parts: list[str] = []
    k = 0
    while k < len(loc):
        item = loc[k]
        if item == "followers" and k + 1 < len(loc) and isinstance(loc[k + 1], int):
            parts.append(f"follower {loc[k + 1] + 1}:")
            k += 2
            continue
        if isinstance(item, int) and parts:
            parts[-1] = f"{parts[-1]}[{item + 1}]"
        elif isinstance(item, str) and "." in item:
            parts.append(f'"{item}"')
        else:
            parts.append(str(item) if str(item).isprintable() else repr(str(item)))
        k += 1
    text = ".".join(parts).replace(":.", ": ").removesuffix(":")
    return text or "(top level)"


def inner_model(annotation: Any) -> tuple[type[BaseModel] | None, bool]:
    """The model a field holds (or None for a plain value) and whether it is a list of them."""
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        return inner_model(typing.get_args(annotation)[0])
    if origin is list:
        model, _ = inner_model(typing.get_args(annotation)[0])
        return model, True
    if origin is not None:  # a union such as ``X | None``
        found = [inner_model(a) for a in typing.get_args(annotation) if a is not type(None)]
        return next((f for f in found if f[0] is not None or f[1]), (None, False))
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation, False
    return None, False


def keys_at(model: type[BaseModel], loc: tuple[Any, ...]) -> list[str]:
    """The keys allowed at ``loc`` inside ``model`` (list indices skipped)."""
    current: type[BaseModel] | None = model
    for part in loc:
        if isinstance(part, int):
            continue
        if current is None or str(part) not in current.model_fields:
            return []
        current, _ = inner_model(current.model_fields[str(part)].annotation)
    return list(current.model_fields) if current is not None else []


def _rule(error: dict[str, Any], model: type[BaseModel]) -> str:
    kind = error["type"]
    if kind == "missing":
        return "required key is missing"
    if kind == "extra_forbidden":
        return unknown_key(error["loc"][-1], keys_at(model, error["loc"][:-1]))
    if kind in ("too_short", "too_long"):
        bound = error["ctx"]["min_length" if kind == "too_short" else "max_length"]
        message = f"must have at {'least' if kind == 'too_short' else 'most'} {bound} item"
        message += "" if bound == 1 else "s"
    elif kind in _PLAIN:
        message = _PLAIN[kind]
    else:
        message = error["msg"][0].lower() + error["msg"][1:]
    if "input" in error and kind != "value_error":
        message += f" (got {_shown(error['input'])})"
    return message.removeprefix("value error, ")


_PLAIN = {
    "model_type": "must be a table",
    "model_attributes_type": "must be a table",
    "dict_type": "must be a table",
    "list_type": "must be a list",
}
"""Pydantic's messages that would name its internals, in a file's words."""


def _shown(value: Any) -> str:
    """A value as a message shows it: its repr, cut short."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
