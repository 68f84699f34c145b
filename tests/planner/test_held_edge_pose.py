"""A compliant steer's command is the held pose nearest the joint cone's edge
(:func:`vineplan.steer_ik.held_edge_pose`): on the benchmark's EPANET routes every
compliant steer aims at the edge, a pose the statics cannot hold, and the plan must still
be flyable; where the held pose no longer selects the branch, the plan says so."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.planner.planner_helpers import load_epanet_network, star, turn_direction
from vineplan import ik
from vineplan.kinematics import device_frame, tilt_angle, world_to_device
from vineplan.mission import unsteerable
from vineplan.planner import plan_route
from vineplan.statics import STANDARD_GRAVITY
from vineplan.steer_ik import HELD_EDGE_TOLERANCE, held_edge_pose
from vineplan.transitions import branches_taken

#: the routes benchmarks/bench_plan.py plans (its pick_pair), long-reach robot
ROUTES = {"Net3": ("205", "601"), "ky4": ("J-730", "J-408"), "ky10": ("J-528", "J-42"),
          "Net6": ("JUNCTION-419", "JUNCTION-195")}


def device_gravity(heading) -> np.ndarray:
    return world_to_device(np.array(heading), np.array([0.0, 0.0, -STANDARD_GRAVITY]))


def way_taken(robot, net, d) -> str | None:
    """The pipe a tip steered along ``d.tip_direction`` enters at ``d.junction`` by
    feasibility's rule for a steered tip, the ways on read from the network itself."""
    ways = [p for p in net.pipes_at(d.junction) if p != d.from_pipe]
    heads = np.array([net.heading_leaving(p, d.junction) for p in ways])
    dias = np.array([net.arrays.diameter[net.pipe_index(p)] for p in ways])
    tip = device_frame(np.array(d.heading_in)) @ np.array(d.tip_direction)
    got = int(branches_taken(robot, tip[None, :], np.zeros(len(ways), dtype=np.int64), heads, dias,
                             steered=True)[0])
    return ways[got] if got >= 0 else None


@pytest.mark.parametrize("name", list(ROUTES))
def test_the_benchmark_routes_are_flyable_through_held_edge_poses(long_reach, fresh_caches, name):
    net = load_epanet_network(name)
    plan = plan_route(net, long_reach, *ROUTES[name])
    assert unsteerable(plan) == []
    compliant = [d for d in plan.steers if d.kind == "compliant"]
    assert compliant                       # the case this is about: every route has some
    for d in compliant:
        assert d.site == "node" and d.ik_reachable and d.spool_angles is not None
        assert d.ik_status.startswith("reachable (held edge pose ")
        g = device_gravity(d.heading_in)
        target = np.array(d.tip_direction)
        # held: the statics hold the pose pointing exactly at the command, and the IK
        # (its full search) reaches it with the plan's spool angles
        assert ik.target_limits(long_reach, target, g) == ("solver",)
        full = ik.solve_ik(long_reach, target, gravity=g, backend="fast")
        assert full.reachable, full.status
        np.testing.assert_allclose(d.spool_angles, full.spool_angles, atol=1e-6)
        assert (d.theta, d.beta) == pytest.approx((full.theta, full.beta), abs=1e-6)
        # on the edge, within the stated tolerance (never past it)
        inside = long_reach.joint_limit - tilt_angle(d.theta, d.beta)
        assert -1e-6 <= inside <= HELD_EDGE_TOLERANCE
        # and it still selects the planned branch
        assert way_taken(long_reach, net, d) == d.to_pipe
    for d in plan.steers:
        if d.kind == "active":              # an active steer's own target, reached
            assert d.ik_status == f"reachable ({ik.solve_ik(long_reach, np.array(d.tip_direction), gravity=device_gravity(d.heading_in), backend='fast').status})"


def tee(straight_deg: float):
    """A level tee of 100 mm pipes: the branch PA turns 90 deg right (beyond the joint
    limit: a compliant steer), PB ``straight_deg`` right (the unsteered tip's way)."""
    return star({"A": (turn_direction(90.0, "right"), 0.1),
                 "B": (turn_direction(straight_deg, "right"), 0.1)}, feed_diameter=0.1, length=0.6)


def test_a_held_pose_that_would_not_select_the_branch_is_reported(robot, fresh_caches):
    # the edge command toward PA (the same whatever PB) and the held pose nearest it
    edge = plan_route(tee(0.0), robot, "IN", "A", check_ik=False).decisions[0]
    assert edge.kind == "compliant"
    g = tuple(float(v) for v in device_gravity(edge.heading_in))
    pose = held_edge_pose(robot, tuple(edge.tip_direction), g)
    assert pose is not None
    shift = math.degrees(math.acos(min(1.0, float(np.dot(pose.direction, edge.tip_direction)))))
    assert 0.0 < shift < 1.0
    # PB placed so that the edge command clears the selection rule's 1 deg margin by
    # half the shift, the held pose (that much nearer PB and farther from PA) does not
    plan = plan_route(tee(14.0 - shift / 2.0), robot, "IN", "A")
    (d,) = plan.steers
    assert d.kind == "compliant" and d.ik_reachable is False and d.spool_angles is None
    assert "held edge pose" in d.ik_status and "would not clearly enter PA" in d.ik_status
    assert [j for j, _ in unsteerable(plan)] == ["J"]
    # with PB straight on, the same steer is commanded to that held pose
    plan = plan_route(tee(0.0), robot, "IN", "A")
    (d,) = plan.steers
    assert d.ik_reachable and unsteerable(plan) == []
    np.testing.assert_allclose(d.tip_direction, pose.target, atol=1e-12)


def test_an_active_steer_whose_target_is_unheld_stays_refused(robot, fresh_caches):
    # motors derated to 13 %: a 45 deg steer (inside the cone: active) is not held, its
    # nearest held pose is a fraction of a degree off; only a compliant steer means "as
    # far as the device holds", an active one must reach its own target
    weak = robot.with_(torque_derating=0.13)
    net = star({"A": (turn_direction(45.0, "right"), 0.1), "B": (turn_direction(0.0, "right"), 0.1)},
               feed_diameter=0.1, length=0.6)
    plan = plan_route(net, weak, "IN", "A")
    (d,) = plan.steers
    g = tuple(float(v) for v in device_gravity(d.heading_in))
    near = held_edge_pose(weak, tuple(d.tip_direction), g)
    assert near is not None and near.reachable
    assert d.kind == "active" and d.ik_reachable is False and d.spool_angles is None
    assert d.ik_status.startswith("unreachable (the target's own pose breaks the torque limit")
    assert [j for j, _ in unsteerable(plan)] == ["J"]
