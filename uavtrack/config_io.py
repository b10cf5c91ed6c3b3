"""Reading scenario files: YAML on disk -> validated :class:`planner.config.Scenario`.

Every failure (missing file, unreadable file, malformed YAML, a bad field) raises
:class:`planner.config.ConfigError` with one line that names the file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from planner.config import ConfigError, Scenario, scenario_from_mapping


def load_scenario(path: str | Path) -> Scenario:
    _, data = read_yaml(path)
    return scenario_from_mapping(data, str(path))


def read_yaml(path: str | Path) -> tuple[str, Any]:
    """A YAML file's text and what it holds; every failure a one-line :class:`ConfigError`."""
    p = Path(path)
    source = str(path)
    if not p.exists():
        raise ConfigError(f"{source}: no such file")
    if p.is_dir():
        raise ConfigError(f"{source}: is a directory, not a scenario file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{source}: cannot read: {exc}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "?"
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{source}: malformed YAML at {where}: {problem}") from None
    return text, data
