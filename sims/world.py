"""The body in the network: growth by eversion, junctions, dead ends, the lumen's walls.

* **Growth.** Body material released at the base everts at the tip: the tip advances
  half the released length (the tail moves at twice the tip speed). It grows only while
  the body pressure exceeds what eversion and the tail tension need
  (:func:`sims.models.growth_needed_pressure`: the capstan tail tension of the bends
  behind the tip, plus obstruction and brace drag); otherwise it stalls and the base
  spool, a brake the tail pulls on, releases nothing.
* **Junctions.** When the tip reaches a node, the way on follows from the tip's world
  direction, the branch headings and diameters, by the planner's rule
  (:func:`sims.models.branch_taken`). No way on (a dead end) or a rejected fit (None)
  stops the tip at the node: it is wedged and growth stalls until it is steered into a
  way on (every growth attempt asks the rule again with the tip's direction then).
* **Walls.** :meth:`World.lumen` says which directions the tip section may point in: a
  cone about the lumen's chord (clearance of the tip container in the pipe); at a
  junction just ahead of the tip, open towards every way on with only the floor below.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sims import models
from sims.route import Leg, Route
from vineplan.network import PipeNetwork
from vineplan.robot import Robot

#: a junction's openings become reachable once the tip is within this many pipe
#: diameters of the node (estimate: a branch mouth opens half a diameter before the
#: junction centre; the 15 cm maze pipes leave no room for more)
OPENING_REACH_DIAMETERS = 0.5


@dataclass(frozen=True)
class Lumen:
    """Where the walls let the tip section point, in the world frame.

    In a pipe: within ``cone`` (rad) of ``axis`` (3,) unit, the lumen's chord over the
    tip section (the tip container's clearance). At a junction just ahead (``floor`` not
    None) the walls are open towards the ways on and only the junction's floor holds
    the tip: its direction's upward (world z) component may not fall below ``floor``
    (the lowest way on's, less the clearance), so a tip steered up there has nothing
    beside it. ``key`` changes whenever any of these does (for caching).
    """

    axis: tuple[float, float, float]
    cone: float
    floor: float | None
    key: tuple


def wall_cone(robot: Robot, diameter: float) -> float:
    """Half angle (rad) the tip section can tilt in a pipe of inner ``diameter`` (m).

    The tip container (diameter 2 r) of length r_eff pivots at the distal joint on the
    axis: it touches the wall when its far rim has used the clearance ``D - 2 r``
    (estimate of the contact geometry; the paper gives none).
    """
    clearance = max(0.0, diameter - 2.0 * robot.joint_radius)
    return math.atan2(clearance, robot.r_eff)


class World:
    """The everting body in ``network``, from ``start_node`` along ``first_pipe``.

    ``tip_arc`` (m) is the tip's arc length along the route from the start node;
    ``released_m`` the body material released so far (twice the tip's advance).
    ``decide`` may replace the junction rule (the tip-wedged fault wraps it).
    """

    def __init__(self, robot: Robot, network: PipeNetwork, start_node: str, first_pipe: str,
                 start_arc: float = 0.0):
        self.robot = robot
        self.network = network
        self.route = Route(network, start_node, first_pipe, robot.wall_friction)
        self.tip_arc = float(start_arc)
        self.start_arc = float(start_arc)
        self.released_m = 0.0
        self.blocked: str | None = None      # why the tip stopped: "dead_end", "wedged", ...
        self.decide: Callable[[str, Leg, np.ndarray, np.ndarray, np.ndarray], int | None] = \
            self.branch_rule
        self._need_key: tuple | None = None
        self._need = 0.0
        self._branch_cache: dict[tuple[str, str], tuple[list[str], np.ndarray, np.ndarray]] = {}

    # ------------------------------------------------------------------ junctions
    def ways_on(self, node: str, incoming: str) -> tuple[list[str], np.ndarray, np.ndarray]:
        """Pipes leaving ``node`` other than ``incoming``: ids, headings (B, 3), diameters (B,)."""
        key = (node, incoming)
        hit = self._branch_cache.get(key)
        if hit is None:
            ids = [p for p in self.network.pipes_at(node) if p != incoming]
            heads = np.array([self.network.heading_leaving(p, node) for p in ids]).reshape(-1, 3)
            diams = np.array([self.network.pipes[p].diameter for p in ids], dtype=float)
            hit = self._branch_cache[key] = (ids, heads, diams)
        return hit

    def branch_rule(self, node: str, leg: Leg, tip_direction: np.ndarray,
                    headings: np.ndarray, diameters: np.ndarray) -> int | None:
        """The planner's rule: :func:`sims.models.branch_taken`."""
        return models.branch_taken(self.robot, tip_direction, headings, diameters)

    # ------------------------------------------------------------------ growth
    def needed_pressure(self, extra_force: float = 0.0) -> float:
        """Pressure (Pa) growth needs now at the tip (bends behind it, ``extra_force`` N)."""
        key = (self.route.capstan(self.tip_arc), extra_force)
        if key != self._need_key:
            self._need_key = key
            self._need = models.growth_needed_pressure(self.robot, key[0], extra_force)
        return self._need

    def advance(self, ds: float, tip_direction: Callable[[], np.ndarray]) -> float:
        """Move the tip by ``ds`` m of arc (negative: retract); returns the arc moved.

        Crossing a node asks the junction rule with ``tip_direction()`` (world, unit).
        Released material changes by twice the arc moved.
        """
        s0 = self.tip_arc
        if ds < 0:
            s = max(self.start_arc, s0 + ds)
            while len(self.route.legs) > 1 and s < self.route.legs[-1].arc0 - 1e-12:
                self.route.pop()
            self.tip_arc = s
            self.blocked = None
        else:
            s = s0
            remaining = ds
            while remaining > 0:
                end = self.route.end_arc
                if s + remaining <= end + 1e-12:
                    # up to the node, not beyond: the way on is chosen only when the
                    # tip passes the node (so it may stop there and be steered first)
                    s = min(end, s + remaining)
                    remaining = 0.0
                    self.blocked = None
                    break
                remaining -= max(0.0, end - s)
                s = end
                leg = self.route.legs[-1]
                node = leg.exit
                ids, heads, diams = self.ways_on(node, leg.pipe)
                if not ids:
                    self.blocked = "dead_end"
                    break
                choice = self.decide(node, leg, tip_direction(), heads, diams)
                if choice is None:
                    self.blocked = "wedged"
                    break
                self.route.append(ids[choice], node)
                self.blocked = None
            self.tip_arc = s
        moved = self.tip_arc - s0
        self.released_m += 2.0 * moved
        return moved

    def at_node_ahead(self) -> bool:
        """True when the tip stands at the end node of its route (waiting to decide)."""
        return self.tip_arc >= self.route.end_arc - 1e-12

    # ------------------------------------------------------------------ walls
    def at_opening(self, s: float) -> bool:
        """Whether the tip at arc ``s`` is at the junction ahead (its openings in reach)."""
        last = self.route.legs[-1]
        return 0.0 <= self.route.end_arc - s <= OPENING_REACH_DIAMETERS * last.diameter

    def lumen(self, s: float | None = None) -> Lumen:
        """The walls around the tip section with the tip at arc ``s`` (default: now)."""
        r = self.robot
        s = self.tip_arc if s is None else s
        joint = s - r.r_eff
        route = self.route
        leg = route.leg_at(s)
        cone = wall_cone(r, leg.diameter)
        p0, p1 = route.point(joint), route.point(s)
        chord = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
        n = math.sqrt(chord[0] ** 2 + chord[1] ** 2 + chord[2] ** 2)
        axis = route.tangent(joint) if n < 1e-9 else (chord[0] / n, chord[1] / n, chord[2] / n)
        floor = None
        if self.at_opening(s):
            last = route.legs[-1]
            _, heads, _ = self.ways_on(last.exit, last.pipe)
            lowest = min([axis[2], *(float(h[2]) for h in heads)])
            floor = math.sin(max(-math.pi / 2, math.asin(max(-1.0, min(1.0, lowest))) - cone))
        seg_j, seg_t = route.segment_index(joint), route.segment_index(s)
        key = (seg_j, seg_t, len(route.legs), leg.pipe, floor, s if seg_j != seg_t else None)
        return Lumen(axis, cone, floor, key)
