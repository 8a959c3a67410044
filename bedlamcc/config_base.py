"""Shared machinery of the YAML configs (dataset, body, training): strict pydantic sections,
YAML reading, ``key.path=value`` overrides, and error messages that name the key, the value,
what is allowed and a "did you mean"."""
from __future__ import annotations

import difflib
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError


from bedlamcc.errors import ConfigError  # noqa: F401  (re-exported: configs raise it)


class Strict(BaseModel):
    """Base for config sections: unknown keys are errors, values are validated on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


def ordered_range(value: tuple[float, float]) -> tuple[float, float]:
    if value[0] > value[1]:
        raise ValueError(f"range must be [low, high] with low <= high, got {list(value)}")
    return value


def find_preset(name_or_path: str | Path, folder: Path, what: str = "preset") -> Path:
    """A YAML path, or the preset ``folder/{name}.yaml``; ConfigError listing presets if unknown."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise ConfigError(f"config file not found: {path}")
        return path
    candidate = folder / f"{name_or_path}.yaml"
    if not candidate.is_file():
        names = sorted(p.stem for p in folder.glob("*.yaml"))
        raise ConfigError(f"unknown {what} {str(name_or_path)!r}; presets: {names}")
    return candidate


def read_yaml(path: Path) -> dict[str, Any]:
    """Safe-load a YAML mapping; anything but a mapping at the top is an error."""
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ConfigError(f"{path}: not valid YAML: {error}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of keys, got {type(data).__name__}")
    return data


def apply_override(data: dict[str, Any], assignment: str) -> None:
    """Apply ``a.b.c=value`` in place; the value is parsed as YAML (numbers, lists, null)."""
    if "=" not in assignment:
        raise ConfigError(f"override {assignment!r} must look like key.path=value")
    key, raw = assignment.split("=", 1)
    parts = key.strip().split(".")
    node = data
    for part in parts[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(f"override {key!r}: {part!r} is a value, not a section")
        node = child
    node[parts[-1]] = yaml.safe_load(raw)


def validate_model(model: type[BaseModel], data: dict[str, Any], source: str):
    """Validate a mapping into ``model``; ConfigError with one line per problem."""
    try:
        return model.model_validate(data)
    except ValidationError as error:
        lines = [describe_error(model, item) for item in error.errors()]
        raise ConfigError(f"{source}: {len(lines)} problem(s)\n  " + "\n  ".join(lines)) from None


def describe_error(model: type[BaseModel], item: dict[str, Any]) -> str:
    """One line for one pydantic error: key, value, what is allowed, did-you-mean."""
    key = ".".join(str(p) for p in item["loc"])
    if item["type"] == "extra_forbidden":
        allowed = _fields_at(model, item["loc"][:-1])
        close = difflib.get_close_matches(str(item["loc"][-1]), allowed, n=1)
        hint = f" (did you mean {'.'.join([*map(str, item['loc'][:-1]), close[0]])!r}?)" if close else ""
        return f"{key}: unknown key{hint}; allowed here: {allowed}"
    message = item["msg"].removeprefix("Value error, ")
    return f"{key}: {message} (got {item.get('input')!r})"


def _fields_at(model: type[BaseModel], loc: tuple) -> list[str]:
    """Field names of the sub-model found by walking ``loc`` from ``model``."""
    for part in loc:
        field = model.model_fields.get(str(part))
        annotation = getattr(field, "annotation", None)
        if not (isinstance(annotation, type) and issubclass(annotation, BaseModel)):
            return []
        model = annotation
    return sorted(model.model_fields)
