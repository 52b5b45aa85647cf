"""Reading and writing FEA moment–angle tables.

Two kinds of table are read:

* the project's own CSV (long format): optional ``# key: value`` metadata lines, then the
  columns ``neck_mm, angle_deg, moment_nmm``; one or several necks per file;
* tables exported from FE tools, one neck per file, with the units in the column names, as a
  suffix (``angle_rad``, ``moment_nm``) or in brackets (``Rotation [deg]``,
  ``Moment [N*mm]``, ``[N·m]``, ``[rad]``); comma, semicolon or tab separated.  The neck comes
  from a ``neck_mm`` column, a ``# neck_mm: 4.5`` line or the file name (``neck_4.5mm.csv``).

Everything returned is SI: diameters in m, angles in rad, moments in N·m.
"""
from __future__ import annotations

import csv
import io
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataError, ParameterError
from ..tomlfile import expect_shape
from ..units import DEG, MM, NMM
from .manifest import check_sweep_folder

__all__ = ["FeaCurve", "FeaSweep", "read_fea", "read_fea_table", "write_fea_table",
           "fea_table_text", "TABLE_SUFFIXES"]

TABLE_SUFFIXES = (".csv", ".tsv", ".txt")

# unit spellings → factor to SI
_ANGLE_UNITS = {"deg": DEG, "degree": DEG, "degrees": DEG, "°": DEG, "rad": 1.0,
                "radian": 1.0, "radians": 1.0}
_MOMENT_UNITS = {"nmm": NMM, "n*mm": NMM, "n·mm": NMM, "n.mm": NMM, "n-mm": NMM, "n mm": NMM,
                 "mm*n": NMM, "mm·n": NMM, "nm": 1.0, "n*m": 1.0, "n·m": 1.0, "n.m": 1.0,
                 "n-m": 1.0, "n m": 1.0, "m*n": 1.0, "m·n": 1.0, "knmm": 1.0,
                 "mnm": 1e-3, "mn*m": 1e-3, "mn·m": 1e-3}
_LENGTH_UNITS = {"mm": MM, "m": 1.0}
_ANGLE_WORDS = ("angle", "rotation", "theta", "bend", "rot")
_MOMENT_WORDS = ("moment", "torque", "reaction", "mom")
_NECK_WORDS = ("neck", "diameter")
_FILENAME_NECK = re.compile(r"neck[_\-\s]*([0-9]+(?:[.p][0-9]+)?)\s*mm", re.IGNORECASE)


@dataclass(frozen=True)
class FeaCurve:
    """One joint's moment–angle curve.

    Attributes
    ----------
    neck_diameter : float
        m.
    angle : ndarray, shape (n,)
        Imposed bend angles, rad, strictly increasing.
    moment : ndarray, shape (n,)
        Reaction moments, N·m.
    source : str
        File the curve came from.
    metadata : dict
        The ``# key: value`` lines of the file.
    """

    neck_diameter: float
    angle: np.ndarray
    moment: np.ndarray
    source: str = ""
    metadata: dict = field(default_factory=dict)

    @property
    def neck_mm(self) -> float:
        return self.neck_diameter / MM


@dataclass(frozen=True)
class FeaSweep:
    """Moment–angle curves of several necks, sorted by neck diameter."""

    curves: tuple

    @property
    def necks(self) -> np.ndarray:
        """Neck diameters, m."""
        return np.array([c.neck_diameter for c in self.curves])

    def __len__(self):
        return len(self.curves)

    def __iter__(self):
        return iter(self.curves)


# --------------------------------------------------------------------------- parsing helpers
def _split_units(name: str):
    """'Moment [N*mm]' → ('moment', 'n*mm'); 'angle_rad' → ('angle', 'rad')."""
    raw = name.strip()
    m = re.match(r"^(.*?)\s*[\[(]\s*([^\])]*)\s*[\])]\s*$", raw)
    if m:
        return m.group(1).strip().lower(), m.group(2).strip().lower()
    low = raw.lower()
    m = re.match(r"^(.*?)[_\s]+([a-z°·*.\-]+)$", low)
    if m:
        return m.group(1).strip(), m.group(2).strip()
    return low, ""


def _classify(name: str):
    """Return (kind, factor) for a column header; kind in angle/moment/neck/None."""
    base, unit = _split_units(name)
    compact = unit.replace(" ", "") if unit not in ("n mm", "n m") else unit
    words = base.replace("_", " ")
    kind = None
    if any(w in words for w in _NECK_WORDS):
        kind = "neck"
    elif any(w in words for w in _MOMENT_WORDS):
        kind = "moment"
    elif any(w in words for w in _ANGLE_WORDS):
        kind = "angle"
    if kind is None:
        return None, None, unit
    table = {"angle": _ANGLE_UNITS, "moment": _MOMENT_UNITS, "neck": _LENGTH_UNITS}[kind]
    for key in (unit, compact):
        if key in table:
            return kind, table[key], unit
    return kind, None, unit


def _parse_meta_value(text: str):
    text = text.strip()
    try:
        return json.loads(text)
    except (ValueError, TypeError, RecursionError):
        return text


#: The shape of the metadata values that are containers (docs/formats.md, "FEA tables"),
#: checked when the table is read: a number where a table or a list belongs is refused with
#: the file and the key.  A new metadata key that holds JSON adds its line here.
_META_SHAPES = {"geometry": "table", "material": "table", "mesh": "table", "solver": "table",
                "versions": "table", "centre_mm": "list", "newton_iterations": "list",
                "axial_force_n": "list", "shear_force_n": "list",
                "fixed_end_moment_nmm": "list", "conjugate_moment_nmm": "list",
                "pivot_x_mm": "list", "pivot_z_mm": "list", "tension_n": "list"}


def _number(text: str, path, line, column):
    try:
        value = float(text)
    except ValueError:
        raise DataError(f"not a number: {text!r}", path=path, line=line, column=column) from None
    if not math.isfinite(value):
        raise DataError(f"non-finite value {text!r}", path=path, line=line, column=column)
    return value


def read_fea_table(path) -> list[FeaCurve]:
    """Read one FEA table file; return its curves (one per neck in the file).

    Raises
    ------
    DataError
        Missing or empty file, non-numeric or non-finite cells, unknown units, no neck
        diameter, fewer than 2 points, duplicate or non-increasing angles, neck ≤ 0.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError("no such file", path=path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise DataError("not a UTF-8 text table", path=path) from None

    metadata: dict = {}
    rows: list[tuple[int, str]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            key, sep, value = stripped[1:].partition(":")
            if sep and key.strip():
                metadata[key.strip()] = _parse_meta_value(value)
            continue
        rows.append((lineno, line))
    if not rows:
        raise DataError("empty table: no header and no data", path=path)
    for key, shape in _META_SHAPES.items():
        if key in metadata:
            expect_shape(metadata[key], shape, f"# {key}", str(path), error=DataError)

    header_line, header = rows[0]
    delimiter = "\t" if "\t" in header else (";" if ";" in header and "," not in header
                                             else ",")
    parse = lambda s: next(csv.reader(io.StringIO(s), delimiter=delimiter))  # noqa: E731
    names = [h.strip() for h in parse(header)]
    columns: dict[str, tuple[int, float, str]] = {}
    for i, name in enumerate(names):
        kind, factor, unit = _classify(name)
        if kind is None:
            continue
        if factor is None:
            raise DataError(f"unknown unit {unit or '(none)'!r} for the {kind} column",
                            path=path, line=header_line, column=name)
        if kind in columns:
            raise DataError(f"two {kind} columns: {columns[kind][2]!r} and {name!r}",
                            path=path, line=header_line, column=name)
        columns[kind] = (i, factor, name)
    for kind in ("angle", "moment"):
        if kind not in columns:
            raise DataError(f"no {kind} column among {names} (expected e.g. 'angle_deg', "
                            "'moment_nmm', 'Rotation [deg]', 'Moment [N*mm]')",
                            path=path, line=header_line)
    if len(rows) < 2:
        raise DataError("empty table: a header but no data rows", path=path)

    neck_default = None
    if "neck" not in columns:
        if "neck_mm" in metadata:
            neck_default = _number(str(metadata["neck_mm"]), path, None, "# neck_mm") * MM
        else:
            m = _FILENAME_NECK.search(path.name)
            if m:
                neck_default = float(m.group(1).replace("p", ".")) * MM
        if neck_default is None:
            raise DataError("no neck diameter: give a 'neck_mm' column, a '# neck_mm: 4.5' "
                            "line or a file name like 'neck_4.5mm.csv'", path=path)

    data: dict[float, list[tuple[int, float, float]]] = {}
    for lineno, line in rows[1:]:
        cells = parse(line)
        if len(cells) < len(names):
            raise DataError(f"{len(cells)} cells, the header has {len(names)}",
                            path=path, line=lineno)
        get = lambda kind: _number(cells[columns[kind][0]].strip(), path, lineno,  # noqa: E731
                                   columns[kind][2]) * columns[kind][1]
        neck = get("neck") if "neck" in columns else neck_default
        data.setdefault(neck, []).append((lineno, get("angle"), get("moment")))

    curves = []
    for neck, points in sorted(data.items()):
        if neck > 1.0:
            raise DataError(f"neck diameter {neck / MM:g} mm is beyond any joint (<= 1000 mm)",
                            path=path, line=points[0][0])
        if not neck > 0:
            raise DataError(f"neck diameter must be > 0, got {neck / MM:g} mm", path=path,
                            line=points[0][0])
        if len(points) < 2:
            raise DataError(f"neck {neck / MM:g} mm has {len(points)} point; at least 2 "
                            "are needed to fit a stiffness", path=path, line=points[0][0])
        angles = np.array([p[1] for p in points])
        widest = float(np.max(np.abs(angles)))
        if widest > 2 * math.pi:          # no joint bends a turn: the unit is wrong
            raise DataError(f"bend angles up to {widest:.4g} rad ({math.degrees(widest):.0f} "
                            "deg), beyond one turn: is the column in the unit its name says?",
                            path=path, column=columns["angle"][2])
        for (l0, a0, _), (l1, a1, _) in zip(points, points[1:]):
            if a1 == a0:
                raise DataError(f"duplicate angle {a1 / DEG:g} deg (also on line {l0})",
                                path=path, line=l1)
            if a1 < a0:
                raise DataError(f"angles must increase: {a1 / DEG:g} deg after "
                                f"{a0 / DEG:g} deg", path=path, line=l1)
        curves.append(FeaCurve(neck_diameter=float(neck), angle=angles,
                               moment=np.array([p[2] for p in points]), source=str(path),
                               metadata=dict(metadata)))
    return curves


def read_fea(*paths) -> FeaSweep:
    """Read FEA tables from files and folders (every ``.csv``/``.tsv``/``.txt`` in a folder).

    A folder written by an FE sweep (it holds ``sweep.json`` or ``.sweep-in-progress``) is
    read only when the sweep is complete: no marker, and ``sweep.json`` lists exactly the
    folder's tables with their sizes and hashes (:mod:`modten_design.stiffness.manifest`);
    otherwise :class:`~modten_design.errors.DataError` says the folder is incomplete.  A folder
    of hand-made tables (neither file) is read as it is.

    Examples
    --------
    >>> from modten_design import bundled_path
    >>> sweep = read_fea(bundled_path("fea_data"))
    >>> len(sweep) >= 2
    True
    """
    if len(paths) == 1 and isinstance(paths[0], (list, tuple)):
        paths = tuple(paths[0])
    if not paths:
        raise ParameterError("read_fea needs at least one file or folder")
    files: list[Path] = []
    for p in paths:
        p = Path(str(p))
        if p.is_dir():
            found = sorted(f for f in p.iterdir()
                           if f.is_file() and f.suffix.lower() in TABLE_SUFFIXES)
            if not found:
                raise DataError(f"no FEA tables ({', '.join(TABLE_SUFFIXES)}) in the folder",
                                path=p)
            check_sweep_folder(p, found)   # an FE sweep's folder must be complete
            files.extend(found)
        elif p.is_file():
            files.append(p)
        else:
            raise DataError("no such file or folder", path=p)
    curves: dict[float, FeaCurve] = {}
    for f in files:
        for curve in read_fea_table(f):
            key = round(curve.neck_diameter / MM, 9)
            if key in curves:
                raise DataError(f"neck {key:g} mm appears twice (also in "
                                f"{curves[key].source})", path=f)
            curves[key] = curve
    return FeaSweep(curves=tuple(curves[k] for k in sorted(curves)))


def fea_table_text(neck_mm: float, angle_deg, moment_nmm, metadata: dict | None = None) -> str:
    """The text of one neck's table in the project's CSV format (see :func:`write_fea_table`)."""
    angle_deg = np.asarray(angle_deg, dtype=float).ravel()
    moment_nmm = np.asarray(moment_nmm, dtype=float).ravel()
    if angle_deg.shape != moment_nmm.shape:
        raise ParameterError(f"angle_deg and moment_nmm differ in length: {angle_deg.size} vs "
                             f"{moment_nmm.size}")
    if not (np.all(np.isfinite(angle_deg)) and np.all(np.isfinite(moment_nmm))):
        raise ParameterError("angle_deg and moment_nmm must be finite")
    if not (math.isfinite(neck_mm) and neck_mm > 0):
        raise ParameterError(f"neck_mm must be > 0, got {neck_mm}")
    lines = ["# modten_design FEA table (reaction moment against imposed bend angle)"]
    meta = {"neck_mm": float(neck_mm), **(metadata or {})}
    for key, value in meta.items():
        if "\n" in str(key) or ":" in str(key):
            raise ParameterError(f"metadata key {key!r} may not contain ':' or a newline")
        text = value if isinstance(value, str) else json.dumps(value)
        lines.append(f"# {key}: {text.replace(chr(10), ' ')}")
    lines.append("neck_mm,angle_deg,moment_nmm")
    for a, m in zip(angle_deg, moment_nmm):
        lines.append(f"{neck_mm:.6g},{a:.10g},{m:.10g}")
    return "\n".join(lines) + "\n"


def write_fea_table(path, neck_mm: float, angle_deg, moment_nmm, metadata: dict | None = None,
                    *, force: bool = False) -> Path:
    """Write one neck's curve in the project's CSV format, atomically.

    Parameters
    ----------
    path : path-like
        Output file; an existing file is kept unless ``force``.
    neck_mm : float
        Neck diameter, mm.
    angle_deg, moment_nmm : array_like, shape (n,)
        Bend angles (deg) and reaction moments (N·mm).
    metadata : dict, optional
        Written as ``# key: value`` lines (values JSON-encoded unless plain strings).

    Raises
    ------
    FileExistsError
        ``path`` exists and ``force`` is false.
    """
    from ..files import atomic_write

    return atomic_write(path, fea_table_text(neck_mm, angle_deg, moment_nmm, metadata),
                        force=force)
