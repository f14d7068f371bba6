"""Which error matters: a global sensitivity analysis of a tolerance study (Morris or Sobol).

Frames: none (scalar outputs of whole builds). Units: the factors are dimensionless scale
factors on the σ of the config's error sources; the outputs are collision probabilities [-]
and course-top scan MAE [m] (mm in the reports, :mod:`drake_masonry.reports.sensitivity`).

A *factor* multiplies every σ of one error source of the
:class:`~drake_masonry.spec.tolerance.ToleranceConfig` by a scale ``s`` drawn over
``scale_range`` (default :data:`SCALE_RANGE`, 0–2×: from "source removed" through the
config's value at 1× to "twice as bad"). :data:`FACTORS` is the one table of sources: each
maps a name to the config fields it scales (``config``) and/or to the sampled
:class:`~drake_masonry.tolerance.world.TrueWorld` arrays whose deviations from nominal it scales
(``world``; brick sizes, whose config gives a standard and a grade rather than a σ).

One *model evaluation* runs trials ``0 .. M−1`` of the study (``M`` = ``trials_per_eval``) in
each mode with the scaled config. Every evaluation uses the same trial seeds
(:class:`~drake_masonry.tolerance.world.TrialSeeds` of the config's seed), and the world
sampler and the model sensor draw a fixed number of standard normals per field scaled by
the σ, so two evaluations differ only by their scales (common random numbers): the indices
are not swamped by Monte Carlo noise. Its outputs, per mode:

* ``collision`` — the fraction of the M trials that ended in a collision [-];
* ``scan_mae`` — the course-top scan metric the study reports (``TrialResult.scan_course_mae``,
  every scanned top point of a finished course, the laser's noise included) averaged over the
  finished courses of a trial, then over the trials with at least one finished course [m]
  (NaN if none finished; that output is then left out of the analysis).

Methods (SALib): ``morris`` (``samples`` = r trajectories, ``r (k + 1)`` evaluations, 4 levels;
μ*, its bootstrap CI and σ of the elementary effects, in output units per the factor's full
range) and ``sobol`` (Saltelli/Sobol' sampling, ``samples`` = N base points, a power of 2,
``N (k + 2)`` evaluations; first-order S1 and total-order ST with bootstrap CIs). Evaluations
run in worker processes; each depends only on its scales, so the result does not depend on
the number of workers.
"""

from __future__ import annotations

import math
import multiprocessing
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from pydantic import ValidationError

from drake_masonry.parallel import default_workers, pool_map
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.tolerance import ToleranceConfig
from drake_masonry.spec.wall import WallDesign
from drake_masonry.tolerance.study import Simulator
from drake_masonry.tolerance.world import TrialSeeds, TrueWorld, sample_world

METHODS = ("morris", "sobol")

#: Default range of every scale factor on its source's σ (0 = removed, 1 = the config's).
SCALE_RANGE = (0.0, 2.0)

#: Morris grid levels (SALib's default; the step is levels / (2 (levels − 1)) of the range).
MORRIS_LEVELS = 4

#: Bootstrap resamples and confidence level of every interval.
RESAMPLES = 200
CONF_LEVEL = 0.95

#: Output kinds of one evaluation (per mode): key → (label, unit in the code).
OUTPUT_KINDS = {"collision": ("collision probability", "-"),
                "scan_mae": ("course-top scan MAE", "m")}


@dataclass(frozen=True)
class Factor:
    """One error source scaled as a whole.

    Attributes:
      label: what it is, for tables and figures.
      config: dotted config field paths whose σ it multiplies (e.g. ``grasp_slip.sigma_z``).
      world: :class:`~drake_masonry.tolerance.world.TrueWorld` attributes whose deviation
        from nominal it multiplies (``size``: true minus nominal brick size).
    """

    label: str
    config: tuple[str, ...] = ()
    world: tuple[str, ...] = ()


#: The error sources, one line each. A new σ in the config is one more entry here.
FACTORS: dict[str, Factor] = {
    "brick_size": Factor("brick dimensions (deviation from nominal)", world=("size",)),
    "pickup": Factor("pickup fixture scatter",
                     ("pickup_scatter.sigma_xy", "pickup_scatter.sigma_yaw_deg")),
    "bed": Factor("adhesive bed thickness σ", ("adhesive.sigma",)),
    "grasp_slip": Factor("grasp slip", ("grasp_slip.sigma_xy", "grasp_slip.sigma_z",
                                        "grasp_slip.sigma_yaw_deg")),
    "repeatability": Factor("robot repeatability at the release",
                            ("placement_error.sigma_xy", "placement_error.sigma_z",
                             "placement_error.sigma_yaw_deg")),
    # The model sensor's σ are calibrated from the laser's range noise: they scale with it.
    "laser": Factor("laser noise (estimates and course-top scans)",
                    ("laser_noise_sigma", "measurement.position_sigma",
                     "measurement.yaw_sigma_deg", "measurement.size_sigma",
                     "measurement.top_sigma", "measurement.course_top_sigma")),
    "laser_linearity": Factor("laser linearity (systematic per trial)", ("laser.linearity_fso",)),
    "robot_accuracy": Factor("robot absolute accuracy (perturbed kinematics)",
                             ("robot_accuracy.sigma_length",
                              "robot_accuracy.sigma_joint_offset_deg")),
    "mount": Factor("laser-mount calibration", ("calibration.mount_sigma_xyz",
                                                 "calibration.mount_sigma_deg")),
    "platform_height": Factor("pickup platform height calibration",
                              ("calibration.platform_height_sigma",)),
}

#: Config fields whose null means a value taken elsewhere: path → (cfg, cell) → that value.
NULL_DEFAULTS: dict[str, Callable[[ToleranceConfig, Workcell], float]] = {
    "laser_noise_sigma": lambda cfg, cell: float(cfg.laser.repeatability),  # [m]
}


# ----------------------------------------------------------------------------- SALib wrappers
def problem(names: Sequence[str], scale_range: tuple[float, float] = SCALE_RANGE) -> dict:
    """The SALib problem of factors ``names``, each uniform over ``scale_range`` [-]."""
    return {"num_vars": len(names), "names": list(names),
            "bounds": [list(scale_range)] * len(names)}


def check_options(method: str, samples: int, n_factors: int) -> None:
    """Raise :class:`InputError` (one line) for an unknown method or an unusable size."""
    if method not in METHODS:
        raise InputError(f"--method: unknown method {method!r}; choose from {', '.join(METHODS)}")
    if n_factors < 2:
        raise InputError(f"--factors: a sensitivity analysis needs at least 2 factors, "
                         f"got {n_factors}")
    least = 2 if method == "morris" else 4
    if samples < least:
        raise InputError(f"--samples: {method} needs at least {least}, got {samples}")
    if method == "sobol" and samples & (samples - 1):
        raise InputError(f"--samples: sobol needs a power of 2 (Sobol' sequence), got {samples}")


def design(prob: dict, method: str, samples: int, seed: int) -> np.ndarray:
    """The evaluation points ``(n, k)`` of ``method`` (``n`` = r (k + 1) or N (k + 2))."""
    check_options(method, samples, prob["num_vars"])
    if method == "morris":
        from SALib.sample import morris

        return morris.sample(prob, samples, num_levels=MORRIS_LEVELS, seed=seed)
    from SALib.sample import sobol

    return sobol.sample(prob, samples, calc_second_order=False, seed=seed)


def analyze(prob: dict, method: str, X: np.ndarray, y: np.ndarray, seed: int,
            ) -> dict[str, np.ndarray]:
    """Indices of one output ``y`` ``(n,)`` at the points ``X`` of :func:`design`.

    Returns:
      morris: ``mu_star``, ``mu_star_conf`` (half width of the CI), ``sigma`` (output units per
      the factor's full range); sobol: ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` [-].
    """
    if method == "morris":
        from SALib.analyze import morris

        r = morris.analyze(prob, X, y, num_resamples=RESAMPLES, conf_level=CONF_LEVEL,
                           num_levels=MORRIS_LEVELS, seed=seed)
        keys = ("mu_star", "mu_star_conf", "sigma")
    else:
        from SALib.analyze import sobol

        r = sobol.analyze(prob, y, calc_second_order=False, num_resamples=RESAMPLES,
                          conf_level=CONF_LEVEL, seed=seed)
        keys = ("S1", "S1_conf", "ST", "ST_conf")
    return {k: np.asarray(r[k], float) for k in keys}


# ------------------------------------------------------------------------------- results
@dataclass
class SensitivityResult:
    """Indices per output of one analysis.

    Attributes:
      method: ``morris`` or ``sobol``.
      factors: factor names (keys of :data:`FACTORS` or a toy model's names).
      outputs: output names, e.g. ``adaptive collision``; ``units`` the unit of each.
      indices: output → index name → ``(k,)`` array (see :func:`analyze`); outputs that were
        NaN at some point are absent.
      Y: ``(n, outputs)`` model outputs at the points ``X`` ``(n, k)``.
      settings: samples, trials per evaluation, seed, scale range, modes, CPU seconds
        (``cpu_s``, this process and its workers).
    """

    method: str
    factors: list[str]
    outputs: list[str]
    units: list[str]
    X: np.ndarray
    Y: np.ndarray
    indices: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    settings: dict = field(default_factory=dict)

    @property
    def primary(self) -> str:
        """The index that ranks factors: μ* (Morris) or ST (Sobol)."""
        return "mu_star" if self.method == "morris" else "ST"

    def ranking(self, output: str) -> list[int]:
        """Factor positions by decreasing :attr:`primary` index of ``output``."""
        v = self.indices[output][self.primary]
        return sorted(range(len(self.factors)), key=lambda i: (-v[i], i))


def run_analysis(model: Callable[[np.ndarray], np.ndarray], names: Sequence[str],
                 outputs: Sequence[str], units: Sequence[str], method: str = "morris",
                 samples: int = 10, seed: int = 0,
                 scale_range: tuple[float, float] = SCALE_RANGE) -> SensitivityResult:
    """Sample, evaluate ``model`` (``X (n, k) → Y (n, len(outputs))``) and analyse each output."""
    prob = problem(names, scale_range)
    X = design(prob, method, samples, seed)
    Y = np.asarray(model(X), float).reshape(len(X), len(outputs))
    res = SensitivityResult(method, list(names), list(outputs), list(units), X, Y)
    for j, out in enumerate(outputs):
        if np.all(np.isfinite(Y[:, j])):
            res.indices[out] = analyze(prob, method, X, Y[:, j], seed)
    res.settings.update(samples=samples, seed=seed, scale_range=list(scale_range),
                        evaluations=len(X))
    return res


# ------------------------------------------------------------------------ tolerance model
def scaled_config(cfg: ToleranceConfig, scales: dict[str, float], cell: Workcell,
                  ) -> ToleranceConfig:
    """A copy of ``cfg`` with each factor's config fields multiplied by its scale.

    A null field is first replaced by its :data:`NULL_DEFAULTS` value (``laser_noise_sigma``:
    the config laser's repeatability).

    Raises:
      InputError: a factor name not in :data:`FACTORS`, a path not in the config or not a
        number, or a scaled value outside its field's range.
    """
    out = cfg.model_copy(deep=True)
    for name, s in scales.items():
        for path in factor(name).config:
            *parents, leaf = path.split(".")
            node = out
            for p in parents:
                node = getattr(node, p, None)
            if node is None or not hasattr(node, leaf):
                raise InputError(f"sensitivity factor {name!r}: no config field {path!r}")
            value = getattr(node, leaf)
            if value is None and path in NULL_DEFAULTS:
                value = NULL_DEFAULTS[path](cfg, cell)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"sensitivity factor {name!r}: config field {path!r} is "
                                 f"{value!r}, not a number to scale")
            value *= float(s)
            try:
                setattr(node, leaf, value)
            except ValidationError as e:
                raise InputError(f"sensitivity factor {name!r} at scale {s:g}: {path} = "
                                 f"{value:g} is outside the field's range "
                                 f"({e.errors()[0]['msg']})") from None
    return out


def factor(name: str) -> Factor:
    """The entry of :data:`FACTORS` called ``name`` (named error otherwise)."""
    if name not in FACTORS:
        raise InputError(f"--factors: unknown factor {name!r}; choose from "
                         f"{', '.join(FACTORS)}")
    return FACTORS[name]


def scale_world(world: TrueWorld, wall: WallDesign, scales: dict[str, float]) -> TrueWorld:
    """``world`` with each factor's world arrays' deviations from nominal multiplied."""
    nominal = {"size": np.array([b.size for b in wall.in_build_order()], float)}
    for name, s in scales.items():
        for attr in factor(name).world:
            ref = nominal[attr]
            setattr(world, attr, ref + float(s) * (getattr(world, attr) - ref))
    return world


class StudyModel:
    """The tolerance study as a model: scales of ``names`` → outputs per mode (picklable).

    Args:
      names: factor names (keys of :data:`FACTORS`).
      trials: M, trials per evaluation (trial numbers 0 .. M−1 of ``cfg.seed``).
    """

    def __init__(self, wall: WallDesign, cell: Workcell, cfg: ToleranceConfig,
                 names: Sequence[str], trials: int):
        for n in names:
            factor(n)
        scaled_config(cfg, dict.fromkeys(names, 1.0), cell)  # every path exists
        self.wall, self.cell, self.cfg = wall, cell, cfg
        self.names = list(names)
        self.trials = int(trials)
        self.modes = list(cfg.modes)

    @property
    def outputs(self) -> list[str]:
        return [f"{m} {k}" for m in self.modes for k in OUTPUT_KINDS]

    @property
    def units(self) -> list[str]:
        return [OUTPUT_KINDS[k][1] for _ in self.modes for k in OUTPUT_KINDS]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Outputs (collision, scan MAE per mode, in :attr:`outputs` order) at scales ``x``."""
        scales = dict(zip(self.names, np.asarray(x, float).tolist(), strict=True))
        cfg = scaled_config(self.cfg, scales, self.cell)
        sim = Simulator(self.wall, self.cell, cfg)
        hit = {m: 0 for m in self.modes}
        mae: dict[str, list[float]] = {m: [] for m in self.modes}
        for t in range(self.trials):
            rng = np.random.default_rng(TrialSeeds.of(cfg.seed, t).world)
            world = scale_world(sample_world(self.wall, cfg, rng), self.wall, scales)
            for m in self.modes:
                r = sim.run_trial(m, t, world)
                hit[m] += r.status == "collision"
                if r.scan_course_mae:
                    mae[m].append(float(np.mean(list(r.scan_course_mae.values()))))
        out = []
        for m in self.modes:
            out += [hit[m] / self.trials, float(np.mean(mae[m])) if mae[m] else math.nan]
        return np.array(out)


def evaluate(model: Callable[[np.ndarray], np.ndarray], X: np.ndarray,
             workers: int | None = None) -> np.ndarray:
    """``model`` at every row of ``X`` ``(n, k)``, in worker processes (forked where the
    platform allows; 1 worker runs here); rows come back in order."""
    workers = min(default_workers() if workers is None else int(workers), len(X))
    if workers <= 1 or multiprocessing.current_process().daemon:
        return np.array([model(x) for x in X])
    return np.array(list(pool_map(model, X, workers=workers,
                                  chunksize=max(1, len(X) // (4 * workers)))))


def study_sensitivity(wall: WallDesign, cell: Workcell, cfg: ToleranceConfig,
                      names: Sequence[str] | None = None, method: str = "morris",
                      samples: int = 10, trials_per_eval: int = 20,
                      scale_range: tuple[float, float] = SCALE_RANGE,
                      workers: int | None = None) -> SensitivityResult:
    """Sensitivity of the study's collision probability and scan MAE to its error sources.

    Args:
      names: factors (default every entry of :data:`FACTORS`).
      samples: Morris trajectories r, or Sobol base points N (a power of 2).
      trials_per_eval: M, Monte Carlo trials per evaluation and mode.
      scale_range: (low, high) of every scale factor on its source's σ [-].
      workers: processes (default one per core).
    """
    names = list(FACTORS) if names is None else list(names)
    if len(set(names)) < len(names):
        raise InputError(f"--factors: a factor given twice in {','.join(names)}")
    check_options(method, samples, len(names))
    lo, hi = scale_range
    if not 0.0 <= lo < hi:
        raise InputError(f"--scale-range: need 0 <= low < high, got {lo:g},{hi:g}")
    model = StudyModel(wall, cell, cfg, names, trials_per_eval)
    t0 = _cpu_seconds()
    res = run_analysis(lambda X: evaluate(model, X, workers), names, model.outputs,
                       model.units, method, samples, cfg.seed, scale_range)
    res.settings.update(trials_per_eval=trials_per_eval, modes=model.modes, wall=wall.name,
                        cpu_s=_cpu_seconds() - t0)
    return res


def _cpu_seconds() -> float:
    """CPU seconds [s] of this process and its finished worker processes."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system
