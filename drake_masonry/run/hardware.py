"""Real controllers behind the :class:`~drake_masonry.run.backend.Backend` interface.

Frames: B robot base (the controller's). Units: SI; RWS reports joints in degrees.

- :class:`UrRtdeBackend` (extra ``ur``: the ``ur-rtde`` package): reads the joints
  (``RTDEReceiveInterface.getActualQ``), refuses to start a brick unless the robot stands at
  the checked start, sends the brick's URScript (``RTDEControlInterface.sendCustomScript``,
  which returns when the program has ended) and checks that the robot ended at the checked end.
- :class:`AbbRwsBackend` (extra ``abb``: the ``abb-robot-client`` package): uploads the brick's
  module over Robot Web Services (``RWS.upload_file``), names it and its procedure in the
  loader module :data:`LOADER_MODULE` (``set_rapid_variable``), runs the loader once
  (``resetpp``, ``start``), polls ``get_execution_state`` until it stops and checks the joints
  (``get_jointtarget``) before and after.

The laser of a real cell is read by a site-specific interface that this project does not
have: both backends take ``laser(k, brick) -> Measurement`` and ``course_laser(k, ids,
estimated) -> tops`` callables and refuse to scan without them. No robot is reachable from the
tests: they exercise the call sequences above against fakes of the client objects; the real
network behaviour of either package is not exercised (``docs/run.md``).
"""

from __future__ import annotations

import math
import time
from typing import Callable

import numpy as np

from drake_masonry.export.program import START_TOL, brick_ident
from drake_masonry.plan import BrickTask
from drake_masonry.run.backend import Backend, Execution, Measurement, Phase
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.wall import BrickSpec

#: The module the integrator loads once on an ABB controller: it loads a brick's module
#: (``dm_brick_file``), calls its procedure (``dm_brick_proc``, late binding) and unloads it.
LOADER_MODULE = """MODULE DM_LOADER
  PERS string dm_brick_file := "";
  PERS string dm_brick_proc := "";
  PROC main()
    Load \\Dynamic, dm_brick_file;
    %dm_brick_proc%;
    UnLoad dm_brick_file;
  ENDPROC
ENDMODULE
"""


class HardwareBackend(Backend):
    """What both controllers share: the site's laser callables and the joint checks."""

    def __init__(self, cell: Workcell, laser: Callable | None, course_laser: Callable | None,
                 poll_s: float = 0.2):
        self.cell = cell
        self.laser, self.course_laser = laser, course_laser
        self.poll_s = poll_s

    def scan_brick(self, k: int, brick: BrickSpec) -> Measurement:
        if self.laser is None:
            raise InputError(f"backend {self.name}: no laser interface (site specific): pass "
                             "laser=... to the backend, see docs/run.md")
        return self.laser(k, brick)

    def scan_course(self, k: int, course_ids, estimated) -> np.ndarray:
        if self.course_laser is None:
            raise InputError(f"backend {self.name}: no course-top laser interface (site "
                             "specific), see docs/run.md")
        return np.asarray(self.course_laser(k, course_ids, estimated), float)

    def off_path(self, q, q_checked, where: str) -> str | None:
        """Why joints ``q`` [rad] are not the checked ``q_checked``, or None."""
        err = float(np.max(np.abs(np.asarray(q, float) - np.asarray(q_checked, float))))
        if err > START_TOL:
            return (f"robot is {math.degrees(err):.2f} deg from the checked {where} "
                    "configuration")
        return None

    def run_checked(self, task: BrickTask, read_q: Callable, run: Callable) -> Execution:
        """Check the start, ``run()`` (True when the program ended normally), check the end."""
        motions = task.motions()
        why = self.off_path(read_q(), motions[0].q_start, "start")
        if why is not None:
            return Execution([], f"{why} (not sent)")
        t0 = time.monotonic()
        ok = run()
        phases = [Phase("execute", "traversal", time.monotonic() - t0, self.name)]
        if not ok:
            return Execution(phases, f"{self.name}: the brick program did not end normally")
        why = self.off_path(read_q(), motions[-1].q_end, "end")
        return Execution(phases, why)


class UrRtdeBackend(HardwareBackend):
    """A UR over RTDE (see the module docstring); ``control``/``receive`` are the ur-rtde
    ``RTDEControlInterface`` / ``RTDEReceiveInterface`` (or fakes)."""

    name = "ur-rtde"

    def __init__(self, cell: Workcell, control, receive, laser=None, course_laser=None):
        super().__init__(cell, laser, course_laser)
        self.control, self.receive = control, receive

    def execute(self, k, brick, task, program, images, measured) -> Execution:
        return self.run_checked(task, self.receive.getActualQ,
                                lambda: bool(self.control.sendCustomScript(program)))

    def close(self) -> None:
        self.control.disconnect()
        self.receive.disconnect()


class AbbRwsBackend(HardwareBackend):
    """An ABB controller over RWS (see the module docstring); ``rws`` is an
    ``abb_robot_client.rws.RWS`` (or a fake). ``folder``: where modules are uploaded."""

    name = "abb-rws"

    def __init__(self, cell: Workcell, rws, folder: str = "$HOME/drake_masonry", laser=None,
                 course_laser=None, poll_s: float = 0.2):
        super().__init__(cell, laser, course_laser, poll_s)
        self.rws, self.folder = rws, folder

    def read_q(self) -> np.ndarray:
        return np.radians(np.asarray(self.rws.get_jointtarget().robax, float))

    def execute(self, k, brick, task, program, images, measured) -> Execution:
        path = f"{self.folder}/brick_{k:03d}.mod"

        def run() -> bool:
            self.rws.upload_file(path, program.encode())
            self.rws.set_rapid_variable("dm_brick_file", f'"{path}"')
            self.rws.set_rapid_variable("dm_brick_proc", f'"{brick_ident(task, k)}"')
            self.rws.resetpp()
            self.rws.start(cycle="once")
            while self.rws.get_execution_state().ctrlexecstate == "running":
                time.sleep(self.poll_s)
            return True

        return self.run_checked(task, self.read_q, run)

    def close(self) -> None:
        self.rws.close()


def connect(name: str, host: str, cell: Workcell) -> Backend:
    """The hardware backend ``name`` connected to ``host`` (InputError without its extra)."""
    try:
        if name == "ur-rtde":
            import rtde_control
            import rtde_receive

            return UrRtdeBackend(cell, rtde_control.RTDEControlInterface(host),
                                 rtde_receive.RTDEReceiveInterface(host))
        from abb_robot_client.rws import RWS

        return AbbRwsBackend(cell, RWS(f"http://{host}"))
    except ImportError as e:
        extra = "ur" if name == "ur-rtde" else "abb"
        raise InputError(f"--backend {name} needs the optional extra "
                         f"'drake-masonry[{extra}]' ({e.name} is not installed)") from None
