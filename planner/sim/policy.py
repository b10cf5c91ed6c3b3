"""The policy interface: a snapshot in, one heading change per UAV out.

A policy is any object with a ``name``, ``reset(scenario, rng)`` called once before a run, and
``decide(snapshot)`` returning an array of shape (N,) of heading changes in radians, one per UAV in
snapshot order. The harness bounds each change to the UAV's turn limit (eq. 1), so a policy may ask
for more; it must not keep state that depends on anything but the snapshots and its ``rng``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from planner.config import Scenario
from planner.sim.snapshot import Snapshot


class PolicyFileError(ValueError):
    """A policy file that cannot be used; the message is one line."""


class Policy(Protocol):
    name: str

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None: ...

    def decide(self, snapshot: Snapshot) -> NDArray[np.float64]: ...
