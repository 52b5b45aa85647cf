"""The top level holds the entry points a user types and nothing else; every other public name
is in its sub-package's ``__all__``; no namespace of the package holds an imported module.

The names the top level held up to version 0.2 keep working for one release with a
DeprecationWarning that names their new place.
"""
import __future__
import importlib
import pkgutil
import subprocess
import sys
import types
import warnings
from pathlib import Path

import pytest

import modten_design as mtd

#: the top level, exactly
TOP = {
    "__version__", "bundled_path", "show_versions",
    "ModtenError", "ParameterError", "DataError", "GeometryError", "ConvergenceError",
    "OutputError", "OutputExistsError", "DependencyError",
    "load_robot", "Robot",
    "solve_shape", "solve_shapes", "Loads", "Shape", "ShapeBatch",
    "design_necks", "load_task", "design_task", "Design",
    "find_tensions", "TensionResult",
    "calibrate", "load_measurements", "Calibration",
    "mesh_joint", "JointMesh", "export_mesh", "robot_to_mjcf", "robot_to_urdf",
}

ROOT = Path(mtd.__file__).parent
#: the bundled data (fea_data/, examples/) is installed as packages of data, not code
DATA_PACKAGES = {"fea_data", "examples"}
PACKAGES = ["modten_design"] + sorted(f"modten_design.{m.name}"
                                      for m in pkgutil.iter_modules([str(ROOT)])
                                      if m.ispkg and m.name not in DATA_PACKAGES)
FEATURE = type(__future__.annotations)


def test_the_top_level_lists_exactly_the_entry_points():
    assert sorted(mtd.__all__) == sorted(TOP) and len(mtd.__all__) == len(TOP)
    subpackages = {p.rsplit(".", 1)[1] for p in PACKAGES[1:]}
    # a data package shows up once bundled_path has loaded it (an installed package)
    shown = {n for n in dir(mtd) if not n.startswith("_")} - DATA_PACKAGES
    assert shown == (TOP | subpackages) - {"__version__"}


def test_every_top_level_name_is_its_sub_package_object_and_warns_nothing():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in mtd.__all__:
            getattr(mtd, name)
    for name, package in mtd._PUBLIC.items():
        sub = importlib.import_module(f"modten_design.{package}")
        assert name in sub.__all__, (name, package)
        assert getattr(mtd, name) is getattr(sub, name)
    with pytest.raises(AttributeError, match="no_such_name"):
        mtd.no_such_name  # noqa: B018


def _moved_by_package():
    out = {}
    for name, package in mtd._MOVED.items():
        out.setdefault(package, []).append(name)
    return sorted(out.items())


@pytest.mark.parametrize("package,names", _moved_by_package(), ids=lambda v: v
                         if isinstance(v, str) else "")
def test_a_moved_name_still_works_with_a_warning_naming_its_new_place(package, names):
    sub = importlib.import_module(f"modten_design.{package}")
    for name in names:
        assert name in sub.__all__, f"{name} is not in modten_design.{package}.__all__"
        assert name not in mtd.__all__ and name not in dir(mtd)
        with pytest.warns(DeprecationWarning, match=rf"use modten_design\.{package}\.{name} "):
            value = getattr(mtd, name)
        assert value is getattr(sub, name)


def test_the_old_names_of_the_readme_and_the_notebooks_are_all_kept():
    """The version 0.2 top level had these; each is now either at the top or moved (not dropped)."""
    old = {"load_robot", "solve_shape", "Loads", "load_task", "design_task", "find_tensions",
           "calibrate", "fit_stiffness_law", "solve_bending", "read_fea", "robot_from_dict",
           "LoadCase", "PointTarget", "closed_form_stiffness", "default_law", "plot_shape"}
    assert old <= set(mtd._PUBLIC) | set(mtd._MOVED)
    assert not set(mtd._PUBLIC) & set(mtd._MOVED)


def test_a_sub_package_is_an_attribute_on_first_use():
    code = ("import sys, modten_design as m; law = m.stiffness.fit_stiffness_law; "
            "print(m.stiffness.__name__, 'modten_design.stiffness' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT.parent).stdout.split()
    assert out == ["modten_design.stiffness", "True"]


#: the two whose ``from __future__ import annotations`` is removed by their owners
_OWNED: dict = {}


@pytest.mark.parametrize("name", [pytest.param(p, marks=pytest.mark.xfail(
    reason=_OWNED[p], strict=True)) if p in _OWNED else p for p in PACKAGES])
def test_no_imported_module_leaks_into_a_package_namespace(name):
    """A package's namespace holds its ``__all__``, its own submodules and private names:
    no module it imported (``importlib``, ``casadi``) and no ``__future__`` feature."""
    pkg = importlib.import_module(name)
    leaked = sorted(k for k, v in vars(pkg).items() if not k.startswith("_") and (
        isinstance(v, FEATURE) or isinstance(v, types.ModuleType)
        and not v.__name__.startswith(name + ".")))
    assert not leaked, f"{name} leaks {leaked}"


@pytest.mark.parametrize("name", PACKAGES[1:])
def test_every_name_in_a_sub_package_all_resolves(name):
    pkg = importlib.import_module(name)
    assert pkg.__all__ and len(set(pkg.__all__)) == len(pkg.__all__)
    for n in pkg.__all__:
        getattr(pkg, n)
