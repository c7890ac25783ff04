"""The contact rule's monitor knows every body a contact can name (the ground, occluders, target links)."""

from __future__ import annotations

import pytest

from harness.interaction.contacts import ContactMonitor
from harness.scenario import load_scenario
from harness.world.scene import scene_spec
from tests.conftest import SCENARIOS

pytestmark = pytest.mark.sim


def test_every_contact_body_of_a_settled_scene_is_named():
    spec, world = scene_spec(load_scenario(SCENARIOS / "smoke.yaml"), 0, keep_world=True)
    try:
        monitor = ContactMonitor(world, allowed_link=None, timestep=1 / 500)
        world.px.step()
        names = set()
        for contact in world.px.get_contacts():
            for body in contact.bodies:
                assert body in monitor.robot or body in monitor.other, body.entity.name
                names.add(monitor.robot.get(body) or monitor.other[body])
        # Occluders rest on the ground: both are named, so a robot touching either is classified.
        assert "ground" in names and any(n.startswith("occluder_") for n in names), names
    finally:
        world.close()
