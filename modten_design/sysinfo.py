"""What to paste into a bug report: this package's version, Python, the platform, every
dependency's release and whether the compiled solver can run here (as ``scipy.show_config()``
and ``pandas.show_versions()`` do).

Reading it imports nothing heavy: versions come from the installed metadata, the compiler is
looked up on the PATH and nothing is built or pruned.
"""
from __future__ import annotations

import os
import platform
import shlex
import shutil
import sys

from .versions import SUPPORTED, installed_version

__all__ = ["system_info", "show_versions"]

#: packages the test extra and notebooks use, reported beside the supported ones
_ALSO = ("pytest", "hypothesis", "pytest-xdist", "nbclient", "ipykernel", "jupytext", "tomli")


def _codegen_folder() -> str:
    # the same rule as codegen.compiler.default_codegen_dir, without importing casadi
    import tempfile
    return os.environ.get("MODTEN_CODEGEN_DIR") or os.path.join(tempfile.gettempdir(),
                                                                 "modten_design_codegen")


def system_info() -> dict:
    """A dict of what :func:`show_versions` prints (JSON-ready)."""
    from . import __version__

    cc = shlex.split(os.environ.get("CC") or "gcc") or ["gcc"]
    compiler = shutil.which(cc[0])
    folder = _codegen_folder()
    libraries = 0
    if os.path.isdir(folder):
        try:
            libraries = sum(1 for n in os.listdir(folder) if n.endswith(".so"))
        except OSError:
            libraries = 0
    deps = {}
    for name, info in SUPPORTED.items():
        version = installed_version(name)
        deps[name] = {"version": version, "supported": info.spec}
    extras = {name: installed_version(name) for name in _ALSO}
    return {
        "modten_design": __version__,
        "python": sys.version.split()[0],
        "executable": sys.executable,
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "dependencies": deps,
        "other packages": {k: v for k, v in extras.items() if v is not None},
        "compiled solver": {
            "available": compiler is not None,
            "compiler": compiler or f"{cc[0]} (not found: solves run on casadi's VM)",
            "cache folder": folder,
            "cached libraries": libraries,
            "model store": ("off (MODTEN_STORE_MODELS=0)"
                            if os.environ.get("MODTEN_STORE_MODELS", "1").strip() == "0"
                            else "on"),
        },
    }


def show_versions(file=None) -> None:
    """Print the package's version, Python, the platform, each dependency's release and the
    compiled solver's state, for bug reports.

    >>> import modten_design as mtd
    >>> mtd.show_versions()  # doctest: +SKIP
    """
    info = system_info()
    out = file or sys.stdout
    lines = [f"modten_design {info['modten_design']}",
             f"  python      {info['python']} ({info['executable']})",
             f"  platform    {info['platform']} ({info['machine']}, {info['cpus']} CPUs)",
             "dependencies (installed; supported range)"]
    for name, d in info["dependencies"].items():
        version = d["version"] or "not installed"
        lines.append(f"  {name:<14}{version:<14}{d['supported']}")
    if info["other packages"]:
        lines.append("other packages")
        lines += [f"  {k:<14}{v}" for k, v in info["other packages"].items()]
    c = info["compiled solver"]
    lines += ["compiled solver",
              f"  available   {'yes' if c['available'] else 'no'}",
              f"  compiler    {c['compiler']}",
              f"  cache       {c['cache folder']} ({c['cached libraries']} libraries)",
              f"  model store {c['model store']}"]
    print("\n".join(lines), file=out)
