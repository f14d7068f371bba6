"""Export tests: RAPID/URScript read back by strict readers and checked against the plan.

Frames: W world, B robot base, F flange, T TCP. Units: SI unless a controller's (mm, deg).
Every expected number comes from the synthetic plan (tests/export_fixtures.py) and FK.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import export_fixtures as fx
import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.math import RigidTransform, RotationMatrix

import drake_masonry.export as mut  # noqa: E402
from drake_masonry import PLANNING_DIR  # noqa: E402
from drake_masonry.cli.main import main as cli_main
from drake_masonry.export import names, rapid  # noqa: E402
from drake_masonry.kinematics.arm import arm_kinematics
from drake_masonry.kinematics.opw import IRB4600_OPW
from drake_masonry.plan import Grip, JointMove, LinearMove, Project, Release, Scan, WaitForOperator
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import pose_error

NUM = r"-?\d+(?:\.\d+)?(?:E[+-]?\d+)?"
#: RAPID loaddata: [mass, [cog], [aom], ix, iy, iz]
LOAD = (rf"\[({NUM}),\[({NUM},{NUM},{NUM})\],\[({NUM},{NUM},{NUM},{NUM})\],"
        rf"({NUM}),({NUM}),({NUM})\]")
#: URScript payload call (set_target_payload with inertia, or set_payload without)
PAYLOAD = (rf"(?:set_target_payload|set_payload)\(({NUM}), \[({NUM},{NUM},{NUM})\]"
           rf"(?:, \[({NUM}(?:,{NUM}){{5}})\])?\)")
CAP = 0.25  # [m/s] the shipped cells' tcp_speed_max (asserted below, not used for output)


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def irb():
    cell = fx.load_cell("irb4600")
    return cell, fx.make_plan(cell, ids=("A1", "A2"))


@pytest.fixture(scope="module")
def ur():
    cell = fx.load_cell("ur10e")
    return cell, fx.make_plan(cell, ids=("A1", "A2"))


@pytest.fixture(scope="module")
def hostile():
    cells = {m: fx.load_cell(m) for m in ("irb4600", "ur10e")}
    return {m: (c, fx.make_plan(c, ids=fx.HOSTILE_IDS)) for m, c in cells.items()}


def expected_ops(task, cell):
    """The controller operations the plan's typed steps must become, in order."""
    io = cell.io
    out = []

    def motion(m):
        if isinstance(m, LinearMove):
            if m.laser_on:
                out.append(("do", io.laser_log_signal.name, 1))
            out.append(("movel", m))
            if m.laser_on:
                out.append(("do", io.laser_log_signal.name, 0))
        else:
            out.append(("movej", m))

    for s in task.steps:
        if isinstance(s, Scan):
            for m in s.moves:
                motion(m)
        elif isinstance(s, (JointMove, LinearMove)):
            motion(s)
        elif isinstance(s, (Grip, Release)):
            grip = isinstance(s, Grip)
            feedback = io.grip_confirmed_input if grip else io.released_input
            out.append(("do", io.grip_signal.name, int(grip)))
            out.append(("wait", s.time) if feedback is None
                       else ("wait_input", feedback.name, io.gripper_timeout))
            out.append(("payload", s.mass if grip else 0.0))
        elif isinstance(s, Project):
            out += [("do", io.projector_signal.name, 1), ("image", s)]
        elif isinstance(s, WaitForOperator):
            out.append(("confirm",))
            if io.safety_zone_clear_input is not None:
                out.append(("wait_input", io.safety_zone_clear_input.name, None))
            out.append(("do", io.projector_signal.name, 0))
    return out


def _nums(text):
    return [float(v) for v in text.split(",")]


# ----------------------------------------------------------------------------- RAPID reader
class RapidModule:
    """A strict reader of the generated RAPID: any unexpected line is an error."""

    def __init__(self, text: str):
        self.jointtargets, self.robtargets, self.speeds, self.procs = {}, {}, {}, {}
        self.main, self.tool, self.name = [], None, None
        proc, routines_started = None, False
        self.loads = {}
        lines = text.splitlines()
        assert lines[0].startswith("MODULE ") and lines[-1] == "ENDMODULE"
        self.name = lines[0].split()[1]
        for raw in lines[1:-1]:
            line = raw.strip()
            if not line or line.startswith("!"):
                continue
            m = re.fullmatch(r"(LOCAL )?PROC (\w+)\((.*)\)", line)
            if m:
                assert proc is None, f"nested PROC: {raw!r}"
                routines_started = True
                proc = m.group(2)
                assert proc not in self.procs
                self.procs[proc] = []
                continue
            if line == "ENDPROC":
                assert proc is not None
                proc = None
                continue
            if proc is None:
                assert not routines_started, f"data after the first routine: {raw!r}"
                self._data(line)
            else:
                self.procs[proc].append(line)
        assert proc is None
        self.main = [self._call(x) for x in self.procs.pop("main", []) if not x.startswith("Conf")]

    @staticmethod
    def _call(line):
        m = re.fullmatch(r"(\w+);", line)
        assert m, line
        return m.group(1)

    def _data(self, line):
        m = re.fullmatch(rf"LOCAL CONST jointtarget (\w+) := \[\[({NUM}(?:,{NUM}){{5}})\],"
                         r"\[9E9,9E9,9E9,9E9,9E9,9E9\]\];", line)
        if m:
            self.jointtargets[m.group(1)] = np.radians(_nums(m.group(2)))
            return
        m = re.fullmatch(rf"LOCAL CONST robtarget (\w+) := \[\[({NUM},{NUM},{NUM})\],"
                         rf"\[({NUM},{NUM},{NUM},{NUM})\],\[(-?\d+),(-?\d+),(-?\d+),(\d)\],"
                         r"\[9E9,9E9,9E9,9E9,9E9,9E9\]\];", line)
        if m:
            p = np.array(_nums(m.group(2))) / 1e3
            w, x, y, z = _nums(m.group(3))
            assert abs(w * w + x * x + y * y + z * z - 1) < 1e-9 and w >= 0
            X = RigidTransform(Quaternion(w, x, y, z), p)
            self.robtargets[m.group(1)] = (X, tuple(int(m.group(i)) for i in range(4, 8)))
            return
        m = re.fullmatch(rf"LOCAL CONST speeddata (\w+) := \[({NUM}),({NUM}),({NUM}),({NUM})\];",
                         line)
        if m:
            self.speeds[m.group(1)] = _nums(",".join(m.groups()[1:]))
            return
        m = re.fullmatch(rf"LOCAL PERS tooldata tool_dm := \[TRUE,\[\[({NUM},{NUM},{NUM})\],"
                         rf"\[({NUM},{NUM},{NUM},{NUM})\]\],{LOAD}\];", line)
        if m:
            w, x, y, z = _nums(m.group(2))
            self.tool = (RigidTransform(Quaternion(w, x, y, z), np.array(_nums(m.group(1))) / 1e3),
                         _load(m.groups()[2:]))
            return
        m = re.fullmatch(rf"LOCAL CONST loaddata (\w+) := {LOAD};", line)
        if m:
            self.loads[m.group(1)] = _load(m.groups()[1:])
            return
        allowed = [r'LOCAL PERS wobjdata wobj_dm := \[FALSE,TRUE,"",\[\[0,0,0\],\[1,0,0,0\]\],'
                   r'\[\[0,0,0\],\[1,0,0,0\]\]\];', r"LOCAL VAR bool dm_timeout := FALSE;",
                   r"LOCAL VAR num dm_answer := 0;", r'LOCAL PERS string dm_image := "";']
        assert any(re.fullmatch(a, line) for a in allowed), f"unexpected module line {line!r}"

    def brick_ops(self, proc: str):
        """Canonical operations of one brick procedure (raises on any unknown line)."""
        ops, lines, i = [], self.procs[proc], 0
        start = None
        while i < len(lines):
            line = lines[i]
            i += 1
            if line.startswith("!"):
                continue
            if m := re.fullmatch(r"dm_check_start (\w+);", line):
                start = self.jointtargets[m.group(1)]
            elif m := re.fullmatch(rf"MoveAbsJ (\w+)\\NoEOffs, (\w+)\\T:=({NUM}), fine, "
                                   r"tool_dm\\WObj:=wobj_dm;", line):
                ops.append(("movej", self.jointtargets[m.group(1)], self.speeds[m.group(2)],
                            float(m.group(3))))
            elif m := re.fullmatch(r"MoveL (\w+), (\w+), fine, tool_dm\\WObj:=wobj_dm;", line):
                ops.append(("movel", self.robtargets[m.group(1)], self.speeds[m.group(2)]))
            elif m := re.fullmatch(r"SetDO (\w+), ([01]);", line):
                ops.append(("do", m.group(1), int(m.group(2))))
            elif m := re.fullmatch(rf"WaitTime ({NUM});", line):
                ops.append(("wait", float(m.group(1))))
            elif line == "GripLoad load0;":
                ops.append(("payload", None))
            elif m := re.fullmatch(r"GripLoad (ld_\d+);", line):
                ops.append(("payload", self.loads[m.group(1)]))
            elif m := re.fullmatch(rf"WaitDI (\w+), 1\\MaxTime:=({NUM})\\TimeFlag:=dm_timeout;",
                                   line):
                assert lines[i] == "IF dm_timeout THEN" and lines[i + 2:i + 4] == [
                    "EXIT;", "ENDIF"] and re.fullmatch(r'TPWrite "[^"]{1,80}";', lines[i + 1])
                i += 4
                ops.append(("wait_input", m.group(1), float(m.group(2))))
            elif line == "TPErase;":
                pass
            elif m := re.fullmatch(r'dm_show_image "([^"]*)";', line):
                ops.append(("image", m.group(1)))
            elif re.fullmatch(r'TPWrite "[^"]*";', line):
                pass
            elif m := re.fullmatch(r"WaitDI (\w+), 0;", line):
                assert lines[i] == f"WaitDI {m.group(1)}, 1;"
                i += 1
                ops.append(("confirm", m.group(1)))
            elif m := re.fullmatch(r"WaitDI (\w+), 1;", line):
                ops.append(("wait_input", m.group(1), None))
            elif line == "dm_answer := 0;":
                assert lines[i] == "WHILE dm_answer <> 5 DO"
                assert re.fullmatch(r'TPReadFK dm_answer, "[^"]*", stEmpty, stEmpty, stEmpty, '
                                    r'stEmpty, "Confirm";', lines[i + 1])
                assert lines[i + 2] == "ENDWHILE"
                i += 3
                ops.append(("confirm", "dialog"))
            else:
                raise AssertionError(f"unexpected line in {proc}: {line!r}")
        return start, ops


# ----------------------------------------------------------------------------- URScript reader
class URProgram:
    """A strict reader of the generated URScript."""

    def __init__(self, text: str):
        lines = [x for x in text.splitlines() if x.strip() and not x.strip().startswith("#")]
        m = re.fullmatch(r"def (\w+)\(\):", lines[0])
        assert m and lines[-2:] == ["end", f"{m.group(1)}()"]  # the def, then its call
        self.name, self.funcs, self.io, self.calls = m.group(1), {}, {}, []
        self.tcp = self.payload = None
        depth, func = 0, None
        for raw in lines[1:-2]:
            line = raw.strip()
            code = line.split("  #")[0].strip()
            if func is not None:
                if re.match(r"(while|if) .*:$", code):
                    depth += 1
                elif code == "end":
                    if depth == 0:
                        func = None
                        continue
                    depth -= 1
                else:
                    assert not code.startswith("def "), f"nested def: {raw!r}"
                self.funcs[func].append(code)
                continue
            if m := re.fullmatch(r"def (\w+)\(([\w, ]*)\):", code):
                func = m.group(1)
                assert func not in self.funcs
                self.funcs[func] = []
            elif m := re.fullmatch(rf"set_tcp\(p\[({NUM}(?:,{NUM}){{5}})\]\)", code):
                self.tcp = _pose(m.group(1))
            elif m := re.fullmatch(PAYLOAD, code):
                self.payload = _ur_payload(m)
            elif m := re.fullmatch(r"global (dm_\w+) = (\d+)", code):
                self.io[m.group(1)] = int(m.group(2))
            elif m := re.fullmatch(r"(\w+)\(\)", code):
                self.calls.append(m.group(1))
            else:
                raise AssertionError(f"unexpected program line {raw!r}")
        assert func is None

    def brick_ops(self, func: str):
        ops, lines, i, start = [], self.funcs[func], 0, None
        while i < len(lines):
            line = lines[i]
            i += 1
            if m := re.fullmatch(rf"dm_check_start\(\[({NUM}(?:,{NUM}){{5}})\]\)", line):
                start = np.array(_nums(m.group(1)))
            elif m := re.fullmatch(rf"movej\(\[({NUM}(?:,{NUM}){{5}})\], a=({NUM}), v=({NUM}), "
                                   r"r=0\)", line):
                ops.append(("movej", np.array(_nums(m.group(1))), float(m.group(2)),
                            float(m.group(3))))
            elif m := re.fullmatch(rf"movel\(p\[({NUM}(?:,{NUM}){{5}})\], a=({NUM}), v=({NUM}), "
                                   r"r=0\)", line):
                ops.append(("movel", _pose(m.group(1)), float(m.group(2)), float(m.group(3))))
            elif m := re.fullmatch(r"set_standard_digital_out\((dm_\w+), (True|False)\)", line):
                ops.append(("do", m.group(1), int(m.group(2) == "True")))
            elif m := re.fullmatch(rf"sleep\(({NUM})\)", line):
                ops.append(("wait", float(m.group(1))))
            elif m := re.fullmatch(PAYLOAD, line):
                ops.append(("payload", _ur_payload(m)))
            elif m := re.fullmatch(rf'dm_wait_input\((dm_\w+), True, ({NUM}), "[^"]{{1,80}}"\)',
                                   line):
                t = float(m.group(2))
                ops.append(("wait_input", m.group(1), t if t > 0 else None))
            elif re.fullmatch(r'popup\("[^"]{1,80}", title="drake_masonry", blocking=False\)',
                              line):
                assert lines[i].startswith("while get_standard_digital_in(")
            elif m := re.fullmatch(r'dm_show_image\("([^"]*)"\)', line):
                ops.append(("image", m.group(1)))
            elif re.fullmatch(r'textmsg\("[^"]*"\)', line):
                pass
            elif m := re.fullmatch(r"while get_standard_digital_in\((dm_\w+)\):", line):
                v = m.group(1)
                assert lines[i:i + 5] == ["sync()", "end",
                                          f"while not get_standard_digital_in({v}):",
                                          "sync()", "end"]
                i += 5
                ops.append(("confirm", v))
            elif re.fullmatch(r'popup\("[^"]*", title="drake_masonry", blocking=True\)', line):
                ops.append(("confirm", "dialog"))
            else:
                raise AssertionError(f"unexpected line in {func}: {line!r}")
        return start, ops


def _load(groups):
    """(mass [kg], cog [m], R_XA, moments [kg m²]) of a RAPID loaddata's regex groups."""
    w, x, y, z = _nums(groups[2])
    return (float(groups[0]), np.array(_nums(groups[1])) / 1e3,
            RotationMatrix(Quaternion(np.array([w, x, y, z]) / math.hypot(w, x, y, z))),
            np.array([float(g) for g in groups[3:6]]))


def _ur_payload(m):
    """(mass [kg], cog [m], inertia (6,) or None) of a URScript payload call."""
    return (float(m.group(1)), np.array(_nums(m.group(2))),
            None if m.group(3) is None else np.array(_nums(m.group(3))))


def _pose(text):
    v = _nums(text)
    r = np.array(v[3:])
    angle = float(np.linalg.norm(r))
    R = RotationMatrix(AngleAxis(angle, r / angle)) if angle > 0 else RotationMatrix()
    return RigidTransform(R, v[:3])


# ----------------------------------------------------------------------------- helpers
def assert_rapid_grammar(text: str) -> None:
    """The module passes the independent ``rapidchecker`` grammar (indentation not checked).

    rapidchecker's grammar has no ``LOCAL PROC`` (RAPID has it: a routine private to its
    module), so a copy with ``LOCAL `` removed from the routine headers is checked; data
    declarations keep their ``LOCAL``, which the grammar knows.
    """
    from rapidchecker.check import check_format
    from rapidchecker.config import CONFIG

    saved = CONFIG.indentation_check
    CONFIG.indentation_check = False
    try:
        errors = check_format(re.sub(r"^(\s*)LOCAL (PROC )", r"\1\2", text, flags=re.M))
    finally:
        CONFIG.indentation_check = saved
    assert errors == [], [str(e) for e in errors]
    literals = re.findall(r'"([^"\n]*)"', text)
    assert literals and max(len(x) for x in literals) <= 80  # RAPID's string limit
    assert not re.search(r'"\s*\+|\+\s*"', text)  # no run-time concatenation either


def _X_BT(cell, q):
    return (arm_kinematics(cell.robot.model).fk(q)
            @ cell.tool.X_FT.to_rigid_transform())


def _assert_pose(X_a, X_b, pos_tol=1e-5, deg_tol=1e-3):
    dp, da = pose_error(X_a, X_b)
    assert dp <= pos_tol and math.degrees(da) <= deg_tol, (dp, math.degrees(da))


def _signal_var(cell):
    """The URScript variable of each cell signal -> its configured name."""
    io = cell.io
    pairs = {"dm_do_grip": io.grip_signal, "dm_do_projector": io.projector_signal,
             "dm_do_laser": io.laser_log_signal, "dm_di_confirm": io.confirm_input,
             "dm_di_grip_closed": io.grip_confirmed_input, "dm_di_released": io.released_input,
             "dm_di_zone_clear": io.safety_zone_clear_input}
    return {k: v.name for k, v in pairs.items() if v is not None}


def _box_moments(m, a, b, c):
    """Principal moments [kg m²] of a solid box of mass m [kg] and sides a, b, c [m]."""
    return m / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])


SYNTHETIC_BRICK = (0.2, 0.1, fx.BRICK_HEIGHT)  # [m] the synthetic plans' brick


def _brick_load_T(cell, mass, size):
    """(centre of mass in T [m], inertia (3, 3) in T [kg m²]) of a brick of ``size`` [m]
    whose centre lies half its height below the top face (the brick frame's origin)."""
    X_TO = cell.tool.X_OT.to_rigid_transform().inverse()
    R = X_TO.rotation().matrix()
    I_O = np.diag(_box_moments(mass, *size))
    return X_TO @ np.array([0.0, 0.0, -size[2] / 2]), R @ I_O @ R.T


def _ur_expected_payload(cell, brick_mass, size=SYNTHETIC_BRICK):
    """Whole UR payload (mass, cog in F, central inertia in F) by the parallel-axis theorem."""
    g = cell.tool.gripper
    X_FT = cell.tool.X_FT.to_rigid_transform()
    R_FT = X_FT.rotation().matrix()
    parts = [(g.mass, np.asarray(g.p_FCm), R_FT @ np.diag(_box_moments(g.mass, *g.housing_size))
              @ R_FT.T)]
    if brick_mass > 0:
        p_T, I_T = _brick_load_T(cell, brick_mass, size)
        parts.append((brick_mass, X_FT @ p_T, R_FT @ I_T @ R_FT.T))
    m = sum(p[0] for p in parts)
    c = sum(p[0] * p[1] for p in parts) / m
    I_F = sum(Ii + mi * (np.dot(pi - c, pi - c) * np.eye(3) - np.outer(pi - c, pi - c))
            for mi, pi, Ii in parts)
    return m, c, I_F


def check_rapid_brick(mod: RapidModule, proc: str, task, cell, size=SYNTHETIC_BRICK):
    start, ops = mod.brick_ops(proc)
    motions = task.motions()
    np.testing.assert_allclose(start, motions[0].q_start, atol=1e-6)
    exp = expected_ops(task, cell)
    assert [o[0] for o in ops] == [e[0] for e in exp]
    X_WB = cell.robot.X_WBase
    for o, e in zip(ops, exp):
        if e[0] == "movej":
            m = e[1]
            np.testing.assert_allclose(o[1], m.q_end, atol=1e-6, rtol=0)
            v_tcp = o[2][0]
            assert v_tcp <= CAP * 1e3 and v_tcp <= m.timing.max_tcp_speed * 1e3 + 1e-9
            assert o[3] >= m.timing.duration - 1e-9  # \T never faster than validated
        elif e[0] == "movel":
            m = e[1]
            X_BT, cf = o[1]
            _assert_pose(X_BT, _X_BT(cell, m.q_end))  # 0.01 mm, 0.001 deg
            _assert_pose(X_WB @ X_BT, m.X_WT_end)
            q = m.q_end
            for c, i in zip(cf[:3], (0, 3, 5)):
                d = math.degrees(q[i]) / 90
                # On a quadrant boundary (within 1e-9 deg) either neighbour is correct.
                ok = {math.floor(d + 1e-11), math.floor(d - 1e-11)}
                assert c in ok, (i, q[i])
            assert o[2][0] <= CAP * 1e3 and o[2][0] <= m.tcp_speed * 1e3 + 1e-9
            assert o[2][0] >= m.tcp_speed * 1e3 - 0.1
        elif e[0] == "do":
            assert o[1:] == e[1:]
        elif e[0] == "wait":
            assert o[1] == pytest.approx(e[1], abs=1e-3)
        elif e[0] == "payload" and e[1] == 0.0:
            assert o[1] is None  # GripLoad load0
        elif e[0] == "payload":  # loaddata: mass, centre of mass in T [mm], box inertia
            mass, cog, R_TA, moments = o[1]
            assert mass == pytest.approx(e[1], abs=1e-3)
            p_T, I_T = _brick_load_T(cell, e[1], size)
            np.testing.assert_allclose(cog, p_T, atol=1e-6)
            R = R_TA.matrix()
            np.testing.assert_allclose(R @ np.diag(moments) @ R.T, I_T, atol=2e-6)
        elif e[0] == "wait_input":
            assert o[1:] == e[1:]
        elif e[0] == "image":
            assert o[1].endswith(".png") and re.fullmatch(r"[A-Za-z0-9._-]+", o[1])
        elif e[0] == "confirm":
            assert o[1] == (cell.io.confirm_input.name if cell.io.confirmation == "input"
                            else "dialog")


def check_ur_brick(prog: URProgram, func: str, task, cell, size=SYNTHETIC_BRICK):
    start, ops = prog.brick_ops(func)
    np.testing.assert_allclose(start, task.motions()[0].q_start, atol=1e-9)
    exp = expected_ops(task, cell)
    assert [o[0] for o in ops] == [e[0] for e in exp]
    sig = _signal_var(cell)
    g = cell.tool.gripper
    for o, e in zip(ops, exp):
        if e[0] == "movej":
            m = e[1]
            np.testing.assert_allclose(o[1], m.q_end, atol=1e-6, rtol=0)
            peak = simulated_movej_tcp_speed(cell, m.q_start, o[1], a=o[2], v=o[3])
            assert peak <= m.timing.max_tcp_speed and peak <= CAP
        elif e[0] == "movel":
            m = e[1]
            _assert_pose(o[1], _X_BT(cell, m.q_end))
            assert o[3] <= CAP and o[3] <= m.tcp_speed + 1e-12 and o[2] > 0
        elif e[0] == "do":
            assert (sig[o[1]], o[2]) == e[1:]
        elif e[0] == "wait":
            assert o[1] == pytest.approx(e[1], abs=1e-3)
        elif e[0] == "payload":
            mass, cog, inertia = o[1]
            m, c, I_F = _ur_expected_payload(cell, e[1], size)
            assert mass == pytest.approx(m, abs=1e-4) and m == pytest.approx(g.mass + e[1])
            np.testing.assert_allclose(cog, c, atol=1e-6)
            if cell.payload.ur_payload_command == "set_payload":
                assert inertia is None
            else:
                np.testing.assert_allclose(inertia, [I_F[0, 0], I_F[1, 1], I_F[2, 2], I_F[0, 1],
                                                     I_F[0, 2], I_F[1, 2]], atol=2e-6)
        elif e[0] == "wait_input":
            assert (sig[o[1]], o[2]) == e[1:]
        elif e[0] == "image":
            assert re.fullmatch(r"[A-Za-z0-9._-]+\.png", o[1])
        elif e[0] == "confirm":
            assert o[1] == ("dm_di_confirm" if cell.io.confirmation == "input" else "dialog")


def simulated_movej_tcp_speed(cell, q0, q1, a, v, dt=2e-3):
    """Peak TCP speed [m/s] of a UR movej: trapezoid of the leading joint (speed v, accel a)
    along the joint line, sampled every dt [s] with FK (independent of the exporter)."""
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    D = float(np.max(np.abs(q1 - q0)))
    if D == 0:
        return 0.0
    t_acc = v / a
    if D < v * t_acc:  # triangle
        t_acc = math.sqrt(D / a)
        v = a * t_acc
    T = 2 * t_acc + (D - v * t_acc) / v
    t = np.arange(0.0, T + dt, dt)
    d = np.where(t < t_acc, 0.5 * a * t**2,
                 np.where(t < T - t_acc, 0.5 * a * t_acc**2 + v * (t - t_acc),
                          D - 0.5 * a * np.clip(T - t, 0, None) ** 2))
    p = np.array([_X_BT(cell, q0 + (dk / D) * (q1 - q0)).translation() for dk in d])
    return float(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) / dt)


# ----------------------------------------------------------------------------- round trips
def test_cells_have_the_250_mm_s_cap(irb, ur):
    assert irb[0].motion.tcp_speed_max == CAP and ur[0].motion.tcp_speed_max == CAP


def test_rapid_round_trip(irb, tmp_path):
    cell, plan = irb
    paths = mut.export_plan(plan, cell, "rapid", tmp_path / "out")
    mod_path = next(p for p in paths if p.suffix == ".mod")
    assert_rapid_grammar(mod_path.read_text())
    mod = RapidModule(mod_path.read_text())
    assert mod.name == "DM_test_wall"
    bricks = [p for p in mod.procs if p.startswith("brick_")]
    assert mod.main == bricks == ["brick_000_A1", "brick_001_A2"]
    for proc, task in zip(bricks, plan.tasks):
        check_rapid_brick(mod, proc, task, cell)
    # tooldata: X_FT, mass and centre of mass of the cell
    X_FT, (mass, p_FCm, R_FA, moments) = mod.tool
    _assert_pose(X_FT, cell.tool.X_FT.to_rigid_transform())
    g = cell.tool.gripper
    assert mass == g.mass
    np.testing.assert_allclose(p_FCm, g.p_FCm, atol=1e-6)
    np.testing.assert_allclose(moments, _box_moments(g.mass, *g.housing_size), atol=1e-6)
    np.testing.assert_allclose(R_FA.matrix(),
                               cell.tool.X_FT.to_rigid_transform().rotation().matrix(), atol=1e-9)
    # every speed field within the cap; the images the program names are in the folder
    assert all(sd[0] <= CAP * 1e3 for sd in mod.speeds.values())
    images = re.findall(r'dm_show_image "([^"]+)";', mod_path.read_text())
    assert len(images) == 2 and all((tmp_path / "out" / f).is_file() for f in images)
    manifest = json.loads((tmp_path / "out" / "export_manifest.json").read_text())
    assert set(manifest["files"]) == {p.name for p in paths} - {"export_manifest.json"}


def test_urscript_round_trip(ur, tmp_path):
    cell, plan = ur
    paths = mut.export_plan(plan, cell, "urscript", tmp_path / "out")
    script = next(p for p in paths if p.suffix == ".script")
    prog = URProgram(script.read_text())
    bricks = [f for f in prog.funcs if f.startswith("brick_")]
    assert prog.calls == bricks == ["brick_000_A1", "brick_001_A2"]
    for func, task in zip(bricks, plan.tasks):
        check_ur_brick(prog, func, task, cell)
    _assert_pose(prog.tcp, cell.tool.X_FT.to_rigid_transform())
    m, c, I_F = _ur_expected_payload(cell, 0.0)
    assert prog.payload[0] == pytest.approx(m)
    np.testing.assert_allclose(prog.payload[1], c, atol=1e-6)
    np.testing.assert_allclose(prog.payload[2][:3], np.diag(I_F), atol=1e-6)
    assert set(prog.io) == set(_signal_var(cell))
    images = re.findall(r'dm_show_image\("([^"]+)"\)', script.read_text())
    assert len(images) == 2 and all((tmp_path / "out" / f).is_file() for f in images)


def test_dialog_confirmation_is_emitted_when_configured(irb, ur):
    for cell, plan in (irb, ur):
        c = cell.model_copy(deep=True)
        c.io.confirmation = "dialog"
        files = mut.render_plan(plan, c, "rapid" if c.robot.model == "irb4600" else "urscript")
        text = next(v for k, v in files.items() if k.endswith((".mod", ".script"))).decode()
        if c.robot.model == "irb4600":
            mod = RapidModule(text)
            check_rapid_brick(mod, "brick_000_A1", plan.tasks[0], c)
            assert "TPReadFK" in text and f"WaitDI {c.io.confirm_input.name}" not in text
        else:
            prog = URProgram(text)
            check_ur_brick(prog, "brick_000_A1", plan.tasks[0], c)
            assert re.search(r'popup\("A1: apply adhesive, return to the safety zone, then '
                             r'confirm", title="drake_masonry", blocking=True\)', text)


def test_rapid_time_bound_holds_for_a_triangular_profile(irb):
    """MoveAbsJ \\T: even a triangular (peak = 2 × mean) path profile of that duration keeps
    the TCP below the verified speed."""
    cell, plan = irb
    mod = RapidModule(mut.render_plan(plan, cell, "rapid")["DM_test_wall.mod"].decode())
    _, ops = mod.brick_ops("brick_000_A1")
    moves = [m for m in plan.tasks[0].motions() if isinstance(m, JointMove)]
    for o, m in zip([o for o in ops if o[0] == "movej"], moves):
        T = o[3]
        D = float(np.max(np.abs(m.q_end - m.q_start)))
        a = 4 * D / T**2  # triangle: t_acc = T/2, D = a (T/2)^2
        peak = simulated_movej_tcp_speed(cell, m.q_start, m.q_end, a=a, v=a * T / 2 * 1.0001)
        assert peak <= m.timing.max_tcp_speed


# ----------------------------------------------------------------------------- confdata
def test_confdata_matches_the_robot_geometry():
    """cfx bits from the wrist-centre geometry of the OPW model (not from branch labels)."""
    arm = arm_kinematics("irb4600")
    p = IRB4600_OPW
    rng = np.random.default_rng(7)
    seen = set()
    for _ in range(40):
        q = rng.uniform(arm.lower, arm.upper)
        for sol in arm.ik_all(arm.fk(q)):
            qs = sol.q
            X_BF = arm.fk(qs)
            c = X_BF.translation() - p.c4 * X_BF.rotation().matrix()[:, 2]  # wrist centre
            h = np.array([math.cos(qs[0]), math.sin(qs[0]), 0.0])
            shoulder = p.a1 * h + np.array([0, 0, p.c1])
            t2 = qs[1]  # OPW θ2 = q2 for this arm
            elbow = shoulder + p.c2 * (math.sin(t2) * h + np.array([0, 0, math.cos(t2)]))
            e = np.array([h @ (elbow - shoulder), (elbow - shoulder)[2]])
            w = np.array([h @ (c - shoulder), (c - shoulder)[2]])
            behind_lower = (e[0] * w[1] - e[1] * w[0]) > 0
            behind_1 = h @ c < 0
            expected = 4 * behind_1 + 2 * behind_lower + int(qs[4] < 0)
            cf = rapid.confdata(arm, qs)
            assert cf[3] == expected, (qs, cf)
            assert cf[:3] == tuple(math.floor(math.degrees(qs[i]) / 90) for i in (0, 3, 5))
            seen.add(cf[3])
    assert len(seen) >= 4  # several configuration branches exercised
    assert rapid.confdata(arm, np.radians([0, 0, 0, 0, 60, 0])) == (0, 0, 0, 0)
    assert rapid.confdata(arm, np.radians([-100, 0, 0, 190, -30, -1]))[::3] == (-2, 1)


# ----------------------------------------------------------------------------- hostile text
def test_hostile_ids_cannot_change_program_structure(hostile, tmp_path):
    for model, fmt in (("irb4600", "rapid"), ("ur10e", "urscript")):
        cell, plan = hostile[model]
        out = tmp_path / fmt
        paths = mut.export_plan(plan, cell, fmt, out)
        assert all(p.parent == out for p in paths)  # no path traversal from image names
        assert sorted(x.name for x in out.iterdir()) == sorted(p.name for p in paths)
        text = next(p for p in paths if p.suffix in (".mod", ".script")).read_text()
        if fmt == "rapid":
            assert_rapid_grammar(text)
        reader = RapidModule(text) if fmt == "rapid" else URProgram(text)
        procs = reader.procs if fmt == "rapid" else reader.funcs
        calls = reader.main if fmt == "rapid" else reader.calls
        bricks = [p for p in procs if p.startswith("brick_")]
        assert len(bricks) == len(fx.HOSTILE_IDS) == len(set(bricks)) and calls == bricks
        helpers = {"dm_show_image", "dm_check_start"} | ({"dm_wait_input"} if fmt == "urscript"
                                                          else set())
        assert set(procs) - set(bricks) == helpers
        for name, task in zip(bricks, plan.tasks):
            assert re.fullmatch(r"brick_\d{3}_[A-Za-z0-9_]+", name) and len(name) <= 32
            (check_rapid_brick if fmt == "rapid" else check_ur_brick)(reader, name, task, cell)
        for bad in ('"', "\r", "\\"):
            for line in text.splitlines():
                body = re.sub(r'"[^"\n]*"', "", line)  # string literals are checked above
                assert bad not in body or line.strip().startswith(("!", "#")) or (
                    bad == "\\" and fmt == "rapid"), line


def test_names_sanitise():
    for hostile_id in fx.HOSTILE_IDS:
        ident = names.identifier(hostile_id, prefix="brick_000_")
        assert re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,31}", ident)
    assert names.identifier("A1", "brick_000_") == "brick_000_A1"
    assert names.identifier("a b") != names.identifier("a_b")  # no collision via sanitising
    assert names.file_name("../../x.png", "d.png") != "../../x.png"
    assert "/" not in names.file_name("../../x.png", "d.png")
    assert names.string_literal_text('a"b\\c\nd') == "a?b?c?d"
    with pytest.raises(InputError, match="io.grip_signal"):
        names.signal_name("do;grip", "io.grip_signal", "rapid")
    with pytest.raises(InputError, match="not a valid rapid"):
        names.signal_name("MODULE", "io.grip_signal", "rapid")


def test_hostile_signal_name_is_refused_for_rapid(irb, tmp_path):
    cell, plan = irb
    c = cell.model_copy(deep=True)
    c.io.grip_signal = "do_grip; Stop"
    with pytest.raises(InputError, match="io.grip_signal"):
        mut.export_plan(plan, c, "rapid", tmp_path / "out")
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- refusal
def test_failed_brick_is_not_exported(irb, tmp_path):
    cell = irb[0]
    plan = fx.make_plan(cell, ids=("A1", "A2"), fail="A2")
    for fmt in ("rapid", "json", "csv"):
        with pytest.raises(mut.ExportRefused, match="A2") as e:
            mut.export_plan(plan, cell, fmt, tmp_path / fmt)
        assert e.value.bricks == ["A2"]
        assert not (tmp_path / fmt).exists()
    with pytest.raises(mut.ExportRefused):
        mut.write_trajectory_csv(plan, tmp_path / "t.csv")
    assert not list(tmp_path.iterdir())


def test_unchecked_motion_is_refused(irb):
    cell, plan = irb
    task = fx.make_task(cell, "B1", 0)
    task.steps[1].check = None  # pregrasp never checked
    with pytest.raises(mut.ExportRefused, match="no collision check"):
        mut.export_brick_task(task, cell, "rapid")
    task = fx.make_task(cell, "B1", 0)
    task.steps[1].timing.max_tcp_speed = 0.26
    with pytest.raises(mut.ExportRefused, match="cap"):
        mut.export_brick_task(task, cell, "rapid")
    task = fx.make_task(cell, "B1", 0)
    task.steps[1].path_q[10] += 0.01  # not the joint line the controller interpolates
    with pytest.raises(mut.ExportRefused, match="joint-linear"):
        mut.export_brick_task(task, cell, "rapid")
    with pytest.raises(mut.ExportRefused, match="previous motion"):
        mut.export_brick_task(fx.make_task(cell, "B1", 0), cell, "rapid",
                              q_prev=cell.robot.q_home + 0.01)
    with pytest.raises(mut.ExportRefused, match="wrong cell"):
        mut.export_plan(plan, fx.load_cell("irb4600").model_copy(
            update={"tool": cell.tool.model_copy(update={"X_FT": type(cell.tool.X_FT)(
                xyz=[0, 0, 0.3])})}), "rapid", "/nonexistent/never")


def test_wrong_format_for_robot(ur, tmp_path):
    cell, plan = ur
    with pytest.raises(InputError, match="robot.model"):
        mut.export_plan(plan, cell, "rapid", tmp_path / "x")
    with pytest.raises(InputError, match="unknown export format"):
        mut.export_plan(plan, cell, "krl", tmp_path / "x")
    assert not (tmp_path / "x").exists()


def test_failure_while_writing_leaves_nothing(irb, tmp_path, monkeypatch):
    cell, plan = irb
    calls = {"n": 0}
    real = Path.write_bytes

    def flaky(self, data):
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError("disk full")
        return real(self, data)

    monkeypatch.setattr(Path, "write_bytes", flaky)
    with pytest.raises(OSError, match="disk full"):
        mut.export_plan(plan, cell, "rapid", tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


def test_export_into_existing_folder_replaces_files(irb, tmp_path):
    cell, plan = irb
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("keep")
    paths = mut.export_plan(plan, cell, "rapid", out)
    assert (out / "old.txt").read_text() == "keep"
    assert all(p.is_file() for p in paths) and paths[-1].name == "export_manifest.json"
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporaries left


# ----------------------------------------------------------------------------- CLI
def _cli(monkeypatch, plan, *extra):
    import drake_masonry.cli.commands.export as cmd

    monkeypatch.setattr(cmd, "make_plan", lambda wall, cell: plan)
    return cli_main(["export", str(PLANNING_DIR / "walls" / "running_bond_21.yaml"), *extra])


def test_cli_refuses_failed_plan(irb, tmp_path, monkeypatch, capsys):
    cell = irb[0]
    plan = fx.make_plan(cell, ids=("A1", "A2"), fail="A1")
    out = tmp_path / "out"
    rc = _cli(monkeypatch, plan, "--cell", str(PLANNING_DIR / "cells" / "irb4600_cell.yaml"),
              "--format", "rapid", "-o", str(out))
    assert rc == 1
    err = capsys.readouterr().err
    assert "A1" in err and "not exported" in err and "A2" not in err.split("not exported")[1]
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_cli_exports(ur, tmp_path, monkeypatch, capsys):
    cell, plan = ur
    out = tmp_path / "out"
    rc = _cli(monkeypatch, plan, "--format", "urscript", "-o", str(out))
    assert rc == 0, capsys.readouterr().err
    assert (out / "dm_test_wall.script").is_file()
    rc = _cli(monkeypatch, plan, "--format", "rapid", "-o", str(tmp_path / "r"))
    assert rc == 2 and "robot.model" in capsys.readouterr().err  # UR cell: no RAPID


# ----------------------------------------------------------------------------- per brick
def test_export_brick_task_is_self_contained(irb, ur):
    cell, plan = irb
    task = plan.tasks[1]
    text = mut.export_brick_task(task, cell, "rapid", index=1,
                                 q_prev=plan.tasks[0].motions()[-1].q_end)
    assert_rapid_grammar(text)
    mod = RapidModule(text)
    assert mod.main == [] and re.search(r"^  PROC brick_001_A2\(\)$", text, re.M)
    check_rapid_brick(mod, "brick_001_A2", task, cell)
    cell, plan = ur
    text = mut.export_brick_task(plan.tasks[0], cell, "urscript")
    prog = URProgram(text)
    assert prog.calls == ["brick_000_A1"]
    check_ur_brick(prog, "brick_000_A1", plan.tasks[0], cell)
    doc = json.loads(mut.export_brick_task(plan.tasks[0], cell, "json"))
    assert doc["ident"] == "brick_000_A1" and doc["task"]["id"] == "A1"
    assert set(mut.render_brick_images(plan.tasks[0], cell)) == set(doc["images"])


def test_export_brick_task_refuses_failed_task(irb):
    cell = irb[0]
    plan = fx.make_plan(cell, ids=("A1",), fail="A1")
    with pytest.raises(mut.ExportRefused, match="collision"):
        mut.export_brick_task(plan.tasks[0], cell, "rapid")


# ----------------------------------------------------------------------------- JSON / CSV
def test_trajectory_csv(ur, tmp_path):
    cell, plan = ur
    path = mut.write_trajectory_csv(plan, tmp_path / "t.csv", rate_hz=100)
    rows = path.read_text().splitlines()
    assert rows[0] == "t,q1,q2,q3,q4,q5,q6,qd1,qd2,qd3,qd4,qd5,qd6"
    data = np.array([_nums(r) for r in rows[1:]])
    t, q, qd = data[:, 0], data[:, 1:7], data[:, 7:]
    assert t[0] == 0 and np.all(np.diff(t) > 0) and np.allclose(np.diff(t)[:-1], 0.01)
    assert t[-1] == pytest.approx(plan.total_time, abs=1e-6)
    np.testing.assert_allclose(q[0], plan.tasks[0].motions()[0].q_start, atol=1e-9)
    np.testing.assert_allclose(q[-1], plan.tasks[-1].motions()[-1].q_end, atol=1e-9)
    # during the operator wait the robot holds still at the projection pose
    task = plan.tasks[0]
    t_wait = sum(s.duration for s in task.steps[:task.steps.index(
        next(s for s in task.steps if isinstance(s, WaitForOperator)))])
    sel = (t > t_wait + 0.05) & (t < t_wait + 20.0)
    proj = next(s for s in task.steps if s.label == "to_projection")
    assert sel.sum() > 100 and np.all(qd[sel] == 0)
    np.testing.assert_allclose(q[sel], np.broadcast_to(proj.q_end, q[sel].shape), atol=1e-9)
    # joint speeds never exceed the validated ones
    qd_max = max(np.max(np.abs(m.timing.qd)) for t_ in plan.tasks for m in t_.motions())
    assert np.max(np.abs(qd)) <= qd_max + 1e-9


def test_plan_json(irb, tmp_path):
    cell, plan = irb
    paths = mut.export_plan(plan, cell, "json", tmp_path / "out")
    doc = json.loads((tmp_path / "out" / "plan.json").read_text())
    assert doc["schema"] == "drake_masonry.export/1" and doc["robot"] == "irb4600"
    assert [p["brick_id"] for p in doc["program"]] == ["A1", "A2"]
    moves = [i for i in doc["program"][0]["instructions"] if i["op"].endswith("_move")]
    motions = plan.tasks[0].motions()
    assert len(moves) == len(motions)
    for i, m in zip(moves, motions):
        np.testing.assert_allclose(i["q"], m.q_end, atol=1e-12)
        X = RigidTransform(Quaternion(*i["X_BT"]["quat_wxyz"]), i["X_BT"]["xyz"])
        _assert_pose(X, _X_BT(cell, m.q_end), 1e-9, 1e-7)
        assert i["min_clearance"] == pytest.approx(m.check.min_clearance)
    assert doc["plan"]["bricks"][0]["steps"][0]["kind"] == "Scan"
    step = doc["plan"]["bricks"][0]["steps"][1]
    np.testing.assert_allclose(step["timing"]["q"], motions[2].timing.q, atol=1e-11)
    tr = doc["trajectory"]
    assert tr["columns"][0] == "t" and len(tr["t"]) == len(tr["q"]) == len(tr["qd"])
    assert any(p.suffix == ".png" for p in paths)


def test_rate_must_be_positive(ur, tmp_path):
    with pytest.raises(InputError, match="rate"):
        mut.write_trajectory_csv(ur[1], tmp_path / "t.csv", rate_hz=0)


# ----------------------------------------------------------------- on a real validated plan
@pytest.fixture(scope="module")
def real_plans():
    """Validated plans of a small rotated wall in both shipped cells (numbers from the plan)."""
    from drake_masonry.planner.planner import plan_build
    from drake_masonry.spec.wall import rotated_bond

    wall = rotated_bond(2, 2)
    out = {}
    for model in ("irb4600", "ur10e"):
        cell = fx.load_cell(model)
        plan = plan_build(wall, cell)
        assert plan.ok
        out[model] = (cell, plan)
    out["brick_size"] = tuple(wall.bricks[0].size)
    assert all(tuple(b.size) == out["brick_size"] for b in wall.bricks)
    return out


def test_rapid_round_trip_real_plan(real_plans, tmp_path):
    cell, plan = real_plans["irb4600"]
    paths = mut.export_plan(plan, cell, "rapid", tmp_path / "out")
    text = next(p for p in paths if p.suffix == ".mod").read_text()
    assert_rapid_grammar(text)
    mod = RapidModule(text)
    bricks = [p for p in mod.procs if p.startswith("brick_")]
    assert len(bricks) == len(plan.tasks) == 4
    for proc, task in zip(bricks, plan.tasks):
        check_rapid_brick(mod, proc, task, cell, real_plans["brick_size"])
    assert all(sd[0] <= CAP * 1e3 for sd in mod.speeds.values())


def test_urscript_round_trip_real_plan(real_plans, tmp_path):
    cell, plan = real_plans["ur10e"]
    paths = mut.export_plan(plan, cell, "urscript", tmp_path / "out")
    prog = URProgram(next(p for p in paths if p.suffix == ".script").read_text())
    bricks = [f for f in prog.funcs if f.startswith("brick_")]
    assert len(bricks) == len(plan.tasks) == 4
    for func, task in zip(bricks, plan.tasks):
        check_ur_brick(prog, func, task, cell, real_plans["brick_size"])


def test_csv_of_real_plan_matches_the_timings(real_plans, tmp_path):
    cell, plan = real_plans["ur10e"]
    path = tmp_path / "traj.csv"
    mut.write_trajectory_csv(plan, path, rate_hz=100)
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape[1] == 13
    assert data[0, 0] == 0.0 and np.all(np.diff(data[:, 0]) > 0)
    assert data[-1, 0] == pytest.approx(sum(t.cycle_time for t in plan.tasks), abs=0.02)
    np.testing.assert_allclose(data[0, 1:7], plan.tasks[0].motions()[0].q_start, atol=1e-9)
    np.testing.assert_allclose(data[-1, 1:7], plan.tasks[-1].motions()[-1].q_end, atol=1e-9)


@pytest.mark.parametrize("model, fmt", [("irb4600", "rapid"), ("ur10e", "urscript")])
def test_mixed_wall_exports_every_brick_with_its_own_payload(model, fmt, tmp_path):
    """Whole bricks and half bats (running_bond_halves): each brick's program is its validated
    task, and the payload switched on at its grip is that brick's own mass."""
    from drake_masonry.planner.planner import BRICK_DENSITY, plan_build
    from drake_masonry.spec.wall import running_bond

    wall = running_bond(2, 2, half_bats=True)
    cell = fx.load_cell(model)
    plan = plan_build(wall, cell)
    assert plan.ok
    paths = mut.export_plan(plan, cell, fmt, tmp_path / "out")
    if fmt == "rapid":
        prog = RapidModule(next(p for p in paths if p.suffix == ".mod").read_text())
        procs, check = [p for p in prog.procs if p.startswith("brick_")], check_rapid_brick
    else:
        prog = URProgram(next(p for p in paths if p.suffix == ".script").read_text())
        procs, check = [f for f in prog.funcs if f.startswith("brick_")], check_ur_brick
    assert len(procs) == len(plan.tasks) == 5
    for proc, task in zip(procs, plan.tasks, strict=True):
        check(prog, proc, task, cell, size=tuple(wall.brick(task.brick_id).size))
        grip = next(s for s in task.steps if isinstance(s, Grip))
        size = wall.brick(task.brick_id).size
        assert grip.mass == pytest.approx(BRICK_DENSITY * float(np.prod(size)), rel=1e-12)
    masses = {round(next(s for s in t.steps if isinstance(s, Grip)).mass, 6) for t in plan.tasks}
    assert len(masses) == 2  # two sizes, two payloads


# ----------------------------------------------------------------------------- issue 14
def test_rapid_grammar_check_catches_data_after_a_routine(irb):
    """The grammar check can fail: a declaration after the first routine is rejected."""
    cell, plan = irb
    text = mut.render_plan(plan, cell, "rapid")["DM_test_wall.mod"].decode()
    bad = text.replace("  ENDPROC\n", "  ENDPROC\n  LOCAL CONST num dm_late := 1;\n", 1)
    with pytest.raises(AssertionError, match="ENDMODULE"):
        assert_rapid_grammar(bad)
    with pytest.raises(AssertionError, match="data after the first routine"):
        RapidModule(bad)


def test_eio_fragment_declares_every_signal(irb, tmp_path):
    cell, plan = irb
    paths = mut.export_plan(plan, cell, "rapid", tmp_path / "out")
    eio = (tmp_path / "out" / "DM_test_wall_EIO.cfg").read_text()
    assert eio.startswith("EIO:CFG_1.0:") and "\nEIO_SIGNAL:\n" in eio
    found = re.findall(r'-Name "(\w+)" -SignalType "(D[IO])" -Device "DM_IO_DEVICE" '
                       r'-DeviceMap "(\d+)"', eio)
    expected = {sig.name: ("DO" if f.endswith("_signal") else "DI")
                for f, sig in cell.io.signals().items()}
    assert {n: t for n, t, _ in found} == expected and len(found) == 7
    used = set(re.findall(r"(?:SetDO|WaitDI) (\w+),", paths[0].read_text()))
    assert used == set(expected)  # every signal the module uses is declared, and no other
    manifest = json.loads((tmp_path / "out" / "export_manifest.json").read_text())
    assert "DM_test_wall_EIO.cfg" in manifest["files"]


def test_urscript_export_without_signal_indices_is_refused(ur, tmp_path, monkeypatch, capsys):
    cell, plan = ur
    c = cell.model_copy(deep=True)
    c.io.projector_signal.index = None
    with pytest.raises(InputError, match=r"^cell field 'io\.projector_signal\.index': URScript "
                       r"export needs the UR digital I/O number of signal 'do_projector_on'$"):
        mut.render_plan(plan, c, "urscript")
    with pytest.raises(InputError, match="io.projector_signal.index"):
        mut.export_brick_task(plan.tasks[0], c, "urscript")
    c.io.projector_signal.index = 1
    c.io.safety_zone_clear_input.index = None  # an optional input, once configured, too
    with pytest.raises(InputError, match="'io.safety_zone_clear_input.index'"):
        mut.check_format("urscript", c)
    # from the CLI: exit 2, one line, nothing written (a cell YAML without indices)
    bad = cell.model_copy(deep=True)
    bad.io.grip_signal.index = None
    bad.save(tmp_path / "cell.yaml")
    rc = _cli(monkeypatch, plan, "--cell", str(tmp_path / "cell.yaml"), "--format", "urscript",
              "-o", str(tmp_path / "out"))
    err = capsys.readouterr().err
    assert rc == 2 and "io.grip_signal.index" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_signal_given_as_a_bare_name_has_no_index():
    from drake_masonry.spec.cell import IOSpec

    io = IOSpec.model_validate({"grip_signal": "do_grip", "confirm_input": {"name": "di_ok",
                                                                           "index": 4}})
    assert (io.grip_signal.name, io.grip_signal.index) == ("do_grip", None)
    assert io.confirm_input.index == 4
    with pytest.raises(ValueError, match="less than or equal to 7"):
        IOSpec.model_validate({"grip_signal": {"name": "do_grip", "index": 8}})


def test_worker_safety_text_and_zone_clear_before_motion_resumes(irb, ur):
    for cell, plan, fmt in ((*irb, "rapid"), (*ur, "urscript")):
        text = next(v for k, v in mut.render_plan(plan, cell, fmt).items()
                    if k.endswith((".mod", ".script"))).decode()
        assert text.count("A1: apply adhesive, return to the safety zone, then confirm") == 1
        assert "confirm, return" not in text
        zone = cell.io.safety_zone_clear_input.name
        body = text[text.index("A1: apply adhesive"):]
        i_zone = body.index("WaitDI " + zone if fmt == "rapid" else "dm_di_zone_clear, True")
        i_move = min(body.index(w) for w in ("MoveAbsJ", "MoveL ", "movej(", "movel(")
                     if w in body)
        assert i_zone < i_move  # no motion before the zone is reported clear
    # input mode on a UR: the instruction is shown in a popup, not only in the log
    assert re.search(r'popup\("A1: apply adhesive[^"]*", title="drake_masonry", '
                     r'blocking=False\)', mut.render_plan(ur[1], ur[0], "urscript")[
                         "dm_test_wall.script"].decode())


def test_without_feedback_inputs_the_fixed_gripper_times_are_waited(irb, ur):
    for cell, plan in (irb, ur):
        c = cell.model_copy(deep=True)
        c.io.grip_confirmed_input = c.io.released_input = c.io.safety_zone_clear_input = None
        fmt = "rapid" if c.robot.model == "irb4600" else "urscript"
        text = next(v for k, v in mut.render_plan(plan, c, fmt).items()
                    if k.endswith((".mod", ".script"))).decode()
        if fmt == "rapid":
            check_rapid_brick(RapidModule(text), "brick_000_A1", plan.tasks[0], c)
            assert "dm_timeout THEN" not in text
        else:
            check_ur_brick(URProgram(text), "brick_000_A1", plan.tasks[0], c)
            assert "    dm_wait_input(" not in text


def test_gripper_timeout_comes_from_the_cell(irb):
    cell, plan = irb
    c = cell.model_copy(deep=True)
    c.io.gripper_timeout = 3.5
    mod = RapidModule(mut.render_plan(plan, c, "rapid")["DM_test_wall.mod"].decode())
    _, ops = mod.brick_ops("brick_000_A1")
    waits = [o for o in ops if o[0] == "wait_input" and o[2] is not None]
    assert waits == [("wait_input", "di_gripper_closed", 3.5),
                     ("wait_input", "di_gripper_open", 3.5)]


def test_old_polyscope_gets_set_payload(ur):
    cell, plan = ur
    c = cell.model_copy(deep=True)
    c.payload.ur_payload_command = "set_payload"
    text = mut.render_plan(plan, c, "urscript")["dm_test_wall.script"].decode()
    assert "set_target_payload" not in text
    prog = URProgram(text)
    check_ur_brick(prog, "brick_000_A1", plan.tasks[0], c)
    assert prog.payload[2] is None and prog.payload[0] == pytest.approx(c.tool.gripper.mass)


def test_explicit_tool_inertia_is_used(irb):
    cell, plan = irb
    c = cell.model_copy(deep=True)
    c.payload.tool_inertia = [0.01, 0.02, 0.03]
    mod = RapidModule(mut.render_plan(plan, c, "rapid")["DM_test_wall.mod"].decode())
    np.testing.assert_allclose(mod.tool[1][3], [0.01, 0.02, 0.03])
