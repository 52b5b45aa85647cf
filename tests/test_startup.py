"""What the light commands import: a command answers at once only if it loads nothing it
does not use (``modten --help`` no numpy, casadi, scipy or matplotlib; ``modten shape`` no
scipy.optimize or matplotlib).  Checked in a fresh interpreter, as ``python -X importtime``
would show it."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
HEAVY = ("numpy", "casadi", "scipy", "scipy.optimize", "scipy.linalg", "matplotlib",
         "skfem", "trimesh", "manifold3d", "mujoco")

SCRIPT = """
import contextlib, io, json, sys
from modten_design.cli import main
out = io.StringIO()
with contextlib.redirect_stdout(out):
    try:
        status = main(sys.argv[1:])
    except SystemExit as exc:
        status = exc.code
print(json.dumps({"status": status, "out": out.getvalue(),
                  "loaded": sorted(m for m in %r if m in sys.modules)}))
""" % (HEAVY,)


def _run(*args, env=None):
    run = subprocess.run([sys.executable, "-c", SCRIPT, *args], capture_output=True,
                         text=True, timeout=120, cwd=ROOT, env=env)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout.splitlines()[-1])


def test_help_imports_no_numerics():
    # numpy alone is ~0.1 s of the 0.15 s a --help may take; casadi, scipy, matplotlib more
    got = _run("--help")
    assert got["status"] == 0 and "shape" in got["out"] and "usage: modten" in got["out"]
    assert got["loaded"] == [], got["loaded"]


@pytest.mark.parametrize("command", ["shape", "mesh", "stiffness", "fea"])
def test_a_commands_help_imports_no_numerics(command):
    got = _run(command, "--help")
    assert got["status"] == 0 and got["out"].startswith("usage: modten")
    assert got["loaded"] == [], got["loaded"]


def test_a_geometry_help_still_names_the_reference_joint():
    # the reference values are read from HourglassJoint only when the help is shown
    from modten_design.joint import HourglassJoint
    got = _run("mesh", "joint", "--help")
    end = HourglassJoint.__dataclass_fields__["end_diameter"].default * 1e3
    assert f"end diameter (reference joint: {end:g} mm)" in " ".join(got["out"].split())


def test_shape_imports_no_optimiser_or_plotting(tmp_path):
    env = dict(os.environ, MODTEN_CODEGEN_DIR=str(tmp_path))
    # twice: the first call fits the default stiffness law (scipy.optimize) and stores it,
    # the second loads it; both print the same
    first = _run("shape", "examples/modten10.toml", "--tension", "T1=1", env=env)
    got = _run("shape", "examples/modten10.toml", "--tension", "T1=1", env=env)
    assert got["status"] == 0 and "tip" in got["out"] and got["out"] == first["out"]
    assert "scipy.optimize" not in got["loaded"] and "matplotlib" not in got["loaded"]
    assert (tmp_path / "laws").is_dir()


def test_the_cli_offers_the_library_law_kinds():
    from modten_design.cli import stiffness as cli_stiffness
    from modten_design.stiffness import LAW_KINDS
    assert cli_stiffness.LAW_KINDS == LAW_KINDS


def test_the_stored_default_law_is_the_fitted_one(tmp_path, monkeypatch):
    import numpy as np

    from modten_design.resources import bundled_path
    from modten_design.stiffness import fit_joint_stiffness, fit_stiffness_law
    from modten_design.stiffness.stored import stored_law
    monkeypatch.setenv("MODTEN_CODEGEN_DIR", str(tmp_path))
    folder = bundled_path("fea_data")
    calls = []

    def fit():
        calls.append(1)
        return fit_stiffness_law(fit_joint_stiffness(folder), "auto", source="bundled")
    first = stored_law(folder, "auto", fit)
    second = stored_law(folder, "auto", fit)
    assert len(calls) == 1                         # the second came from the store
    for name in ("kind", "coefficients", "range", "dof", "residual_std", "loo_rmse", "data",
                 "source"):
        assert getattr(second, name) == getattr(first, name), name     # bit for bit
    assert np.array_equal(second.covariance, first.covariance)
    # another kind or other tables: another entry
    stored_law(folder, "power", lambda: fit_stiffness_law(fit_joint_stiffness(folder),
                                                          "power"))
    assert len(list((tmp_path / "laws").glob("law-*.json"))) == 2
