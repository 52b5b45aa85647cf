"""Unit conversions for the edges of the library.

Everything inside modten_design is SI with radians (m, kg, N, N·m, N·m/rad, Pa).  Values in
other units exist only in file readers, the CLI, plots and mesh export, and always carry the
unit in their name (``neck_mm``, ``theta_deg``, ``k_nmm_per_deg``).  These helpers are the only
place the factors are written down.
"""
from __future__ import annotations

import math

__all__ = [
    "MM", "G", "DEG", "NMM", "MPA", "NMM_PER_DEG", "NMM_PER_DEG3",
    "mm_to_m", "m_to_mm", "deg_to_rad", "rad_to_deg", "g_to_kg", "kg_to_g",
    "nmm_per_deg_to_nm_per_rad", "nm_per_rad_to_nmm_per_deg",
]

MM = 1e-3                 #: one millimetre in metres
G = 1e-3                  #: one gram in kilograms
DEG = math.pi / 180.0     #: one degree in radians
NMM = 1e-3                #: one newton-millimetre in newton-metres
MPA = 1e6                 #: one megapascal in pascals

#: one N·mm/deg in N·m/rad (= 1e-3 · 180/π ≈ 0.0573)
NMM_PER_DEG = NMM / DEG
#: N·mm/deg³ (the cubic joint spring's k3) in N·m/rad³
NMM_PER_DEG3 = NMM / DEG ** 3


def mm_to_m(x):
    """Millimetres → metres (scalar or array)."""
    import numpy as np
    return np.asarray(x, dtype=float) * MM if np.ndim(x) else float(x) * MM


def m_to_mm(x):
    """Metres → millimetres (scalar or array)."""
    import numpy as np
    return np.asarray(x, dtype=float) / MM if np.ndim(x) else float(x) / MM


def deg_to_rad(x):
    """Degrees → radians (scalar or array)."""
    import numpy as np
    return np.asarray(x, dtype=float) * DEG if np.ndim(x) else float(x) * DEG


def rad_to_deg(x):
    """Radians → degrees (scalar or array)."""
    import numpy as np
    return np.asarray(x, dtype=float) / DEG if np.ndim(x) else float(x) / DEG


def g_to_kg(x):
    """Grams → kilograms (scalar or array)."""
    import numpy as np
    return np.asarray(x, dtype=float) * G if np.ndim(x) else float(x) * G


def kg_to_g(x):
    """Kilograms → grams (scalar or array)."""
    import numpy as np
    return np.asarray(x, dtype=float) / G if np.ndim(x) else float(x) / G


def nmm_per_deg_to_nm_per_rad(k):
    """Bending stiffness N·mm/deg → N·m/rad (scalar or array).

    Examples
    --------
    >>> round(nmm_per_deg_to_nm_per_rad(2.0), 4)
    0.1146
    """
    import numpy as np
    return np.asarray(k, dtype=float) * NMM_PER_DEG if np.ndim(k) else float(k) * NMM_PER_DEG


def nm_per_rad_to_nmm_per_deg(k):
    """Bending stiffness N·m/rad → N·mm/deg (scalar or array)."""
    import numpy as np
    return np.asarray(k, dtype=float) / NMM_PER_DEG if np.ndim(k) else float(k) / NMM_PER_DEG
