"""The start_missed of free space, at its cause: a self-contact the planner's checker exempts.

Found on train_pull's pilot (data/reference/pilot/train_pull, unit 12, the negative of item 49):
an attempt ends start_missed with and without the occluders, 6.6 cm short of the start pose. At
the configuration the arm stops in, PhysX holds panda_link6 against panda_link2, a pair the
Panda's SRDF marks "Never" in collision, so :func:`harness.world.collision.srdf_exempt_pairs`
leaves it out of the checker's self-collision pairs and IK and the planner accept a goal the
simulated arm cannot reach. Checking that pair for every attempt changes which attempts are
valid in the procedural world (a world change), so the checker keeps exempting it (the strict
xfail below fails loudly once it sees the pair), and an attempt that misses its start pose is
planned again with the pair checked (``Interactor.run``): the second test.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from harness.data.dataset import Dataset
from harness.interaction.labels import free_space_spec
from harness.interaction.primitives import Interactor
from harness.world.collision import MeshChecker, srdf_exempt_pairs
from harness.world.scene import build_world
from harness.world.spec import SceneSpec
from tests.conftest import ROOT

pytestmark = pytest.mark.sim

# Where the arm stopped (7 arm joints, two fingers open): read from the replay of that attempt.
STOPPED = np.array([-2.769, 1.571, 1.954, -2.953, -2.838, 3.496, 2.042, 0.04, 0.04])


def _physx_self_contacts(world, qpos) -> set[frozenset[str]]:
    robot = world.env.agent.robot
    robot.set_qpos(torch.as_tensor(qpos, dtype=torch.float32)[None])
    robot.set_qvel(torch.zeros((1, len(qpos))))
    scene = world.env.scene
    scene.step()
    names = {link.name for link in robot.get_links()}
    pairs = set()
    for contact in scene.sub_scenes[0].get_contacts():
        a, b = contact.bodies[0].entity.name, contact.bodies[1].entity.name
        if a in names and b in names and any(p.separation < 1e-3 for p in contact.points):
            pairs.add(frozenset((a, b)))
    return pairs


@pytest.mark.xfail(
    strict=True,
    reason="the checker exempts the SRDF's 'Never' pair panda_link2-panda_link6, which PhysX does "
    "collide (a world change: after the reference data)",
)
def test_checker_sees_every_self_contact_physx_simulates():
    data = Dataset(ROOT / "data" / "reference" / "pilot" / "train_pull")
    key = data.records[(data.records["unit"] == 12) & (data.records["pair"] == "negative")]["scene_key"].iloc[
        0
    ]
    world = build_world(free_space_spec(SceneSpec.from_json(data.specs[key])))
    try:
        contacts = _physx_self_contacts(world, STOPPED)
        assert frozenset(("panda_link2", "panda_link6")) in contacts  # what PhysX does
        assert frozenset(("panda_link2", "panda_link6")) in srdf_exempt_pairs()  # what the checker skips
        checker = MeshChecker(Interactor(world).robot, {"target": [], "occluder": []})
        assert not checker.valid(STOPPED), (
            "the checker calls a configuration PhysX finds in self-contact free"
        )
    finally:
        world.close()


@pytest.mark.parametrize(
    ("dataset", "item"),
    [
        ("pilot/train_pull", 49),  # jammed on panda_link2-panda_link6
        ("train_pull", 882),  # the hand caught on a target link within the 5 mm target clearance
    ],
)
def test_a_missed_start_is_planned_again_and_gets_a_label(dataset, item):
    """The smallest cases: attempts that missed their start pose in free space, planned again."""
    from harness.data.positives import _attempt
    from harness.interaction.primitives import REACH_TOLERANCE
    from harness.interaction.record import HARNESS_REASONS, Attempt

    data = Dataset(ROOT / "data" / "reference" / dataset)
    row = data.records[(data.records["item"] == item) & (data.records["pair"] == "negative")].iloc[0]
    # Collected on world 3 before the second plan, both records were start_missed in free space
    # (train_pull's has since been collected again: harness reference-data --redo-failures).
    world = build_world(free_space_spec(SceneSpec.from_json(data.specs[row.scene_key])))
    try:
        interactor = Interactor(world)
        attempt = Attempt(**_attempt(row))
        first = interactor._run(attempt, None, strict=False)
        assert first.reason == "start_missed"  # the checker that exempts the pair plans into the jam
        record = interactor.run(attempt)
        # Checked, neither leaves a start configuration (approach_blocked): a label, not a failure.
        assert record.reason not in HARNESS_REASONS, record.reason
        assert record.timings["first_missed_by"] > REACH_TOLERANCE
        assert record.sim_steps >= first.sim_steps  # both tries are counted
    finally:
        world.close()
