"""The tolerance options of ``validate``: ``--tolerance CONFIG [--trials N] [--seed S]
[--risk P] [--fail-on-risk] [--open-loop] [--workers N] [--risk-json FILE]``.

Units: probabilities are fractions of trials; the JSON is SI (metres). The figures are
those of :mod:`drake_masonry.tolerance.brick_risk`.
"""

from __future__ import annotations

from drake_masonry.cli.inputs import InputFile, number
from drake_masonry.cli.outputs import OutputFile
from drake_masonry.spec.errors import InputError

#: Most trials ``validate --tolerance`` runs (the CLI's ``--trials`` and the config's field).
MAX_TRIALS = 100_000

#: Default ``--risk``: a brick whose ``P(coll.)`` exceeds it is at risk.
DEFAULT_RISK = 0.01

_NEEDS_CONFIG = ("trials", "seed", "risk", "fail_on_risk", "open_loop", "workers", "risk_json")


def add_risk_arguments(p) -> None:
    """Add the tolerance options to the ``validate`` parser ``p``."""
    g = p.add_argument_group("tolerance pre-validation (per brick: P(coll.), clearance p5)")
    g.add_argument("--tolerance", metavar="CONFIG", type=InputFile, default=None,
                   help="tolerance study YAML (e.g. planning/tolerance/default.yaml): run its "
                        "Monte Carlo and add, per brick, the probability of collision of the "
                        "corrected (adaptive) cycle and the 5th-percentile descent clearance")
    g.add_argument("--trials", type=number(1, MAX_TRIALS, integer=True), default=None,
                   help=f"trials, 1..{MAX_TRIALS} (default: the config's)")
    g.add_argument("--seed", type=number(0, 2**32 - 1, integer=True), default=None,
                   help="seed, 0..2^32-1 (default: the config's)")
    g.add_argument("--risk", type=number(0.0, 1.0), default=None, metavar="P",
                   help=f"a brick with P(coll.) above P (fraction) is at risk and highlighted "
                        f"(default {DEFAULT_RISK})")
    g.add_argument("--fail-on-risk", action="store_true",
                   help="exit 1 when a brick is at risk (otherwise the exit status is about "
                        "the deterministic checks only)")
    g.add_argument("--open-loop", action="store_true",
                   help="also simulate open-loop execution (its figures in the report and "
                        "the risk JSON)")
    g.add_argument("--workers", type=number(1, 256, integer=True), default=None, metavar="N",
                   help="worker processes (default: one per core; results do not depend on "
                        "it)")
    g.add_argument("--risk-json", metavar="FILE", type=OutputFile, default=None,
                   help="write the per-brick figures as JSON")


def risk_config(args):
    """The tolerance config of ``args`` with the command line's overrides, or None without
    ``--tolerance``; InputError (one line) for an option without it or an absurd trial count."""
    if args.tolerance is None:
        given = [n for n in _NEEDS_CONFIG if getattr(args, n) not in (None, False)]
        if given:
            raise InputError(f"--{given[0].replace('_', '-')} needs --tolerance CONFIG")
        return None
    from drake_masonry.spec.tolerance import load_config  # its schemas only when needed

    cfg = load_config(args.tolerance)
    if args.trials is None and cfg.trials > MAX_TRIALS:
        raise InputError(f"{args.tolerance}: field 'trials': {cfg.trials} exceeds the "
                         f"{MAX_TRIALS} trials validate runs (use --trials)")
    update = {k: v for k, v in (("trials", args.trials), ("seed", args.seed)) if v is not None}
    return cfg.model_copy(update=update)


def run_risk(args, wall, cell, cfg, progress: bool):
    """The per-brick :class:`~drake_masonry.tolerance.brick_risk.RiskStudy` of ``cfg``."""
    from drake_masonry.tolerance.brick_risk import risk_study

    modes = ["adaptive", "open-loop"] if args.open_loop else ["adaptive"]
    threshold = DEFAULT_RISK if args.risk is None else args.risk
    return risk_study(wall, cell, cfg, threshold, modes, args.workers, progress)


def risk_document(study, wall, cell, cfg, config_path: str) -> dict:
    """The ``--risk-json`` document: the study's figures and what they were made from."""
    return {"wall": wall.name, "cell": cell.name, "config_file": str(config_path),
            "config": cfg.model_dump(mode="json"),
            "units": "metres; probabilities are fractions of the trials that reached the brick",
            **study.as_dict()}
