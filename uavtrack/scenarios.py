"""``uavtrack scenarios``: write random scenario files drawn from a family (uavtrack/families.py),
and list the shipped families.

Files are named ``FAMILY-SEED-INDEX.yaml`` (the scenario's ``name`` is the same stem) and carry,
under the ignored key ``x-generated``, the family, seed and index they were drawn with and the
scenario's features (uavtrack/families.py ``features``), which sweeps record. A file that
already exists with other content is never overwritten without ``--force``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from planner.config import ConfigError, scenario_from_mapping
from uavtrack.config_io import read_yaml
from uavtrack.families import Family, FamilyError, features, generate

#: The shipped families (docs/scenario-families.md).
FAMILY_DIR = Path(__file__).resolve().parents[1] / "configs" / "families"


def shipped_families() -> list[str]:
    return sorted(p.stem for p in FAMILY_DIR.glob("*.yaml"))


def load_family(name_or_path: str) -> Family:
    """A shipped family by name, or a family file by path."""
    path = Path(name_or_path)
    if not path.suffix:
        path = FAMILY_DIR / f"{name_or_path}.yaml"
        if not path.exists():
            raise ConfigError(
                f"--family {name_or_path}: no such family (shipped: {', '.join(shipped_families())};"
                " or give a family file's path)"
            )
    _, data = read_yaml(path)
    try:
        return Family.from_mapping(data, str(path))
    except FamilyError as exc:
        raise ConfigError(str(exc)) from None


def scenario_text(family: Family, seed: int, index: int) -> tuple[str, str]:
    """Scenario ``index`` of ``seed`` in ``family``: its file stem and its YAML text."""
    stem = f"{family.name}-{seed}-{index:03d}"
    try:
        mapping: dict[str, Any] = generate(family, np.random.default_rng([seed, index]), stem)
    except FamilyError as exc:
        raise ConfigError(str(exc)) from None
    scenario = scenario_from_mapping(mapping, stem)
    mapping["x-generated"] = {"family": family.name, "seed": seed, "index": index,
                              "features": features(scenario)}  # fmt: skip
    header = (f"# Drawn by `uavtrack scenarios generate --family {family.name} --seed {seed}`"
              f" (index {index}); docs/scenario-families.md.\n")  # fmt: skip
    return stem, header + yaml.dump(mapping, Dumper=_Dumper, sort_keys=False, width=100)


class _Dumper(yaml.SafeDumper):
    """Points and lists of points on one line (``[x, y]``, ``[[x, y], ...]``), as the
    hand-written scenario files have them."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> Any:
    flat = all(not isinstance(v, (dict, list)) for v in data)
    points = all(isinstance(v, list) and all(not isinstance(w, (dict, list)) for w in v)
                 for v in data)  # fmt: skip
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data,
                                     flow_style=bool(data) and (flat or points))  # fmt: skip


_Dumper.add_representer(list, _represent_list)


def write_scenarios(
    family: Family, seed: int, count: int, out: Path, force: bool = False, progress: bool = True
) -> list[Path]:
    """Write ``count`` scenarios of ``family`` drawn with ``seed`` into ``out``; the paths."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot create: {exc.strerror or exc}") from None
    texts = [scenario_text(family, seed, k) for k in _bar(range(count), progress, family.name)]
    paths = []
    for stem, text in texts:  # every file drawn before any is written: all or none refused
        path = out / f"{stem}.yaml"
        if path.is_dir():
            raise ConfigError(f"{path}: is a folder; a scenario file goes there")
        if path.exists() and not force and _read(path) != text:
            raise ConfigError(f"{path}: exists with other content; --force overwrites it")
        paths.append(path)
    for path, (_, text) in zip(paths, texts, strict=True):
        try:
            path.write_text(text, encoding="utf-8")
        except OSError as exc:
            raise ConfigError(f"{path}: cannot write: {exc.strerror or exc}") from None
    return paths


def _read(path: Path) -> str | None:
    """An existing file's text; None if it cannot be read as text (then it differs)."""
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None


def _bar(items: range, progress: bool, what: str) -> Any:
    if not progress or len(items) < 20 or not sys.stderr.isatty():
        return items
    from tqdm import tqdm

    return tqdm(items, desc=f"drawing {what}", unit="scenario", file=sys.stderr)
