"""The main job on the bundled data: FEA tables → stiffness law → predicted shape → a designed
joint set → printable STL joints, with plots and a short report.

``modten demo`` runs :func:`run_demo`.  It reads only what ships with the package
(``fea_data/`` and ``examples/``, see :mod:`modten_design.resources`) and writes into one
output folder.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from .errors import ParameterError
from .resources import bundled_path

__all__ = ["run_demo", "DemoReport", "DEMO_TENSION_N"]

#: The demo's tendon load: T1 (the +x tendon) at 0.8 N, force control.  With the bundled law
#: the softest (3.5 mm) joints of the example robot then bend about 24°, inside the 30° the
#: FEA covers (1 N takes them just past it; at 3 N they would bend far past it and the
#: segments would overlap: the statics has no self-contact).
DEMO_TENSION_N = {"T1": 0.8}
_LOAD = ", ".join(f"{k} = {v:g} N" for k, v in DEMO_TENSION_N.items())
_LOAD_FILE = "_".join(f"{k}_{v:g}N" for k, v in DEMO_TENSION_N.items())


@dataclass
class DemoReport:
    """What the demo made: ``files`` maps a label to the path written, ``summary`` the key
    numbers (edge units in the key names), ``steps`` the wall time of each step in s."""

    outdir: Path
    files: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)
    steps: dict = field(default_factory=dict)


def _png(ax_or_fig, path, force):
    from .plotting.save import save_figure
    return save_figure(ax_or_fig, path, force=force, dpi=130)


def run_demo(outdir="modten_demo", *, force: bool = False, progress=print) -> DemoReport:
    """Run the whole workflow on the bundled data and write its results into ``outdir``.

    Parameters
    ----------
    outdir : path
        Output folder; a non-empty existing folder is refused unless ``force``.
    force : bool
        Overwrite the demo's files in an existing folder.
    progress : callable
        Called with one line of text per step (``print`` by default; ``None`` for silence).

    Returns
    -------
    DemoReport
    """
    import matplotlib
    matplotlib.use("Agg")

    from .files import atomic_write
    from .plotting.shape import plot_shape
    from .plotting.stiffness import plot_stiffness_law
    from .robot import load_robot
    from .statics import solve_shape
    from .stiffness import compare_laws, fit_joint_stiffness
    from .units import MM, NMM_PER_DEG

    say = progress or (lambda *_: None)
    out = Path(outdir)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"outdir {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise FileExistsError(f"{out} is not empty")
    out.mkdir(parents=True, exist_ok=True)
    report = DemoReport(outdir=out)
    examples = bundled_path("examples")
    fea_dir = bundled_path("fea_data")

    # 1. FEA tables -> k per neck -> laws k(d)
    t0 = time.perf_counter()
    joints = fit_joint_stiffness(fea_dir)
    comparison = compare_laws(joints, source="bundled fea_data")
    law = comparison.best
    report.files["stiffness law (JSON)"] = law.save(out / "stiffness_law.json", force=force)
    ax = plot_stiffness_law(law, joints, others=comparison.laws)
    report.files["k(d) plot"] = _png(ax, out / "k_vs_d.png", force)
    report.summary["stiffness"] = {
        "necks": len(joints), "law": law.kind,
        "k_range_nmm_per_deg": [joints[0].k_nmm_per_deg, joints[-1].k_nmm_per_deg],
        "neck_range_mm": [joints[0].neck_mm, joints[-1].neck_mm],
        "loo_rmse_nmm_per_deg": law.loo_rmse / NMM_PER_DEG}
    report.steps["stiffness"] = time.perf_counter() - t0
    say(f"[1/4] stiffness: {len(joints)} FEA curves, k = {joints[0].k_nmm_per_deg:.2f}–"
        f"{joints[-1].k_nmm_per_deg:.2f} N·mm/deg over {joints[0].neck_mm:g}–"
        f"{joints[-1].neck_mm:g} mm; best law: {law.kind}")

    # 2. predicted shape of the 10-module robot under a tendon load
    t0 = time.perf_counter()
    robot = load_robot(examples / "modten10.toml").with_(stiffness_law=law)
    shape = solve_shape(robot, tensions=DEMO_TENSION_N)
    report.files["shape (JSON)"] = atomic_write(
        out / f"shape_{_LOAD_FILE}.json", json.dumps(shape.to_dict(), indent=2) + "\n",
        force=force)
    ax = plot_shape(robot, shape, title=f"modten-10, {_LOAD}")
    report.files["shape plot"] = _png(ax, out / f"shape_{_LOAD_FILE}.png", force)
    report.summary["shape"] = {
        "tension_n": DEMO_TENSION_N, "converged": shape.converged, "stable": shape.stable,
        "tip_mm": (shape.tip / MM).round(2).tolist(),
        "max_bend_deg": float(max(shape.lam)) * 180 / 3.141592653589793}
    report.steps["shape"] = time.perf_counter() - t0
    limit_deg = float(robot.bend_limit) * 180 / 3.141592653589793
    if report.summary["shape"]["max_bend_deg"] > limit_deg:
        say(f"warning: a joint bends {report.summary['shape']['max_bend_deg']:.1f}°, past the "
            f"robot's bend limit of {limit_deg:.0f}°")
    say(f"[2/4] shape: modten-10 under {_LOAD}, tip at "
        f"({', '.join(f'{v:.1f}' for v in shape.tip / MM)}) mm, converged={shape.converged}, "
        f"stable={shape.stable}")

    # 3. design the necks for the reach-the-switch task
    t0 = time.perf_counter()
    designed, design_summary, design_files = _design_step(examples / "reach_switch.toml", out,
                                                          law, force)
    report.files.update(design_files)
    report.summary["design"] = design_summary
    report.steps["design"] = time.perf_counter() - t0
    say(f"[3/4] design: {design_summary['task']}, success={design_summary['success']}, "
        f"joint types {design_summary['types_mm']} mm, worst target error "
        f"{design_summary['max_error_mm']:.3f} mm")

    # 4. the joint set as STL
    t0 = time.perf_counter()
    from .cad import write_joint_set
    jset = write_joint_set(designed, out / "joint_set", fmt="stl", force=force)
    report.files["joint set (STL)"] = out / "joint_set"
    report.summary["joint_set"] = jset.to_dict()
    report.steps["joint_set"] = time.perf_counter() - t0
    say(f"[4/4] joint set: {len(jset.parts)} STL file(s) for {jset.total} joints, all "
        f"printable: {jset.ok}")

    report.files["report"] = atomic_write(out / "report.md", _report_text(report), force=force)
    return report


def _design_step(task_path, out, law, force):
    """Design the reach-switch task with the law of step 1; returns (robot, summary, files)."""
    from .plotting.design import plot_design_case
    from .robot import save_robot
    from .design import design_task, load_task

    task = load_task(task_path)
    task = replace(task, robot=task.robot.with_(stiffness_law=law))
    design = design_task(task)
    files = {"designed robot (TOML)": save_robot(
        design.robot.with_(name=f"{task.robot.name}-{task.name}"),
        out / f"{task.name}_robot.toml", force=force)}
    for i, case in enumerate(task.cases):
        if design.cases[i].shape is None:
            continue
        ax = plot_design_case(design, i, case=case)
        files[f"design plot, case {case.name}"] = _png(ax, out / f"{task.name}_{case.name}.png",
                                                       force)
    summary = {"task": task.name, "success": bool(design.success), "reason": design.reason,
               "necks_mm": [round(float(x), 2) for x in design.necks_mm],
               "types_mm": [round(t * 1e3, 2) for t in design.types],
               "max_error_mm": float(design.max_error) * 1e3,
               "cases": [c.name for c in design.cases]}
    return design.robot, summary, files


def _table(header, rows) -> list:
    """A Markdown table: a header row and rows of already formatted cells."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return out


def _report_text(report: DemoReport) -> str:
    s = report.summary
    st, sh, de = s["stiffness"], s["shape"], s["design"]
    tensions = ", ".join(f"{k} = {v:g} N" for k, v in sh["tension_n"].items())
    tip = ", ".join(f"{v:.1f}" for v in sh["tip_mm"])
    lines = ["# modten demo report", "",
             "Made by `modten demo` from the data bundled with modten_design.", "",
             "## Stiffness law", ""]
    lines += _table(["quantity", "value"], [
        ("FEA curves", st["necks"]),
        ("necks", f"{st['neck_range_mm'][0]:g}–{st['neck_range_mm'][1]:g} mm"),
        ("k over that range", f"{st['k_range_nmm_per_deg'][0]:.3f}–"
                              f"{st['k_range_nmm_per_deg'][1]:.3f} N·mm/deg"),
        ("best law (leave-one-out error)", st["law"]),
        ("its LOO RMSE", f"{st['loo_rmse_nmm_per_deg']:.4f} N·mm/deg")])
    lines += ["", "## Predicted shape (modten-10)", ""]
    lines += _table(["quantity", "value"], [
        ("tendon load", tensions),
        ("converged / stable", f"{sh['converged']} / {sh['stable']}"),
        ("tip (x, y, z)", f"({tip}) mm"),
        ("largest bend", f"{sh['max_bend_deg']:.1f}°")])
    lines += ["", f"## Designed joint set ({de['task']})", ""]
    lines += _table(["quantity", "value"], [
        ("success", de["success"] if de["success"] else f"False: {de['reason']}"),
        ("joint types", ", ".join(f"{t:g}" for t in de["types_mm"]) + " mm"),
        ("worst target error", f"{de['max_error_mm']:.3f} mm"),
        ("load cases", ", ".join(de["cases"]))])
    lines += ["", "Necks, base to tip:", ""]
    lines += _table(["module"] + [str(i + 1) for i in range(len(de["necks_mm"]))],
                    [["neck [mm]"] + [f"{d:g}" for d in de["necks_mm"]]])
    lines += ["", "## Files", ""]
    lines += _table(["what", "file"], [
        (label, f"`{Path(path).relative_to(report.outdir)}`")
        for label, path in report.files.items() if label != "report"])
    lines += ["", "## Time per step", ""]
    lines += _table(["step", "time [s]"], [(k, f"{v:.2f}") for k, v in report.steps.items()])
    return "\n".join(lines) + "\n"
