"""The bundled stiffness law kept on disk across processes.

Fitting the default law (:func:`~modten_design.stiffness.default_law`: every law kind, each
with its leave-one-out refits, on the bundled FEA tables) takes ~0.7 s and imports
``scipy.optimize`` (~0.9 s on the 2-core benchmark machine): most of a ``modten shape``
call.  :func:`stored_law` keeps the fitted law as exact JSON (Python's float repr round-trips
every double) in the compiled-model cache folder (``$MODTEN_CODEGEN_DIR``, private to the
user), keyed by a digest of the tables, of this package's source and of the numpy and scipy
versions, so changed data or formulas never load an old law.  ``MODTEN_STORE_MODELS=0``
turns the store off, as for the stored model Functions.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

__all__ = ["stored_law", "law_digest"]

#: the StiffnessLaw fields kept, in order (all plain floats, ints, strings and tuples)
FIELDS = ("kind", "coefficients", "range", "covariance", "dof", "residual_std", "loo_rmse",
          "data", "source")


def law_digest(folder, kind: str) -> str:
    """A digest of what the law fitted to ``folder`` with ``kind`` depends on: every file of
    the folder, this package's source, the numpy and scipy versions."""
    import importlib.util

    import numpy
    h = hashlib.sha1(f"{kind}\n{numpy.__version__}\n".encode())
    # scipy's version file, not the package: importing scipy costs more than the fit saves
    spec = importlib.util.find_spec("scipy")
    if spec is not None and spec.origin:
        h.update(Path(spec.origin).with_name("version.py").read_bytes())
    for path in sorted(Path(__file__).parent.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    base = Path(folder)
    for path in sorted(p for p in base.rglob("*") if p.is_file()):
        h.update(str(path.relative_to(base)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:20]


def _enabled() -> bool:
    return os.environ.get("MODTEN_STORE_MODELS", "1").strip() != "0"


def _folder() -> Path:
    from ..codegen.compiler import default_codegen_dir
    return Path(default_codegen_dir()) / "laws"


def _encode(law) -> str:
    cov = law.covariance
    values = {"kind": law.kind, "coefficients": list(law.coefficients),
              "range": list(law.range),
              "covariance": None if cov is None else [list(map(float, r)) for r in cov],
              "dof": law.dof, "residual_std": law.residual_std, "loo_rmse": law.loo_rmse,
              "data": [list(map(float, row)) for row in law.data], "source": law.source}
    return json.dumps(values, allow_nan=True)


def _decode(text):
    import numpy as np

    from .law import StiffnessLaw
    v = json.loads(text)
    if sorted(v) != sorted(FIELDS):
        return None
    cov = None if v["covariance"] is None else np.array(v["covariance"], dtype=float)
    return StiffnessLaw(kind=v["kind"], coefficients=tuple(v["coefficients"]),
                        range=tuple(v["range"]), covariance=cov, dof=int(v["dof"]),
                        residual_std=float(v["residual_std"]), loo_rmse=float(v["loo_rmse"]),
                        data=tuple(tuple(row) for row in v["data"]), source=v["source"])


def stored_law(folder, kind: str, fit):
    """The law ``fit()`` makes from the tables in ``folder`` with ``kind``: loaded from the
    store when it holds this digest's, else fitted and stored (a store that cannot be read
    or written is skipped: the fit is the answer either way)."""
    if not _enabled():
        return fit()
    try:
        from ..codegen.compiler import check_cache_folder
        digest = law_digest(folder, kind)
        store = _folder()
        path = store / f"law-{digest}.json"
        if path.is_file():
            check_cache_folder(store)
            law = _decode(path.read_text(encoding="utf-8"))
            if law is not None:
                return law
    except (OSError, ValueError, KeyError, TypeError):
        path = None
    law = fit()
    if path is not None:
        try:
            store.mkdir(mode=0o700, parents=True, exist_ok=True)
            check_cache_folder(store)
            tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
            tmp.write_text(_encode(law), encoding="utf-8")
            os.replace(tmp, path)
        except (OSError, ValueError):
            pass
    return law
