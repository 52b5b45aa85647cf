"""The result of :func:`~modten_design.statics.batch.solve_shapes`: many equilibrium
shapes as arrays, :class:`ShapeBatch`."""
from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..units import MM

__all__ = ["ShapeBatch", "STATUS_CODES"]

#: ShapeBatch.status codes: converged, no equilibrium found, only an unphysical one.
STATUS_CODES = CONVERGED, NOT_CONVERGED, UNPHYSICAL = 0, 1, 2
_STATUS = {CONVERGED: "converged", NOT_CONVERGED: "no equilibrium found",
           UNPHYSICAL: "only an unphysical equilibrium (a tendon no longer bends its joint "
                       "toward its own side)"}


class ShapeBatch:
    """Equilibrium shapes of many load cases, as arrays (SI, radians; case index first).

    Attributes
    ----------
    theta, lam, twist : (B, n) rad
        Per joint azimuth θ, colatitude λ (the ModTen convention; made from the segments'
        directions on first use) and twist.
    tip : (B, 3) m
        Centre of the last segment's top face.
    tops, pivots : (B, n, 3) m
        Top-face centres of the segments, joint pivots.
    frames : (B, n, 4, 4)
        Each segment's lower-face frame in the base frame.
    tensions : (B, m) N
        Every tendon's tension (given, or found for pulled tendons), columns in
        ``tendon_names`` order.
    converged : (B,) bool
    status : (B,) int
        0 converged, 1 no equilibrium found, 2 only an unphysical equilibrium; see
        :meth:`message`.
    residual : (B,) float
        Max-norm of the final residual (N·m, N).
    nit : (B,) int
        Newton iterations of each case (chord steps on one factorisation included).
    state : (B, nz)
        The solver's unknowns (for warm starts of ``solve_shape`` through ``q0``).
    planar : bool
    loads : tuple
        The cases as given.
    solved_alone : (B,) bool
        Cases the lockstep Newton left to ``solve_shape``.
    """

    def __init__(self, *, robot_name, tendon_names, dirs, twist, tip, tops, pivots,
                 frames, tensions, converged, status, residual, nit, state, planar, loads,
                 solved_alone, compiled):
        self.robot_name, self.tendon_names = robot_name, tuple(tendon_names)
        self._dirs, self._angles = dirs, None
        self.twist = twist
        self.tip, self.tops, self.pivots = tip, tops, pivots
        self._frame_parts, self._frames = frames, None
        self.tensions = tensions
        self.converged, self.status, self.residual, self.nit = converged, status, residual, nit
        self.state, self.planar, self._loads = state, planar, loads
        self.solved_alone, self.compiled = solved_alone, compiled

    def _theta_lam(self):
        if self._angles is None:            # (B, n, 3) unit directions; NaN rows stay NaN
            d = self._dirs
            self._angles = (np.arctan2(d[..., 1], d[..., 0]),
                            np.arctan2(np.hypot(d[..., 0], d[..., 1]), d[..., 2]))
        return self._angles

    @property
    def theta(self) -> np.ndarray:
        """(B, n) rad: each joint's azimuth θ."""
        return self._theta_lam()[0]

    @property
    def lam(self) -> np.ndarray:
        """(B, n) rad: each joint's colatitude λ."""
        return self._theta_lam()[1]

    @property
    def frames(self) -> np.ndarray:
        """(B, n, 4, 4): each segment's lower-face frame (made on first use)."""
        if self._frames is None:
            R, lower = self._frame_parts()
            B, n = lower.shape[:2]
            f = np.zeros((B, n, 4, 4))
            f[:, :, :3, :3] = R
            f[:, :, :3, 3] = lower
            f[:, :, 3, 3] = 1.0
            self._frames = f
        return self._frames

    @property
    def loads(self) -> tuple:
        """The cases as given (an array's rows, made on first use)."""
        if isinstance(self._loads, np.ndarray):
            self._loads = tuple(self._loads)
        return self._loads

    @property
    def success(self) -> bool:
        """Every case converged."""
        return bool(self.converged.all())

    def __len__(self) -> int:
        return len(self.converged)

    @property
    def n_modules(self) -> int:
        return self.twist.shape[1]

    def message(self, i) -> str:
        """What became of case ``i`` (0-based index into the batch)."""
        return _STATUS[int(self.status[i])]

    def tension(self, name) -> np.ndarray:
        """Tension of tendon ``name`` in every case, N ``(B,)``."""
        if name not in self.tendon_names:
            raise ParameterError(f"unknown tendon {name!r}; the robot has "
                                 f"{', '.join(self.tendon_names)}")
        return self.tensions[:, self.tendon_names.index(name)]

    def points(self, module=None) -> np.ndarray:
        """Top-face centre of ``module`` (1-based; None: the tip) in every case, m (B, 3)."""
        if module is None:
            return self.tip
        if isinstance(module, bool) or not isinstance(module, (int, np.integer)) or \
                not 1 <= module <= self.n_modules:
            raise ParameterError(f"module must be an integer in 1...{self.n_modules}, got "
                                 f"{module!r}")
        return self.tops[:, module - 1]

    def __repr__(self) -> str:
        n, bad = len(self), int((~self.converged).sum())
        ok = self.converged
        span = ""
        if ok.any():
            lo, hi = self.tip[ok].min(axis=0) / MM, self.tip[ok].max(axis=0) / MM
            span = ", tip " + " ".join(f"{a} {l:.1f}…{h:.1f}" for a, l, h in
                                       zip("xyz", lo, hi)) + " mm"
            span += f", max λ {np.degrees(self.lam[ok].max()):.1f}°"
        return (f"ShapeBatch({self.robot_name!r}: {n} cases, {n - bad} converged"
                f"{f', {bad} NOT converged' if bad else ''}, {self.n_modules} modules"
                f"{', planar' if self.planar else ''}{span})")
