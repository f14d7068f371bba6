"""Start-up of the command line: building the parser imports no processing code.

Every command's heavy imports (Drake, trimesh, matplotlib, ...) happen when that command runs,
so ``drake-masonry --help`` and a usage error answer at once; ``validate`` never imports
trimesh or scipy, and the CLI keeps OpenBLAS to one thread per process. Checked in a fresh
interpreter (``sys.modules`` of a subprocess), since this test process has imported everything
already.
"""

import os
import subprocess
import sys

import pytest

from drake_masonry.spec.wall import running_bond

HEAVY = ("pydrake", "trimesh", "matplotlib", "scipy", "PIL", "shapely", "pydantic",
         "drake_masonry.spec.cell", "drake_masonry.plan", "drake_masonry.export")


def _heavy_modules_after(code: str, heavy=HEAVY, env=None) -> list[str]:
    """The ``heavy`` modules loaded by running ``code`` in a fresh interpreter."""
    probe = (f"import sys\n{code}\n"
             f"print('HEAVY:' + ','.join(m for m in {tuple(heavy)!r} if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True, env=env).stdout.splitlines()
    return [m for m in out[-1].removeprefix("HEAVY:").split(",") if m]


def test_importing_the_cli_loads_no_heavy_module():
    assert _heavy_modules_after("import drake_masonry.cli.main as m\nm.build_parser()") == []


@pytest.mark.parametrize("argv", [["--help"], ["validate", "--help"], ["tolerance", "--help"],
                                  ["export", "--help"], ["cycle", "--help"]])
def test_help_loads_no_heavy_module(argv):
    code = ("from drake_masonry.cli.main import main\n"
            f"try:\n    main({argv!r})\nexcept SystemExit as e:\n    assert e.code == 0\n")
    assert _heavy_modules_after(code) == []


def test_a_command_loads_what_it_needs_when_it_runs():
    """The probe sees a heavy import once a command runs (the check above can fail)."""
    code = ("from drake_masonry.cli.main import main\n"
            "main(['validate', 'no_such_wall.yaml'])\n")
    # bad input: refused by the file check (spec.io, with pydantic) before any schema loads
    assert _heavy_modules_after(code) == ["pydantic"]
    code = ("from drake_masonry import PLANNING_DIR\n"
            "from drake_masonry.cli.inputs import load_inputs\n"
            "load_inputs(PLANNING_DIR / 'walls' / 'running_bond_21.yaml')\n")
    assert {"pydrake", "pydantic", "drake_masonry.spec.cell"} <= set(_heavy_modules_after(code))


def test_export_offers_the_exporters_formats():
    from drake_masonry.export import FORMATS
    from drake_masonry.spec.export_formats import FORMATS as LIGHT

    assert FORMATS is LIGHT and FORMATS == ("rapid", "urscript", "json", "csv")


def test_validate_plans_without_trimesh_or_scipy(tmp_path):
    """A whole validate (course scans, projections, rays, export gate, table, JSON) imports
    neither trimesh nor its graph, image and plotting dependencies, nor scipy (0.3 CPU s of
    start-up for ``scipy.spatial``: the course-top rectangle takes shapely's hull, the cone
    programs of the certified distances their linear constraints as expressions)."""
    wall = tmp_path / "w.yaml"
    running_bond(2, 2).save(wall)
    out = tmp_path / "p.json"
    code = ("from drake_masonry.cli.main import main\n"
            f"assert main(['validate', {str(wall)!r}, '--quiet', '--json', {str(out)!r}]) == 0\n")
    heavy = ("trimesh", "networkx", "matplotlib", "PIL", "embreex", "scipy", "pydrake")
    assert _heavy_modules_after(code, heavy) == ["pydrake"]
    assert out.stat().st_size > 10_000  # it did plan


@pytest.mark.parametrize("preset, threads", [(None, "1"), ("2", "2")])
def test_the_cli_starts_one_blas_thread_unless_told(preset, threads):
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if preset is not None:
        env["OPENBLAS_NUM_THREADS"] = preset
    code = ("import os\nfrom drake_masonry.cli.main import main\n"
            "try:\n    main(['--version'])\nexcept SystemExit:\n    pass\n"
            "print(os.environ['OPENBLAS_NUM_THREADS'])\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                       env=env)
    assert r.stdout.splitlines()[-1] == threads
