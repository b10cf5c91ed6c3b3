"""Giving up on --auto-engage (companion/app.py): a vehicle the companion armed on the ground is
disarmed again; one in the air is left to the pilot, and the log and the GCS are told."""

from __future__ import annotations

import asyncio
import logging
from dataclasses import replace

import pytest

from companion.app import CompanionApp
from companion.engagement import VehicleReport
from planner.config import scenario_from_mapping
from planner.sim.baselines import PassivePolicy
from uavtrack.link import ids
from uavtrack.link.endpoint import LinkUrl


def _app(small_mapping, result):
    sc = scenario_from_mapping(small_mapping, "small.yaml")
    app = CompanionApp(sc, 1, PassivePolicy(), LinkUrl.parse("udpin://127.0.0.1:1"),
                       LinkUrl.parse("udpout://127.0.0.1:2"))  # fmt: skip
    sent, said = [], []

    async def command(cmd, *params):
        sent.append((cmd, params))
        return result

    app.command = command
    app._say = lambda severity, text: said.append((severity, text))
    return app, sent, said


@pytest.mark.parametrize(
    ("landed", "alt_m", "disarm_result", "expected"),
    [
        (ids.MAV_LANDED_STATE_ON_GROUND, 0.0, ids.MAV_RESULT_ACCEPTED, "disarmed again"),
        (None, 0.5, ids.MAV_RESULT_ACCEPTED, "disarmed again"),  # no landed state: by height
        (ids.MAV_LANDED_STATE_ON_GROUND, 0.0, ids.MAV_RESULT_DENIED, "left ARMED on the ground"),
        (ids.MAV_LANDED_STATE_IN_AIR, 30.0, None, "left ARMED in the air in"),
        (None, None, None, "left ARMED (in the air or not: it does not say)"),
    ],
)
def test_giving_up_disarms_only_a_vehicle_on_the_ground(
    small_mapping, caplog, landed, alt_m, disarm_result, expected
):
    app, sent, said = _app(small_mapping, disarm_result)
    app.vehicle.report = replace(VehicleReport(), armed=True, custom_mode=0, landed_state=landed,
                                 relative_alt_m=alt_m)  # fmt: skip
    with caplog.at_level(logging.WARNING, logger="companion"):
        asyncio.run(app._leave_unengaged())
    on_ground = expected.startswith(("disarmed", "left ARMED on the ground"))
    assert sent == ([(ids.MAV_CMD_COMPONENT_ARM_DISARM, (0.0,))] if on_ground else [])
    assert expected in caplog.text
    assert said == ([] if expected == "disarmed again" else
                    [(ids.MAV_SEVERITY_WARNING, "gave up engaging; vehicle left armed")])  # fmt: skip


def test_giving_up_on_a_disarmed_vehicle_does_nothing(small_mapping, caplog):
    app, sent, said = _app(small_mapping, ids.MAV_RESULT_ACCEPTED)
    app.vehicle.report = replace(VehicleReport(), armed=False, custom_mode=0)
    asyncio.run(app._leave_unengaged())
    assert sent == [] and said == [] and not caplog.text
