"""Regenerate the README's pictures from the bundled data.

    python docs/make_pictures.py            # k(d), a predicted shape, the two design tasks
    python cad/render_pictures.py           # the joint and the assembly preview

Writes into docs/img/ (overwriting: these files are generated).
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from modten_design.plotting.design import plot_design_case  # noqa: E402
from modten_design.plotting.save import save_figure  # noqa: E402
from modten_design.plotting.shape import plot_shape  # noqa: E402
from modten_design.plotting.stiffness import plot_stiffness_law  # noqa: E402
from modten_design.robot import load_robot  # noqa: E402
from modten_design.statics import solve_shape  # noqa: E402
from modten_design.stiffness import compare_laws, fit_joint_stiffness  # noqa: E402
from modten_design.design import design_task, load_task  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
IMG = ROOT / "docs" / "img"


def save(ax, name):
    save_figure(ax, IMG / name, force=True, dpi=110)
    print("wrote", IMG / name)


def main():
    IMG.mkdir(parents=True, exist_ok=True)
    joints = fit_joint_stiffness(ROOT / "fea_data")
    cmp = compare_laws(joints)
    ax = plot_stiffness_law(cmp.best, joints, others=cmp.laws)
    moment = fit_joint_stiffness(ROOT / "fea_data" / "moment_bc")
    ax.plot([j.neck_mm for j in moment], [j.k_nmm_per_deg for j in moment], "x", color="C1",
            label="FEA, pure-moment BC (fea_data/moment_bc)")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("reference joint: k(d), pivot BC (bundled) and pure-moment BC")
    save(ax, "k_vs_d.png")

    robot = load_robot(ROOT / "examples" / "modten10.toml")
    fig = plt.figure(figsize=(11, 5))
    ax1 = fig.add_subplot(1, 2, 1)
    shape = solve_shape(robot, tensions={"T1": 1.0})
    plot_shape(robot, shape, ax=ax1, view="xz", title="T1 = 1 N (x–z plane)")
    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    shape3 = solve_shape(robot, tensions={"T1": 0.8, "T2": 0.5})
    plot_shape(robot, shape3, ax=ax2, view="3d", title="T1 = 0.8 N, T2 = 0.5 N (3D)")
    save(ax1, "shape.png")

    for name in ("reach_switch", "grasp_sphere"):
        task = load_task(ROOT / "examples" / f"{name}.toml")
        design = design_task(task)
        index = max(range(len(task.cases)), key=lambda i: len(task.cases[i].targets))
        save(plot_design_case(design, index, case=task.cases[index]), f"design_{name}.png")


if __name__ == "__main__":
    main()
