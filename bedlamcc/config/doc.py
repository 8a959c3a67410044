"""A resolved config as YAML with every key's description (and unit) as a comment above it
(``bedlamcc config PRESET``), so users need not read the source; a number's comment ends with
its allowed range (``bedlamcc.config.bounds``). The YAML loads back into the same config:
comments are the only addition."""
from __future__ import annotations

import inspect
import textwrap

import yaml
from pydantic import BaseModel

from bedlamcc.config.bounds import limits

WIDTH = 96


def annotated_yaml(config: BaseModel, header: str = "") -> str:
    """``config`` (any pydantic config section) as commented YAML; ``header`` goes on top."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    lines += _section_lines(config, indent=0)
    return "\n".join(lines) + "\n"


def _section_lines(section: BaseModel, indent: int) -> list[str]:
    lines: list[str] = []
    table = limits(type(section))
    for name, field in type(section).model_fields.items():
        value = getattr(section, name)
        if isinstance(value, BaseModel):
            lines += _comment(_summary(type(value)), indent)
            lines.append(" " * indent + f"{name}:")
            lines += _section_lines(value, indent + 2)
        else:
            limit = table.get(name) or table.get(f"{name}.0") or table.get(f"{name}.*")
            text = " ".join(filter(None, [field.description, limit and f"({limit.allowed()})"]))
            lines += _comment(text, indent)
            lines.append(" " * indent + f"{name}: {_flow(section.model_dump(mode='json')[name])}")
    return lines


def _summary(model: type[BaseModel]) -> str:
    """The first paragraph of a section's docstring, on one line."""
    doc = inspect.getdoc(model) or ""
    return " ".join(doc.split("\n\n")[0].split())


def _comment(text: str, indent: int) -> list[str]:
    if not text:
        return []
    pad = " " * indent + "# "
    return textwrap.wrap(text, WIDTH - len(pad), initial_indent=pad, subsequent_indent=pad)


def _flow(value) -> str:
    """A JSON-type value as one line of YAML (lists and mappings in flow style)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=10_000, allow_unicode=True)
    return text.removesuffix("\n").removesuffix("\n...").strip()
