"""The result of a static solve: :class:`Shape`, with its :class:`Contact` records and its
self-contacts (:class:`~modten_design.statics.selfcontact.SelfContact`).

A solve stores what it computed (the unknowns, the forward map's outputs, the final Jacobian)
and the shape derives its fields from them on first access: a loop that reads only
``tip`` or ``lam`` does not pay for the stability test, the self-contact check or the
contact report.  A failed solve raises (:class:`~modten_design.errors.ConvergenceError`), so a
Shape is always a converged equilibrium (``success`` True).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..units import DEG, MM
from .selfcontact import SelfContact  # noqa: F401  (statics.solver imports it from here)
from .selfcontact import self_contact_warning, self_contacts as _find_self_contacts

__all__ = ["Shape", "Contact"]


@dataclass(frozen=True)
class Contact:
    """One active contact between a segment and an obstacle.

    obstacle : int  index in ``robot.obstacles``; module : int  0-based segment;
    point : (3,) m  on the segment's surface; normal : (3,) unit, from obstacle to robot;
    force : (3,) N  exerted by the obstacle on the robot (= magnitude · normal);
    magnitude : N; gap : m (≈ 0).
    """

    obstacle: int
    module: int
    point: np.ndarray
    normal: np.ndarray
    force: np.ndarray
    magnitude: float
    gap: float

    def to_dict(self) -> dict:
        return {"obstacle": self.obstacle, "module": self.module + 1,
                "point_mm": (self.point / MM).tolist(), "force_n": self.force.tolist(),
                "magnitude_n": self.magnitude}


class Shape:
    """An equilibrium shape (scipy-style result: ``success``, ``message``, ``nit``).

    Attributes
    ----------
    success : bool
        Always True (a failed solve raises ConvergenceError); ``converged`` is the same.
    message : str
        How the solve ended.
    nit : int
        Newton iterations (all continuation steps together; on the compiled path the
        chord steps that reuse one factorisation count too); ``iterations`` is the same.
    residual : float
        Max-norm of the final residual (N·m for equilibrium rows, N for complementarity).
    theta, lam : ndarray (n,)
        Per joint, azimuth θ and colatitude λ (rad) of the next segment's axis in the
        previous segment's frame (the ModTen convention).
    twist : ndarray (n,)
        Twist of each joint about its own axis, rad (0 unless solved with ``twist=True``).
    pivots : ndarray (n, 3)
        Joint pivots, m.
    tip : ndarray (3,)
        Centre of the last segment's top face, m.
    frames : ndarray (n, 4, 4)
        Each segment's lower-face frame in the base frame (rotation, origin m).
    tops : ndarray (n, 3)
        Centres of the segments' top faces, m.
    tensions : dict name -> N
        Every tendon's tension (given, or found under displacement control, exactly 0 when
        slack up to ~1e-12 N).
    slacks : dict name -> m
        Slack of displacement-controlled tendons (0 when taut).
    tendon_lengths : dict name -> m
        Routed lengths across the joint gaps.
    contacts : list of Contact
        Active contacts (force above ``1e-9`` N).
    stable : bool
        The stability test (see ``stability_note``).
    stability_note : str
    hessian : ndarray
        Symmetric (reduced) Hessian the stability is judged on, N·m/rad; its smallest
        eigenvalue is ``min_eigenvalue``.
    planar : bool
    q : ndarray
        The solver's coordinates (see :mod:`modten_design.physics`), for warm starts.
    state : ndarray
        Full unknown vector (q, tensions of pulled tendons, contact forces).
    axis : ndarray (3,) or None
        Bending axis of a planar solve.
    warnings : tuple of str
    self_contacts : tuple of SelfContact
        Segment-to-segment overlaps the model does not resist (detected after the solve, each
        also in ``warnings``); empty when there is none.
    """

    success = True

    def __init__(self, robot, problem, z, p, residual, nit, active, forward, out, final):
        """Made by the solver: ``problem`` (its per-structure record), the unknowns ``z``,
        parameters ``p``, the active set, the forward map (a callable ``(q, p)``) and its
        outputs ``out`` if already evaluated (else None: evaluated on first use), and the
        last evaluation ``final`` of the Newton system at ``z``."""
        d = self.__dict__
        d["_robot"] = robot
        d["_problem"] = problem
        d["state"] = z
        d["q"] = z[:problem.nq]
        d["_p"] = p
        d["residual"] = residual
        d["nit"] = nit
        d["_active"] = active
        d["_forward"] = forward
        if out is not None:
            d["_out"] = out
        d["_final"] = final
        d["planar"] = problem.planar
        d["key"] = problem.key

    def __setattr__(self, name, value):
        raise AttributeError(f"Shape is read-only (cannot set {name!r})")

    # ------------------------------------------------------------------ pickling
    _FIELDS = ("theta", "lam", "twist", "pivots", "tip", "frames", "tops", "tensions",
               "slacks", "tendon_lengths", "contacts", "_stability", "self_contacts",
               "warnings", "axis")

    def __getstate__(self):
        """Every field computed (a pickled shape needs neither the model nor its
        evaluators, e.g. to come back from a worker process)."""
        d = {name: getattr(self, name) for name in self._FIELDS}
        d.update(state=self.state, q=self.q, residual=self.residual, nit=self.nit,
                 planar=self.planar, key=self.key, _robot=self._robot, _p=self._p,
                 _n=self._problem.n)
        return d

    def __setstate__(self, d):
        d = dict(d)
        self.__dict__.update(d, _problem=_Detached(d.pop("_n")))

    # ------------------------------------------------------------------ status
    converged = success

    @property
    def iterations(self) -> int:
        return self.nit

    @property
    def message(self) -> str:
        return (f"converged: residual {self.residual:.2e} after {self.nit} Newton "
                f"iteration{'s' if self.nit != 1 else ''}")

    @property
    def n_modules(self) -> int:
        return self._problem.n

    @cached_property
    def axis(self):
        pr = self._problem
        return self._p[pr.layout["planar_axis"]].copy() if pr.planar else None

    # ------------------------------------------------------------------ geometry
    @cached_property
    def _out(self):
        """The forward map's outputs at the solution (pivots, rotations, faces, …)."""
        return self._forward(self.q, self._p)

    @cached_property
    def pivots(self) -> np.ndarray:
        return self._out[0].T

    @cached_property
    def tops(self) -> np.ndarray:
        return self._out[3].T

    @cached_property
    def tip(self) -> np.ndarray:
        return self._out[5].ravel()

    @cached_property
    def frames(self) -> np.ndarray:
        n = self._problem.n
        out = self._out
        frames = np.zeros((n, 4, 4))
        frames[:, :3, :3] = out[1].reshape(3, n, 3).transpose(1, 0, 2)
        frames[:, :3, 3] = out[2].T
        frames[:, 3, 3] = 1.0
        return frames

    @cached_property
    def theta(self) -> np.ndarray:
        dirs = self._out[6]
        return np.arctan2(dirs[1], dirs[0])

    @cached_property
    def lam(self) -> np.ndarray:
        dirs = self._out[6]
        return np.arctan2(np.hypot(dirs[0], dirs[1]), dirs[2])

    @cached_property
    def twist(self) -> np.ndarray:
        return self._out[9].ravel()

    @cached_property
    def tendon_lengths(self) -> dict:
        ell = self._out[7].ravel()
        return {nm: float(ell[j]) for j, nm in enumerate(self._problem.names)}

    def points(self) -> np.ndarray:
        """Base top face, pivots and the tip, ``(n + 2, 3)`` m (for comparisons)."""
        return np.vstack([np.zeros(3), self.pivots, self.tip])

    # ------------------------------------------------------------------ forces
    @cached_property
    def tensions(self) -> dict:
        pr, p, z = self._problem, self._p, self.state
        start = pr.tension_start
        out = {name: 0.0 if pr.mask[j] else float(p[start + j])
               for j, name in enumerate(pr.names)}
        for k, j in enumerate(pr.disp_index):
            # exactly 0 for an inactive (slack) tendon: the active set keeps it there
            out[pr.names[j]] = max(float(z[pr.nq + k]), 0.0) if self._active[k] else 0.0
        return out

    @cached_property
    def slacks(self) -> dict:
        pr = self._problem
        C = self._final.C
        return {pr.names[j]: (0.0 if self._active[k] else max(float(C[k]), 0.0))
                for k, j in enumerate(pr.disp_index)}

    @cached_property
    def _gaps(self):
        pr = self._problem
        if not pr.nc:
            return np.zeros(0), None, None
        g_out = pr.model.gaps.call([self.q, self._p])
        return g_out[0].full().ravel(), g_out[1].full(), g_out[2].full()

    @cached_property
    def contacts(self) -> list:
        pr = self._problem
        if not pr.nc:
            return []
        gaps, pts, nrm = self._gaps
        lam_c = self.state[pr.nq + pr.nd:]
        out = []
        for c in np.nonzero(self._active[pr.nd:] & (lam_c > 1e-9))[0]:
            o, i = pr.model.contact_info[c]
            out.append(Contact(o, i, pts[:, c].copy(), nrm[:, c].copy(), lam_c[c] * nrm[:, c],
                               float(lam_c[c]), float(gaps[c])))
        return out

    # ------------------------------------------------------------------ stability
    @cached_property
    def _stability(self):
        """(reduced symmetric Hessian, stable, note): the Hessian of the Lagrangian on the
        tangent space of the active constraints (taut pulled tendons, touching contacts)."""
        from .newton import is_positive_definite
        pr = self._problem
        nq = pr.nq
        H = self._final.dense_jacobian()[:nq, :nq]
        Hs = 0.5 * (H + H.T)
        rows = ()
        if pr.nd + pr.nc:
            strong = self._active & (self.state[nq:] > 1e-9)
            rows = self._final.JC[:, :nq][strong]
        if len(rows):
            _, sv, Vt = np.linalg.svd(rows)
            rank = int(np.sum(sv > 1e-10 * max(1.0, sv[0])))
            Z = Vt[rank:].T
            Hs = Z.T @ Hs @ Z
        stable = is_positive_definite(Hs) if Hs.size else True
        spec = pr.model.spec
        if spec.friction:
            note = ("no potential (capstan friction): eigenvalues of the Jacobian's "
                    "symmetric part")
        elif pr.model.has_potential:
            note = "Hessian of the energy" + (" on the active constraints' tangent space"
                                              if len(rows) else "")
        else:
            note = ("no potential (moments fixed in space): eigenvalues of the Jacobian's "
                    "symmetric part")
        return Hs, stable, note

    @property
    def hessian(self) -> np.ndarray:
        return self._stability[0]

    @property
    def stable(self) -> bool:
        return self._stability[1]

    @property
    def stability_note(self) -> str:
        return self._stability[2]

    @property
    def min_eigenvalue(self) -> float:
        """Smallest eigenvalue of the (reduced) Hessian, N·m/rad (inf if no freedom left)."""
        if self.hessian.size == 0:
            return float("inf")
        return float(np.linalg.eigvalsh(self.hessian)[0])

    # ------------------------------------------------------------------ checks
    @cached_property
    def self_contacts(self) -> tuple:
        return _find_self_contacts(self._robot, self.frames, self.tops, self.lam)

    @cached_property
    def warnings(self) -> tuple:
        robot = self._robot
        lam = self.lam
        warns = []
        over = np.nonzero(lam > robot.bend_limit + 1e-12)[0]
        if over.size:
            warns.append(f"joint(s) {', '.join(str(i + 1) for i in over)} bend beyond the "
                         f"bend limit {robot.bend_limit / DEG:.0f}° (largest "
                         f"{lam.max() / DEG:.1f}°): the stiffness law is only known up to it")
        if not self.stable:
            ev = np.linalg.eigvalsh(self.hessian)
            scale = max(1e-300, float(np.max(np.abs(ev))))
            if ev[0] > -1e-7 * scale:
                warns.append("the equilibrium is at a singular point (smallest Hessian "
                             f"eigenvalue {ev[0]:.2e} N·m/rad ≈ 0): a bifurcation or limit "
                             "point, the shape may snap through")
            else:
                warns.append("the equilibrium is unstable (snap-through or buckling "
                             "possible)")
        gaps = self._gaps[0]
        if gaps.size and np.any(gaps < -1e-8):
            warns.append(f"penetration of {-gaps.min() / MM:.3g} mm remains")
        if self.self_contacts:
            warns.append(self_contact_warning(self.self_contacts))
        return tuple(warns)

    # ------------------------------------------------------------------ output
    def to_dict(self) -> dict:
        """The JSON form of ``modten shape --json`` (mm, deg, N at this edge)."""
        return {
            "converged": bool(self.converged),
            "stable": self.stable,
            "residual": float(self.residual),
            "joints": [{"theta_deg": float(t / DEG), "lambda_deg": float(lm / DEG)}
                       for t, lm in zip(self.theta, self.lam)],
            "pivots_mm": (self.pivots / MM).tolist(),
            "tip_mm": (self.tip / MM).tolist(),
            "tensions_n": {k: float(v) for k, v in self.tensions.items()},
            "contacts": [c.to_dict() for c in self.contacts],
            "iterations": int(self.iterations),
            "planar": bool(self.planar),
            "stability_note": self.stability_note,
            "warnings": list(self.warnings),
        }

    def __repr__(self) -> str:
        pr = self._problem
        lam = self.lam
        k = int(np.argmax(lam)) if lam.size else 0
        tip = ", ".join(f"{x / MM:.1f}" for x in self.tip)
        tens = ", ".join(f"{nm} {t:.3g}" for nm, t in self.tensions.items() if t > 0) or "none"
        cont = (", ".join(f"module {c.module + 1} on obstacle {c.obstacle + 1} "
                          f"{c.magnitude:.3g} N" for c in self.contacts) or "none")
        lines = [
            f"Shape of {self._robot.name!r} ({pr.n} modules{', planar' if self.planar else ''}):"
            f" {self.message}",
            f"  tip ({tip}) mm; max bend {lam[k] / DEG:.1f}° at joint {k + 1}",
            f"  tensions (N): {tens}; contacts: {cont}",
            f"  {'stable' if self.stable else 'NOT stable'} ({self.stability_note})",
        ]
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)


class _Detached:
    """The problem record of an unpickled shape: only its size (every field is computed)."""

    __slots__ = ("n",)

    def __init__(self, n):
        self.n = n

