"""The catalogue of policies: one name -> one fresh :class:`~planner.sim.policy.Policy`.

``passive`` (the baseline of Sect. 5), ``strategy`` (Sect. 3.1-3.4 without learning),
``lookahead`` (the strategy's plan as one candidate of a joint receding-horizon choice scored by
expected coverage: planner/tactics/lookahead.py),
``route-oracle`` (the strategy told the targets' routes: a reference, not a controller),
``clairvoyant`` (parallel rollout of lookahead, strategy, passive and the look-ahead told the
plan's future on exact copies of the run: the limit beside every result, in-process only), and
the learned ``nashq`` / ``iql`` (Sect. 4), whose Q table the caller reads from a policy file
(the file I/O lives at the edge, in ``uavtrack.policy_io``) and passes in as ``learned``.
``nashq-random`` / ``iql-random`` are their controls: the same file's state space and trust
region with a uniform-random table in place of the learned one
(:func:`planner.learn.nashq.random_table_control`), so that what learning adds can be told from
what the trust region alone does. ``nashq-free`` is the paper's own setting of
Sect. 4 as an ablation: the shipped nashq table flown with the free choice among the 13 actions
of eq. (26) (no trust region round the strategy's action; the same as ``nashq`` with
``trust_deg=180``). ``nashq-joint`` is Nash-Q over the team's choices (the options of
planner/learn/joint_choice.py as the stage game's actions, issue "learning that earns its
place", part 3), read from its own kind of file; ``nashq-joint-random`` is its control, the
same file with a uniform-random table (its visit counts kept).

>>> from planner.sim.factory import POLICIES
>>> POLICIES
('passive', 'strategy', 'lookahead', 'nashq', 'iql', 'route-oracle', 'clairvoyant', 'nashq-random', 'iql-random', 'nashq-free', 'nashq-joint', 'nashq-joint-random')
>>> [learned_kind(name) for name in ("iql-random", "nashq", "nashq-free", "strategy")]
['iql', 'nashq', 'nashq', None]
>>> learned_kind("nashq-joint-random")
'nashq-joint'

"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.config import Scenario
from planner.learn.joint_choice import JointChoicePolicy
from planner.learn.nashq import PolicyFileError, QPolicy, random_table_control
from planner.sim.baselines import PassivePolicy
from planner.sim.clairvoyant import ClairvoyantPolicy, ToldLookahead
from planner.sim.policy import Policy
from planner.sim.route_oracle import RouteOraclePolicy
from planner.tactics.lookahead import LookaheadPolicy
from planner.tactics.strategy_policy import FIXED_ERROR, STRATEGY_SWITCHES, StrategyPolicy

POLICIES = (
    "passive", "strategy", "lookahead", "nashq", "iql", "route-oracle", "clairvoyant",
    "nashq-random", "iql-random", "nashq-free", "nashq-joint", "nashq-joint-random",
)  # fmt: skip
#: The clairvoyant reference rolls its bases out every this many steps (k times cheaper than at
#: every step; planner/sim/clairvoyant.py).
REFERENCE_REPLAN_STEPS = 20
#: The policies that fly a learned Q table.
LEARNED = ("nashq", "iql")
#: Each learned policy's control: its file's shape and trust region, a random table.
CONTROLS = {"nashq-random": "nashq", "iql-random": "iql"}
#: The random tables of the controls are drawn from a fresh generator of this seed: the table
#: depends only on the learned table's shape.
CONTROL_SEED = 0
#: The paper's setting as an ablation: a learned table flown with the free choice (no trust
#: region), the trust region of 180° that every shipped file is trained with.
FREE_CHOICE = {"nashq-free": "nashq"}
FREE_CHOICE_DEG = 180.0
#: Nash-Q over the team's choices and its control: each name -> the kind of file it flies.
JOINT = {"nashq-joint": "nashq-joint", "nashq-joint-random": "nashq-joint"}


def learned_kind(name: str) -> str | None:
    """The kind of policy file a policy name flies (``nashq`` / ``iql``), or None."""
    if name in JOINT:
        return JOINT[name]
    return name if name in LEARNED else CONTROLS.get(name, FREE_CHOICE.get(name))


class UnknownPolicyError(ValueError):
    """A policy name not in :data:`POLICIES`; the message is one line."""


@dataclass(frozen=True)
class PolicyOptions:
    """Ablation switches and the policy file for the learned policies."""

    use_mda: bool = True
    use_intent: bool = True
    use_relay: bool = True
    use_acquisition: bool = True
    policy_file: Path | None = None
    #: Fly a learned policy with this trust region instead of the one its file names.
    trust_deg: float | None = None
    #: The relay plans' error model: ``fixed`` or ``closed-loop`` (planner/tactics/relay.py).
    relay_error: str = FIXED_ERROR
    #: A UAV that alone has a target in its disc plans for that target only (relay.py).
    keep_held: bool = False
    #: No relay plans with as many targets as UAVs or more (relay.py).
    relay_needs_spare: bool = False
    #: The look-ahead's own settings, (field of :class:`LookaheadPolicy`, value) pairs
    #: (planner/sim/policy_spec.py); only ``lookahead`` takes them.
    lookahead: tuple[tuple[str, bool | int | float | str], ...] = ()


def make_policy(
    name: str,
    scenario: Scenario,
    options: PolicyOptions | None = None,
    *,
    learned: QPolicy | JointChoicePolicy | None = None,
) -> Policy:
    """A fresh policy named ``name``, with the ablation switches of ``options``.

    ``learned`` is the Q policy read from its file; it is required for ``nashq`` and ``iql``.
    """
    opt = options or PolicyOptions()
    if opt.lookahead and name != "lookahead":
        raise ValueError(f"policy {name!r} takes no look-ahead settings")
    if name == "passive":
        return PassivePolicy()
    def ablated(cls: type[StrategyPolicy] = StrategyPolicy) -> StrategyPolicy:
        return cls(**{k: getattr(opt, k) for k in STRATEGY_SWITCHES})

    if name in ("strategy", "route-oracle"):
        return ablated(StrategyPolicy if name == "strategy" else RouteOraclePolicy)
    if name == "lookahead":
        settings = dict(opt.lookahead)
        return LookaheadPolicy(strategy=ablated(), **settings)  # type: ignore[arg-type]
    if name == "clairvoyant":
        return ClairvoyantPolicy(
            bases=(
                LookaheadPolicy(strategy=ablated()),
                ablated(),
                PassivePolicy(),
                ToldLookahead(strategy=ablated()),
            ),
            replan_steps=REFERENCE_REPLAN_STEPS,
        )
    if name in JOINT:
        if not isinstance(learned, JointChoicePolicy):
            raise PolicyFileError(f"policy {name!r} needs its joint-choice table (a policy file)")
        if opt.trust_deg is not None:
            raise ValueError(f"policy {name!r} chooses among options; it takes no trust_deg")
        q = learned.q
        if name == "nashq-joint-random":
            assert q is not None
            q = np.random.default_rng(CONTROL_SEED).random(q.shape)
        return JointChoicePolicy(
            q=q, visits=learned.visits, commit_steps=learned.commit_steps,
            min_visits=learned.min_visits, strategy=ablated(), name=name,
        )  # fmt: skip
    if learned_kind(name) is not None:
        if learned is None or isinstance(learned, JointChoicePolicy):
            raise PolicyFileError(f"policy {name!r} needs its Q table (a policy file)")
        if name in CONTROLS:
            learned = random_table_control(learned, np.random.default_rng(CONTROL_SEED), name)
        for k in STRATEGY_SWITCHES:
            setattr(learned, k, getattr(opt, k))
        if opt.trust_deg is not None:
            learned.trust_deg = opt.trust_deg
        if name in FREE_CHOICE:
            if opt.trust_deg is not None and opt.trust_deg != FREE_CHOICE_DEG:
                raise ValueError(f"policy {name!r} flies the free choice; it takes no trust_deg")
            learned.trust_deg, learned.name = FREE_CHOICE_DEG, name
        return learned
    raise UnknownPolicyError(f"unknown policy {name!r}; available: {', '.join(POLICIES)}")
