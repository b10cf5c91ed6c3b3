"""Shared helpers: a small valid scenario mapping that each test can alter."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]

_SMALL: dict[str, Any] = {
    "name": "small",
    "arena": {"width_m": 300, "height_m": 120},
    "time": {"dt_s": 1.0, "physics_rate_hz": 10, "steps": 20},
    "obstacles": [{"id": "box", "shape": "rectangle", "center_m": [150, 60], "size_m": [20, 20]}],
    "uavs": [
        {
            "id": 1,
            "position_m": [20, 20],
            "heading_deg": 0,
            "speed_mps": 1.5,
            "turn_limit_deg": 90,
            "turn_rate_deg_s": None,
            "sensing_radius_m": 40,
        },
        {
            "id": 2,
            "position_m": [20, 100],
            "heading_deg": 0,
            "speed_mps": 1.5,
            "turn_limit_deg": 90,
            "turn_rate_deg_s": None,
            "sensing_radius_m": 40,
        },
    ],
    "targets": [
        {
            "id": "T1",
            "start_m": [60, 60],
            "heading_deg": 0,
            "speed": {
                "base_mps": 2.0,
                "boost_min_mps": 1.0,
                "boost_max_mps": 2.0,
                "uav_scale_m": 40,
                "cover_scale_m": 20,
            },
            "behaviour": {"kind": "waypoints", "points_m": [[280, 60]]},
            "process_noise_mps2": 0.0,
        },
    ],
    "ground_stations": [
        {"id": "GS1", "position_m": [0, 0], "position_noise_m": 3.0, "velocity_noise_mps": 0.5},
        {"id": "GS2", "position_m": [300, 120], "position_noise_m": 3.0, "velocity_noise_mps": 0.5},
    ],
    "fusion": {"method": "average", "process_noise_mps2": 0.5},
    "algorithm": {
        "sensing_threshold": 200,
        "xi": 10,
        "d_bar_m": 100,
        "d_min_m": 5,
        "alpha": 1,
        "beta": 3,
        "alpha_tilde": 0.6667,
        "beta_tilde": 0.3333,
        "h_bar": 12,
        "delta_m": 20,
        "sigma": 0.6,
        "gamma": 0.9,
        "initial_exploration": 0.125,
        "dt_o_s": 2.5,
        "dt_p_bar_s": 1.5,
        "learning_cycles": 500,
        "learning_steps": 80,
    },
}


@pytest.fixture
def small_mapping() -> dict[str, Any]:
    """A fresh deep copy of a small, valid, non-square scenario (300 m x 120 m)."""
    return copy.deepcopy(_SMALL)


@pytest.fixture
def write_config(tmp_path: Path):
    def write(data: Any, name: str = "scenario.yaml") -> Path:
        path = tmp_path / name
        path.write_text(data if isinstance(data, str) else yaml.safe_dump(data), encoding="utf-8")
        return path

    return write


# Port offsets for tests that open a whole stack on loopback: each call gets a fresh block of
# 100 ports, away from the default layout and from other test runs (by process id).
_PORT_BLOCKS = iter(range(2000 + (__import__("os").getpid() % 200) * 200, 60000, 100))


@pytest.fixture
def port_offset() -> int:
    return next(_PORT_BLOCKS)
