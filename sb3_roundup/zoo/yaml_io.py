"""Reading the zoo's YAML files (hyperparameter files, recipes, a run's ``args.yml`` and ``latest.yml``)
as mappings, with one-line errors."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml


def yaml_problem(err: yaml.YAMLError) -> str:
    """A YAML error in one line (PyYAML's own message spans several)."""
    mark = getattr(err, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return f"{getattr(err, 'problem', None) or type(err).__name__}{where}"


def read_mapping(path: Path, where: str, holding: str, empty: dict[str, Any] | None = None) -> dict[str, Any]:
    """``path`` read as a YAML mapping (``empty``, if given, for an empty file); bad YAML or another
    type is a one-line ``ValueError`` starting with ``where`` and saying what the file must hold."""
    try:
        value = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise ValueError(f"{where} is not valid YAML ({yaml_problem(err)})") from None
    if value is None and empty is not None:
        return empty
    if not isinstance(value, dict):
        raise ValueError(f"{where} must be a mapping {holding}, got {type(value).__name__}")
    return value
