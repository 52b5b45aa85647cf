"""Magnetic proprioception: each joint's angles from its coil and magnetometer, the whole
robot's shape from all of them (``modten sense``; ``docs/sensing.md``).

Modules, one concept each: ``hardware`` (the ``[sensing]`` table), ``field`` (the coil's
closed-form field; magpylib as the reference), ``joint`` (what one joint's sensor reads),
``data`` (the CSV of samples), ``labels`` (joint angles from gravity), ``calibrate``
(per-unit calibration from a rig wobble), ``physics_estimator`` and ``learned`` (the two
estimators), ``model`` (the fitted model file), ``chain`` (the whole robot), ``schedules``
(which coils are on when), ``simulate`` (data with nuisances).  Everything is SI inside;
µT, mm and degrees only in files.  magpylib (the ``sensing`` extra) is needed only for
:func:`magpylib_field`.
"""
from .hardware import (  # noqa: F401
    CoilSpec, SensingSpec, SENSING_KEYS, sensing_from_dict, load_sensing, DEFAULT_SENSOR_AXES)
from .field import cel, solenoid_field, coil_field, coil_field_at, magpylib_field  # noqa: F401
from .joint import (  # noqa: F401
    UnitCalibration, joint_field, joint_accel, angles_of, coordinates_of, rotations)
from .data import (  # noqa: F401
    COLUMNS, EST_COLUMNS, Readings, read_samples, samples_csv, write_samples, estimates_csv)
from .labels import gravity_labels, LABEL_METHODS  # noqa: F401
from .calibrate import UnitFit, fit_unit  # noqa: F401
from .physics_estimator import JointEstimates, PhysicsEstimator  # noqa: F401
from .simulate import (  # noqa: F401
    Nuisances, SimulatedUnits, draw_units, simulate_rig, simulate_robot, random_tilts)
from .chain import (  # noqa: F401
    Kinematics, RobotShape, chain_shape, robot_fields, coil_contributions)
from .learned import LearnedEstimator  # noqa: F401
from .model import SensingModel, fit_model, load_model  # noqa: F401
from .schedules import (  # noqa: F401
    SCHEDULES, Schedule, schedule, schedule_period, estimate_schedule, simulate_schedule)

__all__ = [
    "CoilSpec", "SensingSpec", "SENSING_KEYS", "sensing_from_dict", "load_sensing",
    "DEFAULT_SENSOR_AXES", "cel", "solenoid_field", "coil_field", "coil_field_at",
    "magpylib_field", "UnitCalibration", "joint_field", "joint_accel", "angles_of",
    "coordinates_of", "rotations", "COLUMNS", "EST_COLUMNS", "Readings", "read_samples",
    "samples_csv", "write_samples", "estimates_csv", "gravity_labels", "LABEL_METHODS",
    "UnitFit", "fit_unit", "JointEstimates", "PhysicsEstimator", "Nuisances",
    "SimulatedUnits", "draw_units", "simulate_rig", "simulate_robot", "random_tilts",
    "Kinematics", "RobotShape", "chain_shape", "robot_fields", "coil_contributions",
    "LearnedEstimator", "SensingModel", "fit_model", "load_model", "SCHEDULES", "Schedule",
    "schedule", "schedule_period", "estimate_schedule", "simulate_schedule",
]
