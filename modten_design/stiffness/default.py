"""The default stiffness law: the law fitted to the bundled FEA tables of the reference ModTen
joint (or, asked for by name, the paper's law).

Apart from :mod:`.law` because it uses both the laws (:mod:`.law`) and the paper's
characterisation (:mod:`.paper`, itself built on :mod:`.law`), and the on-disk store of the
fitted law (:mod:`.stored`).
"""
from __future__ import annotations

from functools import lru_cache

from .law import StiffnessLaw, fit_joint_stiffness, fit_stiffness_law

__all__ = ["default_law"]


@lru_cache(maxsize=4)
def default_law(kind: str = "auto") -> StiffnessLaw:
    """The law fitted to the bundled FEA tables of the reference ModTen joint.

    See ``fea_data/README.md`` for how those tables are computed.  ``kind="auto"`` picks the
    best monotone law by leave-one-out error (:func:`~.law.compare_laws`).  ``kind="paper"`` is
    :func:`modten_design.stiffness.paper_law`: the law that reproduces the paper's published
    2 → 8 N·mm/deg on purpose (``[stiffness] kind = "paper"``), not the robot's physics.
    """
    from ..resources import bundled_path

    if kind == "paper":
        from .paper import paper_law
        return paper_law()
    from .stored import stored_law
    folder = bundled_path("fea_data")
    # kept on disk across processes: the fit is most of a light command's time
    return stored_law(folder, kind, lambda: fit_stiffness_law(
        fit_joint_stiffness(folder), kind, source="bundled fea_data (reference ModTen joint)"))
