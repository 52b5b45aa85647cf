"""The options of :func:`~modten_design.design.design_necks`, grouped and checked once."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from ..errors import ParameterError
from ..inverse.targets import DEFAULT_DIRECTION_TOLERANCE, DEFAULT_TOLERANCE, PRINT_TOLERANCE
from ..units import MM

__all__ = ["DesignOptions", "DISCRETE_METHODS", "ROBUST_OPTIONS"]

DISCRETE_METHODS = ("auto", "local", "bonmin", "both")
ROBUST_OPTIONS = (None, "expected", "worst", "yield", "quantile")


@dataclass(frozen=True)
class DesignOptions:
    """Every option of :func:`~modten_design.design.design_necks` (see there; SI units).

    ``DesignOptions(catalog=..., max_types=3)`` can be passed as ``options=`` and keywords
    of ``design_necks`` override its fields.
    """

    law: object = None
    neck_range: tuple | None = None
    catalog: np.ndarray | None = None
    max_types: int | None = None
    sections: tuple | None = None
    tolerance: float = DEFAULT_TOLERANCE
    direction_tolerance: float = DEFAULT_DIRECTION_TOLERANCE
    bend_limit: float | None = None
    tension_limit: float = math.inf
    print_tolerance: float = PRINT_TOLERANCE
    monte_carlo: int = 0
    robust: str | None = None
    robust_samples: int = 4
    discrete: str = "auto"
    init: np.ndarray | None = None
    seed: int = 0
    max_iter: int = 500
    tolerance_report: bool = True
    segment_lengths: np.ndarray | None = None
    max_length_designs: int = 24
    robust_quantile: float = 0.9
    target_yield: float | None = None
    robust_retune: bool = False

    @classmethod
    def names(cls) -> tuple:
        return tuple(f.name for f in fields(cls))

    def with_(self, **changes) -> "DesignOptions":
        unknown = set(changes) - set(self.names())
        if unknown:
            raise ParameterError(f"unknown design option {sorted(unknown)[0]!r}; known: "
                                 f"{', '.join(self.names())}")
        return replace(self, **changes)

    def as_dict(self) -> dict:
        return asdict(self)

    def checked(self, n_modules: int, law) -> "DesignOptions":
        """The options with the catalog, lengths and limits checked and normalised for a
        robot of ``n_modules`` with stiffness law ``law`` (ParameterError naming the
        argument otherwise)."""
        lo, hi = law.range
        changes = {}
        if self.neck_range is not None:
            plo, phi = float(self.neck_range[0]), float(self.neck_range[1])
            if not (lo - 1e-12 <= plo < phi <= hi + 1e-12):
                raise ParameterError(
                    f"neck_range {plo / MM:g}–{phi / MM:g} mm must lie inside the stiffness "
                    f"law's range {lo / MM:g}–{hi / MM:g} mm")
            lo, hi = max(lo, plo), min(hi, phi)
        changes["neck_range"] = (lo, hi)
        if self.catalog is not None:
            catalog = np.unique(np.asarray(self.catalog, float).ravel())
            if catalog.size == 0:
                raise ParameterError("catalog must hold at least one neck")
            bad = catalog[(catalog < lo - 1e-12) | (catalog > hi + 1e-12)]
            if bad.size:
                raise ParameterError(f"catalog neck {bad[0] / MM:g} mm is outside the usable "
                                     f"range {lo / MM:g}–{hi / MM:g} mm (law and printable "
                                     "range)")
            changes["catalog"] = catalog
        if self.segment_lengths is not None:
            try:
                lset = np.unique(np.asarray(self.segment_lengths, float).ravel())
            except (TypeError, ValueError):
                raise ParameterError(f"segment_lengths must be numbers (m), got "
                                     f"{self.segment_lengths!r}") from None
            if lset.size == 0:
                raise ParameterError("segment_lengths must hold at least one length (m)")
            if not np.all(np.isfinite(lset)) or lset[0] <= 0:
                raise ParameterError(f"segment_lengths must be finite and > 0 (m), got "
                                     f"{lset.tolist()}")
            m = self.max_length_designs
            if int(m) != m or m < 1:
                raise ParameterError(f"max_length_designs must be an integer >= 1, got {m!r}")
            changes["segment_lengths"] = lset
            changes["max_length_designs"] = int(m)
        if self.max_types is not None and (int(self.max_types) != self.max_types or
                                           self.max_types < 1):
            raise ParameterError(f"max_types must be an integer >= 1, got {self.max_types!r}")
        if self.robust not in ROBUST_OPTIONS:
            raise ParameterError(f"robust must be None, 'yield', 'quantile', 'expected' or "
                                 f"'worst', got {self.robust!r}")
        if not isinstance(self.robust_retune, bool):
            raise ParameterError(f"robust_retune must be True or False, got "
                                 f"{self.robust_retune!r}")
        for name in ("robust_quantile", "target_yield"):
            v = getattr(self, name)
            if v is None and name == "target_yield":
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < 1:
                raise ParameterError(f"{name} must be a number between 0 and 1 (a share of "
                                     f"prints), got {v!r}")
        if self.discrete not in DISCRETE_METHODS:
            raise ParameterError(f"discrete must be 'auto', 'local', 'bonmin' or 'both', got "
                                 f"{self.discrete!r}")
        if self.init is not None:
            d0 = np.asarray(self.init, float).reshape(-1)
            if d0.size != n_modules:
                raise ParameterError(f"init must have {n_modules} necks, got {d0.size}")
        return replace(self, **changes)
