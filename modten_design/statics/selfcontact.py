"""Self-contact of a solved shape, detected (not modelled): overlapping capsules of
non-adjacent segments, and joints folded until the discs of their bounding faces meet (about
2 atan((h/2)/R) in the pivot model).  The equilibrium has no force between the robot's own
parts, so such a shape passes through itself and is not physical.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics import PerObjectCache, segment_distance
from ..units import MM

__all__ = ["SelfContact", "self_contacts", "self_contact_warning", "disc_overlap"]

_ROBOT_DATA = PerObjectCache()
_CYC1, _CYC2 = [1, 2, 0], [2, 0, 1]


@dataclass(frozen=True)
class SelfContact:
    """A self-contact found in a solved shape (detected only: the statics has no contact
    force between the robot's own parts, so such a shape is not physical).

    kind : str
        ``"capsules"``: the capsules of two non-adjacent segments ``first`` < ``second``
        (0-based) overlap; ``"faces"``: joint ``second`` (0-based) is folded so far that the
        discs of the faces bounding it intersect, segment ``first`` = ``second - 1`` below it
        (−1: the base's top face, taken with the radius of segment 0).
    first, second : int
    depth : float
        Overlap, m: for capsules r_i + r_j − the distance of their axes; for faces the
        smaller of the depths each face's rim passes beyond the other face's plane.
    """

    kind: str
    first: int
    second: int
    depth: float


def _dot(x, y):
    """Row-wise dot products of ``(m, 3)`` arrays (faster than einsum or np.cross at m ~ 10)."""
    return (x * y).sum(axis=1)


def _robot_data(robot) -> dict:
    """Per-robot constants of :func:`self_contacts` (kept here, per robot)."""
    cache = _ROBOT_DATA.of(robot)
    data = cache.get("self_contact")
    if data is None:
        n = robot.n_modules
        h = np.array([m.joint.length for m in robot.modules])
        ell = np.array([m.segment.length for m in robot.modules])
        r = np.array([m.segment.radius for m in robot.modules])
        r_below = np.concatenate([r[:1], r[:-1]])        # the base's face: segment 0's radius
        # faces of joint k cannot meet below the touching bend of two discs of the larger
        # radius (the smaller discs lie inside them): 2 atan((h/2)/R_max), exact for equal
        # radii in the pivot model (faces h/2 from the pivot on each axis)
        face_gate = 2.0 * np.arctan(0.5 * h / np.maximum(r, r_below)) - 1e-9
        # capsules: only segments two or more apart; a sufficient no-contact test for all of
        # them at once: the path from segment i's top face to segment j's lower face (joints
        # i+1..j, segments i+1..j-1) keeps within Φ = Σλ of segment i's axis, so the axes are
        # at least cos Φ · path apart; its shortest is for j = i + 2
        path_min = (h[1:-1] + ell[1:-1] + h[2:]).min() if n > 2 else math.inf
        rsum_max = 2.0 * r.max()
        # bounding spheres of the axes: centre mid-segment, the squared reach at which two
        # capsules might touch; -1 on pairs not checked (same, adjacent, below the diagonal)
        reach = 0.5 * ell + r
        sphere2 = (reach[:, None] + reach[None, :]) ** 2
        sphere2[np.tril_indices(n, 1)] = -1.0
        data = cache["self_contact"] = dict(
            r=r, r_below=r_below, face_gate=face_gate, path_min=float(path_min),
            rsum_max=float(rsum_max), sphere2=sphere2)
    return data


def self_contacts(robot, frames, tops, lam) -> tuple:
    """Self-contacts of a shape: overlapping capsules of non-adjacent segments (axis from the
    lower to the top face, radius ``segment.radius``) and joints whose bounding face discs
    intersect.  Cheap gates skip the geometry for shapes that cannot touch (a few µs).

    frames (n, 4, 4), tops (n, 3) m, lam (n,) rad -> tuple of :class:`SelfContact`.
    """
    d = _robot_data(robot)
    found = []
    # (b) faces bounding a joint
    cand = np.nonzero(lam > d["face_gate"])[0]
    if cand.size:
        lower = frames[:, :3, 3]
        axes = frames[:, :3, 2]
        a = np.where(cand[:, None] > 0, tops[cand - 1], 0.0)            # lower face centre
        na = np.where(cand[:, None] > 0, axes[cand - 1], [0.0, 0.0, 1.0])   # into the joint
        b = lower[cand]
        nb = -axes[cand]                                                 # into the joint
        depth = disc_overlap(a, na, d["r_below"][cand], b, nb, d["r"][cand])
        for k, dep in zip(cand, depth):
            if dep > 0:
                found.append(SelfContact("faces", int(k) - 1, int(k), float(dep)))
    # (a) capsules of non-adjacent segments
    total = float(lam.sum())
    if total >= 0.5 * math.pi or math.cos(total) * d["path_min"] <= d["rsum_max"]:
        lower = frames[:, :3, 3]
        mid = 0.5 * (lower + tops)
        diff = mid[:, None, :] - mid[None, :, :]
        I, J = np.nonzero((diff * diff).sum(axis=2) < d["sphere2"])
        if I.size:
            depth = d["r"][I] + d["r"][J] - segment_distance(lower[I], tops[I], lower[J], tops[J])
            for i, j, dep in zip(I, J, depth):
                if dep > 0:
                    found.append(SelfContact("capsules", int(i), int(j), float(dep)))
    return tuple(found)


def self_contact_warning(contacts) -> str:
    parts = []
    for c in contacts:
        if c.kind == "faces":
            below = "the base" if c.first < 0 else f"segment {c.first + 1}"
            parts.append(f"joint {c.second + 1} folded until its faces meet ({below} and "
                         f"segment {c.second + 1}, {c.depth / MM:.2f} mm)")
        else:
            parts.append(f"segments {c.first + 1} and {c.second + 1} overlap by "
                         f"{c.depth / MM:.2f} mm")
    return ("self-contact, not modelled (the shape passes through itself and is not "
            "physical): " + "; ".join(parts))


def disc_overlap(a, na, ra, b, nb, rb) -> np.ndarray:
    """Overlap of disc pairs (centres ``(m, 3)`` m, unit normals ``(m, 3)`` pointing toward
    each other, radii ``(m,)`` m): 0 where the discs do not intersect, else the smaller of the
    depths each disc's rim passes beyond the other disc's plane, m ``(m,)``.

    Two discs in non-parallel planes intersect iff both reach the planes' common line L and
    their chords on it overlap; a centre's distance to L in its own plane is its height over
    the other plane divided by the sine of the angle between the planes."""
    u = na[:, _CYC1] * nb[:, _CYC2] - na[:, _CYC2] * nb[:, _CYC1]      # na × nb, along L
    sin = np.sqrt(_dot(u, u))
    ok = sin > 1e-12
    inv = 1.0 / np.where(ok, sin, 1.0)
    ab = b - a
    gb = _dot(ab, na)                   # height of b over a's plane
    ga = -_dot(ab, nb)                  # height of a over b's plane
    rsa, rsb = ra * sin, rb * sin
    # each chord: centre (projection on L) ± half-length
    ta, tb = _dot(a, u) * inv, _dot(b, u) * inv
    sa = np.sqrt(np.maximum(rsa * rsa - ga * ga, 0.0)) * inv
    sb = np.sqrt(np.maximum(rsb * rsb - gb * gb, 0.0)) * inv
    meet = ok & (np.abs(ga) < rsa) & (np.abs(gb) < rsb) & (np.abs(ta - tb) < sa + sb)
    # lowest rim points over the other plane: gb − rb sin, ga − ra sin (negative: beyond)
    return np.where(meet, np.minimum(rsb - gb, rsa - ga), 0.0)
