"""Policy files on disk: JSON, small, versioned, tied to one scenario by its hash, or for any map.

A learned policy flies the file it is given; without one, the scenario's own shipped file
(configs/policies/<scenario>_<kind>.json) if there is one, else the shipped policy for any map
(configs/policies/general_<kind>.json)."""

from __future__ import annotations

import json
from pathlib import Path

from planner.config import Scenario
from planner.learn.joint_choice import KIND as JOINT_KIND
from planner.learn.joint_choice import JointChoicePolicy
from planner.learn.nashq import PolicyFileError, QPolicy
from planner.sim.factory import PolicyOptions, learned_kind, make_policy
from planner.sim.policy import Policy

ROOT = Path(__file__).resolve().parents[1]
POLICY_DIR = ROOT / "configs" / "policies"


def shipped_policy_path(scenario: Scenario, kind: str) -> Path:
    """configs/policies/<scenario name>_<kind>.json"""
    return POLICY_DIR / f"{scenario.name}_{kind}.json"


def policy_label(path: Path) -> str:
    """A policy file as messages and records name it: relative to the project when it lies in
    it (configs/policies/...), else as given."""
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def general_policy_path(kind: str) -> Path:
    """configs/policies/general_<kind>.json: the shipped policy for any map."""
    return POLICY_DIR / f"general_{kind}.json"


def policy_path(scenario: Scenario, kind: str, policy_file: Path | None = None) -> Path:
    """The file a learned policy of ``kind`` flies on ``scenario`` (see the module's text)."""
    if policy_file is not None:
        return Path(policy_file)
    own = shipped_policy_path(scenario, kind)
    return own if own.is_file() else general_policy_path(kind)


def load_policy(path: Path, scenario: Scenario, kind: str) -> QPolicy | JointChoicePolicy:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise PolicyFileError(
            f"{path}: no such policy file (train one with `uavtrack train`, or `make policies`)"
        ) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise PolicyFileError(f"{path}: not a policy file ({exc})") from None
    if kind == JOINT_KIND:
        return JointChoicePolicy.from_json(data, str(path))
    return QPolicy.from_json(data, scenario, str(path), kind)


def open_policy(name: str, scenario: Scenario, options: PolicyOptions | None = None) -> Policy:
    """:func:`planner.sim.factory.make_policy`, with a learned policy's file read first:
    ``options.policy_file``, or the shipped file for the scenario (:func:`policy_path`; for a
    control, the file of the kind it controls)."""
    opt = options or PolicyOptions()
    learned = None
    kind = learned_kind(name)
    if kind is not None:
        path = policy_path(scenario, kind, opt.policy_file)
        if opt.policy_file is None and not path.is_file():
            raise PolicyFileError(
                f"no policy file for {scenario.name}: neither"
                f" {policy_label(shipped_policy_path(scenario, kind))} nor"
                f" {policy_label(path)} (train one with `uavtrack train`, or `make policies`)"
            )
        learned = load_policy(path, scenario, kind)
    return make_policy(name, scenario, opt, learned=learned)


def save_policy(path: Path, data: dict[str, object]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        json.dumps(data, sort_keys=True, separators=(",", ":")) + "\n", encoding="utf-8"
    )
