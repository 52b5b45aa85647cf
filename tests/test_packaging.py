"""The wheel carries every package of the source tree (a package missing from pyproject's list
would install without error and fail at its first import on a user's machine)."""
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_of_the_tree_is_listed_in_pyproject():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts)
             for p in (ROOT / "modten_design").rglob("__init__.py")
             if "__pycache__" not in p.parts}
    missing = sorted(found - listed)
    assert not missing, f"packages not listed in pyproject.toml [tool.setuptools] packages: {missing}"
    assert {"modten_design.fea_data", "modten_design.examples"} <= listed
