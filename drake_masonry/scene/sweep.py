"""Geometric paths of robot motions and their collision/clearance checks.

Frames: W world, B robot base, F flange, T TCP. Units: metres, radians.

* ``JointMove``: the controller interpolates linearly in joint space (MoveAbsJ / movej), so
  the checked path is ``q(s) = q0 + s (q1 − q0)``, ``s ∈ [0, 1]``.
* ``LinearMove``: the controller moves the TCP on a straight line with the orientation
  slerped (MoveL / movel); the checked path is a dense IK of that line that stays on one
  configuration branch (Newton steps on the analytic Jacobian from the previous sample,
  verified by FK to 1e-9 m), dense enough that no point of the robot moves more than
  ``max_sample_displacement`` between samples.

**Sampling bound.** Between two configurations the displacement of any point of the robot,
tool or held brick is bounded by ``Σ_i |Δq_i| r_i`` where ``r_i`` is the largest distance
from joint ``i``'s axis to any point moved by it (:func:`joint_radii`, a conservative bound
from the kinematic parameters and the tool's extent). The check uses *conservative
advancement*: at every sample it queries the signed distance ``d`` to the nearest unfiltered
pair (SceneGraph, up to ``far`` metres) and advances by a displacement bound of
``max(step, d − required)``, so the clearance between samples is at least ``required`` when
``d`` is large and at least ``d − step`` close to obstacles. Hence the true minimum clearance
of a motion is ≥ min(``required``, reported minimum − ``step``) (``step`` 2 mm by default) and
≤ the reported minimum (a sampled value): a motion whose samples all keep ``required`` is
certified to keep ``required − step``, so checking at ``required + step`` certifies
``required``. This needs every queried distance to be no longer than the true one: the
distances of pairs with a cylinder or capsule, where SceneGraph's (FCL's GJK) answer can err
long, are certified first (:mod:`drake_masonry.scene.exact`).

**Configuration-dependent radii** (:class:`SweepBound`, used by :class:`PathChecker`).
``joint_radii`` holds for every configuration and is therefore loose (1.87 m for UR joint 1
while the tool is usually ≈ 0.7 m from that axis). The checker also evaluates, at each sample
``q_a``, the radii ``R_i = max_{p ∈ P_i} ρ_i(p, q_a)`` where ``P_i`` is every collision
geometry moved by joint ``i`` (arm links after joint ``i``, tool, the active held brick) and
``ρ_i(p, q) = dist(p, axis i)``; geometries are covered by points with radii (box: its 8
corners, radius 0 — the distance to a line is convex, so its maximum over a box is at a
corner; cylinder/capsule: the two end-cap centres with the cap radius; sphere: centre and
radius), so ``ρ_i ≤ |(c − o_i) × a_i| + radius``. Joint axes and points come from the
plant's body poses (the same kinematics SceneGraph checks).

Derivation. Let the step run over a path ``q(s)`` with total variation ``V_i = ∫|q̇_i|`` per
joint (``|Δq_i|`` on one straight segment). (1) A point ``p`` moved by joints ``1..k`` has
world velocity ``Σ_i q̇_i a_i × (p − o_i)``, of norm ``≤ Σ_i |q̇_i| ρ_i(p)``, so its travel is
``≤ Σ_i V_i R_i*`` with ``R_i* = max over the step and over P_i of ρ_i``. (2) ``ρ_i(p)`` is the
distance from ``p`` to a line fixed in link ``i``'s frame, so it changes only through ``p``'s
motion in that frame, which is due to joints ``j > i`` and by (1) is ``≤ Σ_{j>i} V_j R_j*``:
``R_i* ≤ R_i + Σ_{j>i} V_j R_j* ≤ R_i + δ*`` with ``δ* = Σ_j V_j R_j*`` (and ``R_6* = R_6``).
(3) Hence ``δ* ≤ Σ_i V_i R_i + σ δ*`` with ``σ = Σ_{i≤5} V_i``, i.e. for ``σ < 1``

    ``δ* ≤ Σ_i V_i R_i(q_a) / (1 − σ)``,

a bound on the travel of every robot point during the step. (4) For a pair of robot
geometries the relative travel of the distal one in the proximal one's frame involves only
the joints between them, so the same ``δ*`` bounds the change of every pair's distance (as
for ``joint_radii``). The same argument applied to one geometry's points and only the joints
between it and the other body of a pair bounds that pair's distance change by
``Σ_{lo ≤ i < hi} V_i R_i(g) / (1 − σ)`` (``R_i(g)``: radii of the distal geometry ``g``
alone); :meth:`PathChecker.check_polyline` gives each reported pair its own budget
``max(step, d − required)`` under that bound, every unreported pair (``d > far``) the
budget ``far − required`` under the global one, and also accepts the static advancement
``Σ V_i r_i ≤ max(step, d_min − required)``; so every pair keeps ``≥ required`` or loses at
most ``step`` between samples and the guarantee above is unchanged — only fewer samples are
needed (67 536 → ≈ 20 500 signed-distance queries for ``nonstandard_28`` on the UR10e cell).

**Broad phase** (:mod:`drake_masonry.scene.broadphase`, ``gap_bound``). The unreported pairs
of a robot geometry and the static geometry or a brick get, per group of geometry levels,
the budget ``max(far, L − inflation) − required`` under that group's radii and joints, ``L``
a lower bound on their distance from axis-aligned box gaps at the radii's reference sample;
the unreported pairs of two robot geometries keep ``far − required`` under the radii of
joints 2..6 only. Each row admits at least the step of the single row it replaces, so the
guarantee is unchanged (derivation in that module); ``nonstandard_28`` on the UR10e cell:
7 814 → 6 456 queries. Off by default: the bounds cost as much CPU as the queries they save
(the whole plan 2.80 s without, 3.24 s with them, best of 4 alternated runs in one process).

**Far field** (:mod:`drake_masonry.scene.farfield`, ``far_field``, on by default). After a
query that found no pair but the fixed ones (below), the samples the advancement would take
if every following query answered the same are computed ahead (the advancement needs nothing
else from a query that finds no pair) and their configurations bounded at once: box gaps to
the static geometry and the bricks, ball and separating-slab bounds for the robot's own
pairs, each never above the true distance. The leading run of samples at which every bound
exceeds ``far`` (+ 10 µm) is taken without a query — SceneGraph would return no pair there —
so every sample and every result is the one of the plain check (tested on the shipped walls:
identical results, ``nonstandard_28`` on the UR10e cell 7 814 → 4 510 queries).

**Bodies of revolution** (:meth:`SweepBound.pair_key`, :mod:`drake_masonry.scene.chain`).
Let a pair's proximal geometry ``A`` be a body of revolution about the axis of joint ``lo``,
the first joint between the two (a sphere centred on the axis, a cylinder or capsule whose
axis lies on it, to ``AXIS_TOL``): turning joint ``lo`` by ``θ`` maps the distal geometry
``B`` by a rotation ``Q`` about a symmetry axis of ``A``, and ``d(A, Q B) = d(Q⁻¹ A, B) =
d(A, B)``, so the pair's distance along any path equals its distance along the path with
joint ``lo`` frozen. Likewise, if ``B`` is a body of revolution about the axis of joint
``hi − 1``, the last joint that moves it, that joint maps ``B`` (and its covering points,
which lie on the axis) onto itself. The bound above applied to the frozen path charges only
the joints left, ``lo' ≤ i < hi'``, with the same radii ``R_i(g)`` (the covering points do
not move); a pair left with no joint keeps its distance at every configuration and needs no
budget. On the UR arms this removes the budgets of the four robot pairs that are within
``far`` at every sample: ``base_link`` and ``link_2`` (cylinders about joints 1 and 2),
``link_3`` and ``link_5`` (about joints 4 and 5), ``link_4`` and ``link_6`` (about joints 5
and 6), ``link_5`` and the gripper housing (about joint 6). Such a pair is not computed at
every sample: the scene filters it out of SceneGraph's queries and reports it at its one
distance (:attr:`~drake_masonry.scene.diagram.Scene.fixed_pairs`).

**Pairs of one joint** (:func:`~drake_masonry.scene.chain.exclude_fixed_pairs`). A robot pair
left with one joint ``j`` whose child carries the distal geometry has a distance ``f(q_j)``
of that joint alone, with rate at most the distal geometry's largest distance from the axis;
a Lipschitz search over ``q_j ∈ [−π, π]`` on certified values gives a lower bound ``L ≤ f``
at every configuration. When ``L`` is at least every clearance the cell requires (its
``clearance_margin`` and ``place_clearance``) and within ``far``, the scene filters the pair
out of SceneGraph's queries too and reports it at ``L`` with no budget: its true distance
never falls below ``L``, which is at least the required clearance and at least the reported
minimum, so the guarantee above holds for it without samples. On the IRB 4600 this is
``link_5`` and the gripper housing (≈ 20 mm, in every query otherwise, certified in each,
and keeping the far field from ever applying); on the UR10e the base and the upper-arm tube
and ``link_3`` and ``link_5``. Reported clearances of such a pair are lower bounds, up to
0.35 mm below the sampled value. Where attempts keep failing (``FAR_FAILS`` in a row) the far
field backs off exponentially, and after an attempt that certified nothing the next one first
bounds ``FAR_PROBE`` samples: the samples are the same, only fewer batches are bounded in
vain. The other pairs of one joint are bounded per angle in the far field
(:mod:`drake_masonry.scene.angles`; on the IRB 4600 the upper arm beside the base: the transit
and descent of ``tests/scene/test_angles.py`` 125 → 8 queries, ``facade_1000`` −26 % queries,
the same samples and results).

**Separating slabs** (:mod:`drake_masonry.scene.slab`, ``slab``, on by default, for polylines of
more than one segment). A row of reported pairs of one moving geometry and fixed geometry
that would limit the advance may instead go as far as each pair's separating plane, carried
along the line's own kinematics with a bound on the chord deviation between vertices, keeps
``min(d − step, required)``; the pairs beyond ``far`` are split into those with a fixed
geometry (bounded by the summed chord travel of the moving points) and those of two robot
geometries (the radii of joints 2..6, joint 1 turning both alike). Each pair keeps
``required`` or loses at most ``step`` between samples: the guarantee above is unchanged
(``nonstandard_28`` on the UR10e cell: 4 519 → 1 600 queries, the same verdicts, clearances
and durations of the shipped walls).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from drake_masonry.kinematics.arm import ArmKinematics
from drake_masonry.plan import CheckResult
from drake_masonry.scene.bound import SweepBound, joint_radii
from drake_masonry.scene.broadphase import GapBound
from drake_masonry.scene.diagram import Scene
from drake_masonry.scene.farfield import TOL as FAR_TOL
from drake_masonry.scene.farfield import FarField
from drake_masonry.scene.polyline import Polyline, TightAdvance
from drake_masonry.scene.queries import Clearance
from drake_masonry.scene.recheck import RecheckCache
from drake_masonry.scene.slab import SlabAdvance
from drake_masonry.scene.tool import tool_radius


@dataclass
class PathChecker:
    """Collision/clearance checks of joint-space paths in one :class:`Scene`.

    ``tight``: advance with the configuration-dependent radii (:class:`SweepBound`, six
    revolute joints) as well as the static radii (always at least as far, same guarantee);
    False uses the static radii only. ``gap_bound`` (with ``tight``; off by default): the
    budgets of the unreported pairs from the box-gap bounds of
    :mod:`drake_masonry.scene.broadphase`.
    ``radii``: the static radii ``r_i`` [m] for a held brick of a size (None: empty gripper),
    valid from any configuration; by default :func:`joint_radii` of ``arm`` with the cell's
    tool and that brick.

    With ``tight``, a check identical to an earlier one (same path or configuration,
    required clearance, ignored pairs, held brick) returns the earlier result while every
    brick changed since stays out of the query range of its samples
    (:mod:`drake_masonry.scene.recheck`: the same samples would be taken, the same result
    found); ``n_queries`` counts the signed-distance queries actually run, ``n_far`` the
    samples taken in the far field without one (``far_field``).
    """

    scene: Scene
    arm: ArmKinematics | None
    step: float = 0.002  # [m] max displacement between samples near obstacles
    far: float = 0.05  # [m] signed-distance query range
    tight: bool = True
    gap_bound: bool = False  # measured: fewer queries, but no less CPU (see the docstring)
    far_field: bool = True  # certify samples far from everything without a query (farfield)
    slab: bool = True  # lines: pairs with a fixed geometry advance by their slabs (slab)
    radii: Callable[[tuple | None], np.ndarray] | None = None
    REFRESH = 0.1  # [m] re-evaluate the radii once the accumulated inflation exceeds this
    FAR_BATCH = 16  # samples ahead certified at once in the far field
    FAR_PROBE = 2  # the first batch after an attempt that certified nothing
    FAR_FAILS = 4  # far-field attempts that certify nothing, in a row, before backing off
    FAR_CAP = 10  # the back-off waits at most 2 ** FAR_CAP queries between attempts

    def __post_init__(self):
        self.n_queries = 0
        self.n_far = 0  # samples taken in the far field, without a query
        self.sweep = SweepBound(self.scene) if self.tight else None
        self._static: dict = {}  # held size (None: empty) -> static radii
        # results reused while the bricks changed since stay out of range (scene.recheck)
        self.recheck = RecheckCache(self.far) if self.tight else None
        self._gaps: dict = {}  # id of a SweepBound -> its GapBound
        self._fields: dict = {}  # id of a SweepBound -> its FarField
        self._far_wait, self._far_fails = 0, 0  # far-field attempts to skip; failures in a row

    def _gap_bound(self, sweep: SweepBound) -> GapBound:
        """The :class:`~drake_masonry.scene.broadphase.GapBound` of ``sweep`` (built once)."""
        if id(sweep) not in self._gaps:
            self._gaps[id(sweep)] = GapBound(sweep)
        return self._gaps[id(sweep)]

    def _far_field(self, sweep: SweepBound) -> FarField:
        """The :class:`~drake_masonry.scene.farfield.FarField` of ``sweep`` (built once)."""
        if id(sweep) not in self._fields:
            self._fields[id(sweep)] = FarField(sweep)
        return self._fields[id(sweep)]

    def static_radii(self) -> np.ndarray:
        """The static radii [m] (one per joint) with the scene's current held brick at its own
        size (valid from any configuration)."""
        held = self.scene.holding
        if held not in self._static:
            self._static[held] = (
                self.radii(held) if self.radii is not None
                else joint_radii(self.arm, tool_radius(self.scene.cell.tool, held)))
        return self._static[held]

    def _reused(self, key) -> tuple[CheckResult | None, frozenset]:
        """``(stored result or None, the scene's free bricks)`` for the check ``key``: the
        result of an earlier identical check that the bricks changed since cannot alter
        (:class:`~drake_masonry.scene.recheck.RecheckCache`)."""
        if self.recheck is None:
            return None, frozenset()
        bricks = self.scene.present_bricks()
        hit = self.recheck.lookup((*key, self.scene.holding), bricks)
        return (None if hit is None else replace(hit)), bricks

    def _remember(self, key, bricks: frozenset, result: CheckResult, samples: list) -> None:
        """Store ``result`` with the robot's geometry boxes at its samples (configurations
        (6,) [rad]), computed only when a lookup needs them: the key holds the held brick's
        size, which with the samples and the base pose taken now fixes the boxes."""
        if self.recheck is not None:
            sweep, chain = self.sweep, self.scene.chain
            Q, X_WF0 = np.array(samples), chain.base_pose(self.scene.plant_context)
            self.recheck.store((*key, self.scene.holding), bricks, result,
                               lambda: sweep.geometry_aabbs(chain.carrier_poses(Q, X_WF0)))

    def check_config(self, q, required: float, ignore=frozenset()) -> CheckResult:
        """Check one configuration ``q`` (6,) [rad] at the clearance ``required`` [m]."""
        q = np.asarray(q, float)
        key = ("config", q.tobytes(), required, ignore)
        hit, bricks = self._reused(key)
        if hit is not None:
            return hit
        d, r, _, _, _, _ = self._query_raw(q, ignore)
        res = self._result(d, r, 1, required, (d if np.isfinite(d) else self.far) >= required,
                           ignore, 0.0)
        self.n_queries += 1
        self._remember(key, bricks, res, [q])
        return res

    def _result(self, d: float, r, n: int, required: float, ok: bool, ignore,
                displacement: float | None = None) -> CheckResult:
        """The :class:`CheckResult` of ``n`` samples whose closest pair was ``r`` at the
        distance ``d`` [m] (None and inf: none within range), named in the active scene."""
        name = self.scene.geometry_name
        pair = ("", "") if r is None else (name(r.id_A), name(r.id_B))
        return CheckResult(
            min_clearance=float(d), pair=pair, n_samples=n,
            max_sample_displacement=self.step if displacement is None else displacement,
            required=required, ok=ok, allowed_contacts=tuple(tuple(sorted(p)) for p in ignore))

    def _query_raw(self, q, ignore):
        """``(d, r, qo, combos, planes, n)`` at ``q``: the closest unfiltered, not ignored pair
        within ``far`` (its distance ``d`` — inf if none — and ``SignedDistancePair`` ``r``,
        the pair :meth:`Scene.clearance` reports; of equally close pairs the first by names),
        the QueryObject, ``combos`` and ``planes`` (:meth:`_closest`) and the number ``n`` of
        pairs reported."""
        qo, pairs = self.scene.distance_pairs(q, self.far, ignore)
        return (*self._closest(pairs, qo), len(pairs))

    def _closest(self, pairs: list, qo) -> tuple:
        """``(d, r, qo, combos, planes)`` of the pairs ``pairs`` of a query
        (:meth:`_query_raw`): ``combos`` is ``(lo, hi, slot) -> smallest distance`` over the
        pairs whose geometry levels (:attr:`SweepBound.level`) are ``lo < hi``, ``slot`` being
        the distal (level ``hi``) geometry's row in :meth:`SweepBound.radii_by_geometry`, and
        ``planes`` the same keys with ``lo = 0`` (the proximal geometry fixed) → their pairs,
        for the separating slabs (:mod:`~drake_masonry.scene.slab`); both empty without
        ``tight``."""
        scene, sweep = self.scene, self.sweep
        best_r, best_d, combos, planes = None, np.inf, {}, {}
        keys = None if sweep is None else sweep.pair_keys
        name = scene.geometry_name
        for r in pairs:
            d = r.distance
            if d < best_d or (d == best_d  # a tie by name: independent of the geometry ids
                              and (name(r.id_A), name(r.id_B)) < (name(best_r.id_A),
                                                                  name(best_r.id_B))):
                best_r, best_d = r, d
            if keys is not None:
                key = keys.get((r.id_A, r.id_B), False)
                if key is False:
                    key = sweep.pair_key(r.id_A, r.id_B)
                if key is None:
                    continue
                if d < combos.get(key, np.inf):
                    combos[key] = d
                if key[0] == 0:  # moved from joint 1 on: the other geometry is fixed
                    planes.setdefault(key, []).append(r)
        return best_d, best_r, qo, combos, planes

    def _query(self, q, ignore) -> tuple[Clearance, dict]:
        """``(closest Clearance, combos)`` at ``q`` (see :meth:`_query_raw`)."""
        d, r, qo, combos, _, _ = self._query_raw(q, ignore)
        return self.scene.clearance_of(qo, r), combos

    def check_polyline(self, path_q: np.ndarray, required: float, ignore=frozenset(),
                       stop_at_violation: bool = True) -> CheckResult:
        """Check a joint-space polyline ``(k, 6)`` [rad] (linear between its vertices) at the
        clearance ``required`` [m], ignoring the name pairs in ``ignore``.

        Conservative advancement along the polyline (see module docstring). The position on
        the polyline is ``t = (k, f)`` (segment ``k``, fraction ``f``); along it every bound
        is a cumulative sum that is linear within a segment, so the farthest admissible next
        sample is found by a search on those sums.

        With ``tight`` the next sample is the farther of (a) the static advancement
        (``Σ V_i r_i ≤ max(step, d_min − required)``) and (b) the nearest point where one
        of these per-pair budgets would be exceeded: every reported pair of geometry levels
        ``lo < hi`` (distance ``d``) keeps ``Σ_{lo ≤ i < hi} V_i Rg[g, i] / (1 − σ) ≤
        max(step, d − required)``, ``Rg[g]`` being the radii of the distal geometry ``g``
        alone (only the joints between the two bodies move one relative to the other; the
        derivation of the module docstring applied to that point set and those joints), and
        every unreported pair (distance > ``far``) keeps ``Σ_i V_i R_i / (1 − σ) ≤ far −
        required`` — or, with ``gap_bound``, the budgets of its group of the broad phase
        (:mod:`drake_masonry.scene.broadphase`). Pairs on one rigid carrier keep their
        distance. The radii are evaluated at a reference sample and reused for the following
        ones inflated by the travel bound accumulated since (``R_i(q) ≤ R_i(q_ref) +
        δ*(q_ref → q)``, step (2) of the derivation), re-evaluated once that inflation
        exceeds ``REFRESH`` [m].
        """
        path_q = np.asarray(path_q, float)
        key = ("polyline", path_q.tobytes(), path_q.shape, required, ignore, stop_at_violation)
        hit, bricks = self._reused(key)
        if hit is not None:
            return hit
        line = Polyline(path_q, self.static_radii())
        return self._advance_along(line, required, ignore, stop_at_violation, key, bricks)

    def _advance_along(self, line: Polyline, required: float, ignore, stop_at_violation: bool,
                       key, bricks: frozenset) -> CheckResult:
        """The conservative advancement of :meth:`check_polyline` on ``line``; with
        ``far_field``, the samples ahead of a query that found only the fixed pairs are
        certified in batches where they can be (:meth:`_far_ahead`)."""
        scene, sweep = self.scene, self.sweep
        gap = None if sweep is None or not self.gap_bound else (self._gap_bound(sweep),
                                                                self.scene.present_bricks())
        tight = None if sweep is None else TightAdvance(
            sweep, line, self.step, self.REFRESH, self.far, gap)
        # the slabs follow dense lines (a joint move, one long segment, deviates too far)
        slab = (None if tight is None or not self.slab or len(line.seg) < 2
                else SlabAdvance(sweep, line, self.step))
        fixed = scene.fixed_within(self.far, ignore)  # a query's answer in the far field
        d_fixed = self._closest(fixed, None)[0]
        far = (None if tight is None or not self.far_field or d_fixed < required
               else (self._far_field(sweep), scene.present_bricks()))
        best_d, best_r, n, ok, t = np.inf, None, 0, True, (0, 0.0)
        samples = []  # the configuration of every sample, for re-use
        while True:
            q = line.at(t)
            samples.append(q)
            d, r, qo, combos, planes, n_pairs = self._query_raw(q, ignore)
            self.n_queries += 1
            if d < best_d:
                best_d, best_r = d, r
            d = d if np.isfinite(d) else self.far
            n += 1
            if d < required:
                ok = False
                if stop_at_violation:
                    break
            if line.at_end(t):
                break
            t_next = line.walk(t, max(self.step, d - required), line.inc_static)
            if tight is not None:
                t_next = tight.advance(t, t_next, combos, required,
                                       slabs=None if slab is None else (slab, planes, qo))
            t = line.normalised(t_next)
            if far is not None and n_pairs == len(fixed) and self._far_wait:
                self._far_wait -= 1
            elif far is not None and n_pairs == len(fixed):  # SceneGraph found no pair here
                t, skipped = self._far_ahead(line, tight, t, d_fixed, required, far, slab)
                # where the bound keeps certifying nothing (a cell whose robot is always
                # near something) the attempts back off exponentially after FAR_FAILS in a
                # row; the samples are the same either way, only the queries differ
                self._far_fails = 0 if skipped else self._far_fails + 1
                over = self._far_fails - self.FAR_FAILS
                self._far_wait = 0 if over < 0 else 2 ** min(over, self.FAR_CAP)
                samples += skipped
                n += len(skipped)
                self.n_far += len(skipped)
                if t is None:  # the last sample skipped was the end
                    break
        res = self._result(best_d, best_r, n, required, ok, ignore)
        self._remember(key, bricks, res, samples)
        return replace(res)

    def _far_ahead(self, line: Polyline, tight: TightAdvance, t, d_fixed: float,
                   required: float, far: tuple, slab=None) -> tuple[tuple | None, list]:
        """``(next position, skipped samples)``: from the sample at position ``t`` on, the
        samples the advancement takes if every query there answers with the fixed pairs
        alone (distance ``d_fixed`` [m]) are certified in batches (``FAR_BATCH`` samples, twice
        as many after a batch certified whole;
        :meth:`FarField.lower_bounds <drake_masonry.scene.farfield.FarField.lower_bounds>`);
        the leading run of certified ones is taken without a query — the same samples, each
        with the answer its query would give (module docstring of
        :mod:`drake_masonry.scene.farfield`) — and the advancement continues after it (next
        position None: the run reached the end of the line).
        ``far``: ``(FarField, present bricks)``; ``slab``: the check's
        :class:`~drake_masonry.scene.slab.SlabAdvance` (or None), for the same advancement as
        the queried samples'."""
        field, present = far
        budget = max(self.step, (d_fixed if np.isfinite(d_fixed) else self.far) - required)
        # after an attempt that certified nothing, a probe of FAR_PROBE samples first
        skipped, size = [], self.FAR_PROBE if self._far_fails else self.FAR_BATCH
        while True:
            start, ahead = tight.state(), []  # (position, next position, state after it)
            pos = t
            while len(ahead) < size and pos is not None:
                nxt = None
                if not line.at_end(pos):
                    if tight.refresh_due:  # the radii are read at the sample's configuration
                        self.scene.set_q(line.at(pos))
                    t_next = line.walk(pos, budget, line.inc_static)
                    nxt = line.normalised(tight.advance(
                        pos, t_next, {}, required,
                        slabs=None if slab is None else (slab, {}, None)))
                ahead.append((pos, nxt, tight.state()))
                pos = nxt
            Q = np.array([line.at(p) for p, _, _ in ahead])
            free = field.lower_bounds(Q, present, self.far + FAR_TOL) > self.far + FAR_TOL
            k = len(free) if free.all() else int(np.argmin(free))
            skipped += list(Q[:k])
            if k == 0:
                tight.restore(start)
                return t, skipped
            t, state = ahead[k - 1][1:]
            tight.restore(state)
            if k < len(free) or t is None:
                return t, skipped
            size = min(max(2 * size, self.FAR_BATCH), 8 * self.FAR_BATCH)
