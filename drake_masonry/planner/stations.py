"""Stations of a robot on a linear track: which track positions build the wall, in what order.

Frames: W world, B robot base (at track position ``s``: ``X_WB(s) = translation(s · axis_W) ·
X_WB0``, :mod:`drake_masonry.spec.track`), F flange, T TCP, O brick (top-face centre).
Units: metres [m], radians [rad].

**Reach.** Brick ``i`` is *reachable* from candidate station ``s`` when its release pose
``X_WOdesign · X_OT``, its pre-place pose (one brick height + ``approach_distance`` above) and
its depart pose (straight above, at the safe transit plane of the finished wall,
:func:`safe_plane_z`: the highest the cycle ever leaves it) each have an analytic IK solution
within the joint limits from the base ``X_WB(s)``, the depart pose one whose wrist bend
``q5`` keeps the tool clear of the arm's own links (:class:`WristFold`; a far brick seen from
high up folds the gripper onto link 4):
:meth:`~drake_masonry.kinematics.base.ArmKinematics.ik_batch` over every (brick, station)
pair whose brick lies within the arm's reach sphere of the shoulder at ``s`` (the others
cannot reach it), one batch — O(N·S). The planner checks the whole cycle (scan,
grasp, projection, collisions) afterwards; this only decides where the robot stands.

A station counts as reaching a brick only if every candidate within the track's
``reach_margin`` of it does too (the reach is eroded along the track, the ends of the travel
padded), so bricks are laid away from the edge of the arm's workspace, where the cycle's
other motions (scan, projection, transit) would have no room; the wrist test applies at the
station itself.

**Build-order rule.** A brick is laid only once every brick that *supports* it (a brick whose
top lies at its bed, ``adhesive`` below its bottom, and whose footprint overlaps its footprint
by more than 1 mm²) is laid, and every brick of the course below whose footprint comes within
``BESIDE`` (0.1 m) of its own (:func:`predecessors`): otherwise the robot would lay that lower
brick, and scan its course, under the overhang of the brick above; bricks on the platform need
nothing. At a station the robot lays,
in the design's build order, every brick it reaches whose supports are laid (also those laid
earlier at this station): it builds the section in reach course by course and racks back at
the section's ends wherever a brick would rest on one not yet laid. Then it moves on.

**Choice of stations** (deterministic; three greedy plans, the one with the fewest
relocations wins, then the shortest travel, then the first). (1) Sweeping towards +axis:
among the bricks not yet laid, the one whose last reaching station comes first must be laid
at the next stop, so the next stop is the farthest station that still lays it (with the rule
above); if no station lays it yet, the station that lays the most bricks. Each stop then moves
to the middle of the stations that lay the same bricks from the same state (away from the edge
of reach, same bricks). (2) The same towards −axis. (3) Each stop at the station that lays the
most bricks now (set-cover greedy; nearest on a tie). The carriage starts at track position 0,
so a first station away from 0 counts as a relocation. Without support constraints the sweep
is the interval-stabbing greedy and uses the fewest stations; with them (a tall running-bond
wall racks back half a brick per course, which narrows what one stop can finish) all three
are heuristics. Every brick that some station reaches is laid eventually (the bricks under it
come earlier in the design's build order, which the wall's validation checks); a brick that
no station reaches is refused, naming it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import numpy as np
from shapely import STRtree

from drake_masonry.kinematics.arm import robot_arm
from drake_masonry.kinematics.common import TWO_PI, wrap_pi
from drake_masonry.parallel import can_fork, default_workers, pool_map
from drake_masonry.planner.frames import grasp_target
from drake_masonry.scene.tool import held_brick_box, tool_boxes
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.wall import BrickSpec, WallDesign, footprint_polygon

SUPPORT_AREA = 1e-6  # [m²] footprint overlap that makes one brick support another
BESIDE = 0.1  # [m] a brick of the course below this close to a brick's footprint goes first


@dataclass(frozen=True)
class Station:
    """One stop of the track: position ``s`` [m] and the bricks laid there, in order."""

    s: float
    bricks: tuple[BrickSpec, ...]


# ------------------------------------------------------------------------------ reach
def tool_length(cell: Workcell) -> float:
    """Flange-to-TCP distance plus the grasp offset of the brick frame [m]: how far beyond
    the flange a brick's top-face centre can be."""
    return float(np.linalg.norm(cell.tool.X_FT.xyz) + np.linalg.norm(cell.tool.X_OT.xyz))


def shoulder_distances(wall: WallDesign, cell: Workcell) -> np.ndarray:
    """Distance [m] (N,) from each brick's top-face centre to the nearest shoulder position
    over the whole track travel (to the fixed shoulder without a track) — O(N)."""
    arm = robot_arm(cell.robot)
    p_WO = np.array([b.X_WO.xyz for b in wall.bricks], float).reshape(-1, 3)
    p_W0 = cell.X_WB(0.0) @ arm.p_B_shoulder
    if cell.track is None:
        return np.linalg.norm(p_WO - p_W0, axis=1)
    a = cell.track.axis_W
    lo, hi = cell.track.travel
    s = np.clip((p_WO - p_W0) @ a, lo, hi)
    return np.linalg.norm(p_WO - (p_W0 + s[:, None] * a), axis=1)


def reach_precheck(wall: WallDesign, cell: Workcell, source: str) -> None:
    """O(N) reach pre-check before any planning: every brick's top-face centre must lie within
    the arm's reach of the shoulder plus :func:`tool_length`, at some track position.
    :class:`InputError` naming the first brick out of reach."""
    arm = robot_arm(cell.robot)
    tool = tool_length(cell)
    d = shoulder_distances(wall, cell)
    far = np.flatnonzero(d > arm.reach + tool)
    if far.size:
        b = wall.bricks[int(far[0])]
        where = ("" if cell.track is None else
                 f" at every track position in [{cell.track.travel[0]:g}, "
                 f"{cell.track.travel[1]:g}] m")
        raise InputError(f"{source}: brick '{b.id}' is {d[far[0]]:.3f} m from the shoulder"
                         f"{where}, beyond the {arm.reach:.3f} m reach (+{tool:.3f} m tool) "
                         f"of the {cell.robot.model} ({far.size} bricks out of reach)")


def _fits_limits(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Whether each solution (..., 6) [rad] has, per joint, a 2π representative inside
    ``[lower, upper]`` (NaN: no): (...) bool."""
    k_lo = np.ceil((lower - 1e-9 - q) / TWO_PI)
    k_hi = np.floor((upper + 1e-9 - q) / TWO_PI)
    return np.all(k_lo <= k_hi, axis=-1)


def tool_extent_below_T(cell: Workcell, sizes) -> float:
    """How far [m] the tool, or a held brick of one of ``sizes`` (3,) [m], reaches beyond T
    along +z_T (downwards)."""
    tool = cell.tool
    boxes = tool_boxes(tool) + [held_brick_box(tool, s) for s in sizes]
    return max(float(b.corners_T()[:, 2].max()) for b in boxes)


def safe_plane_z(cell: Workcell, sizes, brick_tops, below_T: float) -> float:
    """TCP height [m] of the safe transit plane over bricks whose top faces are at heights
    ``brick_tops`` [m] (bricks of ``sizes`` (3,) [m] in the wall; ``below_T``
    [m] from :func:`tool_extent_below_T`): the highest obstacle top (pickup brick, construction
    platform, bricks) + ``transit_clearance`` + ``below_T``."""
    tops = [cell.pickup_platform.top_z + max(s[2] for s in sizes),
            cell.construction_platform.top_z, *brick_tops]
    return max(tops) + cell.motion.transit_clearance + below_T


class WristFold:
    """Whether the tool clears the arm's own links by the cell's ``clearance_margin`` at a
    wrist bend ``q5`` and flange turn ``q6`` [rad] (the distance of the tool to the links
    depends on those two joints only): signed distances in the cell's scene, the other joints
    at home, on a grid of bends ``STEP`` apart and turns ``TURN`` apart. :attr:`bend` [rad]:
    the bend up to which the tool clears at every turn, on both sides; beyond it a solution is
    clear when the grid is clear at its bend rounded away from 0 and at both neighbouring
    turns, for its grasp or the symmetric grasp (``q6 + π``), which the planner also tries.

    Along one turn the bends are walked outwards, and a query there also certifies the bends
    after it: turning joint 5 moves no tool point farther from its axis, so the tool–link
    distance changes by at most ``ρ₅`` (the tool's largest distance from that axis at this
    turn) per radian of bend, and a bend within ``(d − required − MARGIN) / ρ₅`` of a query
    that found the tool ``d`` from the links (up to ``RANGE``) is clear — a query there would
    find it at least ``required`` away too (its certified distances are within ``CERT_TOL`` of
    the true ones). The table is the one of a query at every grid point."""

    STEP = 0.01  # [rad]
    TURN = math.radians(5.0)  # [rad]
    RANGE = 0.02  # [m] query range of the walk (the distance it learns)
    MARGIN = 1e-4  # [m] kept above ``required`` by a bend certified without a query

    def __init__(self, cell: Workcell, jobs: int = 1):
        from drake_masonry.scene.diagram import Scene

        self.scene = Scene(cell, None)
        plant = self.scene.plant
        self.tool = {b.name for b in tool_boxes(cell.tool)}
        self.links = {plant.get_body(i).name() for i in plant.GetBodyIndices(self.scene.arm)
                      } - self.tool - {"tool", "flange", "held_brick"}
        self.q_home = np.array(cell.robot.q_home, float)
        self.required = cell.motion.clearance_margin
        self.n_queries = 0
        self._tool_points = self._tool_cover()
        arm = robot_arm(cell.robot)
        self._bends = np.arange(0.0, max(-arm.lower[4], arm.upper[4]) + self.STEP, self.STEP)
        self._turns = np.arange(0.0, TWO_PI, self.TURN)
        bends = self._bends
        # the two sides on two cores (``jobs`` > 1 and forked workers): the same tables
        if jobs > 1 and can_fork():
            sides = list(pool_map(self._side, (-1.0, 1.0), workers=2, chunksize=1))
        else:
            sides = [self._side(-1.0), self._side(1.0)]
        #: clear[side, i, j]: clear at bend side · bends[i] (side 0: −, 1: +), turn turns[j]
        self.clear = np.stack([table for table, _ in sides])
        self.n_queries = sum(n for _, n in sides)
        whole = self.clear.all(axis=2).all(axis=0)  # clear at every turn, both sides
        first = int(np.argmin(whole)) if not whole.all() else len(bends)
        self.bend = float(bends[first - 1]) if first else -1.0  # [rad] (-1: not even at 0)

    def _side(self, sign: float) -> tuple[np.ndarray, int]:
        """``(clear (bends, turns) bool, queries)``: the table of one side (``sign`` of the
        bend), walked outwards turn by turn (class docstring)."""
        bends, turns = self._bends, self._turns
        clear = np.zeros((len(bends), len(turns)), bool)
        n0 = self.n_queries
        credit = np.zeros(len(turns), int)  # bends certified ahead on each turn
        rho = [self._rho(q6) for q6 in turns]  # [m/rad]
        for i, q5 in enumerate(bends):
            for j, q6 in enumerate(turns):
                if credit[j] > 0:
                    clear[i, j], credit[j] = True, credit[j] - 1
                    continue
                d = self._tool_to_links(sign * q5, q6)
                clear[i, j] = d >= self.required
                spare = d - self.required - self.MARGIN
                credit[j] = int(spare / (rho[j] * self.STEP)) if spare > 0 else 0
            if not clear[i].any():
                break  # farther bends fold the tool further
        return clear, self.n_queries - n0

    def _tool_cover(self) -> tuple[np.ndarray, np.ndarray]:
        """``(p_C (m, 3) [m], radii (m,) [m])``: covering balls of the tool's geometry in the
        frame of its carrier (the last link; :func:`~drake_masonry.scene.chain.cover_points`)."""
        from drake_masonry.scene.chain import cover_points

        chain, plant = self.scene.chain, self.scene.plant
        points, radii = [], []
        for gid, carrier in chain.carrier_body.items():
            if self.scene.geometry_name(gid) not in self.tool:
                continue
            body = plant.GetBodyFromFrameId(chain.inspector.GetFrameId(gid))
            X_CB = plant.CalcRelativeTransform(chain.ctx, carrier.body_frame(),
                                               body.body_frame())
            p, r = cover_points(chain.inspector.GetShape(gid),
                                X_CB @ chain.inspector.GetPoseInFrame(gid), body.name())
            points.append(p)
            radii.append(r)
        return np.vstack(points), np.concatenate(radii)

    def _rho(self, q6: float) -> float:
        """``ρ₅`` [m]: the largest distance of a tool point from the axis of joint 5 at the
        turn ``q6`` (the same at every bend: turning about an axis keeps distances to it)."""
        chain = self.scene.chain
        q = self.q_home.copy()
        q[5] = q6
        X = chain.carrier_poses(q[None], chain.base_pose(self.scene.plant_context))[0]
        p_C, rad = self._tool_points
        p_W = p_C @ X[5][:, :3].T + X[5][:, 3]
        o = X[4][:, :3] @ chain.p_CJ[4] + X[4][:, 3]
        a = X[4][:, :3] @ chain.a_C[4]
        return float(np.max(np.linalg.norm(np.cross(p_W - o, a), axis=1) + rad))

    def _tool_to_links(self, q5: float, q6: float) -> float:
        """The smallest distance [m] between a tool geometry and a link (``RANGE`` if none
        is within it) at the bend ``q5`` and turn ``q6`` [rad]."""
        q = self.q_home.copy()
        q[4], q[5] = q5, q6
        _, pairs = self.scene.distance_pairs(q, self.RANGE)
        self.n_queries += 1
        d = self.RANGE
        for r in pairs:
            names = {self.scene.geometry_name(r.id_A), self.scene.geometry_name(r.id_B)}
            if names & self.tool and names & self.links:
                d = min(d, r.distance)
        return d

    def unfolded(self, q: np.ndarray) -> np.ndarray:
        """Whether each solution ``q`` (..., 6) [rad] (NaN: none) keeps the tool clear."""
        q5 = wrap_pi(q[..., 4])
        fine = np.abs(q5) <= self.bend
        far = np.isfinite(q5) & ~fine
        side = (q5[far] > 0).astype(int)
        i = np.minimum(np.ceil(np.abs(q5[far]) / self.STEP - 1e-9).astype(int),
                       self.clear.shape[1] - 1)
        n = self.clear.shape[2]
        ok = np.zeros(side.shape, bool)
        for flip in (0.0, math.pi):
            j = np.floor(np.mod(q[..., 5][far] + flip, TWO_PI) / self.TURN).astype(int) % n
            ok |= self.clear[side, i, j] & self.clear[side, i, (j + 1) % n]
        fine[far] = ok
        return fine


#: (brick, station) pairs from which :func:`reach_matrix` runs on every core by default
PARALLEL_PAIRS = 20_000
PART = 8192  # (brick, station) pairs solved at once by reach_matrix


def reach_matrix(bricks: list[BrickSpec], cell: Workcell, stations: np.ndarray,
                 jobs: int | None = None) -> np.ndarray:
    """``reach[i, k]``: brick ``i`` reachable from station ``stations[k]`` [m] (module
    docstring), (N, S) bool; ``jobs`` worker processes (None: every core from
    :data:`PARALLEL_PAIRS` pairs within reach on; the wrist table's two sides and the IK of
    the pairs split between them, the same matrix)."""
    arm = robot_arm(cell.robot)
    X_OT = cell.tool.X_OT.to_rigid_transform()
    X_TF = cell.tool.X_FT.to_rigid_transform().inverse().GetAsMatrix4()
    X_B0W = cell.X_WB(0.0).inverse().GetAsMatrix4()
    a = np.zeros(3) if cell.track is None else cell.track.axis_W
    up = cell.motion.approach_distance
    sizes = sorted({tuple(b.size) for b in bricks})
    z_safe = safe_plane_z(cell, sizes, [b.X_WO.xyz[2] for b in bricks],
                          tool_extent_below_T(cell, sizes))
    # X_WF of the release, the pre-place and the depart of every brick, (N, 3, 4, 4)
    X_WF = np.empty((len(bricks), 3, 4, 4))
    for i, b in enumerate(bricks):
        X_WT = grasp_target(b.X_WOdesign, X_OT, False).GetAsMatrix4()
        X_WF[i, :] = X_WT @ X_TF
        X_WF[i, 1, 2, 3] += b.size[2] + up
        X_WF[i, 2, 2, 3] += max(z_safe - X_WT[2, 3], b.size[2] + up)
    p_Wsh0 = cell.X_WB(0.0) @ arm.p_B_shoulder
    p_WO = np.array([b.X_WO.xyz for b in bricks], float).reshape(-1, 3)
    d = np.linalg.norm(p_WO[:, None, :] - (p_Wsh0 + stations[:, None] * a)[None], axis=2)
    ii, kk = np.nonzero(d <= arm.reach + tool_length(cell))
    reach = np.zeros((len(bricks), len(stations)), bool)
    if ii.size == 0:
        return reach
    X = X_WF[ii].copy()  # (m, 3, 4, 4): shift the targets by -s·axis, i.e. the base by +s·axis
    X[:, :, :3, 3] -= (stations[kk][:, None] * a[None])[:, None, :]
    X_BF = X_B0W @ X.reshape(-1, 4, 4)
    jobs = default_workers() if jobs is None else jobs
    jobs = jobs if jobs > 1 and len(ii) >= PARALLEL_PAIRS and can_fork() else 1
    judge = partial(_reach_pairs, arm, WristFold(cell, jobs), X_BF)
    # parts of at most PART pairs (temporaries that stay in the cache), at least two per
    # worker; forked workers inherit X_BF and the wrist table
    cuts = np.linspace(0, len(ii), max(2 * jobs, -(-len(ii) // PART)) + 1).astype(int)
    parts = (list(pool_map(judge, cuts[:-1], cuts[1:], workers=jobs, chunksize=1)) if jobs > 1
             else [judge(a, b) for a, b in zip(cuts[:-1], cuts[1:], strict=True)])
    reach[ii, kk] = np.concatenate([every for every, _ in parts])
    if cell.track is not None:
        reach = erode(reach, cell.track.reach_margin, cell.track.station_step)
    unfolded = np.zeros_like(reach)
    unfolded[ii, kk] = np.concatenate([depart for _, depart in parts])
    return reach & unfolded


def _reach_pairs(arm, fold: WristFold, X_BF: np.ndarray, a: int, b: int) -> tuple:
    """``(every pose reached (b − a,), the depart reached unfolded (b − a,))`` for the pairs
    ``a:b`` of :func:`reach_matrix` (their release, pre-place and depart flange poses
    ``X_BF[3a:3b]`` in the base at track position 0)."""
    sol = arm.ik_batch(X_BF[3 * a:3 * b])
    ok = (sol.valid & _fits_limits(sol.q, arm.lower, arm.upper)).reshape(b - a, 3, -1)
    depart = sol.q.reshape(b - a, 3, -1, 6)[:, 2]
    return ok.any(axis=2).all(axis=1), (ok[:, 2] & fold.unfolded(depart)).any(axis=1)


def erode(reach: np.ndarray, margin: float, step: float) -> np.ndarray:
    """``reach`` (N, S) bool true only where it holds at every station within ``margin``
    [m] (stations ``step`` [m] apart; the ends of the travel padded with their own value)."""
    w = int(round(margin / step))
    if w == 0:
        return reach
    padded = np.pad(reach, ((0, 0), (w, w)), mode="edge")
    return np.lib.stride_tricks.sliding_window_view(padded, 2 * w + 1, axis=1).all(axis=2)


# --------------------------------------------------------------------- build order
def supports(wall: WallDesign) -> list[list[int]]:
    """For each brick of ``wall.in_build_order()``, the indices (same order) of the bricks
    that support it (module docstring): :func:`predecessors` at distance 0."""
    return predecessors(wall, 0.0)


def predecessors(wall: WallDesign, beside: float = BESIDE) -> list[list[int]]:
    """For each brick of ``wall.in_build_order()``, the bricks (same order) of the course below
    that must be laid before it: its supports and every brick whose footprint comes within
    ``beside`` [m] of its footprint. A brick laid after a neighbour of the course above would
    be placed (and its course scanned) under that neighbour's overhang; by induction the rule
    keeps every brick more than ``beside`` per course outside the cone above the unlaid ones,
    so the arm never reaches under a racked-back section. A shapely STRtree keeps it near
    O(N log N)."""
    bricks = wall.in_build_order()
    polys = [footprint_polygon(b.X_WOdesign, b.size) for b in bricks]
    grown = [p.buffer(beside) for p in polys]
    tree = STRtree(polys)
    top = np.array([b.X_WO.xyz[2] for b in bricks])
    out = []
    for i, b in enumerate(bricks):
        bed = b.X_WO.xyz[2] - b.size[2] - wall.adhesive
        near = tree.query(grown[i])
        out.append(sorted(int(j) for j in near if j != i and abs(top[j] - bed) <= 1e-6
                          and grown[i].intersection(polys[j]).area > SUPPORT_AREA))
    return out


def layable(reach: np.ndarray, laid: np.ndarray, support: list[list[int]]) -> np.ndarray:
    """``new[i, k]``: brick ``i`` (build order) is laid at station ``k`` by the build-order
    rule, given the bricks ``laid`` (N,) bool before the robot gets there, (N, S) bool."""
    new = np.zeros_like(reach)
    done = laid[:, None] | new  # laid before, or at this station
    for i in range(reach.shape[0]):
        if laid[i]:
            continue
        ok = reach[i].copy()
        for j in support[i]:
            ok &= done[j]
        new[i] = ok
        done[i] = ok
    return new


def _sweep(reach: np.ndarray, support: list[list[int]], order: np.ndarray
           ) -> list[tuple[int, np.ndarray]]:
    """Greedy stops ``(station index, bricks laid mask)`` visiting stations in ``order``
    (indices, the sweep direction); ValueError carrying the index of a brick that no
    station reaches (nothing can be laid any more)."""
    n = reach.shape[0]
    rank = np.empty(len(order), int)
    rank[order] = np.arange(len(order))
    last = np.where(reach.any(axis=1), np.max(np.where(reach, rank[None, :], -1), axis=1), -1)
    laid = np.zeros(n, bool)
    stops = []
    while not laid.all():
        new = layable(reach, laid, support)
        gain = new.sum(axis=0)
        pending = np.flatnonzero(~laid)
        first = int(pending[np.lexsort((pending, last[pending]))[0]])
        if gain.max() == 0:
            raise ValueError(first)
        at = np.flatnonzero(new[first])
        k = int(at[np.argmax(rank[at])]) if at.size else int(order[np.argmax(gain[order])])
        stops.append((k, new[:, k]))
        laid |= new[:, k]
    return stops


def _centred(reach: np.ndarray, support: list[list[int]], stops: list[tuple[int, np.ndarray]]
              ) -> list[tuple[int, np.ndarray]]:
    """Each stop moved to the middle of the stations that lay the same bricks there (the
    sweep's stops sit at the edge of their bricks' reach)."""
    laid = np.zeros(reach.shape[0], bool)
    out = []
    for _, mask in stops:
        new = layable(reach, laid, support)
        same = np.flatnonzero(np.all(new[mask], axis=0))
        out.append((int(same[len(same) // 2]), mask))
        laid |= mask
    return out


def _most_bricks(reach: np.ndarray, support: list[list[int]], stations: np.ndarray
                 ) -> list[tuple[int, np.ndarray]]:
    """Greedy stops, each at the station that lays the most bricks now (the nearest to the
    current one on a tie; the carriage starts at 0); ValueError as :func:`_sweep`."""
    laid = np.zeros(reach.shape[0], bool)
    s, stops = 0.0, []
    while not laid.all():
        new = layable(reach, laid, support)
        gain = new.sum(axis=0)
        if gain.max() == 0:
            raise ValueError(int(np.flatnonzero(~reach.any(axis=1) & ~laid)[0]))
        best = np.flatnonzero(gain == gain.max())
        k = int(best[np.argmin(np.abs(stations[best] - s))])
        stops.append((k, new[:, k]))
        laid |= new[:, k]
        s = stations[k]
    return stops


def _cost(stops: list[tuple[int, np.ndarray]], stations: np.ndarray) -> tuple[int, float]:
    """(relocations, travel [m]) of a stop sequence, the carriage starting at 0."""
    s = np.r_[0.0, stations[[k for k, _ in stops]]]
    moves = np.abs(np.diff(s)) > 1e-12
    return int(moves.sum()), float(np.abs(np.diff(s)).sum())


def choose_stations(reach: np.ndarray, support: list[list[int]], stations: np.ndarray
                    ) -> list[tuple[int, np.ndarray]]:
    """The fewest-relocation plan (then the shortest travel; then the first) of the sweeps
    towards +axis and −axis, each stop centred among the stations that lay its bricks, and
    the most-bricks-first greedy, as ``(station index, laid mask)`` stops; ValueError carrying
    the index of a brick that no station reaches."""
    n = len(stations)
    plans = [_centred(reach, support, _sweep(reach, support, order))
             for order in (np.arange(n), np.arange(n)[::-1])]
    plans.append(_most_bricks(reach, support, stations))
    return min(plans, key=lambda stops: _cost(stops, stations))


def plan_stations(wall: WallDesign, cell: Workcell, source: str = "wall") -> list[Station]:
    """The stations that build ``wall`` in ``cell`` and the bricks laid at each, in order.

    A cell without a track has one station at 0 laying every brick in build order.
    :class:`InputError` naming a brick that no station reaches.
    """
    bricks = wall.in_build_order()
    if cell.track is None:
        return [Station(0.0, tuple(bricks))]
    stations = cell.track.candidates()
    reach = reach_matrix(bricks, cell, stations)
    none = np.flatnonzero(~reach.any(axis=1))
    if none.size:
        raise InputError(f"{source}: brick '{bricks[none[0]].id}' is out of reach (no IK "
                         f"solution within the joint limits) from every station of the track "
                         f"in [{stations[0]:g}, {stations[-1]:g}] m ({none.size} bricks)")
    stops = choose_stations(reach, predecessors(wall), stations)
    return [Station(float(stations[k]), tuple(b for b, m in zip(bricks, mask, strict=True) if m))
            for k, mask in stops]
