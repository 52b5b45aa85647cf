"""The package works straight from a source checkout, and what it writes gets the permissions
the user's umask gives any new file.

The checkout tests run a fresh interpreter with the repository root as working directory and
only the checkout on the path in front of the interpreter's own libraries, as a user who
clones the repository and types ``python`` there gets.
"""
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from modten_design import bundled_path
from modten_design.cli import main

ROOT = Path(__file__).resolve().parents[1]


#: Drops a development (editable) install's import hook: it maps ``modten_design.examples``
#: and ``modten_design.fea_data`` to the checkout's folders, which a user's plain install
#: does not, and would hide exactly the failure these tests look for.
NO_EDITABLE = textwrap.dedent("""
    import sys
    sys.meta_path[:] = [f for f in sys.meta_path if not getattr(
        f if isinstance(f, type) else type(f), "__module__", "").startswith("__editable__")]
    for name in [m for m in sys.modules if m.startswith("__editable__")]:
        del sys.modules[name]
""")


def _python(code: str, *args) -> subprocess.CompletedProcess:
    """Run ``code`` in ``python -I`` (no PYTHONPATH, no user site, no cwd on the path) from
    the repository root, with the checkout first on sys.path and no editable-install hook."""
    prelude = NO_EDITABLE + textwrap.dedent(f"""
        sys.path.insert(0, {str(ROOT)!r})
    """)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["MPLBACKEND"] = "Agg"
    return subprocess.run([sys.executable, "-I", "-c", prelude + textwrap.dedent(code), *args],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


def test_a_robot_given_by_necks_solves_from_the_checkout():
    r = _python("""
        import modten_design as mtd
        from pathlib import Path
        root = Path(sys.path[0])
        assert Path(mtd.__file__).resolve().parent == root / "modten_design", mtd.__file__
        # the bundled data are the checkout's own folders
        assert mtd.bundled_path("fea_data") == root / "fea_data"
        assert mtd.bundled_path("examples") == root / "examples"
        robot = mtd.load_robot(root / "examples" / "modten10.toml")
        assert all(m.joint.stiffness is None for m in robot.modules)   # necks only
        shape = mtd.solve_shape(robot, tensions={"T1": 1.0})
        assert shape.converged and shape.tip[0] > 0.1
        # the opt-in nonlinear joints fit their law to the same bundled tables
        text = (root / "examples" / "modten10.toml").read_text()
        nonlinear = mtd.robot.robot_from_dict(__import__("tomllib" if sys.version_info >= (3, 11) else "tomli").loads(
            text + "\\n[stiffness]\\nnonlinear = true\\n"), "nonlinear.toml")
        assert nonlinear.cubic_law is not None
        print("tip_mm", *(round(float(v) * 1e3, 3) for v in shape.tip))
    """)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("tip_mm")


def test_the_same_shape_installed_or_from_the_checkout():
    """The checkout and this interpreter's package solve the same robot alike."""
    import modten_design as mtd
    r = _python("""
        import modten_design as mtd
        robot = mtd.load_robot(mtd.bundled_path("examples") / "modten10.toml")
        print(*mtd.solve_shape(robot, tensions={"T1": 1.0}).tip.tolist())
    """)
    assert r.returncode == 0, r.stderr
    here = mtd.solve_shape(mtd.load_robot(bundled_path("examples") / "modten10.toml"),
                           tensions={"T1": 1.0}).tip
    there = [float(v) for v in r.stdout.split()]
    assert there == pytest.approx(here.tolist(), abs=1e-9)


def test_pytest_collects_from_the_repository_root():
    """``python -m pytest`` from the root: the checkout's package is the one imported (the
    working directory comes first), and every test module finds the bundled data."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    code = NO_EDITABLE + textwrap.dedent("""
        sys.path.insert(0, "")             # what python -m does: the working directory first
        import pytest
        sys.exit(pytest.main(["--collect-only", "-q", "-p", "no:cacheprovider", "tests"]))
    """)
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "ERROR" not in r.stdout                 # "ERROR collecting ..."
    assert "tests/test_robot.py::" in r.stdout


def _written_with_umask(mask, tmp_path):
    """STL, JSON and PNG written by the CLI under ``mask``: {suffix: mode}."""
    example = bundled_path("examples") / "modten10.toml"
    old = os.umask(mask)
    try:
        assert main(["mesh", "joint", "--neck", "4.5", "-o", str(tmp_path / "j.stl")]) == 0
        assert main(["stiffness", "fit", str(bundled_path("fea_data")), "--law", "power",
                     "-o", str(tmp_path / "law.json")]) == 0
        assert main(["shape", str(example), "--tension", "T1=1", "--plot",
                     str(tmp_path / "s.png")]) == 0
    finally:
        os.umask(old)
    return {p.suffix: stat.S_IMODE(p.stat().st_mode) for p in tmp_path.iterdir()}


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_outputs_get_the_umask_permissions(tmp_path, capsys, mask, mode):
    modes = _written_with_umask(mask, tmp_path)
    capsys.readouterr()
    assert modes == {".stl": mode, ".json": mode, ".png": mode}
