"""The releases of each dependency that modten_design supports, and the check at first use.

``SUPPORTED`` is the one table of ranges; ``pyproject.toml`` states the same bounds (a test
compares the two), ``requirements/lock.txt`` pins the set CI tests in full, and CI also tests
the newest releases of the day.  A lower bound is the oldest release the suite passed with; an
upper bound is set only where a release is known to break, with the reason beside it.

:func:`require` is called where a dependency is first used (the solid kernel for manifold3d,
the model builder for casadi, ...): a release outside its range raises
:class:`~modten_design.errors.DependencyError` with one line naming the package, the version
found, the range and the command that installs a supported one, rather than a ``TypeError``
deep inside.
"""
from __future__ import annotations

import re
import sys
from dataclasses import dataclass

from .errors import DependencyError

__all__ = ["Supported", "SUPPORTED", "installed_version", "require", "parse_version"]


@dataclass(frozen=True)
class Supported:
    """A dependency's supported range: ``floor <= version`` (and ``< ceiling`` where set).

    ``tested`` is the newest release CI has passed with (the lock's newest pin, over the
    Pythons it covers), quoted in messages when a newer release fails in a way that looks like
    an API change.
    """
    distribution: str
    module: str
    floor: str
    tested: str
    ceiling: str | None = None
    reason: str = ""

    @property
    def spec(self) -> str:
        return f">={self.floor}" + (f",<{self.ceiling}" if self.ceiling else "")

    @property
    def install(self) -> str:
        return f"pip install '{self.distribution}{self.spec}'"


#: distribution -> supported range.  Floors: the oldest releases the whole suite passed with
#: (``requirements/floor.txt``, tested by ``bash .ci/run floor``); ``tested``: the locked set.
SUPPORTED: dict[str, Supported] = {s.distribution: s for s in (
    Supported("numpy", "numpy", "1.24", "2.5.5"),
    # the suite's reference rotations need 1.12's exact single-vector align_vectors
    Supported("scipy", "scipy", "1.12", "1.18.1"),
    # 3.6.0's IPOPT plugin loads the system's libgfortran.so.5, absent on a plain machine
    # ("Plugin 'ipopt' is not found"); 3.6.1 and later carry their own
    Supported("casadi", "casadi", "3.6.1", "3.8.2"),
    Supported("trimesh", "trimesh", "4.0", "5.2.5"),
    # ray casts (the print check's wall thickness) came with 3.5
    Supported("manifold3d", "manifold3d", "3.5", "4.0.0"),
    Supported("matplotlib", "matplotlib", "3.7", "3.11.2"),
    Supported("scikit-fem", "skfem", "10.0", "12.0.2"),
    Supported("tqdm", "tqdm", "4.60", "4.70.2"),
    # optional: the MuJoCo cross-check and MJCF round trips (test extra), the magnetic field
    # reference (sensing extra)
    Supported("mujoco", "mujoco", "3.1", "4.2.0"),
    Supported("magpylib", "magpylib", "5.0", "6.3.0"),
)}

_checked: dict[str, str] = {}


def parse_version(text: str) -> tuple[int, ...]:
    """The leading numeric release of a version string: ``"2.0.0rc1"`` -> ``(2, 0, 0)``."""
    parts = []
    for piece in str(text).split("."):
        m = re.match(r"\d+", piece)
        if not m:
            break
        parts.append(int(m.group()))
        if m.end() != len(piece):
            break
    return tuple(parts)


def _at_least(version: str, bound: str) -> bool:
    v, b = parse_version(version), parse_version(bound)
    n = max(len(v), len(b))
    return v + (0,) * (n - len(v)) >= b + (0,) * (n - len(b))


def installed_version(distribution: str) -> str | None:
    """The installed release of a distribution, or ``None`` where it is not installed.

    Read from the module's ``__version__`` where it is already imported (no metadata scan),
    else from the installed metadata.
    """
    info = SUPPORTED.get(distribution)
    module = sys.modules.get(info.module if info else distribution)
    version = getattr(module, "__version__", None) if module is not None else None
    if isinstance(version, str) and parse_version(version):
        return version
    from importlib import metadata

    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return None


def require(distribution: str) -> str:
    """Check that a supported release of ``distribution`` is installed; return its version.

    Raises
    ------
    DependencyError
        Not installed, or outside ``SUPPORTED[distribution]``: one line with the package, the
        version found, the supported range and the command that installs one.
    """
    found = _checked.get(distribution)
    if found is not None:
        return found
    info = SUPPORTED[distribution]
    version = installed_version(distribution)
    if version is None:
        raise DependencyError(
            f"{distribution} is not installed; modten_design needs {distribution}{info.spec}: "
            f"{info.install}")
    too_new = info.ceiling is not None and _at_least(version, info.ceiling)
    if not _at_least(version, info.floor) or too_new:
        why = f" ({info.reason})" if too_new and info.reason else ""
        raise DependencyError(
            f"{distribution} {version} is outside the supported range {info.spec}{why}: "
            f"{info.install}")
    _checked[distribution] = version
    return version


def untested_api(distribution: str, exc: BaseException) -> DependencyError:
    """The error to raise when a call into a dependency fails the way an API change does (a
    ``TypeError`` or ``AttributeError`` from its own signature) on a release newer than any
    tested one; other releases re-raise the original error."""
    info = SUPPORTED[distribution]
    version = installed_version(distribution) or "?"
    return DependencyError(
        f"{distribution} {version} is newer than the newest tested release {info.tested} and "
        f"its API differs ({type(exc).__name__}: {str(exc).splitlines()[0]}): "
        f"pip install '{distribution}>={info.floor},<={info.tested}'")
