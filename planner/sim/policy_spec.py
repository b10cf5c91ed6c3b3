"""A policy and its settings as one string: ``NAME`` or ``NAME:key=value:key=value``.

A sweep compares policies across maps; a researcher who wants to know what one setting does
(the look-ahead's horizon, a line of sight in its score, an ablation of the paper's parts)
names the variant beside the policy it varies, e.g. ``lookahead,lookahead:line_of_sight=true``.
Each spec has one canonical text (its settings in key order, values written one way), which
is what a record names, so a sweep resumed with the same settings written differently runs
nothing twice.

The settings are the catalogue's own switches, by the names of their fields:

- every policy but ``passive``: the ablations of :class:`planner.sim.factory.PolicyOptions`
  (``use_mda``, ``use_intent``, ``use_relay``, ``use_acquisition``: Sect. 3's MDA-Voronoi of
  eq. 15-18, intent of eq. 8-13, relay planning and acquisition; ``relay_error``;
  ``keep_held``, ``relay_needs_spare``);
- the learned ``nashq`` / ``iql`` and their controls: ``trust_deg``;
- ``lookahead`` (planner/tactics/lookahead.py): ``horizon_steps``, ``samples``, ``growth``
  (κ of σ(t)), ``switch_margin``, ``targets_per_uav``, ``line_of_sight``,
  ``route_rollouts``, ``balanced_samples``, and ``draw`` (another draw of its samples: the
  same planner, to measure what chance alone moves, e.g. ``lookahead,lookahead:draw=1``).

>>> spec = parse_policy_spec("lookahead:switch_margin=2:line_of_sight=yes")
>>> spec.name, spec.text
('lookahead', 'lookahead:line_of_sight=true:switch_margin=2')
>>> parse_policy_spec("strategy").text
'strategy'
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

from planner.sim.factory import CONTROLS, LEARNED, POLICIES, PolicyOptions
from planner.tactics.strategy_policy import RELAY_ERRORS

Value = bool | int | float | str

_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")


class PolicySpecError(ValueError):
    """A policy spec that cannot be read; the message is one line and names the spec."""


def _bool(text: str) -> bool:
    low = text.lower()
    if low in _TRUE:
        return True
    if low in _FALSE:
        return False
    raise ValueError("expected true or false")


def _whole_number(text: str, least: int) -> int:
    expected = f"expected a whole number >= {least}"
    try:
        value = int(text)
    except ValueError:
        raise ValueError(expected) from None
    if value < least:
        raise ValueError(expected)
    return value


def _count(text: str) -> int:
    return _whole_number(text, 1)


def _whole(text: str) -> int:
    return _whole_number(text, 0)


def _number(text: str, expected: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(expected) from None


def _non_negative(text: str) -> float:
    value = _number(text, "expected a number >= 0")
    if not math.isfinite(value) or value < 0.0:
        raise ValueError("expected a number >= 0")
    return value


def _degrees(text: str) -> float:
    value = _number(text, "expected degrees in [0, 180]")
    if not 0.0 <= value <= 180.0:  # also refuses nan
        raise ValueError("expected degrees in [0, 180]")
    return value


def _relay_error(text: str) -> str:
    if text not in RELAY_ERRORS:
        raise ValueError(f"expected one of {', '.join(RELAY_ERRORS)}")
    return text


#: The policies built on the strategy policy (the ablations apply to them): all but passive.
ON_STRATEGY = tuple(name for name in POLICIES if name != "passive")
#: The policies that fly a Q table of heading changes inside a trust region.
WITH_TRUST = LEARNED + tuple(CONTROLS)

#: Setting -> (how its value is read, the policies it applies to, where it goes).
SETTINGS: dict[str, tuple[Callable[[str], Value], tuple[str, ...], str]] = {
    "use_mda": (_bool, ON_STRATEGY, "options"),
    "use_intent": (_bool, ON_STRATEGY, "options"),
    "use_relay": (_bool, ON_STRATEGY, "options"),
    "use_acquisition": (_bool, ON_STRATEGY, "options"),
    "relay_error": (_relay_error, ON_STRATEGY, "options"),
    "keep_held": (_bool, ON_STRATEGY, "options"),
    "relay_needs_spare": (_bool, ON_STRATEGY, "options"),
    "trust_deg": (_degrees, WITH_TRUST, "options"),
    "horizon_steps": (_count, ("lookahead",), "lookahead"),
    "samples": (_count, ("lookahead",), "lookahead"),
    "growth": (_non_negative, ("lookahead",), "lookahead"),
    "switch_margin": (_non_negative, ("lookahead",), "lookahead"),
    "targets_per_uav": (_count, ("lookahead",), "lookahead"),
    "line_of_sight": (_bool, ("lookahead",), "lookahead"),
    "route_rollouts": (_bool, ("lookahead",), "lookahead"),
    "balanced_samples": (_bool, ("lookahead",), "lookahead"),
    "draw": (_whole, ("lookahead",), "lookahead"),
}


def _written(value: Value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}" if float(f"{value:g}") == value else repr(value)
    return str(value)


@dataclass(frozen=True)
class PolicySpec:
    """A policy name and its settings, in key order."""

    name: str
    settings: tuple[tuple[str, Value], ...] = ()

    @property
    def text(self) -> str:
        """The canonical spec: the name, then ``:key=value`` per setting in key order."""
        return ":".join([self.name, *(f"{k}={_written(v)}" for k, v in self.settings)])

    def options(self, base: PolicyOptions | None = None) -> PolicyOptions:
        """``base`` with these settings: the ablations and ``trust_deg`` in its fields, the
        look-ahead's in ``lookahead``."""
        fields = {k: v for k, v in self.settings if SETTINGS[k][2] == "options"}
        ahead = tuple((k, v) for k, v in self.settings if SETTINGS[k][2] == "lookahead")
        return replace(base or PolicyOptions(), **fields, lookahead=ahead)  # type: ignore[arg-type]


def parse_policy_spec(text: str, names: tuple[str, ...] | None = None) -> PolicySpec:
    """Read ``NAME[:key=value]...``; ``names``: the policies there are (None: any name).

    >>> try:
    ...     parse_policy_spec("lookahead:horizon_steps=0")
    ... except PolicySpecError as exc:
    ...     print(exc)
    lookahead:horizon_steps=0: horizon_steps: expected a whole number >= 1
    """
    parts = text.strip().split(":")
    name = parts[0].strip()
    if not name:
        raise PolicySpecError(f"{text!r}: no policy name before the settings")
    if names is not None and name not in names:
        raise PolicySpecError(f"{text}: unknown policy {name!r}; available: {', '.join(names)}")
    settings: dict[str, Value] = {}
    for part in parts[1:]:
        key, eq, raw = (s.strip() for s in part.partition("="))
        if not eq or not key or not raw:
            raise PolicySpecError(f"{text}: {part!r}: expected key=value")
        if key not in SETTINGS:
            raise PolicySpecError(
                f"{text}: unknown setting {key!r}; settings: {', '.join(SETTINGS)}"
            )
        read, applies, _ = SETTINGS[key]
        if name not in applies:
            raise PolicySpecError(
                f"{text}: {key} is not a setting of {name} (only of {', '.join(applies)})"
            )
        if key in settings:
            raise PolicySpecError(f"{text}: {key} is given twice")
        try:
            settings[key] = read(raw)
        except ValueError as exc:
            raise PolicySpecError(f"{text}: {key}: {exc}") from None
    return PolicySpec(name, tuple(sorted(settings.items())))
