"""Training a Q policy in the in-process simulator (Sect. 4 and 5: 500 cycles of 80 steps).

Cycle c flies the scenario (of several, scenario c mod K, in the order given: a policy for any
map learns on all of them in turn) for ``steps`` decision steps from its start with world seed
``seeds[c]`` (seeds disjoint from every evaluation range: see :data:`TRAINING_SEED_BASE`),
learning as it flies, then closes the cycle: the last step's own reward of eq. (29) from where
the UAVs ended, plus the Φ-band term (eq. 29-30). The exploration
rate starts at the paper's 1/8 ("probability of the initial action selection") and falls
linearly to 0 over the cycles. Same arguments, same tables.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from planner.config import Scenario
from planner.learn.joint_choice import KIND as JOINT_KIND
from planner.learn.joint_choice import JointChoicePolicy
from planner.learn.nashq import QPolicy
from planner.sim.simulator import Simulator

#: Training seeds are TRAINING_SEED_BASE + seed * 100_000 + cycle: never 0-99_999, where the
#: evaluation seeds (0-19, 100-119, 1000-1049) live.
TRAINING_SEED_BASE = 1_000_000


@dataclass(frozen=True)
class TrainingResult:
    policy: QPolicy | JointChoicePolicy
    seeds: tuple[int, ...]
    average_q: tuple[float, ...]  # per cycle: mean Q of the (state, action) entries taken
    mean_reward_phi: tuple[float, ...]  # per cycle: Φ, the total sensing performance


def training_seeds(seed: int, cycles: int) -> list[int]:
    return [TRAINING_SEED_BASE + seed * 100_000 + c for c in range(cycles)]


def train(
    scenario: Scenario | Sequence[Scenario],
    kind: str,
    cycles: int,
    steps: int,
    seed: int,
    sigma: float,
    gamma: float,
    epsilon0: float,
    progress: Callable[[int, int, float], None] | None = None,
    trust_deg: float = 180.0,
    general: bool = False,
    commit_steps: int = 1,
    min_visits: int = 0,
) -> TrainingResult:
    """``general``: learn in the state space for any map (planner.learn.nashq.StateSpace);
    required when there is more than one scenario (their maps' sections differ). ``kind``
    ``nashq-joint`` learns the choices of planner/learn/joint_choice.py (its state space is
    for any map; ``trust_deg`` does not apply; ``commit_steps`` and ``min_visits`` are its
    own)."""
    scenarios = [scenario] if isinstance(scenario, Scenario) else list(scenario)
    if not scenarios:
        raise ValueError("training needs at least one scenario")
    joint = kind == JOINT_KIND
    if len(scenarios) > 1 and not (general or joint):
        raise ValueError("training on several scenarios needs the state space for any map")
    sims = [Simulator(s) for s in scenarios]
    policy: QPolicy | JointChoicePolicy = (
        JointChoicePolicy(
            learning=True, sigma=sigma, gamma=gamma, commit_steps=commit_steps,
            min_visits=min_visits,
        )
        if joint
        else QPolicy(
            kind=kind, learning=True, sigma=sigma, gamma=gamma, trust_deg=trust_deg,
            general=general,
        )
    )  # fmt: skip
    seeds = training_seeds(seed, cycles)
    avg_q: list[float] = []
    phis: list[float] = []
    for c, world_seed in enumerate(seeds):
        policy.epsilon = epsilon0 * (1.0 - c / max(cycles, 1))
        policy.taken_q = []
        record = sims[c % len(sims)].run(policy, world_seed, steps=steps)
        phi = float(record.sensing.sum())
        policy.finish_cycle(phi, record.uav_position_m[-1])
        avg_q.append(float(np.mean(policy.taken_q)) if policy.taken_q else 0.0)
        phis.append(phi)
        if progress is not None:
            progress(c + 1, cycles, avg_q[-1])
    policy.learning = False
    policy.epsilon = 0.0
    return TrainingResult(policy, tuple(seeds), tuple(avg_q), tuple(phis))
