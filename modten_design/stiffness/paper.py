"""A stiffness law that reproduces the paper's published characterisation, on purpose.

The ModTen project page reports k rising from roughly 2 to 8 N·mm/deg over 3–7 mm necks.
Our FE reproduces that trend (k7/k3 ≈ 4–5) only under the *face* boundary condition — the
upper face rotated rigidly about its own centroid with its translations held, which is what
an FE package's remote displacement on the face does by default — with the moment read by a
reaction probe at the fixed end (``fea_data/face_bc/``, see ``fea_data/README.md``).  That
S-bending load case is not how the joint is loaded in the robot (``fea_data/tendon_p0/``).

:func:`paper_law` fits a law to the face-BC set's fixed-end reaction moments (|M| fitted
through the origin over 0–30°, per neck) with every k scaled by one factor, the ratio of
Young's moduli E_paper/E that best matches the published end points (least squares in log k
at 3 and 7 mm).  Use it to replicate the paper's numbers and to compare, not to design a robot
whose joints should bend as designed: ``[stiffness] kind = "paper"`` in a robot file.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..errors import DataError
from ..units import MM, NMM, NMM_PER_DEG
from .law import PUBLISHED_RANGE, StiffnessLaw, fit_joint_stiffness, fit_stiffness_law
from .tables import FeaCurve, read_fea

__all__ = ["paper_law", "paper_scale", "PAPER_SET"]

#: The bundled set the paper law is fitted to (a sub-folder of fea_data).
PAPER_SET = "face_bc"


def _fixed_end_curves(folder) -> list:
    curves = []
    for c in read_fea(folder).curves:
        fixed = c.metadata.get("fixed_end_moment_nmm")
        if not isinstance(fixed, list) or len(fixed) != c.angle.size or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in fixed):
            raise DataError("the table has no fixed_end_moment_nmm list of finite numbers, one "
                            "per angle",
                            path=c.source)
        curves.append(FeaCurve(neck_diameter=c.neck_diameter, angle=c.angle,
                               moment=np.abs(np.asarray(fixed, float)) * NMM,
                               source=c.source, metadata=c.metadata))
    return curves


def paper_scale(joints) -> float:
    """The factor s on every k (= E_paper / E) that best matches the published 2 → 8."""
    (d3, d7), (k3p, k7p) = PUBLISHED_RANGE["neck_mm"], PUBLISHED_RANGE["k_nmm_per_deg"]
    d = np.array([j.neck_diameter / MM for j in joints])
    k = np.array([j.stiffness / NMM_PER_DEG for j in joints])
    at = {}
    for target in (d3, d7):
        i = np.flatnonzero(np.isclose(d, target))
        if i.size != 1:
            raise DataError(f"the paper set needs a {target:g} mm neck to match the published "
                            "range")
        at[target] = k[i[0]]
    return math.sqrt((k3p / at[d3]) * (k7p / at[d7]))


def _youngs_mpa(material: dict):
    """Small-strain E of a table's hyperelastic solid (μ = 2(C10 + C01), K), MPa."""
    try:
        mu = 2.0 * (float(material["c10_mpa"]) + float(material.get("c01_mpa", 0.0)))
        bulk = float(material["bulk_modulus_mpa"])
    except (KeyError, TypeError, ValueError):
        return None
    return 9.0 * bulk * mu / (3.0 * bulk + mu)


@lru_cache(maxsize=4)
def paper_law(kind: str = "quadratic", folder=None) -> StiffnessLaw:
    """The law reproducing the paper's published 2 → 8 N·mm/deg (not the robot's physics).

    Parameters
    ----------
    kind : str
        Law kind (the paper fitted a quadratic).
    folder : path, optional
        A face-BC sweep (default: the bundled ``fea_data/face_bc``).

    Returns
    -------
    StiffnessLaw
        Its ``source`` says what it is and the E it implies.
    """
    from ..resources import bundled_path

    folder = bundled_path("fea_data") / PAPER_SET if folder is None else folder
    curves = _fixed_end_curves(folder)
    joints = fit_joint_stiffness(curves)
    s = paper_scale(joints)
    e_mpa = _youngs_mpa(curves[0].metadata.get("material", {}))
    scaled = [FeaCurve(c.neck_diameter, c.angle, c.moment * s, c.source, c.metadata)
              for c in curves]
    implied = f"E = {s * e_mpa:.1f} MPa" if isinstance(e_mpa, (int, float)) else \
        f"E x {s:.3f}"
    source = (f"PAPER CHARACTERISATION, not the robot's physics: fixed-end reaction moment "
              f"of the face BC ({folder}), every k x {s:.3f} ({implied}) to match the "
              f"published {PUBLISHED_RANGE['k_nmm_per_deg'][0]:g} -> "
              f"{PUBLISHED_RANGE['k_nmm_per_deg'][1]:g} N*mm/deg")
    return fit_stiffness_law(fit_joint_stiffness(scaled), kind, source=source)
