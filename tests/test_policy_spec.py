"""Policy specs, NAME:key=value:... (planner/sim/policy_spec.py): one canonical text per
setting, each value checked, each setting only where it means something, and the settings
reach the policy that make_policy builds."""

from __future__ import annotations

import pytest

from planner.sim.factory import POLICIES, PolicyOptions, make_policy
from planner.sim.policy_spec import SETTINGS, PolicySpec, PolicySpecError, parse_policy_spec
from planner.tactics.lookahead import LookaheadPolicy
from planner.tactics.strategy_policy import CLOSED_LOOP_ERROR
from uavtrack.config_io import load_scenario

from conftest import SCENARIO1


def test_a_plain_name_is_its_own_spec():
    spec = parse_policy_spec("strategy", POLICIES)
    assert spec == PolicySpec("strategy", ()) and spec.text == "strategy"
    assert spec.options() == PolicyOptions()


@pytest.mark.parametrize(
    "written",
    [
        "lookahead:switch_margin=2:line_of_sight=true",
        "lookahead:line_of_sight=yes:switch_margin=2.0",
        " lookahead : line_of_sight = ON : switch_margin = 2e0 ",
        "lookahead:line_of_sight=1:switch_margin=02",
    ],
)
def test_the_same_settings_written_differently_have_one_text(written):
    spec = parse_policy_spec(written, POLICIES)
    assert spec.text == "lookahead:line_of_sight=true:switch_margin=2"
    assert spec.settings == (("line_of_sight", True), ("switch_margin", 2.0))
    # The text reads back as itself.
    assert parse_policy_spec(spec.text, POLICIES) == spec


def test_values_that_are_not_whole_keep_every_digit_in_the_text():
    assert parse_policy_spec("lookahead:growth=0.6").text == "lookahead:growth=0.6"
    spec = parse_policy_spec("lookahead:growth=0.1234567")
    assert spec.settings == (("growth", 0.1234567),)
    assert parse_policy_spec(spec.text) == spec
    assert parse_policy_spec("lookahead:line_of_sight=off").text == "lookahead:line_of_sight=false"
    # Whole numbers and words as they are.
    assert parse_policy_spec("lookahead:samples=04").text == "lookahead:samples=4"
    spec = parse_policy_spec(f"strategy:relay_error={CLOSED_LOOP_ERROR}")
    assert spec.text == f"strategy:relay_error={CLOSED_LOOP_ERROR}"


@pytest.mark.parametrize(
    "text, message",
    [
        ("lookahead:horizon=3", "unknown setting 'horizon'; settings: use_mda, use_intent, use_"),
        ("lookahead:horizon_steps=0", "horizon_steps: expected a whole number >= 1"),
        ("lookahead:horizon_steps=2.5", "horizon_steps: expected a whole number >= 1"),
        ("lookahead:samples=-1", "samples: expected a whole number >= 1"),
        ("lookahead:growth=-0.1", "growth: expected a number >= 0"),
        ("lookahead:growth=nan", "growth: expected a number >= 0"),
        ("lookahead:growth=inf", "growth: expected a number >= 0"),
        ("lookahead:switch_margin=much", "switch_margin: expected a number >= 0"),
        ("lookahead:line_of_sight=maybe", "line_of_sight: expected true or false"),
        ("lookahead:draw=-1", "draw: expected a whole number >= 0"),
        ("lookahead:draw=1.5", "draw: expected a whole number >= 0"),
        ("lookahead:balanced_samples=2", "balanced_samples: expected true or false"),
        ("lookahead:line_of_sight", "'line_of_sight': expected key=value"),
        ("lookahead:=3", "'=3': expected key=value"),
        ("lookahead:samples=", "'samples=': expected key=value"),
        ("lookahead:samples=2:samples=3", "samples is given twice"),
        ("strategy:horizon_steps=3", "not a setting of strategy (only of lookahead)"),
        ("passive:use_mda=false", "use_mda is not a setting of passive (only of strategy, look"),
        ("nashq-free:trust_deg=10", "trust_deg is not a setting of nashq-free"),
        ("nashq:trust_deg=181", "trust_deg: expected degrees in [0, 180]"),
        ("nashq:trust_deg=-1", "trust_deg: expected degrees in [0, 180]"),
        ("nashq:trust_deg=wide", "trust_deg: expected degrees in [0, 180]"),
        ("strategy:relay_error=fixed=1", "relay_error: expected one of fixed, closed-loop"),
        ("strategy:relay_error=wide", "relay_error: expected one of fixed, closed-loop"),
        ("fly:x=1", "unknown policy 'fly'; available: passive, strategy"),
        (":use_mda=false", "no policy name before the settings"),
    ],
)
def test_a_bad_spec_is_refused_in_one_line_naming_it(text, message):
    with pytest.raises(PolicySpecError) as err:
        parse_policy_spec(text, POLICIES)
    assert message in str(err.value) and "\n" not in str(err.value)
    if not text.startswith(":"):
        assert str(err.value).startswith(text)


def test_the_boundaries_of_each_range_are_taken():
    # A control takes the ablations and the trust region of the policy it controls.
    assert parse_policy_spec("iql-random:keep_held=1:trust_deg=9", POLICIES).text == (
        "iql-random:keep_held=true:trust_deg=9"
    )
    assert parse_policy_spec("nashq:trust_deg=0").settings == (("trust_deg", 0.0),)
    assert parse_policy_spec("nashq:trust_deg=180").settings == (("trust_deg", 180.0),)
    assert parse_policy_spec("lookahead:growth=0").settings == (("growth", 0.0),)
    assert parse_policy_spec("lookahead:samples=1").settings == (("samples", 1),)
    assert parse_policy_spec("lookahead:draw=0").settings == (("draw", 0),)
    assert parse_policy_spec("lookahead:draw=07").text == "lookahead:draw=7"


def test_every_setting_is_a_field_of_what_it_sets():
    fields = set(PolicyOptions.__dataclass_fields__)
    ahead = set(LookaheadPolicy.__dataclass_fields__)
    for key, (_, applies, where) in SETTINGS.items():
        assert key in (fields if where == "options" else ahead), key
        assert set(applies) <= set(POLICIES), key


def test_the_settings_reach_the_policy_that_is_built():
    scenario = load_scenario(SCENARIO1)
    spec = parse_policy_spec(
        "lookahead:horizon_steps=12:samples=8:line_of_sight=true:use_relay=false"
        f":relay_error={CLOSED_LOOP_ERROR}"
    )
    options = spec.options(PolicyOptions(keep_held=True))
    assert options.use_relay is False and options.keep_held is True  # the base's own kept
    assert options.relay_error == CLOSED_LOOP_ERROR
    policy = make_policy(spec.name, scenario, options)
    assert isinstance(policy, LookaheadPolicy)
    assert (policy.horizon_steps, policy.samples, policy.line_of_sight) == (12, 8, True)
    assert policy.growth == LookaheadPolicy().growth  # not given: the default
    assert policy.strategy.use_relay is False and policy.strategy.keep_held is True
    assert policy.strategy.relay_error == CLOSED_LOOP_ERROR
    plain = make_policy("lookahead", scenario)
    assert isinstance(plain, LookaheadPolicy)
    assert (plain.horizon_steps, plain.samples, plain.line_of_sight) == (30, 24, False)


def test_look_ahead_settings_on_another_policy_are_refused_by_the_catalogue():
    scenario = load_scenario(SCENARIO1)
    options = PolicyOptions(lookahead=(("horizon_steps", 5),))
    for name in ("passive", "strategy", "clairvoyant"):
        with pytest.raises(ValueError, match="takes no look-ahead settings"):
            make_policy(name, scenario, options)
