"""Policy files on disk: JSON, small, versioned, tied to one scenario by its hash."""

from __future__ import annotations

import json
from pathlib import Path

from planner.config import Scenario
from planner.learn.nashq import PolicyFileError, QPolicy
from planner.sim.factory import PolicyOptions, learned_kind, make_policy
from planner.sim.policy import Policy

POLICY_DIR = Path(__file__).resolve().parents[1] / "configs" / "policies"


def shipped_policy_path(scenario: Scenario, kind: str) -> Path:
    """configs/policies/<scenario name>_<kind>.json"""
    return POLICY_DIR / f"{scenario.name}_{kind}.json"


def load_policy(path: Path, scenario: Scenario, kind: str) -> QPolicy:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise PolicyFileError(
            f"{path}: no such policy file (train one with `uavtrack train`, or `make policies`)"
        ) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise PolicyFileError(f"{path}: not a policy file ({exc})") from None
    return QPolicy.from_json(data, scenario, str(path), kind)


def open_policy(name: str, scenario: Scenario, options: PolicyOptions | None = None) -> Policy:
    """:func:`planner.sim.factory.make_policy`, with a learned policy's file read first:
    ``options.policy_file``, or the scenario's shipped file (for a control, the file of the
    kind it controls)."""
    opt = options or PolicyOptions()
    learned = None
    kind = learned_kind(name)
    if kind is not None:
        learned = load_policy(opt.policy_file or shipped_policy_path(scenario, kind), scenario, kind)
    return make_policy(name, scenario, opt, learned=learned)


def save_policy(path: Path, data: dict[str, object]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        json.dumps(data, sort_keys=True, separators=(",", ":")) + "\n", encoding="utf-8"
    )
