"""The execution-ready plan: every change of heading, arc lengths, roll reference, and a
plan file that round-trips exactly (vineplan.plan, plan.schema.json)."""

from __future__ import annotations

import itertools
import json
import math

import jsonschema
import numpy as np
import pytest

from tests.planner.planner_helpers import star, turn_direction
from tests.planner.test_planner_errors import loop_back
from vineplan.cli import main
from vineplan.errors import PlanFileError
from vineplan.network.io import load_network
from vineplan.plan import BranchPlan, load_plan, plan_schema
from vineplan.planner import plan_route


@pytest.fixture(scope="module")
def lab_plan(request):
    from vineplan.robot import load_robot

    return plan_route(load_network("lab3d"), load_robot(), "IN", "OUT")


def test_every_change_of_heading_is_an_entry_passive_ones_included(lab_plan):
    kinds = [d.kind for d in lab_plan.decisions]
    assert kinds == ["passive"] * 5                     # five 45 deg connectors
    assert all(d.spool_angles is None and d.ik_reachable is None for d in lab_plan.decisions)
    assert all("enters" in d.passive_behaviour for d in lab_plan.decisions)


def test_arc_lengths_position_and_diameters(robot, lab_plan):
    net = load_network("lab3d")
    for d in lab_plan.decisions:
        assert d.position == pytest.approx(net.arrays.positions[net.nodes.index(d.junction)])
        assert d.diameter_in_m == pytest.approx(net.pipes[d.from_pipe].diameter)
        assert d.steer_start_m == pytest.approx(d.distance_m - d.diameter_in_m / 2)
        assert d.release_m == pytest.approx(d.distance_m + robot.r_eff + robot.joint_spacing
                                            + d.diameter_out_m / 2)
        assert np.dot(d.heading_in, d.heading_out) == pytest.approx(math.cos(d.turn))
        assert np.dot(d.roll_reference, d.heading_in) == pytest.approx(0.0, abs=1e-12)


def test_segment_pressures_rise_between_decisions(lab_plan):
    p = lab_plan.segment_pressures_pa
    assert len(p) == len(lab_plan.decisions) + 1
    assert all(a < b for a, b in itertools.pairwise(p))
    assert p[-1] == pytest.approx(lab_plan.growth_pressure_pa)
    for before, d in zip(p, lab_plan.decisions):
        assert before < d.growth_pressure_pa


def test_a_junction_passed_twice_is_numbered_per_visit(robot):
    net = loop_back(0.1)          # 100 mm: wide enough to pass J beside the body
    plan = plan_route(net, robot.with_(brace_diameter=0.12), "IN", "GOAL")
    assert plan.nodes.count("J") == 2
    # the first pass of J is straight on (no change of heading), the second turns: visit 2
    at_j = [d.visit for d in plan.decisions if d.junction == "J"]
    assert at_j == [2]


def test_a_vertical_riser_has_a_defined_roll_reference(robot):
    s2 = math.sqrt(0.5)
    net = star({"S": ((0.0, 0.0, 1.0), 0.053), "P": ((0.0, s2, s2), 0.053)},
               feed=(0.0, 0.0, -1.0), bend_radius=0.08)      # a swept branch (sharp: no fit)
    plan = plan_route(net, robot, "IN", "P", check_ik=False)
    (d,) = plan.decisions
    assert d.kind != "passive" and not d.brace  # gravity along the axis: no roll torque
    assert d.roll_reference == pytest.approx((0.0, 1.0, 0.0))     # world +y stands in for up


def test_plan_file_round_trips_exactly(tmp_path, lab_plan):
    path = lab_plan.save(tmp_path / "plan.json")
    back = load_plan(path)
    assert back == lab_plan and back.stats == lab_plan.stats
    assert back.to_dict() == lab_plan.to_dict()
    assert BranchPlan.from_dict(json.loads(path.read_text())) == lab_plan
    jsonschema.validate(json.loads(path.read_text()), plan_schema())


def test_a_steered_plan_round_trips_with_its_commands(tmp_path, robot):
    plan = plan_route(load_network("antigravity"), robot, "IN", "UP_END")
    assert any(d.spool_angles for d in plan.decisions)
    assert load_plan(plan.save(tmp_path / "p.json")) == plan


def test_a_bad_plan_file_gets_a_clear_error(tmp_path, lab_plan):
    with pytest.raises(PlanFileError, match="file not found"):
        load_plan(tmp_path / "none.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(PlanFileError, match="not a JSON plan file"):
        load_plan(bad)
    data = lab_plan.to_dict()
    data["decisions"][0]["turn"] = "45"
    bad.write_text(json.dumps(data))
    with pytest.raises(PlanFileError, match="decisions/0/turn"):
        load_plan(bad)


def test_units_in_the_file_are_si_and_radians(lab_plan):
    data = lab_plan.to_dict()
    d = data["decisions"][0]
    assert d["turn"] == pytest.approx(math.pi / 4) and d["turn_deg"] == pytest.approx(45.0)
    degree_keys = {k for k in d if "deg" in k}
    assert degree_keys == {"turn_deg", "theta_deg", "beta_deg"}


def test_unreachable_ik_answers_are_not_commands(monkeypatch, robot, fresh_caches):
    from vineplan import ik

    real = ik.solve_ik

    def unreachable(*args, **kwargs):
        sol = real(*args, **kwargs)
        object.__setattr__(sol, "reachable", False)
        return sol

    monkeypatch.setattr(ik, "solve_ik", unreachable)
    plan = plan_route(load_network("maze2d"), robot, "IN", "GOAL")
    assert all(d.ik_reachable is False and d.spool_angles is None for d in plan.decisions)


def test_cli_out_writes_the_plan_file(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", "lab3d", "--start", "IN", "--goal", "OUT", "--out", str(out)]) == 0
    assert f"plan    : {out}" in capsys.readouterr().out
    assert load_plan(out).pipes == ("P1", "P2", "P3", "P4", "P5", "P6")


def test_cli_explain_lists_the_blocking_reasons_near_the_goal(capsys, robot):
    import argparse

    from vineplan.cli.plan import run
    from vineplan.errors import InfeasibleRouteError

    net = star({"N": (turn_direction(0), 0.040), "X": (turn_direction(130), 0.053)})
    args = argparse.Namespace(start="IN", goal="X", cost="default", explain=True, plot=None,
                              json=False, out=None, xy_scale=None)
    with pytest.raises(InfeasibleRouteError):
        run(args, network=net, robot=robot)
    out = capsys.readouterr().out
    assert out.startswith("No route IN -> X; candidate branches at the junctions nearest the goal:")
    assert "node J: F->PX: 130 deg turn F->PX exceeds 52.5 deg + compliance 52.5 deg" in out
    assert "node J: F->PN: 40 mm < device 44 mm" in out
