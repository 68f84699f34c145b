"""The planner's IK confirmation of a steer (:func:`vineplan.steer_ik.steer_ik_answer`):
where the statics settle that the target's own pose cannot be held, a bounded local solve
replaces the IK's global search; the verdict must be the full search's."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import examples
from tests.planner.planner_helpers import load_epanet_network
from vineplan import ik
from vineplan import steer_ik as steer_ik_module
from vineplan.kinematics import world_to_device
from vineplan.planner import plan_route, steer_ik_answer
from vineplan.statics import STANDARD_GRAVITY
from vineplan.workspace import cone_directions


def gravity_in_frame(pitch: float, yaw: float) -> tuple[float, float, float]:
    """Gravity (m/s^2) in frame {2} of a heading ``pitch`` (rad) above level toward ``yaw``."""
    heading = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw),
                        math.sin(pitch)])
    g = world_to_device(heading, np.array([0.0, 0.0, -STANDARD_GRAVITY]))
    return tuple(float(v) for v in g)


def full_search(robot, target, gravity):
    return ik.solve_ik(robot, np.array(target), gravity=np.array(gravity), backend="fast")


@settings(max_examples=examples(12))
@given(tilt_off=st.floats(-math.radians(3.0), math.radians(1.0)),
       azimuth=st.floats(-math.pi, math.pi),
       pitch=st.floats(-math.radians(40.0), math.radians(40.0)),
       yaw=st.floats(0.0, 2.0 * math.pi))
def test_the_verdict_is_the_full_searchs_near_the_cone_edge(long_reach, tilt_off, azimuth, pitch, yaw):
    # a compliant steer aims at the cone's edge toward the branch: the targets here are
    # within a few degrees of it, inside and outside, at any heading's gravity
    target = tuple(float(v) for v in cone_directions(long_reach.joint_limit + tilt_off, azimuth))
    gravity = gravity_in_frame(pitch, yaw)
    reachable, status, spools, error = steer_ik_answer(long_reach, target, gravity)
    full = full_search(long_reach, target, gravity)
    assert error == ""
    assert reachable == full.reachable, (target, gravity, status, full.status)
    assert (spools is not None) == reachable          # an unreachable answer is no command
    if reachable:
        np.testing.assert_allclose(spools, full.spool_angles, atol=1e-9)


def test_ky4s_compliant_steers_hold_the_full_searchs_nearest_pose(long_reach, fresh_caches):
    # the benchmark's ky4 route (benchmarks/bench_plan.py): six compliant steers at the
    # cone's edge that the statics cannot hold (torque or gravity), two active ones held.
    # The edge targets stay unreachable by the full search too; each compliant steer is
    # commanded to the held pose nearest its edge target, the one the full search finds
    net = load_epanet_network("ky4")
    edges = plan_route(net, long_reach, "J-730", "J-408", check_ik=False).steers
    plan = plan_route(net, long_reach, "J-730", "J-408")
    kinds = [(d.kind, d.ik_reachable) for d in plan.steers]
    assert kinds.count(("compliant", True)) == 6 and kinds.count(("active", True)) == 2
    for edge, d in zip(edges, plan.steers, strict=True):
        g = world_to_device(np.array(d.heading_in), np.array([0.0, 0.0, -STANDARD_GRAVITY]))
        full = full_search(long_reach, edge.tip_direction, g)
        if d.kind == "active":
            assert full.reachable and d.ik_status == f"reachable ({full.status})"
            assert d.tip_direction == edge.tip_direction
            continue
        assert not full.reachable
        assert d.ik_status.startswith("reachable (held edge pose ")
        np.testing.assert_allclose(d.tip_direction, full.direction, atol=1e-5)
        shift = math.acos(min(1.0, float(np.dot(d.tip_direction, edge.tip_direction))))
        assert shift == pytest.approx(full.error, abs=1e-5)
        assert f"{math.degrees(shift):.2g} deg from the edge target" in d.ik_status


def test_a_near_miss_goes_to_the_full_search(monkeypatch, long_reach, fresh_caches):
    # a local answer within NEAR_MISS of the target does not settle "unreachable": with
    # the margin wide open every unheld target is decided by the full search
    target = tuple(float(v) for v in cone_directions(long_reach.joint_limit, 0.0))
    gravity = gravity_in_frame(0.0, 0.0)
    assert ik.target_limits(long_reach, np.array(target), np.array(gravity)) != ("solver",)
    monkeypatch.setattr(steer_ik_module, "NEAR_MISS", math.inf)
    reachable, status, spools, _ = steer_ik_answer(long_reach, target, gravity)
    full = full_search(long_reach, target, gravity)
    assert (reachable, status, spools) == (False, full.status, None)
