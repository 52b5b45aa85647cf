"""The hourglass joint: one parametric geometry shared by the FE analysis and the CAD export.

Coordinates: the joint's axis is +z; the body runs from the lower end face ``z = 0`` (glued to
the previous segment's top face) to the upper end face ``z = length``; the pivot of the
kinematic model is the body's centre ``z = length / 2``.  The dovetail tabs stand outside the
body (``z < 0`` and ``z > length``) inside the segments' slots, which the FE analysis treats as
rigid.  All lengths are metres.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import GeometryError, ParameterError
from .material import TPU_95A, Material
from ..tomlfile import check_keys, number, string
from ..units import MM

__all__ = ["HourglassJoint", "PROFILES", "reference_joint"]

PROFILES = ("arc", "cosine")


@dataclass(frozen=True)
class HourglassJoint:
    """A solid of revolution with a narrow neck, plus dovetail tabs at both ends.

    Parameters
    ----------
    neck_diameter : float
        Diameter at the throat (``z = length/2``), m.
    end_diameter : float
        Diameter at both end faces, m.
    length : float
        Body length between the two end faces, m.  The pivot sits at its centre.
    profile : {"arc", "cosine"}
        Meridian shape.  ``"arc"``: a circular arc through the neck and both end edges (the
        classic notch hinge).  ``"cosine"``: r = r_n + (r_e − r_n)(1 − cos πu)/2 with
        u = |z − L/2| / (L/2); tangent to the end faces and flatter, so its overhang stays
        small for an upright print.
    bore_diameter : float
        Diameter of a central through-bore (0 for a solid joint), m.
    tab_height, tab_root_width, tab_tip_width, tab_depth : float
        Dovetail tab at each end: a prism of trapezoidal section (width ``tab_root_width`` at
        the end face, widening to ``tab_tip_width`` at distance ``tab_height`` from it, the
        dovetail), extruded ``tab_depth`` along y.  ``tab_height = 0`` means no tabs.  m.
    nozzle_width : float
        Printer nozzle width, m: the thinnest wall allowed is one nozzle width and the
        thinnest neck two.

    Examples
    --------
    >>> j = reference_joint(5.0)
    >>> round(j.neck_diameter * 1e3, 3), round(j.pivot_z * 1e3, 3)
    (5.0, 12.0)
    """

    neck_diameter: float
    end_diameter: float = 12.0 * MM
    length: float = 24.0 * MM
    profile: str = "arc"
    bore_diameter: float = 0.0
    tab_height: float = 4.0 * MM
    tab_root_width: float = 6.0 * MM
    tab_tip_width: float = 8.0 * MM
    tab_depth: float = 8.0 * MM
    nozzle_width: float = 0.4 * MM

    def __post_init__(self):
        for name in ("neck_diameter", "end_diameter", "length", "bore_diameter", "tab_height",
                     "tab_root_width", "tab_tip_width", "tab_depth", "nozzle_width"):
            value = getattr(self, name)
            if not isinstance(value, (int, float, np.floating)) or not math.isfinite(value):
                raise ParameterError(f"{name} must be a finite number (m), got {value!r}")
        if self.profile not in PROFILES:
            raise ParameterError(f"profile must be one of {PROFILES}, got {self.profile!r}")
        mm = lambda x: f"{x / MM:.3g} mm"  # noqa: E731
        if not self.neck_diameter > 0:
            raise GeometryError(f"neck_diameter must be > 0, got {mm(self.neck_diameter)}")
        if not self.length > 0:
            raise GeometryError(f"length must be > 0, got {mm(self.length)}")
        if not self.nozzle_width > 0:
            raise GeometryError(f"nozzle_width must be > 0, got {mm(self.nozzle_width)}")
        if self.neck_diameter >= self.end_diameter:
            raise GeometryError(
                f"neck_diameter ({mm(self.neck_diameter)}) must be smaller than end_diameter "
                f"({mm(self.end_diameter)})")
        if self.bore_diameter < 0:
            raise GeometryError(f"bore_diameter must be >= 0, got {mm(self.bore_diameter)}")
        if self.bore_diameter >= self.neck_diameter:
            raise GeometryError(
                f"bore_diameter ({mm(self.bore_diameter)}) must be smaller than neck_diameter "
                f"({mm(self.neck_diameter)})")
        if self.neck_diameter < 2 * self.nozzle_width:
            raise GeometryError(
                f"neck_diameter ({mm(self.neck_diameter)}) is under two nozzle widths "
                f"({mm(2 * self.nozzle_width)}): not printable")
        if self.bore_diameter > 0 and self.wall_thickness < self.nozzle_width:
            raise GeometryError(
                f"bore_diameter {mm(self.bore_diameter)} leaves a neck wall of "
                f"{mm(self.wall_thickness)}, under the nozzle width {mm(self.nozzle_width)}")
        if self.tab_height < 0:
            raise GeometryError(f"tab_height must be >= 0, got {mm(self.tab_height)}")
        if self.tab_height > 0:
            if not 0 < self.tab_root_width <= self.tab_tip_width:
                raise GeometryError(
                    "a dovetail widens away from the face: need 0 < tab_root_width <= "
                    f"tab_tip_width, got {mm(self.tab_root_width)} and "
                    f"{mm(self.tab_tip_width)}")
            if not self.tab_depth > 0:
                raise GeometryError(f"tab_depth must be > 0, got {mm(self.tab_depth)}")
            # the tab's root must sit on the end face so that the part is one body
            corner = math.hypot(self.tab_root_width / 2, self.tab_depth / 2)
            if corner > self.end_diameter / 2:
                raise GeometryError(
                    f"the dovetail tab's root ({mm(self.tab_root_width)} x "
                    f"{mm(self.tab_depth)}) does not fit on the end face of diameter "
                    f"{mm(self.end_diameter)}")
            if self.bore_diameter > 0 and (
                    min(self.tab_root_width, self.tab_depth) - self.bore_diameter
                    < 2 * self.nozzle_width):
                raise GeometryError(
                    f"bore_diameter {mm(self.bore_diameter)} leaves the dovetail tab a wall "
                    f"under the nozzle width {mm(self.nozzle_width)}")

    # ---------------------------------------------------------------- derived dimensions
    @property
    def neck_radius(self) -> float:
        return 0.5 * self.neck_diameter

    @property
    def end_radius(self) -> float:
        return 0.5 * self.end_diameter

    @property
    def bore_radius(self) -> float:
        return 0.5 * self.bore_diameter

    @property
    def pivot_z(self) -> float:
        """Axial position of the pivot (the body's centre), m."""
        return 0.5 * self.length

    @property
    def wall_thickness(self) -> float:
        """Thinnest radial wall: at the neck, (neck − bore)/2 (the neck radius if solid), m."""
        return self.neck_radius - self.bore_radius

    @property
    def arc_radius(self) -> float:
        """Radius of the circular arc of the ``"arc"`` profile, m."""
        c, s = 0.5 * self.length, self.end_radius - self.neck_radius
        return (c * c + s * s) / (2.0 * s)

    @property
    def throat_curvature_radius(self) -> float:
        """Meridian's radius of curvature at the neck, m (R of the notch-hinge formulas)."""
        c, s = 0.5 * self.length, self.end_radius - self.neck_radius
        if self.profile == "arc":
            return self.arc_radius
        return 2.0 * c * c / (math.pi ** 2 * s)

    # ---------------------------------------------------------------- the profile r(z)
    def _u(self, z):
        z = np.asarray(z, dtype=float)
        if np.any(z < -1e-12 * self.length) or np.any(z > self.length * (1 + 1e-12)):
            raise ParameterError(f"z must lie within the body [0, {self.length}] m")
        return np.clip(z, 0.0, self.length) - self.pivot_z

    def radius(self, z):
        """Outer radius r(z) of the body at axial positions ``z`` (m, 0 ≤ z ≤ length), m."""
        x = self._u(z)
        rn, s, c = self.neck_radius, self.end_radius - self.neck_radius, self.pivot_z
        if self.profile == "arc":
            R = self.arc_radius
            return rn + R - np.sqrt(np.maximum(R * R - x * x, 0.0))
        return rn + 0.5 * s * (1.0 - np.cos(math.pi * np.abs(x) / c))

    def slope(self, z):
        """dr/dz of the outer profile at ``z`` (dimensionless)."""
        x = self._u(z)
        s, c = self.end_radius - self.neck_radius, self.pivot_z
        if self.profile == "arc":
            R = self.arc_radius
            return x / np.sqrt(np.maximum(R * R - x * x, 1e-300))
        return 0.5 * s * math.pi / c * np.sin(math.pi * np.abs(x) / c) * np.sign(x)

    def meridian(self, n: int = 64):
        """Points (z, r) of the outer profile, ``(n, 2)`` m, from z = 0 to z = length.

        Points are spaced by arc length along the meridian.
        """
        if n < 3:
            raise ParameterError(f"n must be >= 3, got {n}")
        zf = np.linspace(0.0, self.length, 4097)
        rf = self.radius(zf)
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(zf), np.diff(rf)))])
        z = np.interp(np.linspace(0.0, s[-1], n), s, zf)
        z[0], z[-1] = 0.0, self.length
        return np.column_stack([z, self.radius(z)])

    # ---------------------------------------------------------------- analytic properties
    def _integrate(self, f) -> float:
        """∫_0^L f(z) dz, Gauss–Legendre on both halves (the profile is smooth on each)."""
        x, w = np.polynomial.legendre.leggauss(64)
        total = 0.0
        for a, b in ((0.0, self.pivot_z), (self.pivot_z, self.length)):
            z = 0.5 * (b - a) * x + 0.5 * (a + b)
            total += 0.5 * (b - a) * float(np.dot(w, f(z)))
        return total

    def body_volume(self) -> float:
        """Volume of the solid of revolution minus the bore over the body, m³."""
        return self._integrate(lambda z: math.pi * (self.radius(z) ** 2 - self.bore_radius ** 2))

    def tab_volume(self) -> float:
        """Volume of one dovetail tab minus the bore through it, m³."""
        if self.tab_height == 0:
            return 0.0
        area = 0.5 * (self.tab_root_width + self.tab_tip_width) * self.tab_height
        return area * self.tab_depth - math.pi * self.bore_radius ** 2 * self.tab_height

    def volume(self) -> float:
        """Volume of the whole printed part (body and both tabs), m³."""
        return self.body_volume() + 2.0 * self.tab_volume()

    def mass(self, material: Material = TPU_95A) -> float:
        """Mass of the printed part at 100 % infill, kg."""
        return self.volume() * material.density

    def beam_compliance(self, youngs_modulus: float) -> float:
        """Euler–Bernoulli bending compliance C = ∫ dz / (E I(z)) of the body, rad/(N·m).

        I(z) = π (D(z)⁴ − D_bore⁴) / 64 (docs/references.md, "Flexure hinges and beam theory").
        """
        if not youngs_modulus > 0:
            raise ParameterError(f"youngs_modulus must be > 0 Pa, got {youngs_modulus}")
        rb4 = self.bore_radius ** 4
        return self._integrate(
            lambda z: 4.0 / (math.pi * youngs_modulus * (self.radius(z) ** 4 - rb4)))

    def beam_stiffness(self, youngs_modulus: float) -> float:
        """Euler–Bernoulli bending stiffness 1/C of the body under a pure moment, N·m/rad."""
        return 1.0 / self.beam_compliance(youngs_modulus)

    def notch_stiffness(self, youngs_modulus: float) -> float:
        """Closed-form notch-hinge estimate k ≈ E d^3.5 / (20 √R), N·m/rad.

        R is the throat's curvature radius (derived from the beam-theory integral;
        docs/references.md, "Flexure hinges and beam theory").
        """
        return youngs_modulus * self.neck_diameter ** 3.5 / (
            20.0 * math.sqrt(self.throat_curvature_radius))

    def max_overhang_deg(self) -> float:
        """Largest overhang of the body's surface from vertical for an upright print, deg.

        Printed along its axis, the upper half of the hourglass flares outward: its surface
        overhangs by atan(dr/dz) from vertical.
        """
        z = np.linspace(self.pivot_z, self.length, 2001)
        return math.degrees(math.atan(float(np.max(np.abs(self.slope(z))))))

    def peak_surface_strain(self, bend_angle: float) -> float:
        """Beam-theory peak axial strain at the neck's surface at bend ``bend_angle`` (rad).

        Under a pure moment the curvature is M/(E I); at the neck κ = θ/(C E I_neck) and the
        surface strain κ d/2.
        """
        e = 1.0  # the strain does not depend on E
        i_neck = math.pi * (self.neck_diameter ** 4 - self.bore_diameter ** 4) / 64.0
        curvature = abs(bend_angle) / (self.beam_compliance(e) * e * i_neck)
        return curvature * self.neck_radius

    # ---------------------------------------------------------------- copies
    def with_(self, **changes) -> "HourglassJoint":
        """A copy with some parameters changed (validated again)."""
        return replace(self, **changes)

    def with_neck(self, neck_diameter: float) -> "HourglassJoint":
        """A copy with another neck diameter, m."""
        return replace(self, neck_diameter=neck_diameter)

    def to_mm_dict(self) -> dict:
        """The parameters with lengths in mm, for files and reports (keys end in ``_mm``)."""
        out = {}
        for name in ("neck_diameter", "end_diameter", "length", "bore_diameter", "tab_height",
                     "tab_root_width", "tab_tip_width", "tab_depth", "nozzle_width"):
            out[f"{name}_mm"] = round(getattr(self, name) / MM, 9)
        out["profile"] = self.profile
        return out

    @classmethod
    def from_mm_dict(cls, data: dict, *, source: str | None = None,
                     where: str = "the joint geometry") -> "HourglassJoint":
        """Inverse of :meth:`to_mm_dict`; unknown keys are an error naming the key.

        ``source`` (the file) and ``where`` (the table) name the place in every message,
        those of the geometry checks included.
        """
        kwargs = cls.changes_from_mm(data, source=source, where=where)
        if "neck_diameter" not in kwargs:
            raise ParameterError(f"{source or '<dict>'}: missing key 'neck_diameter_mm' in "
                                 f"{where}")
        try:
            return cls(**kwargs)
        except (ParameterError, GeometryError) as exc:
            if source is None:
                raise
            raise type(exc)(f"{source}: {where}: {exc}") from None

    @classmethod
    def changes_from_mm(cls, data, *, source: str | None = None,
                        where: str = "the joint geometry") -> dict:
        """The fields (m, and ``profile``) of a table of ``*_mm`` keys, each checked for its
        type and range (0..1000 mm) but not yet against the others (the neck may come from
        elsewhere: :meth:`from_mm_dict` or :func:`reference_joint` check the whole)."""
        src = source or "<dict>"
        allowed = {f"{name}_mm" for name in cls.__dataclass_fields__ if name != "profile"}
        check_keys(data, allowed | {"profile"}, where, src)
        kwargs = {}
        for key, value in data.items():
            if key == "profile":
                kwargs["profile"] = string(value, key, where, src, choices=PROFILES)
                continue
            # strict: a string or a bool is never a length; nothing beyond 1 m is a joint
            kwargs[key[:-3]] = number(value, key, where, src, nonneg=True, hi=1000.0,
                                      why="mm") * MM
        return kwargs


def reference_joint(neck_mm: float, **changes) -> HourglassJoint:
    """The reference ModTen joint with a neck of ``neck_mm`` millimetres.

    The paper does not publish the hourglass (docs/references.md, "ModTen paper"); this one is
    chosen to fit the released geometry: a 24 mm body with the pivot at its centre puts the
    pivot 12 mm from the next segment (ROS ``coil_radius: 0.012``), and 12 mm ends with
    6 × 8 mm dovetail roots sit inside the 19 mm coil and a 32 mm segment.
    """
    try:
        neck = float(neck_mm) * MM
    except (TypeError, ValueError):
        raise ParameterError(f"neck_mm must be a number, got {neck_mm!r}") from None
    if isinstance(neck_mm, bool) or not math.isfinite(neck):
        raise ParameterError(f"neck_mm must be a finite number of mm, got {neck_mm!r}")
    return HourglassJoint(neck_diameter=neck, **changes)
