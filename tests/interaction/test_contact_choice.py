"""One physics step's forbidden contacts are recorded by rank, not by PhysX's listing order."""

from __future__ import annotations

import itertools

from harness.interaction.contacts import ForbiddenContact, choose


def _v(reason, link, other, impulse=1.0, point=(0.0, 0.0, 0.0)):
    return ForbiddenContact(reason, link, other, list(point), 0.1, impulse)


def test_the_choice_does_not_depend_on_the_order_of_the_contacts():
    violations = [
        _v("arm_collision", "panda_link5", "target/link_4"),
        _v("arm_collision", "panda_link5", "target/link_0"),
        _v("ground_collision", "panda_link2", "ground"),
        _v("occluder_collision", "panda_hand", "occluder_3", 0.5),
        _v("occluder_collision", "panda_hand", "occluder_1", 0.2, (0.0, 0.0, 1.0)),
        _v("occluder_collision", "panda_hand", "occluder_1", 0.9, (1.0, 0.0, 0.0)),
    ]
    chosen = {id(choose(list(order))) for order in itertools.permutations(violations)}
    assert chosen == {id(violations[5])}  # an occluder first, then by name, then the larger impulse


def test_without_an_occluder_the_ground_ranks_before_the_robots_own_collisions():
    arm = _v("arm_collision", "panda_link5", "target/link_0")
    ground = _v("ground_collision", "panda_link7", "ground")
    assert choose([arm, ground]) is ground and choose([ground, arm]) is ground
    other_link = _v("arm_collision", "panda_link3", "target/link_0")
    assert choose([arm, other_link]) is other_link  # same body: the robot link's name decides
