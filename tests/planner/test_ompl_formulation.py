"""The route problem in OMPL's terms: the project's planner is an ompl.base.Planner, and
OMPL's own sampling planners run on the same ProblemDefinition for comparison."""

from __future__ import annotations

import math
from pathlib import Path

import ompl.base as ob
import pytest

from tests.planner.planner_helpers import reference_optimum
from vineplan.network.io import load_network
from vineplan.planner import OmplRouteProblem, compare_with_ompl, plan_route, planner_class
from vineplan.route_search import COSTS, RouteSearch, build_graph


def test_planner_is_an_ompl_planner_and_writes_the_solution_path(robot):
    net = load_network("maze2d")
    graph = build_graph(net, robot, net.nodes.index("IN"), net.nodes.index("GOAL"), COSTS["default"])
    problem = OmplRouteProblem(graph, RouteSearch(graph, robot, None), net)
    planner = planner_class()(problem.si, problem, (robot.tail_length, math.inf))
    assert isinstance(planner, ob.Planner) and planner.getName() == "TransitionGraphPlanner"
    planner.setProblemDefinition(problem.pdef)
    planner.setup()
    status = planner.solve(1.0)
    assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    assert problem.pdef.hasExactSolution()
    states = problem.path_states()
    assert states[0] == graph.start_state and states[-1] == graph.goal_state
    cost = problem.pdef.getSolutionPath().cost(problem.objective).value()
    assert cost == pytest.approx(reference_optimum(net, robot, "IN", "GOAL"))


def test_objective_and_motion_validator_encode_the_transition_graph(robot):
    net = load_network("antigravity")
    graph = build_graph(net, robot, net.nodes.index("IN"), net.nodes.index("UP_END"), COSTS["default"])
    problem = OmplRouteProblem(graph, RouteSearch(graph, robot, None), net)
    for e in range(len(graph.src)):
        a, b = problem.state(int(graph.src[e])), problem.state(int(graph.dst[e]))
        assert problem.motion_validator.checkMotion(a, b)
        assert problem.objective.motionCost(a, b).value() == pytest.approx(graph.cost[e])
    # FEED travelled backwards (state 1) is not entered from the start node IN... from IN
    # only FEED forwards (state 0) is
    s, wrong = problem.state(graph.start_state), problem.state(1)
    assert not problem.motion_validator.checkMotion(s, wrong)
    assert math.isinf(problem.objective.motionCost(s, wrong).value())


@pytest.mark.parametrize("name, start, goal, must_solve", [
    ("lab3d", "IN", "OUT", True), ("antigravity", "IN", "UP_END", True),
    ("maze2d", "IN", "X3", False)])   # maze2d: solved in ~1 run of 3 in 0.5 s (docs/planner.md)
def test_ompl_planners_on_the_same_problem_never_beat_the_exact_planner(robot, name, start, goal,
                                                                         must_solve):
    results = compare_with_ompl(load_network(name), robot, start, goal,
                                planners=("RRT", "RRTConnect", "RRTstar", "AORRTC"), time_limit=0.5)
    exact = results.pop("TransitionGraphPlanner")
    assert exact["solved"]
    assert exact["cost"] == pytest.approx(plan_route(load_network(name), robot, start, goal).cost)
    solved = [r for r in results.values() if r["solved"] and math.isfinite(r["cost"])]
    if must_solve:
        assert solved, "RRTConnect solves these small networks in every run we tried"
    for r in solved:
        assert r["cost"] >= exact["cost"] - 1e-9


def test_simple_setup_drives_the_planner_and_its_termination_condition(long_reach):
    from vineplan.network.generators import grid_network

    net = grid_network(60, 60, diameter=0.1)
    graph = build_graph(net, long_reach, 0, len(net.nodes) - 1, COSTS["default"])
    problem = OmplRouteProblem(graph, RouteSearch(graph, long_reach, None), net)
    planner = planner_class()(problem.si, problem, (long_reach.tail_length, math.inf))
    # SimpleSetup.solve calls solve(ptc) from C++; a spent time budget stops the search
    assert problem.solve(planner, 0.0).getStatus() == ob.PlannerStatus.TIMEOUT
    assert problem.solve(planner, 60.0).getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    assert problem.setup.haveExactSolutionPath()


def test_ompl_tools_benchmark_runs_both_kinds_of_planner(robot, tmp_path):
    from vineplan.planner import benchmark_with_ompl

    log = benchmark_with_ompl(load_network("lab3d"), robot, "IN", "OUT", str(tmp_path / "b.log"),
                              planners=("RRTConnect",), time_limit=0.3, runs=2)
    text = Path(log).read_text(encoding="utf-8")
    # the results: one block per planner, "geometric_<name>" ... "<n> runs"
    start = text.index("geometric_TransitionGraphPlanner\n")
    block = text[start:text.index("geometric_", start + 10)]
    assert "2 runs" in block and "geometric_RRTConnect\n" in text
