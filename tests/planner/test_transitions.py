"""The one rule for which way on the tip takes (vineplan.transitions)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.planner.planner_helpers import turn_direction
from vineplan import transitions as tr
from vineplan.errors import InvalidInputError
from vineplan.statics import gravity_torque, stiffness_torque

X = np.array([1.0, 0.0, 0.0])


@pytest.mark.parametrize(("k", "droop_deg"), [(None, 20.56), (0.012, 41.26)])
def test_free_droop_of_a_horizontal_tip_balances_gravity_and_stiffness(robot, k, droop_deg):
    robot = robot if k is None else robot.with_(joint_stiffness=k)
    droop = tr.passive_droop(robot, X)
    assert math.degrees(droop) == pytest.approx(droop_deg, abs=0.05)   # robot file: 20.6 deg
    g2 = np.array([0.0, -9.80665, 0.0])                             # horizontal, upright
    q = gravity_torque(robot, droop, 0.0, g2) + stiffness_torque(robot, droop, 0.0)
    assert abs(q[0]) < 1e-9
    d = tr.passive_tip_direction(robot, X)
    assert d == pytest.approx([math.cos(droop), 0.0, -math.sin(droop)])


def test_a_guiding_pipe_bounds_the_droop_by_the_tip_play(robot):
    assert math.degrees(tr.tip_tilt(robot, 0.053)) == pytest.approx(9.45, abs=0.01)
    assert tr.tip_tilt(robot, 0.044) == 0.0
    assert tr.tip_tilt(robot, 0.2) == pytest.approx(math.pi / 2)
    # the body (50 mm) carries the device on its axis: in the 53 mm pipe the tip droops
    # only as far as the body's wall lets it (6.1 deg), the simulator's bound too
    play = tr.tip_play(robot, 0.053)
    assert math.degrees(play) == pytest.approx(6.14, abs=0.05)
    assert play < tr.tip_tilt(robot, 0.053)
    assert tr.passive_droop(robot, X, diameter=0.053) == pytest.approx(play)
    assert tr.passive_droop(robot, X, diameter=0.048) == pytest.approx(tr.tip_tilt(robot, 0.048))


@pytest.mark.parametrize("heading", [(0.0, 0.0, 1.0), (0.0, 0.0, -1.0)])
def test_a_vertical_tip_does_not_droop(robot, heading):
    # the paper's device: m g c = 0.0115 < k = 0.03 N*m/rad, so upright is stable
    assert tr.passive_droop(robot, heading) == 0.0
    assert tr.passive_tip_direction(robot, heading) == pytest.approx(heading)


def test_a_rising_tip_droops_more_but_ends_above_a_level_one(soft_joint):
    # the lever of gravity is largest when the tip is level: a rising tip droops past it
    level = tr.passive_droop(soft_joint, X)
    rising = tr.passive_droop(soft_joint, turn_direction(30, "up"))
    assert rising > level
    assert 0.0 > math.radians(30) - rising > -level


def ways(*spec):
    """(k, 3) headings and (k,) diameters from (deg, plane, diameter) triples."""
    return (np.array([turn_direction(deg, plane) for deg, plane, _ in spec]),
            np.array([d for _, _, d in spec]))


def passive(robot, *spec):
    heads, dias = ways(*spec)
    return tr.passive_branch(robot, X, heads, dias, diameter_in=0.053)


def test_straight_on_at_a_tee_is_passive(robot):
    assert passive(robot, (0, "left", 0.053), (90, "left", 0.053)) == 0


def test_an_89_91_deg_tee_is_not_clearly_either_way(robot):
    assert passive(robot, (89, "left", 0.053), (91, "right", 0.053)) is None


def test_a_rising_branch_is_not_taken_by_the_drooping_tip(soft_joint):
    # 30 deg up against a 45 deg level branch: the tip droops ~41 deg, toward the level one
    assert passive(soft_joint, (30, "up", 0.053), (45, "left", 0.053)) == 1


def test_gravity_takes_the_tip_into_a_downward_branch(soft_joint):
    assert passive(soft_joint, (0, "left", 0.053), (45, "down", 0.053)) == 1


def test_a_narrow_way_on_is_not_entered_and_a_sharp_sole_way_wedges(robot):
    assert passive(robot, (0, "left", 0.040), (90, "left", 0.053)) == 1
    assert passive(robot, (0, "left", 0.040)) is None
    assert passive(robot, (120, "left", 0.053)) is None
    assert passive(robot, (90, "up", 0.053)) == 0    # an elbow guides the tip


def test_a_steered_tip_enters_the_way_it_points_to(robot):
    heads, dias = ways((0, "left", 0.053), (90, "left", 0.053))
    toward = np.array(turn_direction(52.5, "left"))   # the workspace edge toward the branch
    assert tr.branch_taken(robot, toward, heads, dias) == 1
    assert tr.branch_taken(robot, toward, heads[:0], dias[:0]) is None


def test_branch_taken_checks_its_input(robot):
    with pytest.raises(InvalidInputError, match="branch_diameters"):
        tr.branch_taken(robot, X, [[1.0, 0.0, 0.0]], [0.05, 0.05])
    with pytest.raises(InvalidInputError, match="tip_direction"):
        tr.branch_taken(robot, [np.nan, 0.0, 0.0], [[1.0, 0.0, 0.0]], [0.05])


def test_batched_and_scalar_rule_agree(robot):
    rng = np.random.default_rng(3)
    tips = rng.normal(size=(40, 3))
    tips /= np.linalg.norm(tips, axis=1)[:, None]
    group = np.repeat(np.arange(40), 3)
    heads = rng.normal(size=(120, 3))
    heads /= np.linalg.norm(heads, axis=1)[:, None]
    dias = rng.choice([0.04, 0.053, 0.1], 120)
    batch = tr.branches_taken(robot, tips, group, heads, dias)
    for i in range(40):
        k = tr.branch_taken(robot, tips[i], heads[3 * i:3 * i + 3], dias[3 * i:3 * i + 3])
        assert batch[i] == (-1 if k is None else 3 * i + k)


def test_a_steered_tip_is_held_an_unsteered_one_known_to_its_play(robot):
    heads, dias = ways((0, "left", 0.1), (45, "up", 0.1))
    up = np.array(turn_direction(45, "up"))
    assert tr.branch_taken(robot, up, heads, dias, steered=True) == 1
    # unsteered, its direction is known to the play of the tip in the body (6.1 deg)
    assert math.degrees(tr.tip_play(robot, 0.1)) == pytest.approx(6.14, abs=0.01)
    near = np.array(turn_direction(5, "left"))
    heads, dias = ways((0, "left", 0.1), (6, "right", 0.1))   # 5 and 11 deg away
    assert tr.branch_taken(robot, near, heads, dias) is None
    assert tr.branch_taken(robot, near, heads, dias, steered=True) == 0
