"""Simulated sensor data: rig wobbles and robot readings with realistic nuisances.

The forward model is the project's: joint rotations and robot frames from the physics model,
the coil's closed-form field, shapes from the statics solver for random tendon tensions.  The
nuisances (:class:`Nuisances`) are drawn per unit: coil gain and axis tilt, board mounting
rotation (about all three axes), soft and hard iron; per run: the Earth's field (its direction
and a slow drift), coil heating (the field falls as the winding warms), the rig's rest tilt;
per sample: magnetometer noise and 0.15 µT quantisation, accelerometer noise.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import ParameterError
from ..units import DEG
from .hardware import SensingSpec
from .joint import (STANDARD_GRAVITY, UnitCalibration, joint_accel, joint_field,
                    rotation_matrices, sensor_pose, tilt_vector)

__all__ = ["Nuisances", "SimulatedUnits", "draw_units", "simulate_rig", "simulate_robot",
           "random_tilts"]


@dataclass(frozen=True)
class Nuisances:
    """Sizes of the simulated imperfections (1-σ unless said; SI, rad).

    Defaults are plausible for hand-wound coils and boards pressed into printed carriers
    (assumptions, not measurements); ``noise`` is of the order of the AK09916's RMS noise.
    """

    gain: float = 0.05              #: unit-to-unit coil gain, fraction
    coil_tilt: float = 2.0 * DEG    #: coil axis tilt per axis
    mount: float = 2.0 * DEG        #: board mounting rotation per axis (x, y and z)
    soft_iron: float = 0.02         #: symmetric soft-iron deviation per element
    hard_iron: float = 30e-6        #: hard-iron offset per axis, T
    earth: float = 50e-6            #: magnitude of the Earth's field, T
    drift: float = 0.02e-6          #: ambient drift, T/√s (random walk)
    heating: float = 0.03           #: steady-state fall of the field by coil heating, fraction
    heating_tau: float = 120.0      #: heating time constant, s
    noise: float = 0.3e-6           #: magnetometer noise per sample, T
    accel_noise: float = 0.02       #: accelerometer noise per sample, m/s²
    rest_tilt: float = 0.5 * DEG    #: a rig's lower segment off upright, per axis
    quantise: bool = True           #: round the magnetometer to its resolution

    @classmethod
    def none(cls) -> "Nuisances":
        """No imperfection at all (for tests of the exact model)."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 120.0, 0.0, 0.0, 0.0, False)


@dataclass(frozen=True)
class SimulatedUnits:
    """Per joint: the unit pair as built, its hard iron (T, sensor axes)."""

    units: tuple
    hard_iron: np.ndarray


def draw_units(n: int, nuisances: Nuisances, rng) -> SimulatedUnits:
    """Draw the imperfections of ``n`` joints' coil + board pairs."""
    units = []
    rig = rng.normal(0.0, nuisances.rest_tilt, 2)      # one rig for every unit
    for _ in range(n):
        E = rng.normal(0.0, nuisances.soft_iron, (3, 3))
        units.append(UnitCalibration(
            gain=1.0 + rng.normal(0.0, nuisances.gain),
            coil_tilt=rng.normal(0.0, nuisances.coil_tilt, 2),
            mount=rng.normal(0.0, nuisances.mount, 3),
            soft_iron=np.eye(3) + 0.5 * (E + E.T),
            rest_tilt=rig.copy()))
    return SimulatedUnits(tuple(units), rng.normal(0.0, nuisances.hard_iron, (n, 3)))


def random_tilts(m: int, max_bend: float, rng) -> np.ndarray:
    """Tilt coordinates uniform over the disc of bends up to ``max_bend`` rad, (m, 2)."""
    r = max_bend * np.sqrt(rng.uniform(0, 1, m))
    a = rng.uniform(-np.pi, np.pi, m)
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def _earth(nuisances, rng):
    v = rng.normal(size=3)
    return nuisances.earth * v / np.linalg.norm(v)


def _quantise(mag, spec, nuisances):
    if not nuisances.quantise:
        return mag
    return np.round(mag / spec.mag_resolution) * spec.mag_resolution


class _Sampler:
    """Collects raw samples in the CSV's columns."""

    def __init__(self):
        self.rows = {k: [] for k in ("run", "waypoint", "joint", "phase", "sample", "t")}
        self.mag, self.acc = [], []

    def add(self, run, waypoint, joint, phase, t, mag, acc):
        k = len(t)
        self.rows["run"] += [run] * k
        self.rows["waypoint"] += [waypoint] * k
        self.rows["joint"] += [joint] * k
        self.rows["phase"] += [phase] * k
        self.rows["sample"] += list(range(1, k + 1))
        self.rows["t"] += list(t)
        self.mag.append(mag)
        self.acc.append(acc)

    def columns(self):
        r = self.rows
        return (r["run"], r["waypoint"], r["joint"], r["phase"], r["sample"],
                np.asarray(r["t"]), np.vstack(self.mag), np.vstack(self.acc))


def _phase_samples(spec, nuisances, rng, t0, n_samples, clean, ambient, drift0, accel):
    """``n_samples`` samples at the magnetometer's rate from t0 (clean field + ambient)."""
    dt = 1.0 / spec.mag_rate
    t = t0 + dt * np.arange(n_samples)
    drift = drift0 + np.cumsum(rng.normal(0.0, nuisances.drift * np.sqrt(dt),
                                          (n_samples, 3)), axis=0)
    mag = clean + ambient + drift + rng.normal(0.0, nuisances.noise, (n_samples, 3))
    acc = accel + rng.normal(0.0, nuisances.accel_noise, (n_samples, 3))
    return t, _quantise(mag, spec, nuisances), acc, drift[-1]


def simulate_rig(spec: SensingSpec, units: SimulatedUnits, joints, *, waypoints: int = 100,
                 runs: int = 1, samples: int = 10, max_bend: float = 30 * DEG,
                 nuisances: Nuisances = Nuisances(), rig_tilt=None, seed=0):
    """Rig wobbles: each joint's unit pair on a two-segment rig, lower segment upright.

    Parameters
    ----------
    spec : SensingSpec
    units : SimulatedUnits
    joints : sequence of int
        1-based joints (unit pairs) to put on the rig.
    waypoints, runs, samples : int
        Random waypoints per run, runs per joint, samples per phase.
    max_bend : float
        Largest bend of a waypoint, rad.
    rig_tilt : ndarray, shape (2,), optional
        The rig tilted on purpose (rotation vector x, y of the lower segment from upright),
        rad, on top of the units' drawn rig error.

    Returns
    -------
    columns : tuple
        The CSV's columns (see :func:`~modten_design.sensing.data.samples_csv`).
    truth : ndarray, shape (k, 5)
        run, waypoint, joint, θ, λ (rad) of every waypoint.
    """
    rng = np.random.default_rng(seed)
    out = _Sampler()
    truth = []
    settle_on, settle_off = spec.coil_settle, spec.ambient_settle
    for j in joints:
        if not 1 <= int(j) <= len(units.units):
            raise ParameterError(f"joint {j} is not one of the simulated units 1..."
                                 f"{len(units.units)}")
        cal = units.units[int(j) - 1]
        for run in range(1, runs + 1):
            earth = _earth(nuisances, rng)
            q = random_tilts(waypoints, max_bend, rng)
            rest = cal.rest_tilt + (0.0 if rig_tilt is None else np.asarray(rig_tilt, float))
            R_rest = rotation_matrices(tilt_vector(rest))
            t, drift = 0.0, np.zeros(3)
            for w in range(waypoints):
                R = rotation_matrices(tilt_vector(q[w]))
                _, read = sensor_pose(spec, cal, R)
                ambient = read @ (R_rest.T @ earth) + units.hard_iron[int(j) - 1]
                acc = joint_accel(spec, q[w], replace(cal, rest_tilt=rest))
                t += 0.5                                   # the tendons move, settle
                ts, mag, a, drift = _phase_samples(spec, nuisances, rng, t + settle_off,
                                                   samples, 0.0, ambient, drift, acc)
                out.add(run, w + 1, int(j), "off", ts, mag, a)
                t = ts[-1] + settle_on
                heat = 1.0 - nuisances.heating * (1.0 - np.exp(-t / nuisances.heating_tau))
                clean = joint_field(spec, q[w], cal, gain=heat)
                ts, mag, a, drift = _phase_samples(spec, nuisances, rng, t, samples, clean,
                                                   ambient, drift, acc)
                out.add(run, w + 1, int(j), "on", ts, mag, a)
                t = ts[-1]
                truth.append((run, w + 1, int(j), *_angles(q[w])))
    return out.columns(), np.array(truth, dtype=float)


def _angles(q):
    from .joint import angles_of
    th, la = angles_of(np.asarray(q)[None])
    return float(th[0]), float(la[0])


def simulate_robot(spec: SensingSpec, units: SimulatedUnits, kin, q, *, samples: int = 10,
                   nuisances: Nuisances = Nuisances(), seed=0, run: int = 1):
    """Robot readings, one coil at a time (the published schedule), for poses ``q``.

    Parameters
    ----------
    kin : Kinematics
        The robot's kinematics (:class:`~modten_design.sensing.chain.Kinematics`).
    q : ndarray, shape (m, n, 2)
        Tilt coordinates of every joint per pose (waypoint), rad.

    Returns
    -------
    columns : tuple
        The CSV's columns (``run`` = ``run``, waypoints 1..m, joints 1..n).
    """
    from .chain import coil_contributions
    rng = np.random.default_rng(seed)
    q = np.asarray(q, float)
    m, n = q.shape[:2]
    rot, _, _ = kin.frames(q)
    c = coil_contributions(kin, spec, units.units, q)
    fields = c[:, np.arange(n), np.arange(n)]                        # (m, n, 3): coil j alone
    earth = _earth(nuisances, rng)
    gravity = np.asarray(kin.robot.gravity, float)
    force = -gravity if np.linalg.norm(gravity) > 0 else np.array([0, 0, STANDARD_GRAVITY])
    out = _Sampler()
    t, drift = 0.0, np.zeros((n, 3))
    for w in range(m):
        t += 0.5
        for j in range(n):
            _, read = sensor_pose(spec, units.units[j], rot[w, j])   # base -> sensor
            ambient = read @ earth + units.hard_iron[j]
            # the accelerometer: the same axes without the magnetometer's soft iron
            acc = np.linalg.solve(units.units[j].soft_iron, read) @ force
            ts, mag, a, drift[j] = _phase_samples(spec, nuisances, rng, t + spec.ambient_settle,
                                                  samples, 0.0, ambient, drift[j], acc)
            out.add(run, w + 1, j + 1, "off", ts, mag, a)
            t = ts[-1] + spec.coil_settle
            heat = 1.0 - nuisances.heating * (1.0 - np.exp(-t / nuisances.heating_tau))
            ts, mag, a, drift[j] = _phase_samples(spec, nuisances, rng, t, samples,
                                                  heat * fields[w, j], ambient, drift[j], acc)
            out.add(run, w + 1, j + 1, "on", ts, mag, a)
            t = ts[-1] + spec.read_per_sensor
    return out.columns()


def statics_poses(robot, m: int, rng, *, max_tension: float = 1.0) -> np.ndarray:
    """Tilt coordinates (k ≤ m, n, 2) of equilibrium shapes for random tendon tensions.

    Each pose pulls one or two adjacent tendons with tensions uniform in (0, max_tension] N
    (the statics solver, :func:`modten_design.statics.solve_shapes`); unconverged cases and
    shapes bent past the robot's ``bend_limit`` are dropped.
    """
    from ..statics import solve_shapes
    names = [t.name for t in robot.tendons]
    if not names:
        raise ParameterError(f"robot {robot.name!r} has no tendons to pose it with")
    cases = []
    for _ in range(m):
        k = int(rng.integers(len(names)))
        case = {names[k]: float(rng.uniform(0.05, 1.0) * max_tension)}
        if len(names) > 1 and rng.uniform() < 0.5:
            case[names[(k + 1) % len(names)]] = float(rng.uniform(0.05, 1.0) * max_tension)
        cases.append({n: case.get(n, 0.0) for n in names})
    batch = solve_shapes(robot, cases, compiled=False)
    ok = np.asarray(batch.converged, bool) & np.all(np.asarray(batch.lam)
                                                     <= robot.bend_limit, axis=1)
    th, la = np.asarray(batch.theta)[ok], np.asarray(batch.lam)[ok]
    return np.stack([-la * np.sin(th), la * np.cos(th)], axis=-1)
