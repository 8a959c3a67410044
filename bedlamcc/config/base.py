"""Shared machinery of the YAML configs (dataset, body, training): strict pydantic sections,
YAML reading, ``key.path=value`` overrides, and error messages that name the key, the value,
what is allowed and a "did you mean".

What a config file may hold (``validate_model``): numbers are numbers (the string "0.8" is
refused; a YAML integer is a valid float), never NaN or infinite (anywhere, tuples and lists
included), booleans are ``true``/``false`` only, and a mapping never repeats a key. The limits
of the dataset config's numbers, with their reasons, are in ``bedlamcc.config.bounds``.
"""
from __future__ import annotations

import difflib
import json
from pathlib import Path
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError

from bedlamcc.config.bounds import limit_at, ordered_range  # noqa: F401  (ordered_range re-exported)
from bedlamcc.config.yaml_io import YAML_ERRORS, describe_yaml_error, load_yaml_text
from bedlamcc.errors import ConfigError  # noqa: F401  (re-exported: configs raise it)


class Strict(BaseModel):
    """Base for config sections: unknown keys are errors, values are validated on assignment,
    NaN and infinities are refused in every float (nested in tuples and lists too)."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)


NonNegativeRange = Annotated[
    tuple[Annotated[float, Field(ge=0.0)], Annotated[float, Field(ge=0.0)]],
    AfterValidator(ordered_range),
]
"""[low, high] with 0 <= low <= high, sampled uniformly (strengths, intensities)."""

UnitRange = Annotated[
    tuple[Annotated[float, Field(ge=0.0, le=1.0)], Annotated[float, Field(ge=0.0, le=1.0)]],
    AfterValidator(ordered_range),
]
"""[low, high] within [0, 1], sampled uniformly (probabilities, colour channels, phenotypes)."""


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
    """Load a config file: UTF-8 text holding one YAML mapping without repeated keys.

    ConfigError naming the file for bytes that are not UTF-8, YAML errors (with line and
    column), an empty document and anything but a mapping at the top."""
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as error:
        raise ConfigError(f"{path}: not UTF-8 text (byte {error.start}: "
                          f"{error.object[error.start:error.start + 1]!r})") from None
    except OSError as error:
        raise ConfigError(f"{path}: cannot be read ({error.strerror})") from None
    try:
        data = load_yaml_text(text)
    except YAML_ERRORS as error:
        raise ConfigError(f"{path}: not valid YAML: {describe_yaml_error(error)}") from None
    if data is None:
        raise ConfigError(f"{path}: the file is empty (no keys); write at least one key, "
                          f"e.g. name: my-dataset")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of keys, got {type(data).__name__}")
    return data


def apply_override(data: dict[str, Any], assignment: str) -> None:
    """Apply ``a.b.c=value`` in place; the value is parsed as YAML (numbers, lists, null)."""
    if "=" not in assignment:
        raise ConfigError(f"override {assignment!r} must look like key.path=value")
    key, raw = assignment.split("=", 1)
    parts = key.strip().split(".")
    if not all(parts):
        raise ConfigError(f"override {assignment!r}: empty key name in {key!r}")
    node = data
    for part in parts[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(f"override {key!r}: {part!r} is a value, not a section")
        node = child
    try:
        node[parts[-1]] = load_yaml_text(raw)
    except YAML_ERRORS as error:
        raise ConfigError(f"--set {assignment!r}: the value is not valid YAML: "
                          f"{describe_yaml_error(error)}") from None


def validate_model(model: type[BaseModel], data: dict[str, Any], source: str):
    """Validate a mapping into ``model`` strictly (see the module docstring); ConfigError on
    one line for one problem, else one line per problem.

    The mapping goes through JSON so that pydantic's strict mode sees YAML's lists as tuples
    and its strings as paths, while refusing strings for numbers and integers for booleans."""
    try:
        text = to_json(data)
    except ConfigError as error:
        raise ConfigError(f"{source}: {error}") from None
    try:
        return model.model_validate_json(text, strict=True)
    except ValidationError as error:
        lines = [describe_error(model, item) for item in error.errors()]
        if len(lines) == 1:
            raise ConfigError(f"{source}: {lines[0]}") from None
        raise ConfigError(f"{source}: {len(lines)} problem(s)\n  " + "\n  ".join(lines)) from None


MAX_CONFIG_NODES = 100_000
"""Most values (scalars, lists, mappings) a config may hold; YAML aliases can expand a short
text into billions, and a recursive alias into infinitely many."""


def to_json(data: Any) -> str:
    """``data`` as JSON text: mapping keys become strings, NaN/inf stay (to be refused by name),
    values JSON has no type for (dates, bytes, sets, paths) become their ``str``. ConfigError
    for a recursive structure or one of more than ``MAX_CONFIG_NODES`` values."""
    budget = [MAX_CONFIG_NODES]
    return json.dumps(_jsonable(data, budget, ()), allow_nan=True, default=str)


def _jsonable(value: Any, budget: list[int], path: tuple[int, ...]) -> Any:
    budget[0] -= 1
    if budget[0] < 0:
        raise ConfigError(f"the config holds more than {MAX_CONFIG_NODES} values "
                          "(YAML aliases expanding?)")
    if not isinstance(value, (dict, list, tuple)):
        return value
    if id(value) in path:
        raise ConfigError("the config contains itself (a recursive YAML alias)")
    inner = (*path, id(value))
    if isinstance(value, dict):
        return {str(key): _jsonable(item, budget, inner) for key, item in value.items()}
    return [_jsonable(item, budget, inner) for item in value]


BOUND_ERRORS = {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}
"""pydantic's error types of a number outside its bounds (the message adds the Limit)."""


def describe_error(model: type[BaseModel], item: dict[str, Any]) -> str:
    """One line for one pydantic error: key, value, what is allowed, did-you-mean; for a number
    out of bounds also its ``Limit`` (range, unit, reason: ``bedlamcc.config.bounds``)."""
    key = ".".join(str(p) for p in item["loc"])
    if item["type"] == "extra_forbidden":
        allowed = _fields_at(model, item["loc"][:-1])
        close = difflib.get_close_matches(str(item["loc"][-1]), allowed, n=1)
        hint = f" (did you mean {'.'.join([*map(str, item['loc'][:-1]), close[0]])!r}?)" if close else ""
        return f"{key}: unknown key{hint}; allowed here: {allowed}"
    message = item["msg"].removeprefix("Value error, ")
    if item["type"] in BOUND_ERRORS and (limit := limit_at(model, item["loc"])):
        return f"{key}: {message} (got {item.get('input')!r}); {limit.describe()}"
    if isinstance(item.get("input"), dict) and _fields_at(model, item["loc"]):
        # a section's own check (a relation between its keys): the message names them
        return f"{key}: {message}" if key else message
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
