"""Hold-and-turn pairs on the PR2: the pads stay on the layers they grip, so a holder and a turner on
opposite faces do not touch, while a holder whose fingers cross the turner's still blocks it."""

from __future__ import annotations

import pytest

from rubikbot.motion.grasps import Grasp


@pytest.fixture(scope="module")
def worker():
    from rubikbot.kinematics.validate import ARMS, Worker
    from rubikbot.motion.profile import load_profile

    w = Worker(str(load_profile().source))
    for arm in ARMS:
        w.solutions[arm] = w.solve_arm(arm, (2, 3, 4))   # +y, -y, +z
    return w


def test_turner_fingertips_end_within_the_first_layer(worker):
    """Depth 1: the pads' contact patch is the first layer; the fingertips' collision shapes reach no
    further into the cube than that layer (3 mm for the hull's rounding and the box margin bullet adds;
    the pads used to reach 15 mm into the second layer)."""
    g = Grasp.parse("+z/r0/d1/C")                   # pointing up at the bottom face
    sc = worker.scene("right")
    q = worker.solutions["right"].contact(g.index)
    assert q is not None
    sc.place(q, sc.arm.gripper_closed)
    kin = worker.kin
    layer_top = kin.cube.position[2] - kin.cube_edge_m / 2 + kin.cube_edge_m / 3
    tips = [proxy for link, proxy in sc.moving if "finger_tip" in sc.link_name(sc.arm.body, link)]
    assert len(tips) == 2
    reach = max(sc.pb.getAABB(p, physicsClientId=sc.c)[1][2] for p in tips)
    assert reach <= layer_top + 0.003, (reach - layer_top) * 1000


def test_a_holder_on_the_opposite_face_does_not_block_the_turn(worker):
    from rubikbot.kinematics.validate import CLOSED, Item, status

    turner = Grasp.parse("-y/r0/d1/C")             # left hand on the +y face, first layer
    opposite = Grasp.parse("+y/r0/d2/C")           # right hand on the -y face, the other two layers
    on_turner_face = Grasp.parse("+z/r1/d2/C")     # right hand from below: its palm and +y finger cross
    # the turner's lower fingertip at the bottom +y edge (-32 mm), a real intersection
    for angle in (90, -90, 180):
        result = worker.run(Item("left", "turn", (turner.index, angle)))
        assert result.reason == "kept"
        assert status(CLOSED, opposite.index) not in result.blocked
        assert status(CLOSED, on_turner_face.index) in result.blocked
