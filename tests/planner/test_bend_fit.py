"""Bends with a radius: the closed-form fit of the rigid sections in a curved bend
(vineplan.bend_fit), checked against the wall mesh, and what it does to the plans."""

from __future__ import annotations

import math

import fcl
import numpy as np
import pytest

from tests.planner.planner_helpers import star, turn_direction
from vineplan import manoeuvre as mv
from vineplan.bend_fit import (
    chord_angle,
    curved_bend_fit,
    curved_bend_mesh,
    section_min_radius,
    section_tilt,
)
from vineplan.errors import InfeasibleRouteError, InvalidInputError
from vineplan.network import Node, Pipe, PipeNetwork
from vineplan.network.io import load_network
from vineplan.plan import Decision
from vineplan.planner import plan_route


def _wall(diameter: float, radius: float, turn: float) -> fcl.CollisionObject:
    vertices, faces = curved_bend_mesh(diameter, radius, turn, leg=0.3)
    bvh = fcl.BVHModel()
    bvh.beginModel(len(vertices), len(faces))
    bvh.addSubModel(vertices, faces.astype(np.int32))
    bvh.endModel()
    return fcl.CollisionObject(bvh, fcl.Transform())


def _chord_collides(length: float, width: float, diameter: float, radius: float,
                    clearance: float) -> bool:
    """The cylinder as a chord at the middle of a 90 deg bend, its inner face
    ``clearance`` (m) off the inner wall: does it touch the wall mesh?"""
    turn = math.pi / 2
    psi = turn / 2
    centre = np.array([radius, 0.0, 0.0])
    radial = np.array([-math.cos(psi), 0.0, math.sin(psi)])   # bend centre -> centreline
    axis = np.array([math.sin(psi), 0.0, math.cos(psi)])      # the tangent there
    rot = np.column_stack((np.cross([0.0, 1.0, 0.0], axis), [0.0, 1.0, 0.0], axis))
    at = centre + (radius - diameter / 2 + width / 2 + clearance) * radial
    rod = fcl.CollisionObject(fcl.Cylinder(width / 2, length), fcl.Transform(rot, at))
    return fcl.collide(rod, _wall(diameter, radius, turn), fcl.CollisionRequest(),
                       fcl.CollisionResult()) > 0


# (the tip container in 53 mm needs 25 mm, less than the pipe's radius: no tighter torus)
@pytest.mark.parametrize("section, diameter", [("proximal_length", 0.050), ("tip_length", 0.050),
                                               ("proximal_length", 0.053)])
def test_least_radius_matches_the_wall_mesh(robot, section, diameter):
    length, width = getattr(robot, section), robot.outer_diameter
    need = section_min_radius(length, width, diameter)
    # just wider than needed, the tightest chord clears the torus; just tighter, it cannot
    assert not _chord_collides(length, width, diameter, need + 0.010, clearance=2e-4)
    assert _chord_collides(length, width, diameter, need - 0.010, clearance=2e-4)


def test_least_radius_figures_for_the_paper_device(robot):
    # rigid segment 2 (70 mm x 44 mm) binds: 80 mm in the lab's 50 mm, 46 mm in 53 mm
    assert section_min_radius(robot.proximal_length, robot.outer_diameter, 0.050) == \
        pytest.approx(0.0801, abs=1e-4)
    assert section_min_radius(robot.proximal_length, robot.outer_diameter, 0.053) == \
        pytest.approx(0.0461, abs=1e-4)
    assert section_min_radius(0.07, 0.044, 0.044) == math.inf
    assert section_tilt(0.07, 0.044, 0.044) == 0.0 and section_tilt(0.07, 0.044, 0.09) == math.pi / 2
    assert chord_angle(0.2, 0.05) == math.pi / 2


def test_closed_form_is_monotone(robot):
    g = mv.robot_geometry(robot)
    turns = np.radians(np.arange(0, 181, 5))
    dias = np.arange(0.044, 0.084, 0.002)
    radii = np.arange(0.0, 0.3, 0.01)
    ok = np.array([[[curved_bend_fit(g, t, d, r)[0] for r in radii] for d in dias] for t in turns])
    assert ok.any() and not ok.all()
    assert (ok[:-1] >= ok[1:]).all()          # gentler turn
    assert (ok[:, 1:] >= ok[:, :-1]).all()    # wider pipe
    assert (ok[:, :, 1:] >= ok[:, :, :-1]).all()   # larger radius


@pytest.mark.parametrize("turn, d, radius, fits, planner", [
    (45, 50, 100, True, "bend"),         # the lab's connectors (2 D estimate)
    (45, 50, 75, False, "RRTConnect"),   # a long-radius elbow is too tight in 50 mm
    (45, 53, 80, True, "bend"),          # the maze's and anti-gravity branches (1.5 D)
    (45, 53, 0, False, "RRTConnect"),    # the same as a sharp tee
    (45, 50, 0, False, "RRTConnect"),
    (90, 53, 80, False, "RRTConnect"),   # the distal joint would bend 59 deg in that bend
    (90, 53, 100, True, "bend"),
    (5, 53, 0, True, "geometry"),        # within the sections' tilt in the pipe: any corner
])
def test_the_paper_turns_pass_because_of_their_radius(robot, turn, d, radius, fits, planner):
    res = mv.junction_fits(robot, turn, d, d, radius)
    assert (res.fits, res.planner) == (fits, planner), res.detail
    assert res.radius_mm == radius


def test_refusal_names_the_binding_section(robot):
    res = mv.junction_fits(robot, 45, 50, 50, 75)
    assert "rigid segment 2 (70 mm x 44 mm) needs a bend radius >= 80.1 mm" in res.detail
    assert "as a sharp corner: sharpest turn through 50 mm pipes: 0 deg" in res.detail
    tight = mv.junction_fits(robot, 45, 50, 50, 30)
    assert "tighter than 41.3 mm: a sharp corner" in tight.detail


@pytest.mark.parametrize("radius", [-1, 2.5, "80", True])
def test_bad_radius_is_refused(robot, radius):
    with pytest.raises(InvalidInputError, match="radius_mm"):
        mv.junction_fits(robot, 45, 53, 53, radius)


def _tee(radius: float | None) -> PipeNetwork:
    """A 53 mm tee: straight on, or 45 deg left, the junction's radius as given."""
    return star({"S": ((1.0, 0.0, 0.0), 0.053), "L": (turn_direction(45), 0.053),
                 "R": (turn_direction(45, "right"), 0.053)}, bend_radius=radius)


def test_a_sharp_tee_in_a_narrow_pipe_is_refused_a_swept_one_is_not(robot):
    with pytest.raises(InfeasibleRouteError, match="rigid sections do not fit"):
        plan_route(_tee(None), robot, "IN", "L")          # a tee: sharp by default
    plan = plan_route(_tee(0.08), robot, "IN", "L")
    (d,) = plan.steers
    assert d.junction == "J" and d.bend_radius_m == pytest.approx(0.08)
    assert plan_route(_tee(None), robot, "IN", "S").pipes == ("F", "PS")   # straight on: no turn


def test_a_bend_drawn_as_a_vertex_uses_the_vertex_radius(robot):
    a = math.radians(45)
    corner = [0.3, 0.0, 0.0]
    end = [0.3 + 0.3 * math.cos(a), 0.3 * math.sin(a), 0.0]

    def pipe(radius):
        return PipeNetwork("v", [Node("IN", [0, 0, 0], "entry"), Node("E", end)],
                           [Pipe("P", "IN", "E", [corner], 0.050, bend_radii=radius)])

    with pytest.raises(InfeasibleRouteError, match="vertex 1 of pipe P"):
        plan_route(pipe(None), robot, "IN", "E")          # default 1.5 D = 75 mm in 50 mm
    plan = plan_route(pipe([0.1]), robot, "IN", "E")
    (d,) = plan.decisions
    assert d.site == "vertex" and d.bend_radius_m == pytest.approx(0.1)


@pytest.mark.parametrize("name, start, goal, radius", [
    ("lab3d", "IN", "OUT", 0.1), ("maze2d", "IN", "GOAL", 0.08),
    ("antigravity", "IN", "UP_END", 0.08)])
def test_bundled_set_ups_pass_by_their_connectors_radius(robot, name, start, goal, radius):
    net = load_network(name)
    plan = plan_route(net, robot, start, goal, check_ik=False)
    turns = [d for d in plan.decisions if d.turn > math.radians(10)]
    assert turns and all(d.bend_radius_m == pytest.approx(radius) for d in turns)
    # the same set-up with sharp connectors has no route
    data = net.to_dict()
    for node in data["nodes"]:
        if "bend_radius" in node:
            node["bend_radius"] = 0.0
    from vineplan.network.io import network_from_dict

    with pytest.raises(InfeasibleRouteError):
        plan_route(network_from_dict(data), robot, start, goal, check_ik=False)


def test_a_plan_file_without_the_field_reads_as_sharp():
    d = Decision("J", "A", "B", 0.3, 0.5, (0.0, 0.0, 1.0), False, 100.0, bend_radius_m=0.08)
    data = d.to_dict()
    assert data["bend_radius_m"] == 0.08 and Decision.from_dict(data) == d
    del data["bend_radius_m"]
    assert Decision.from_dict(data).bend_radius_m == 0.0
