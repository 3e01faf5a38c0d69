"""A ``.pt`` driver is checked against the env's controls when the benchmark loads it (torch)."""

import json
from pathlib import Path

import pytest
import torch
from linefollow.benchmark import loaders
from linefollow.learn import nets


def saved_driver(path, outputs, env):
    """A file in the format of ``nets.save`` whose actor's last layer gives ``outputs`` actions."""
    actor = {"body.0.weight": torch.zeros(8, 4), "body.2.weight": torch.zeros(outputs, 8)}
    torch.save(
        {
            "format": nets.FORMAT,
            "format_version": nets.FORMAT_VERSION,
            "recipe": json.dumps({"env": env}),
            "meta": "{}",
            "actor": actor,
        },
        path,
    )
    return path


def test_a_driver_of_two_actions_for_an_env_of_one_is_refused_at_load_naming_both(tmp_path):
    path = saved_driver(tmp_path / "driver.pt", 2, {})
    with pytest.raises(ValueError, match=r"driver.pt: the driver's network gives 2 .* takes 1"):
        loaders.resolve(str(path))


def test_a_driver_of_one_action_for_an_env_with_speed_and_pan_is_refused(tmp_path):
    path = saved_driver(tmp_path / "d.pt", 1, {"control_speed": True, "control_pan": True})
    with pytest.raises(ValueError, match=r"gives 1 action.*takes 3 \(ω, V, pan"):
        loaders.resolve(str(path))


def test_the_shipped_pixel_agent_still_loads_with_its_one_control():
    c = loaders.resolve(Path(__file__).resolve().parents[1] / "models" / "pixel_agent.pt")
    assert c.env_options == {}
