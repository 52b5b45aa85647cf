"""Coil schedules: which coils are on when, what a whole-robot reading costs, and the joint
solve that undoes the crosstalk when several coils are on together.

* ``one-at-a-time`` (the paper): per joint, all coils off (the ambient bias), then its coil
  on; 2N phases a reading.
* ``all-on``: one phase with every coil off, one with all on; sensor j then also sees its own
  segment's coil j + 1 (23 mm away: a few hundred µT, fixed by the segment's geometry) and the
  farther coils (which depend on the shape).  Every coil's field is known given the shape, so
  the 2N angles follow from the N readings jointly.
* ``staggered-k``: coils j ≡ c (mod k) on together (k on-phases and one off-phase); sensor j
  sees coil j and coils k, 2k, … joints away.

Timing (:class:`~modten_design.sensing.hardware.SensingSpec`): a phase waits its settling
time, takes ``samples_per_phase`` samples at ``mag_rate`` and reads each sensor in it over the
bus (``read_per_sensor``).  The joint solve (:func:`estimate_schedule`) is Gauss–Seidel:
subtract the other coils' predicted fields at the current shape, invert each joint with the
physics estimator, repeat.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from .chain import Kinematics, coil_contributions
from .hardware import SensingSpec

__all__ = ["Schedule", "schedule", "SCHEDULES", "schedule_period", "estimate_schedule",
           "simulate_schedule", "own_coil_fields"]

SCHEDULES = ("one-at-a-time", "all-on", "staggered-2", "staggered-3")


@dataclass(frozen=True)
class Schedule:
    """A schedule for n joints: its on-phases (bool masks over the coils) and the phase in
    which each sensor is read."""

    name: str
    phases: tuple          # tuple of (n,) bool arrays
    read_in: np.ndarray    # (n,) phase index of each sensor's reading

    def __repr__(self):
        return f"Schedule({self.name!r}, {len(self.phases)} on-phases)"


def schedule(name: str, n: int) -> Schedule:
    """The schedule ``name`` (one of :data:`SCHEDULES`) for ``n`` joints."""
    if name not in SCHEDULES:
        raise ParameterError(f"schedule must be one of {', '.join(SCHEDULES)}, got {name!r}")
    j = np.arange(n)
    if name == "one-at-a-time":
        return Schedule(name, tuple(j == k for k in range(n)), j.copy())
    if name == "all-on":
        return Schedule(name, (np.ones(n, bool),), np.zeros(n, int))
    k = int(name.split("-")[1])
    return Schedule(name, tuple(j % k == c for c in range(min(k, n))), j % k)


def schedule_period(spec: SensingSpec, sched: Schedule) -> float:
    """Time of one whole-robot reading, s."""
    n = sched.read_in.size
    sample = spec.samples_per_phase / spec.mag_rate
    if sched.name == "one-at-a-time":       # per joint: its own off phase and on phase
        per = (spec.ambient_settle + spec.coil_settle + 2 * sample
               + 2 * spec.read_per_sensor)
        return n * per
    off = spec.ambient_settle + sample + n * spec.read_per_sensor
    on = sum(spec.coil_settle + sample + int(np.sum(sched.read_in == p)) * spec.read_per_sensor
             for p in range(len(sched.phases)))
    return off + on


def simulate_schedule(spec: SensingSpec, units, kin: Kinematics, q, sched: Schedule, *,
                      noise: float = 0.3e-6, samples: int = 10, seed=0) -> np.ndarray:
    """Debiased readings (m, n, 3) of every sensor under ``sched`` for true poses ``q``
    (m, n, 2): the fields of the coils on in its phase plus noise averaged over ``samples``
    on and off samples (T)."""
    rng = np.random.default_rng(seed)
    c = coil_contributions(kin, spec, units, q)
    m, n = c.shape[:2]
    on = np.stack([sched.phases[p] for p in sched.read_in])          # (n sensors, n coils)
    f = np.einsum("mjci,jc->mji", c, on.astype(float))
    return f + rng.normal(0, noise * np.sqrt(2.0 / samples), f.shape)


def own_coil_fields(spec: SensingSpec, units, kin: Kinematics, *, noise: float = 0.3e-6,
                    samples: int = 100, seed=0) -> np.ndarray:
    """Each sensor's reading of its own segment's coil (coil j + 1 at sensor j), measured:
    it does not depend on the shape, so one long reading with only that coil on (or the
    sensor read along in the one-at-a-time schedule) gives it once.  Simulated here from
    the true ``units`` with ``samples`` averaged samples (T, shape (n, 3); row n − 1 is 0:
    the last segment carries no joint's coil)."""
    rng = np.random.default_rng(seed)
    n = kin.n
    c = coil_contributions(kin, spec, units, np.zeros((1, n, 2)))[0]
    own = np.zeros((n, 3))
    for j in range(n - 1):
        own[j] = c[j, j + 1] + rng.normal(0, noise * np.sqrt(2.0 / samples), 3)
    return own


def estimate_schedule(estimator, kin: Kinematics, fields, sched: Schedule, *,
                      own=None, iterations: int = 4):
    """Joint angles of whole-robot readings under ``sched`` (the joint solve).

    Parameters
    ----------
    estimator : PhysicsEstimator
        Its units (joints 1..n) also predict the other coils' fields.
    fields : ndarray, shape (m, n, 3)
        Debiased readings, T.
    own : ndarray, shape (n, 3), optional
        Measured fields of each sensor's own segment's coil (:func:`own_coil_fields`),
        subtracted as measured where that coil is on with the sensor's: a few hundred µT,
        which the calibrated model predicts only to ~1 % (a 1° coil tilt is 6 µT, a joint
        error of several degrees).  Without it the model's prediction is used.

    Returns
    -------
    q : ndarray, shape (m, n, 2)
        Tilt coordinates.
    estimates : JointEstimates
        Of the last pass, readings in (pose, joint) order.
    """
    f = np.asarray(fields, float)
    m, n = f.shape[:2]
    units = [estimator.unit(j + 1) for j in range(n)]
    on = np.stack([sched.phases[p] for p in sched.read_in]).astype(float)
    others = on.copy()
    others[np.arange(n), np.arange(n)] = 0.0
    joints = np.tile(np.arange(1, n + 1), m)
    measured = np.zeros((n, 3))
    if own is not None:
        own = np.asarray(own, float)
        for j in range(n - 1):
            if others[j, j + 1]:
                measured[j] = own[j]
                others[j, j + 1] = 0.0
    q = np.zeros((m, n, 2))
    est = None
    for it in range(iterations if others.any() else 1):
        if it:
            c = coil_contributions(kin, estimator.spec, units, q)
            corrected = f - measured - np.einsum("mjci,jc->mji", c, others)
        else:
            corrected = f - measured - _fixed_part(kin, estimator.spec, units, others, m)
        est = estimator.estimate(corrected.reshape(-1, 3), joints)
        q = est.q.reshape(m, n, 2)
    return q, est


def _fixed_part(kin, spec, units, others, m):
    """The first pass: only the own segment's coil (its field does not depend on the shape)
    is subtracted, at the straight pose."""
    n = others.shape[0]
    own = np.zeros_like(others)
    for j in range(n - 1):
        own[j, j + 1] = others[j, j + 1]
    c = coil_contributions(kin, spec, units, np.zeros((1, n, 2)))
    return np.broadcast_to(np.einsum("mjci,jc->mji", c, own), (m, n, 3))
