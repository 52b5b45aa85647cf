"""Delivery: the supported ranges are one fact in three places (the code's table, pyproject and
the lock), an out-of-range dependency is one line at first use, ``modten info`` reports what a
bug report needs, and the built wheel works outside the checkout."""
import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import types
from pathlib import Path

import pytest

from modten_design import versions
from modten_design.cli import main
from modten_design.errors import DependencyError, ModtenError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def _pyproject_bounds() -> dict:
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = list(data["dependencies"])
    for extra in data["optional-dependencies"].values():
        reqs += extra
    out = {}
    for req in reqs:
        m = re.match(r"^([A-Za-z0-9_.\-]+)\s*([^;]*)", req)
        out[m.group(1).lower()] = m.group(2).replace(" ", "")
    return out


def test_the_supported_table_states_the_bounds_of_pyproject():
    bounds = _pyproject_bounds()
    for name, info in versions.SUPPORTED.items():
        assert bounds.get(name) == info.spec, (name, bounds.get(name), info.spec)


def test_the_lock_pins_a_supported_release_of_every_dependency():
    lock = (ROOT / "requirements" / "lock.txt").read_text()
    for name, info in versions.SUPPORTED.items():
        pins = re.findall(rf"^{re.escape(name)}==(\S+)", lock, flags=re.M)
        assert pins, f"{name} is not pinned in requirements/lock.txt"
        for version in pins:
            assert versions.parse_version(version) >= versions.parse_version(info.floor), name
        # the newest pin (over the Pythons the lock covers) is the release quoted as tested
        assert max(pins, key=versions.parse_version) == info.tested, (name, pins, info.tested)


def test_the_floor_set_pins_each_floor():
    floor = (ROOT / "requirements" / "floor.txt").read_text()
    for name, info in versions.SUPPORTED.items():
        if name == "magpylib":       # the sensing extra: not in the floor run
            continue
        pin, = re.findall(rf"^{re.escape(name)}==(\S+)", floor, flags=re.M)
        assert versions.parse_version(pin)[:len(versions.parse_version(info.floor))] == \
            versions.parse_version(info.floor), (name, pin, info.floor)


@pytest.mark.parametrize("found, ok", [("3.4.1", False), ("3.5.0", True), ("4.0.0", True),
                                       ("2.4.5", False)])
def test_an_out_of_range_dependency_is_one_line_naming_package_version_range_and_fix(
        monkeypatch, found, ok):
    fake = types.ModuleType("manifold3d")
    fake.__version__ = found
    monkeypatch.setitem(sys.modules, "manifold3d", fake)
    monkeypatch.setattr(versions, "_checked", {})
    if ok:
        assert versions.require("manifold3d") == found
        return
    with pytest.raises(DependencyError) as err:
        versions.require("manifold3d")
    msg = str(err.value)
    assert "\n" not in msg
    assert f"manifold3d {found}" in msg and ">=3.5" in msg and "pip install 'manifold3d>=3.5'" in msg
    assert isinstance(err.value, ModtenError) and isinstance(err.value, ImportError)


def test_a_ceiling_with_its_reason_is_refused_with_the_reason(monkeypatch):
    fake = types.ModuleType("tqdm")
    fake.__version__ = "9.1"
    monkeypatch.setitem(sys.modules, "tqdm", fake)
    monkeypatch.setattr(versions, "_checked", {})
    monkeypatch.setitem(versions.SUPPORTED, "tqdm", versions.Supported(
        "tqdm", "tqdm", "4.60", "4.70.2", ceiling="9", reason="9.0 removed tqdm.auto"))
    with pytest.raises(DependencyError, match=r"tqdm 9.1 is outside the supported range "
                                              r">=4.60,<9 \(9.0 removed tqdm.auto\)"):
        versions.require("tqdm")


def test_a_missing_dependency_names_the_install_command(monkeypatch):
    monkeypatch.setattr(versions, "_checked", {})
    monkeypatch.setitem(versions.SUPPORTED, "no-such-dist", versions.Supported(
        "no-such-dist", "no_such_module", "1.0", "1.0"))
    with pytest.raises(DependencyError, match=r"no-such-dist is not installed.*"
                                              r"pip install 'no-such-dist>=1.0'"):
        versions.require("no-such-dist")


def test_a_manifold3d_api_change_on_an_untested_release_is_one_line(monkeypatch):
    """What a user met with manifold3d 4.0 on the 0.2 code: a TypeError from a renamed keyword,
    now one line, on a release newer than the tested one (simulated: a fake manifold3d whose
    revolve takes a keyword ours does not pass)."""
    from modten_design.cad import kernel
    from modten_design.joint import reference_joint
    from modten_design.cad import mesh_joint

    class Manifold:
        @staticmethod
        def revolve(section, *, resolution):
            return None

    import importlib.machinery

    fake = types.ModuleType("manifold3d")
    fake.__spec__ = importlib.machinery.ModuleSpec("manifold3d", None)
    fake.__version__ = "9.0.0"
    fake.Manifold, fake.ManifoldError = Manifold, RuntimeError
    fake.CrossSection = lambda contours: contours
    fake.version = lambda: (9, 0, 0)
    monkeypatch.setitem(sys.modules, "manifold3d", fake)
    monkeypatch.setattr(versions, "_checked", {})
    with pytest.raises(DependencyError) as err:
        mesh_joint(reference_joint(4.5))
    msg = str(err.value)
    assert "\n" not in msg and "manifold3d 9.0.0 is newer than the newest tested release" in msg
    assert "pip install 'manifold3d>=3.5,<=" in msg
    assert kernel is not None


def test_modten_info_prints_versions_python_platform_and_the_compiled_solver(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    import modten_design
    assert f"modten_design {modten_design.__version__}" in out
    assert sys.version.split()[0] in out
    for name in versions.SUPPORTED:
        assert re.search(rf"^  {re.escape(name)}\s", out, flags=re.M), name
    assert "compiled solver" in out and "cache" in out
    assert main(["info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    import numpy
    assert info["dependencies"]["numpy"]["version"] == numpy.__version__
    assert info["compiled solver"]["available"] == (shutil.which(
        (os.environ.get("CC") or "gcc").split()[0]) is not None)


def test_version_flag_and_show_versions_agree(capsys):
    import modten_design
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"modten_design {modten_design.__version__}"
    modten_design.show_versions()
    assert capsys.readouterr().out.startswith(f"modten_design {modten_design.__version__}\n")


def test_the_package_version_is_pyproject_version():
    import modten_design
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert modten_design.__version__ == data["version"]


@pytest.mark.slow
def test_the_wheel_works_outside_the_checkout(tmp_path):
    """Build the wheel, install it into a fresh virtual environment and, in an empty folder
    far from the checkout, run the main job, a joint mesh, a calibration and a notebook.

    The fresh environment gets the wheel alone (``--no-deps``); its dependencies are reached
    through a path file naming this environment's site-packages, after the fresh one's own,
    so the package imported is the wheel's and never the checkout's (checked)."""
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w",
                    str(dist), str(ROOT)], check=True, timeout=600)
    wheel, = dist.glob("modten_design-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--no-deps", str(wheel)],
                   check=True, timeout=300)
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                           "['purelib'])"], check=True, capture_output=True, text=True
                          ).stdout.strip()
    ours = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (Path(site) / "deps_of_the_test_env.pth").write_text("\n".join(sorted(ours)) + "\n")
    work = tmp_path / "empty"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["MPLBACKEND"] = "Agg"
    bin_ = venv / "bin"

    def run(*args, timeout=600):
        r = subprocess.run([str(a) for a in args], cwd=work, env=env, capture_output=True,
                           text=True, timeout=timeout)
        assert r.returncode == 0, (args, r.stdout[-2000:], r.stderr[-2000:])
        return r.stdout

    where = run(py, "-c", "import modten_design, sys; print(modten_design.__file__)")
    assert where.strip().startswith(str(venv)), where
    assert str(ROOT) not in where
    run(bin_ / "modten", "demo", "-o", "demo")
    assert (work / "demo" / "report.md").is_file()
    run(bin_ / "modten", "mesh", "joint", "--neck", "4.5", "-o", "j45.stl")
    assert (work / "j45.stl").stat().st_size > 10_000
    examples = Path(run(py, "-c", "import modten_design as m; print(m.bundled_path('examples'))"
                        ).strip())
    assert str(examples).startswith(str(venv)), examples
    run(bin_ / "modten", "calibrate", examples / "modten10.toml",
        examples / "measurements_example.toml", "--fit", "section_scale", "--no-cv",
        "-o", "calibrated.toml")
    assert (work / "calibrated.toml").is_file()
    notebook, = sorted((ROOT / "notebooks").glob("02_*.ipynb"))
    shutil.copy(notebook, work / notebook.name)
    run(py, "-c", "import nbformat, nbclient; nb = nbformat.read(%r, as_version=4); "
                  "nbclient.NotebookClient(nb, timeout=600, kernel_name='python3').execute()"
        % notebook.name)
    # nothing was written outside the empty folder's children
    assert sorted(p.name for p in work.iterdir()) == sorted(
        ["demo", "j45.stl", "calibrated.toml", notebook.name])
