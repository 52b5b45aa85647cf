"""Build the teaching notebooks from the plain Python/markdown source in this file.

The notebooks are generated, not edited by hand, so that a review reads one Python file and a
change regenerates them all the same way::

    python notebooks/make_notebooks.py            # (re)write every notebook
    python notebooks/make_notebooks.py 01 05      # only those whose name starts so
    python notebooks/make_notebooks.py --check    # exit 1 if a committed notebook differs

They are written WITHOUT outputs and execution counts (tests/test_notebooks.py checks this and
runs each one with nbclient; the kernel runs with the working directory ``notebooks/``).  Cell
ids are deterministic so that regenerating an unchanged notebook gives the same bytes.

Each notebook's cells are a list of ``md(...)`` and ``code(...)`` below: edit them here.
"""
from __future__ import annotations

import sys
import textwrap
from pathlib import Path

HERE = Path(__file__).resolve().parent


def md(text: str) -> tuple:
    return ("markdown", textwrap.dedent(text).strip("\n"))


def code(text: str) -> tuple:
    return ("code", textwrap.dedent(text).strip("\n"))


# The same first code cell in every notebook: paths relative to notebooks/ (the kernel's
# working directory), with the installed package's copies as a fallback, and a timer.
SETUP = code("""
    import time
    _t0 = time.perf_counter()

    from importlib.resources import files
    from pathlib import Path

    import matplotlib.pyplot as plt
    import numpy as np

    # The repository's data folders, seen from notebooks/ (the installed package carries copies)
    FEA_DATA = Path("../fea_data")
    if not FEA_DATA.is_dir():
        FEA_DATA = Path(str(files("modten_design.fea_data")))
    EXAMPLES = Path("../examples")
    if not EXAMPLES.is_dir():
        EXAMPLES = Path(str(files("modten_design.examples")))
    print("FEA tables:", FEA_DATA.resolve())
    print("examples:  ", EXAMPLES.resolve())
""")

FOOTER = code("""
    print(f"notebook ran in {time.perf_counter() - _t0:.1f} s")
""")


# =============================================================================================
# 01 from FEA curves to a stiffness law
# =============================================================================================
NB01 = [
    md("""
    # 01 · From FEA curves to a stiffness law

    **Goal.** Turn the bundled finite-element (FE) moment–angle curves of the hourglass joint
    into a law k(d) for the joint's bending stiffness against its neck diameter, check how
    good that law is, and invert it to choose a neck for a wanted stiffness.

    **Assumptions.**
    - The FE tables in `fea_data/` follow the paper's protocol: one end face fixed, the other
      rotated rigidly to 30° in 3° steps, geometrically nonlinear statics, reaction moment M
      recorded at each step (`fea_data/sweep.json` and each file's header say how they were
      made, mesh quality and boundary condition included).
    - Like the paper, each joint is summarised by one number, the slope k of a line through the
      origin M = kθ fitted over 0–30°. The curve is not exactly straight; we measure by how much.
    - The joint material is TPU 95A (E = 26 MPa, ν = 0.47, `modten_design.joint.TPU_95A`).
    - A law is trusted only inside the range of necks it was fitted to (3–7 mm).

    **Units.** Inside the package everything is SI: neck diameters in m, angles in rad,
    moments in N·m, stiffness in N·m/rad. Tables and plots use mm, deg, N·mm and N·mm/deg,
    and every such variable carries its unit in its name (`neck_mm`, `k_nmm_per_deg`).
    1 N·mm/deg = 0.0573 N·m/rad.
    """),
    SETUP,
    md("""
    ## 1. Read the FE tables

    `read_fea` reads a folder of tables (our CSV, or exports of FE tools with the units in
    the column names) and returns SI curves, one per neck, sorted by neck diameter.
    """),
    code("""
    import json

    from modten_design.stiffness import read_fea
    from modten_design.units import DEG, MM, NMM, NMM_PER_DEG

    sweep = read_fea(FEA_DATA)
    print(f"{len(sweep)} necks:", np.round(sweep.necks / MM, 2).tolist(), "mm")
    meta = sweep.curves[0].metadata
    for key in ("source", "quality", "bc", "protocol"):
        if key in meta:
            print(f"{key:>9}: {meta[key]}")
    summary = FEA_DATA / "sweep.json"
    if summary.is_file():
        info = json.loads(summary.read_text())
        print("made by:  ", info.get("command", "?"))
    """),
    code("""
    fig, ax = plt.subplots(figsize=(6, 4))
    for curve in sweep:
        ax.plot(curve.angle / DEG, curve.moment / NMM, "o-", ms=3,
                label=f"{curve.neck_mm:g} mm")
    ax.set_xlabel("bend angle θ [deg]")
    ax.set_ylabel("reaction moment M [N·mm]")
    ax.set_title("FE moment–angle curves, one per neck")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2, title="neck")
    plt.show()
    """),
    md("""
    ## 2. One number per joint: M = kθ

    `fit_joint_stiffness` fits a line through the origin to each curve (the paper's method) and
    also fits M = k₁θ + k₃θ³, whose cubic term measures the nonlinearity:
    `nonlinearity = k₃ θ_max² / k₁` is the relative size of the cubic term at 30°.
    """),
    code("""
    from modten_design.stiffness import fit_joint_stiffness

    joints = fit_joint_stiffness(sweep)
    print(f"{'neck mm':>8} {'k N·mm/deg':>11} {'±1.96 se':>9} {'R²':>7} {'k1 N·mm/deg':>12}"
          f" {'cubic at 30°':>13}")
    for j in joints:
        print(f"{j.neck_mm:8.2f} {j.k_nmm_per_deg:11.4f} {1.96 * j.stderr / NMM_PER_DEG:9.4f}"
              f" {j.r2:7.4f} {j.k1 / NMM_PER_DEG:12.4f} {j.nonlinearity:13.1%}")
    """),
    md("""
    ## 3. How nonlinear is a joint?

    If M = kθ held exactly, the secant stiffness M/θ would be flat. Plotting M/θ divided by the
    fitted k shows how the joint stiffens with the bend, and the residual M − kθ shows what the
    single number throws away. A linear law is then an average over 0–30°: it is too stiff
    for small bends and too soft near 30°.
    """),
    code("""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for curve, j in zip(sweep, joints):
        th, m = curve.angle, curve.moment
        keep = th > 0
        a1.plot(th[keep] / DEG, m[keep] / th[keep] / j.stiffness, "o-", ms=3,
                label=f"{j.neck_mm:g} mm")
        a2.plot(th / DEG, (m - j.stiffness * th) / NMM, "o-", ms=3)
    a1.axhline(1.0, color="k", lw=0.8)
    a1.set_xlabel("bend angle θ [deg]")
    a1.set_ylabel("secant stiffness (M/θ) / k")
    a1.set_title("stiffening with the bend")
    a1.legend(fontsize=7, ncol=2, title="neck")
    a2.axhline(0.0, color="k", lw=0.8)
    a2.set_xlabel("bend angle θ [deg]")
    a2.set_ylabel("residual M − kθ [N·mm]")
    a2.set_title("what the linear fit leaves out")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    plt.show()
    worst = max(joints, key=lambda j: j.nonlinearity)
    print(f"largest cubic term: {worst.nonlinearity:.0%} of the linear one at 30° "
          f"(neck {worst.neck_mm:g} mm)")
    """),
    md("""
    ## 4. A law k(d): quadratic, power or series?

    Three candidate laws (coefficients act on d in mm and give N·mm/deg):

    | kind | formula | why |
    |---|---|---|
    | quadratic | k = c₀ + c₁d + c₂d² | the paper's fit; an interpolant only |
    | power | k = c dⁿ | a notch hinge scales as d^3.5, a prismatic neck as d⁴ |
    | series | 1/k = 1/(c dⁿ) + 1/k_s | the hinge in series with a fixed compliance |

    `compare_laws` fits all three and ranks them by leave-one-out (LOO) error: each neck is
    predicted by a law fitted to the others, which penalises a law that merely bends through
    the points. Among monotone laws the one with the smallest LOO error wins.
    """),
    code("""
    from modten_design.plotting.stiffness import plot_stiffness_law
    from modten_design.stiffness import compare_laws

    comparison = compare_laws(joints)
    print(comparison.table())
    law = comparison.best
    print(f"\\nbest: {law.kind}, coefficients {np.round(law.coefficients, 5).tolist()}, "
          f"range {law.range_mm[0]:g}–{law.range_mm[1]:g} mm")

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.5))
    plot_stiffness_law(law, joints, others=comparison.laws, ax=a1)
    a1.set_title("k(d): FE points, laws, published figures")
    d = np.array([j.neck_diameter for j in joints])
    k = np.array([j.stiffness for j in joints])
    for other in comparison.laws:
        dd = np.linspace(*other.range, 100)
        a2.plot(dd / MM, other.stiffness(dd) / NMM_PER_DEG, lw=1, label=other.kind)
    a2.plot(d / MM, k / NMM_PER_DEG, "ko", ms=4, label="FE, M = kθ")
    a2.set_xscale("log")
    a2.set_yscale("log")
    for axis in (a2.xaxis, a2.yaxis):
        axis.set_major_formatter(plt.ScalarFormatter())
        axis.set_minor_formatter(plt.NullFormatter())
    a2.set_xticks([3, 4, 5, 6, 7])      # no decade lies within 3-7 mm: name the necks
    a2.set_xlabel("neck diameter d [mm] (log)")
    a2.set_ylabel("k [N·mm/deg] (log)")
    a2.set_title("log–log: the slope is the exponent n")
    a2.grid(alpha=0.3, which="both")
    a2.legend(fontsize=8)
    plt.show()
    slope = np.polyfit(np.log(d), np.log(k), 1)[0]
    print(f"apparent exponent of the FE data (log–log slope): n ≈ {slope:.2f}")
    """),
    md("""
    ### Outside the data the laws part ways

    Inside 3–7 mm the three laws agree to a few hundredths of a N·mm/deg. Outside, a quadratic
    can turn round (a thinner neck that is *stiffer*), while the physical laws stay monotone.
    `law.stiffness(d)` refuses to extrapolate unless asked (`extrapolate=True`), and the
    design code keeps necks inside `law.range`.
    """),
    code("""
    from modten_design.errors import ParameterError

    wide = np.linspace(1.0, 10.0, 200) * MM
    fig, ax = plt.subplots(figsize=(6, 4))
    for other in comparison.laws:
        ax.plot(wide / MM, other.stiffness(wide, extrapolate=True) / NMM_PER_DEG,
                label=other.kind)
    ax.axvspan(*law.range_mm, color="0.9", label="fitted range")
    ax.plot(d / MM, k / NMM_PER_DEG, "ko", ms=4)
    ax.set_xlabel("neck diameter d [mm]")
    ax.set_ylabel("k [N·mm/deg]")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    plt.show()
    try:
        law.stiffness(9 * MM)
    except ParameterError as exc:
        print("ParameterError:", exc)
    """),
    md("""
    ## 5. A physics check: beam theory

    An independent estimate needs no FE at all. Euler–Bernoulli beam theory integrates the
    compliance of the hourglass, C = ∫ dz / (E I(z)), and the closed-form notch-hinge formula
    k ≈ E d^3.5 / (20 √R) uses only the throat's curvature radius R (docs/references.md). The FE data
    should be of the same order; how far it departs measures what beam theory leaves out
    (shear in a short, thick joint, the 30° large-deflection stiffening seen above, and the
    boundary condition of the FE model). Compare beam theory both with the fitted k (an
    average over 0–30°) and with k₁, the small-angle slope of the cubic fit: beam theory is a
    small-deflection theory, so k₁ is the fair comparison.
    """),
    code("""
    from modten_design.joint import reference_joint
    from modten_design.joint import TPU_95A

    E = TPU_95A.youngs_modulus
    print(f"{'neck mm':>8} {'FE k':>7} {'FE k1':>7} {'beam':>7} {'notch':>7} {'k/beam':>7}"
          f" {'k1/beam':>8}   [N·mm/deg]")
    for j in joints:
        geom = reference_joint(j.neck_mm)
        kb, kn = geom.beam_stiffness(E), geom.notch_stiffness(E)
        print(f"{j.neck_mm:8.2f} {j.k_nmm_per_deg:7.3f} {j.k1 / NMM_PER_DEG:7.3f} "
              f"{kb / NMM_PER_DEG:7.3f} {kn / NMM_PER_DEG:7.3f} {j.stiffness / kb:7.2f} "
              f"{j.k1 / kb:8.2f}")
    """),
    md("""
    ### Where the stiffening comes from: the boundary condition

    The open FE model of the package (`modten_design.fea`) can rerun one joint in a few
    seconds on a coarse mesh. The bundled tables use the `"pivot"` condition: the upper face
    turns rigidly about the joint's centre, its position prescribed, as the pivot model of the
    statics assumes. Under a pure moment (`"moment"`: the face turns and is free to move) the
    same joint has no axial force on it. Comparing the two shows how much of the 30°
    stiffening is the joint's material and shape, and how much is the constraint.
    """),
    code("""
    from modten_design.fea import hex_mesh as fe_mesh
    from modten_design.fea import solve_bending

    geom = reference_joint(5.0)
    mesh = fe_mesh(geom, "coarse")        # coarse: seconds, not minutes
    t = time.perf_counter()
    fig, ax = plt.subplots(figsize=(6, 4))
    for bc in ("pivot", "moment"):
        curve = solve_bending(geom, bc=bc, mesh=mesh)
        sec = curve.secant_stiffness() / NMM_PER_DEG
        ax.plot(curve.angle[1:] / DEG, sec, "o-", ms=3, label=f"bc = {bc!r}")
        print(f"{bc:>7}: fitted k {curve.fitted_stiffness() / NMM_PER_DEG:.3f} N·mm/deg, secant "
              f"{sec[0]:.3f} at 3° -> {sec[-1]:.3f} at 30°, axial force at 30° "
              f"{curve.axial_force[-1]:+.2f} N")
    print(f"beam theory (small angles, pure moment): "
          f"{geom.beam_stiffness(E) / NMM_PER_DEG:.3f} N·mm/deg; two FE solves took "
          f"{time.perf_counter() - t:.1f} s")
    ax.set_xlabel("bend angle θ [deg]")
    ax.set_ylabel("secant stiffness M/θ [N·mm/deg]")
    ax.set_title("neck 5 mm, coarse mesh")
    ax.grid(alpha=0.3)
    ax.legend()
    plt.show()
    """),
    md("""
    ### Which boundary condition is the joint in the robot? The published 2 → 8 N·mm/deg

    The paper reports k rising from roughly 2 to 8 N·mm/deg over 3–7 mm (k7/k3 ≈ 4); the
    bundled tables give 0.33 → 5.0 (k7/k3 ≈ 15). The paper's protocol, "one end fixed, the
    other face rotated rigidly", is in an FE package usually a remote displacement on the face
    whose remote point defaults to the face's own centroid, translations held, with the
    moment read by a reaction probe at the fixed end. `bc="face"` is that set-up: the joint is
    forced into S-bending, where its shear and axial stiffness (∝ d², not d^3.5) carry much of
    the load. `bc="tendon"` is the joint as the robot loads it: the upper segment free, pulled
    by the tendons that cross the joint (compression ≈ T, moment ≈ T·r, the span's lateral
    force); its k is the tendons' moment about the joint centre in the pivot model over θ,
    the number the statics needs. All sets are shipped at `fine` (`fea_data/*/sweep.json`).
    """),
    code("""
    from modten_design.stiffness import PUBLISHED_RANGE, FeaCurve

    def k_of(folder, fixed_end=False):
        curves = list(read_fea(folder).curves)
        if fixed_end:   # the reaction probe at the fixed end, as a magnitude
            curves = [FeaCurve(c.neck_diameter, c.angle,
                               np.abs(np.array(c.metadata["fixed_end_moment_nmm"])) * NMM)
                      for c in curves]
        return {round(j.neck_mm, 2): j.k_nmm_per_deg for j in fit_joint_stiffness(curves)}

    def label(folder):
        info = json.loads((folder / "sweep.json").read_text())
        bc = info["bc"]
        return {"tendon": f"robot, preload {info.get('preload_n', 0):g} N",
                "face": "face, dW/dθ"}.get(bc, bc)

    sets = {f"{label(FEA_DATA)} (bundled default)": k_of(FEA_DATA)}
    for sub in ("pivot_bc", "moment_bc", "face_bc", "tendon_p0", "tendon_p2", "tendon_p5",
                "tendon_p10"):
        folder = FEA_DATA / sub
        if (folder / "sweep.json").is_file() and label(folder) not in sets:
            sets[label(folder)] = k_of(folder)
            if sub == "face_bc":
                sets["face, fixed-end probe"] = k_of(folder, fixed_end=True)
    (k3p, k7p) = PUBLISHED_RANGE["k_nmm_per_deg"]
    E_mpa = TPU_95A.youngs_modulus / 1e6
    print(f"{'set':>22} {'k 3 mm':>7} {'k 5 mm':>7} {'k 7 mm':>7} {'k7/k3':>6} {'E to match':>11}")
    for name, k in sets.items():
        e_match = E_mpa * np.sqrt(k3p / k[3.0] * k7p / k[7.0])
        print(f"{name:>22} {k[3.0]:7.3f} {k[5.0]:7.3f} {k[7.0]:7.3f} {k[7.0] / k[3.0]:6.2f} "
              f"{e_match:8.1f} MPa")
    print(f"{'published':>22} {k3p:7.3f} {'':>7} {k7p:7.3f} {k7p / k3p:6.2f}")

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for name, k in sets.items():
        d = np.array(sorted(k))
        ax.plot(d, [k[x] for x in d], "o-", ms=3, label=name)
    ax.plot(PUBLISHED_RANGE["neck_mm"], PUBLISHED_RANGE["k_nmm_per_deg"], "k*", ms=12,
            label="published (2 → 8)")
    ax.set_yscale("log")
    ax.set_xlabel("neck diameter d [mm]")
    ax.set_ylabel("k fitted over 0–30° [N·mm/deg] (log)")
    ax.set_title("one joint, seven ways to load it (TPU 95A, E = 26 MPa)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    plt.show()
    """),
    md("""
    Only the face BC gives the published *ratio* k7/k3 ≈ 4–5; its fixed-end probe with one
    modulus E ≈ 18 MPa (between the 85A and 95A data sheets) gives the published magnitudes
    too. The robot load case follows the pure-moment joint instead (k7/k3 ≈ 17), 6–11 % above
    it without preload. Its effective pivot sits exactly at the joint's centre height (the
    joint is symmetric about its mid-plane, so is its deformation) and a fraction of a mm
    sideways (the axial shortening under the tendon's compression). A preload stiffens what
    the pivot model needs, most at thin necks; a negative tension means the preload alone
    would buckle the joint:
    """),
    code("""
    for p in (0, 2, 5, 10):
        folder = FEA_DATA / f"tendon_p{p}"
        if not (folder / "sweep.json").is_file():
            continue
        rows = [(c.neck_mm, c.metadata["pivot_z_mm"][-1], c.metadata["pivot_x_mm"][-1],
                 c.metadata["tension_n"][-1]) for c in read_fea(folder)]
        print(f"preload {p:2d} N, at 30°: pivot height (mm) "
              + ", ".join(f"{d:g}: {z:.2f}" for d, z, _, _ in rows[::2])
              + " | bending tension (N) " + ", ".join(f"{t:.1f}" for *_, t in rows[::2]))
    print(f"joint centre: {reference_joint(5.0).length / 2 / MM:g} mm above the fixed face")
    """),
    md("""
    **Designing with the paper's numbers, on purpose.** `default_law("paper")` (in a robot
    file: `[stiffness] kind = "paper"`) is a law fitted to the face-BC fixed-end moments with
    E scaled to match the published 2 → 8. It reproduces the paper's characterisation, not
    the robot's physics: a design made with it and printed is far softer at the thin necks
    than designed (`python benchmarks/bench_fea.py --bc-study` gives the shape error on
    `examples/reach_switch.toml`; `fea_data/README.md` has the numbers).
    """),
    code("""
    from modten_design.stiffness import default_law

    paper = default_law("paper")
    print(paper.source)
    for neck_mm in (3.0, 5.0, 7.0):
        print(f"neck {neck_mm:g} mm: paper law {paper.stiffness(neck_mm * MM) / NMM_PER_DEG:6.2f}"
              f" N·mm/deg, bundled law {law.stiffness(neck_mm * MM) / NMM_PER_DEG:6.2f}")
    """),
    md("""
    ## 6. Invert the law: which neck for a wanted stiffness?

    Because the law is monotone over its range, `law.neck_for(k)` has one answer (found by
    bracketing root search). A stiffness the range cannot give is refused with a message that
    says the reachable range.
    """),
    code("""
    klo, khi = law.stiffness_range
    print(f"reachable: {klo / NMM_PER_DEG:.3f}–{khi / NMM_PER_DEG:.3f} N·mm/deg")
    for k_nmm_per_deg in (0.5, 1.0, 2.0, 4.0):
        k_want = k_nmm_per_deg * NMM_PER_DEG
        if not klo <= k_want <= khi:
            continue
        neck = law.neck_for(k_want)
        back = law.stiffness(neck)
        print(f"k = {k_nmm_per_deg:4.1f} N·mm/deg  ->  neck {neck / MM:.3f} mm "
              f"(round trip {back / NMM_PER_DEG:.6f})")
        assert abs(back - k_want) < 1e-9 * k_want
    try:
        law.neck_for(20 * NMM_PER_DEG)
    except ParameterError as exc:
        print("ParameterError:", exc)
    """),
    md("""
    ## 7. How sure are we? The confidence band

    `law.band(d, level)` propagates the covariance of the fitted coefficients (delta method,
    Student t). It only covers the *fit* uncertainty, given these FE points; the model error of
    the FE itself (mesh, boundary condition, material) is not in it, and neither is the
    printer. For the printer we ask what a ±0.1 mm neck error does to k: the slope dk/dd turns
    a neck tolerance into a stiffness tolerance.
    """),
    code("""
    necks_mm = np.array([3.0, 4.0, 5.0, 6.0, 7.0])
    necks = necks_mm * MM
    lo, hi = law.band(necks, 0.95)
    kk = law.stiffness(necks)
    dk = law.slope(necks) * 0.1 * MM
    print(f"{'neck mm':>8} {'k':>8} {'95% band ±':>11} {'k change per ±0.1 mm neck':>27}")
    for i, dm in enumerate(necks_mm):
        print(f"{dm:8.1f} {kk[i] / NMM_PER_DEG:8.3f} {(hi[i] - lo[i]) / 2 / NMM_PER_DEG:11.4f}"
              f" {dk[i] / NMM_PER_DEG:10.3f} N·mm/deg = {dk[i] / kk[i]:6.1%}")
    """),
    md("""
    ## 8. The published 2 → 8 N·mm/deg, and why ours differs

    The only stiffness figures the ModTen authors published (the project page,
    https://ansue1234.github.io/ModTenV1/, cited in `docs/references.md`): across necks of 3 to 7 mm "the fitted stiffness
    rises from roughly 2 to 8 N·mm/deg". That is a ratio k₇/k₃ ≈ 4, an apparent exponent
    n = ln 4 / ln(7/3) ≈ 1.6. A neck-dominated hinge scales as d^3.5 to d⁴ (k₇/k₃ ≈ 17–21,
    docs/references.md), and our FE data come close. The next cell puts numbers on the gap, for both
    boundary conditions (the second set, `fea_data/moment_bc/`, is the same sweep under a
    pure moment).
    """),
    code("""
    from modten_design.stiffness import PUBLISHED_RANGE

    (d3, d7), (k3_pub, k7_pub) = PUBLISHED_RANGE["neck_mm"], PUBLISHED_RANGE["k_nmm_per_deg"]
    k3, k7 = (law.stiffness(x * MM) / NMM_PER_DEG for x in (d3, d7))
    n_pub = np.log(k7_pub / k3_pub) / np.log(d7 / d3)
    n_ours = np.log(k7 / k3) / np.log(d7 / d3)
    print(f"{'':>12} {'k(3 mm)':>8} {'k(7 mm)':>8} {'k7/k3':>6} {'n':>5}   [N·mm/deg]")
    print(f"{'published':>12} {k3_pub:8.2f} {k7_pub:8.2f} {k7_pub / k3_pub:6.1f} {n_pub:5.2f}")
    print(f"{'FE, pivot':>12} {k3:8.2f} {k7:8.2f} {k7 / k3:6.1f} {n_ours:5.2f}   (fea_data/)")
    other_bc = FEA_DATA / "moment_bc"
    if other_bc.is_dir():
        law_m = compare_laws(fit_joint_stiffness(read_fea(other_bc))).best
        k3m, k7m = (law_m.stiffness(x * MM) / NMM_PER_DEG for x in (d3, d7))
        n_m = np.log(k7m / k3m) / np.log(d7 / d3)
        print(f"{'FE, moment':>12} {k3m:8.2f} {k7m:8.2f} {k7m / k3m:6.1f} {n_m:5.2f}"
              "   (fea_data/moment_bc/)")
    print(f"ratio ours (pivot) / published: {k3 / k3_pub:.2f} at 3 mm, {k7 / k7_pub:.2f} at 7 mm")
    print("source of the published figures:", PUBLISHED_RANGE["source"])
    """),
    md("""
    Why do they differ? `fea_data/README.md` (written with the FE sweep) works through it:

    - **It is not numerical.** At small angles the FE agrees with beam theory within a few
      per cent (section 5; within 1.5 % under a pure moment), and the mesh is converged far
      below that.
    - **The geometry is not published.** Ours is a plausible reconstruction. A shorter body or
      a sharper notch raises every k (k ∝ 1/√R), but not the ratio k₇/k₃.
    - **The material scales every k alike.** Matching 8 N·mm/deg at 7 mm needs a larger E,
      and then the 3 mm joint comes out far below 2.
    - **Boundary condition and strain stiffening** flatten the trend only slightly (the table
      above).
    - **What remains lies outside a bare hourglass with fixed ends:** a stiffness of order
      1–2 N·mm/deg *in parallel* with the joint that does not depend on d (something in the
      paper's FE model that bridges the joint, another fixture), or a geometry that changed
      with the neck. A compliance *in series* lowers the stiff end and cannot raise the 3 mm
      joint.

    The two-point arithmetic behind the material and the parallel-stiffness arguments takes
    one cell. Nothing here is tuned into the package: the default law is our FE's.
    """),
    code("""
    # (a) a stiffer material: k scales with E, so match the 7 mm joint and look at the 3 mm one
    scale = k7_pub / k7
    print(f"(a) E x {scale:.2f} = {scale * E / 1e6:.0f} MPa matches 8 N·mm/deg at 7 mm, "
          f"then k(3 mm) = {scale * k3:.2f} N·mm/deg (published ≈ 2)")
    # (b) a scale on E and a stiffness k_p in parallel, through both published points
    s_b = (k7_pub - k3_pub) / (k7 - k3)
    k_par = k3_pub - s_b * k3
    print(f"(b) E x {s_b:.2f} ({s_b * E / 1e6:.0f} MPa) plus {k_par:.2f} N·mm/deg in parallel "
          "passes through both published points")

    dd = np.linspace(*law.range, 100)
    kk_ours = law.stiffness(dd) / NMM_PER_DEG
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(dd / MM, kk_ours, label="our FE law (pivot)")
    ax.plot(dd / MM, scale * kk_ours, "--", label=f"(a) E × {scale:.2f}")
    ax.plot(dd / MM, s_b * kk_ours + k_par, "-.", label=f"(b) E × {s_b:.2f} + {k_par:.1f} parallel")
    ax.plot([d3, d7], [k3_pub, k7_pub], "s", color="C3", mfc="none", ms=8, mew=1.5,
            label="published (≈2, ≈8)")
    ax.set_xlabel("neck diameter d [mm]")
    ax.set_ylabel("k [N·mm/deg]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    plt.show()

    readme = FEA_DATA / "README.md"
    if readme.is_file():    # the FE helper's own words on the comparison
        text = readme.read_text()
        head = "### Comparison with the published"
        if head in text:
            print(text[text.index(head):])
    """),
    md("""
    ## 9. Save the law, load it back

    A law is a small JSON file (N·mm/deg and mm, named so) that robot files can point to
    (`[stiffness] law_file = ...`). We write it into a temporary folder, never into the
    repository.
    """),
    code("""
    import tempfile

    from modten_design.stiffness import StiffnessLaw

    with tempfile.TemporaryDirectory() as tmp:
        path = law.save(Path(tmp) / "law.json")
        again = StiffnessLaw.load(path)
        print(path.read_text()[:400], "...")
    assert again.kind == law.kind
    assert np.allclose(again.stiffness(necks), law.stiffness(necks), rtol=1e-12)
    """),
    md("""
    ## What to take away

    - One stiffness per joint is an average: under the pivot condition these joints stiffen
      noticeably by 30°, so a shape predicted with k is best near mid-range bends. Under a
      pure moment the curve is nearly straight: state the boundary condition with every
      stiffness.
    - Pick a law by how well it *predicts* (leave-one-out), not by how well it fits, and never
      use a quadratic outside its data.
    - The fit band is narrow; a ±0.1 mm print error on the neck is the larger uncertainty.
    - Our reconstructed joint does not reproduce the published 2 → 8 N·mm/deg trend, and no
      change of size or material can: the trend needs something the bare hourglass does not
      have. Anything designed with this law is a design for *our* joint.
    """),
    FOOTER,
]


# =============================================================================================
# 02 predicting shapes from tendon tension
# =============================================================================================
NB02 = [
    md("""
    # 02 · Predicting shapes from tendon tension

    **Goal.** Predict the static shape of a tendon-driven stack of hourglass joints from the
    tendon tensions: first one joint against a hand calculation, then planar curls of the
    10-module ModTen robot, a 3D shape, the effect of gravity, tendons under displacement
    control that go slack, and contact with an obstacle.

    **Assumptions** (the model of `modten_design.physics`, solved by `statics.solve_shape`).
    - Each soft joint is a ball joint at its centre with constant length and no twist (the
      paper's pivot model; motion capture put the next segment on a hemisphere to 0.5 mm).
    - Each joint is a linear rotational spring, M = kθ, with k from the stiffness law of
      notebook 01 (known up to 30°; the solver warns beyond).
    - Segments are rigid; tendons are frictionless and run straight between holes at their
      routing radius on the segment faces; a tendon can pull, never push.
    - Loads are static: tendon tension (or pull-in length), gravity, point forces; contacts
      are frictionless and without penetration. Segments do not collide with each other.

    **Units.** SI inside: m, rad, N, N·m/rad, m/s². Plots and printed tables use mm and deg.
    """),
    SETUP,
    code("""
    from modten_design.plotting.shape import plot_shape
    from modten_design.robot import JointSpec, Module, Robot, SegmentSpec, Tendon, load_robot
    from modten_design.statics import solve_shape
    from modten_design.units import DEG, MM, NMM_PER_DEG


    def plot_family(shapes, labels, ax, title=""):
        \"\"\"The backbones of several planar shapes in their x–z plane (mm).\"\"\"
        for s, label in zip(shapes, labels):
            p = s.points() / MM
            ax.plot(p[:, 0], p[:, 2], "o-", ms=3, label=label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("z [mm]")
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        return ax
    """),
    md("""
    ## 1. One joint, by hand and by the solver

    A tendon at radius r passes through holes at a distance a = h/2 from the pivot on both
    sides of a joint of length h. Bent by θ toward the tendon, its straight run between the
    holes has the moment arm m(θ) = r cos(θ/2) + a sin(θ/2) (docs/references.md,
    "Tendon mechanics"), so the equilibrium is **kθ = T m(θ)**, one equation we can solve with a
    scalar root finder. The solver must agree to round-off.
    """),
    code("""
    from scipy.optimize import brentq

    k, r, h = 0.2, 11 * MM, 24 * MM            # N·m/rad, m, m
    one = Robot("one joint",
                (Module(JointSpec(h, stiffness=k), SegmentSpec(35 * MM, 0.030, 16 * MM)),),
                (Tendon("T1", r, 0.0, end_module=0),), gravity=(0, 0, 0))
    print(f"{'T N':>5} {'solver θ deg':>13} {'by hand θ deg':>14} {'difference rad':>15}")
    for T in (0.5, 2.0, 5.0, 10.0):
        s = solve_shape(one, tensions={"T1": T})
        by_hand = brentq(lambda t: k * t - T * (r * np.cos(t / 2) + h / 2 * np.sin(t / 2)),
                         0.0, np.pi)
        print(f"{T:5.1f} {s.lam[0] / DEG:13.6f} {by_hand / DEG:14.6f} {s.lam[0] - by_hand:15.1e}")
        assert abs(s.lam[0] - by_hand) < 1e-9
    """),
    md("""
    ## 2. The 10-module robot: planar curls

    `examples/modten10.toml` is the paper's robot: 10 modules in three sections of decreasing
    stiffness (necks 7, 5 and 3.5 mm, from base to tip; which necks the paper used is not
    published, the file says what it assumes), four tendons at ±x, ±y, and no gravity (it lies
    on the floor, as in the paper's experiments). Pulling T1 curls it in the x–z plane; the
    solver sees the symmetry and solves with one angle per joint. Each solve starts from the
    previous shape (`q0=`), a warm start.
    """),
    code("""
    robot = load_robot(EXAMPLES / "modten10.toml")
    k = robot.stiffnesses()
    print(f"{robot.name}: {robot.n_modules} modules, tendons {robot.tendon_names}, "
          f"gravity {robot.gravity} m/s²")
    print("necks mm:      ", np.round(robot.necks / MM, 2).tolist())
    print("k N·mm/deg:    ", np.round(k / NMM_PER_DEG, 3).tolist())

    tensions = [0.25, 0.5, 1.0, 1.5]
    curls, prev = [], None
    t = time.perf_counter()
    for T in tensions:
        prev = solve_shape(robot, tensions={"T1": T}, q0=prev)
        curls.append(prev)
    print(f"{len(curls)} shapes in {time.perf_counter() - t:.2f} s; planar: "
          f"{[s.planar for s in curls]}; all converged: {all(s.converged for s in curls)}")

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 5))
    plot_family(curls, [f"T1 = {T} N" for T in tensions], a1, "curl under T1")
    for s, T in zip(curls, tensions):
        a2.plot(np.arange(1, robot.n_modules + 1), s.lam / DEG, "o-", label=f"T1 = {T} N")
    a2.axhline(30, color="k", ls=":", label="30°: end of the FE data")
    a2.set_xlabel("joint (1 = base)")
    a2.set_ylabel("bend λ [deg]")
    a2.set_title("where the robot bends")
    a2.grid(alpha=0.3)
    a2.legend(fontsize=8)
    plt.show()
    for w in curls[-1].warnings:
        print("warning:", w)
    """),
    md("""
    The bend concentrates in the soft tip section: the tendon's moment is nearly the same at
    every joint (T times the arm), so each joint bends by about T·m/k. That is the lever shape
    programming uses (notebook 03): the distribution of stiffness along the robot decides the
    shape one tendon makes. `plot_shape` draws one shape with its tendons and their tensions.
    """),
    code("""
    plot_shape(robot, curls[2], title="T1 = 1 N, tendons drawn through their holes")
    plt.show()
    """),
    md("""
    ## 3. A 3D shape

    Two tendons at right angles, both anchored at the tip, only bend the robot in a tilted
    plane (azimuth atan(T2/T1)). A real 3D shape needs tendons that end at different modules:
    we add a tendon `S1` at +x that ends on module 5, and pull it together with T2 (+y, to
    the tip). The lower half bends toward +x, the whole robot toward +y.
    """),
    code("""
    tilted = solve_shape(robot, tensions={"T1": 1.0, "T2": 0.5})
    print(f"T1 = 1 N, T2 = 0.5 N: joint azimuths {np.round(tilted.theta / DEG, 2).tolist()} deg "
          f"(atan(0.5) = {np.degrees(np.arctan(0.5)):.2f} deg)")

    robot3 = robot.with_(tendons=robot.tendons + (Tendon("S1", 11 * MM, 0.0, end_module=4),))
    spatial = solve_shape(robot3, tensions={"S1": 1.5, "T2": 0.5})
    print(f"S1 = 1.5 N, T2 = 0.5 N: planar {spatial.planar}; azimuth per joint "
          f"{np.round(spatial.theta / DEG, 1).tolist()} deg")
    print(f"tip at {np.round(spatial.tip / MM, 1).tolist()} mm")
    fig = plt.figure(figsize=(6, 6))
    plot_shape(robot3, spatial, ax=fig.add_subplot(projection="3d"),
               title="S1 (to module 5) and T2 (to the tip)")
    plt.show()
    """),
    md("""
    ## 4. Gravity

    The 30 g segments are heavy for these joints. Three ways to hold the robot:

    - **standing** (gravity −z in the base frame): the straight shape is an equilibrium, but
      the solver finds it **unstable** (the smallest eigenvalue of the stiffness matrix is
      negative): the stack buckles under its own weight;
    - **held horizontally** (gravity −x): it does not just sag, it folds over at the base
      joints, which carry the largest moment, and hangs down: these joints cannot hold the
      robot out (the paper's robot lies on the floor);
    - **hanging** (gravity +z): gravity straightens it, and the same T1 curls only the tip.
    """),
    code("""
    g = 9.81
    standing = solve_shape(robot, gravity=(0, 0, -g))
    print(f"standing: straight {np.allclose(standing.lam, 0, atol=1e-9)}, stable {standing.stable}, "
          f"min eigenvalue {standing.min_eigenvalue:.3f} N·m/rad")
    print("   ", standing.stability_note)
    sag = solve_shape(robot, gravity=(-g, 0, 0))
    hang_free = solve_shape(robot, gravity=(0, 0, g), tensions={"T1": 1.0})
    print(f"horizontal: tip {np.round(sag.tip / MM, 0).tolist()} mm, base joint bent "
          f"{sag.lam[0] / DEG:.1f}°, stable {sag.stable}")
    for w in sag.warnings:
        print("    warning:", w)
    print(f"hanging, T1 = 1 N: tip {np.round(hang_free.tip / MM, 0).tolist()} mm "
          f"(no gravity: {np.round(curls[2].tip / MM, 0).tolist()} mm)")

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 5))
    # held horizontally, "up" in the world is +x of the base frame: draw it so
    p = sag.points() / MM
    a1.plot(p[:, 2], p[:, 0], "o-", ms=3, label="gravity −x, no tension")
    a1.plot([0, robot.total_length() / MM], [0, 0], "k:", label="straight")
    a1.annotate("g", xy=(300, -250), xytext=(300, -120), ha="center",
                arrowprops=dict(arrowstyle="->"))
    a1.set_aspect("equal", adjustable="datalim")
    a1.set_xlabel("z, along the base axis (horizontal) [mm]")
    a1.set_ylabel("x, up [mm]")
    a1.set_title("held horizontally: the robot sags")
    a1.grid(alpha=0.3)
    a1.legend(fontsize=8)
    plot_family([curls[2], hang_free], ["T1 = 1 N, no gravity", "T1 = 1 N, hanging (gravity +z)"],
                a2, "hanging: gravity (along +z here) straightens it")
    plt.show()
    """),
    md("""
    ## 5. Displacement control and slack tendons

    Servos usually set a tendon's *length*, not its tension. With `pulls=` a tendon is pulled
    in by a length (from the straight, just-taut state) and the solver finds its tension, with
    the rule that a tendon cannot push: tension ≥ 0, slack ≥ 0, and one of them is zero.

    Pull T1 in by up to 20 mm and T2 (at +y, on the neutral axis of the x–z curl) by 1 mm.
    T2's straight runs across the joints shorten as the robot curls, so at some point T2's
    1 mm is used up: it goes slack, its tension is exactly zero, and the solver reports how
    much slack it has.
    """),
    code("""
    pulls_mm = np.linspace(1.0, 20.0, 12)
    rows, prev = [], None
    for p_mm in pulls_mm:
        prev = solve_shape(robot, pulls={"T1": p_mm * MM, "T2": 1.0 * MM}, q0=prev)
        rows.append((prev.tensions["T1"], prev.tensions["T2"], prev.slacks["T2"],
                     prev.lam.max()))
    rows = np.array(rows)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    a1.plot(pulls_mm, rows[:, 0], "o-", label="T1")
    a1.plot(pulls_mm, rows[:, 1], "s-", label="T2 (pulled 1 mm)")
    a1.set_xlabel("T1 pull-in [mm]")
    a1.set_ylabel("tension found [N]")
    a1.legend()
    a2.plot(pulls_mm, rows[:, 2] / MM, "s-", color="C1")
    a2.set_xlabel("T1 pull-in [mm]")
    a2.set_ylabel("T2 slack [mm]")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    plt.show()
    slack = rows[:, 2] > 0
    print(f"T2 goes slack from a T1 pull of {pulls_mm[slack][0]:.1f} mm; its tension there: "
          f"{rows[slack][0, 1]:.1e} N")
    """),
    md("""
    A consistency check: force control with the tensions that displacement control found must
    give the same shape.
    """),
    code("""
    s_pull = solve_shape(robot, pulls={"T1": 10 * MM, "T2": 1 * MM})
    s_force = solve_shape(robot, tensions={k: v for k, v in s_pull.tensions.items() if v > 0})
    print("tensions found:", {k: round(v, 4) for k, v in s_pull.tensions.items()})
    print(f"tip difference: {np.linalg.norm(s_pull.tip - s_force.tip) / MM:.2e} mm")
    assert np.allclose(s_pull.tip, s_force.tip, atol=1e-6)
    """),
    md("""
    ## 6. Contact with an obstacle

    Put a sphere of 12 cm diameter (the size of the paper's grasp demo) in the way of the
    curl. Contacts are frictionless: the obstacle pushes along its normal, only when touching,
    and never lets a segment (a capsule of the segment's radius) in. The solver reports each
    contact's segment and force; `plot_shape` draws them as red arrows.
    """),
    code("""
    from modten_design.robot import Sphere

    ball = Sphere(center=(150 * MM, 0.0, 300 * MM), radius=60 * MM)
    blocked_robot = robot.with_(obstacles=(ball,))
    T = 2.0
    free = solve_shape(robot, tensions={"T1": T})
    blocked = solve_shape(blocked_robot, tensions={"T1": T})
    print(f"T1 = {T} N: free tip {np.round(free.tip / MM, 0).tolist()} mm, "
          f"blocked tip {np.round(blocked.tip / MM, 0).tolist()} mm")
    for c in blocked.contacts:
        print(f"  contact on segment {c.module + 1}: {c.magnitude:.3f} N, gap {c.gap:.1e} m")

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 5.5))
    plot_shape(robot, free, ax=a1, view="planar", title=f"free, T1 = {T} N")
    plot_shape(blocked_robot, blocked, ax=a2, view="planar", force_scale=200.0,
               title=f"blocked by a 120 mm sphere, T1 = {T} N")
    plt.show()
    """),
    md("""
    ## What to take away

    - The solver is checked against a hand calculation where one exists; trust grows from there.
    - One tendon, one stiffness distribution, one family of shapes: the softest section bends
      most. Tendons ending at different modules make 3D shapes.
    - Read `stable` and `warnings`: an equilibrium can be unstable (the standing robot) or lie
      beyond the range the stiffness law was fitted to.
    - Under displacement control the tensions are outputs, and slack is exactly zero tension.
    """),
    FOOTER,
]


# =============================================================================================
# 03 programming a shape: designing a joint set for a task
# =============================================================================================
NB03 = [
    md("""
    # 03 · Programming a shape: designing a joint set for a task

    **Goal.** Choose the neck diameters of the joints so that the robot takes the shape a task
    needs: first in closed form (one tendon, one shape), then as an optimisation over a task
    file (reach over a box and press a switch), rounded to a catalog of printable necks, with a
    report of what the print tolerance does to the result.

    **Assumptions.**
    - The statics model of notebook 02 (pivot joints, M = kθ, frictionless tendons, rigid
      segments), with k from the stiffness law of notebook 01; designs stay inside the law's
      range (3–7 mm) and below the bend limit (30°, the range of the FE data).
    - The task `examples/reach_switch.toml` reproduces the paper's first demo (bend around an
      obstacle and reach a switch); the paper gives no dimensions, so the box and the switch
      are assumed (the file says so). The robot lies on the floor: no gravity.
    - Every number the design reports comes from an independent forward solve of the final
      design (`solve_shape`), not from the optimiser's internal state.
    - Print tolerance: ±0.1 mm on every neck, independently.

    **Units.** SI inside (m, rad, N, N·m/rad); task files and reports use mm, deg, N and
    N·mm/deg, named so.
    """),
    SETUP,
    md("""
    ## 1. The closed form: one tendon, one shape

    With one tendon at a fixed tension and a planar target shape, each joint's equilibrium
    k_i θ_i* = τ_i(θ*) can be solved for k_i directly (docs/references.md,
    "Tendon mechanics"): the torque τ_i that the tendon (and gravity) put on joint i in the target
    shape is known, so k_i = τ_i / θ_i*. `closed_form_stiffness` takes τ from the model itself,
    so it is exact; the law's inverse turns each k into a neck.

    The target: a curl that tightens toward the tip, joint bends growing from 3° to 24°,
    under T1 = 1 N.
    """),
    code("""
    from modten_design.design import closed_form_stiffness
    from modten_design.robot import load_robot
    from modten_design.statics import solve_shape
    from modten_design.units import DEG, MM, NMM_PER_DEG

    robot = load_robot(EXAMPLES / "modten10.toml")
    law = robot.law()
    tension = {"T1": 1.0}
    # the sign of the planar angle: T1 bends the robot the way a solve says
    sign = np.sign(solve_shape(robot, tensions=tension).q[0])
    q_target = sign * np.radians(np.linspace(3.0, 24.0, robot.n_modules))

    k = closed_form_stiffness(robot, q_target, tension, gravity=False)
    necks = law.neck_for(k)
    designed = robot.with_necks(necks)
    check = solve_shape(designed, tensions=tension, gravity=False)
    print(f"{'joint':>5} {'target bend °':>13} {'k N·mm/deg':>11} {'neck mm':>8} {'solved bend °':>14}")
    for i in range(robot.n_modules):
        print(f"{i + 1:5d} {abs(q_target[i]) / DEG:13.2f} {k[i] / NMM_PER_DEG:11.3f} "
              f"{necks[i] / MM:8.3f} {check.lam[i] / DEG:14.6f}")
    err = np.max(np.abs(check.q - q_target))
    print(f"largest angle error of the forward solve: {err:.1e} rad")
    assert err < 1e-8
    """),
    md("""
    The optimiser solves the same problem when asked to put every module's top face where the
    target shape has it. It recognises the case and starts from the closed form
    (`stats["init"]`), so it only has to confirm it.
    """),
    code("""
    from modten_design.design import design_necks
    from modten_design.inverse import LoadCase, PointTarget

    curl = LoadCase("curl", tensions=tension, gravity=False,
                    targets=tuple(PointTarget(i, check.tops[i], name=f"top {i + 1}")
                                  for i in range(robot.n_modules)))
    t = time.perf_counter()
    d_curl = design_necks(robot.with_necks(np.full(robot.n_modules, 5 * MM)), [curl],
                          tolerance_report=False)
    print(f"{time.perf_counter() - t:.2f} s: success {d_curl.success}, start "
          f"{d_curl.stats['init']!r}, largest neck difference from the closed form "
          f"{np.max(np.abs(d_curl.necks - necks)) / MM:.1e} mm, "
          f"largest target error {d_curl.max_error / MM:.1e} mm")
    """),
    md("""
    ## 2. A task: reach over a box and press a switch

    Real tasks are not "this shape exactly": the tip must *touch* a switch, press along its
    axis, and the robot must keep clear of a box, both when pulled and when released. The
    tension is left free within bounds (the optimiser picks it), and manufacturing is
    constrained: three sections of equal joints, at most three distinct necks, taken from a
    0.5 mm catalog. A task file says all that.
    """),
    code("""
    from modten_design.design import design_task, load_task

    task = load_task(EXAMPLES / "reach_switch.toml")
    print(task.description)
    for case in task.cases:
        print(f"case {case.name!r}: tensions {case.tensions}, free tensions "
              f"{case.free_tensions}")
        for target in case.targets:
            print(f"    {target.kind:>9} {target.name!r}")
    for key in ("catalog", "max_types", "sections", "tolerance", "direction_tolerance",
                "print_tolerance"):
        value = task.options.get(key)
        if key == "catalog" and value is not None:
            value = (np.asarray(value) / MM).tolist()
        print(f"{key:>20}: {value}")
    """),
    md("""
    `design_task` runs `design_necks` with the file's options; we keep it quick with the local
    catalog search only (the file also asks for bonmin, a mixed-integer solver, for
    comparison) and 20 Monte Carlo samples for the tolerance report.
    """),
    code("""
    t = time.perf_counter()
    design = design_task(task, monte_carlo=20, discrete="local")
    print(f"designed in {time.perf_counter() - t:.1f} s ({design.stats['statics_solves']} forward "
          f"solves, method {design.stats['method']!r}, start {design.stats['init']!r})")
    print("success:", design.success, design.reason)
    print("necks mm:", np.round(design.necks_mm, 2).tolist())
    print("distinct necks mm:", [round(v / MM, 2) for v in design.types])
    print("free tensions N:", design.free_tensions)
    for res in design.cases:
        for e in res.errors:
            print(f"  {res.name}/{e.name:<11} {e.kind:>9}: {e.to_dict()}")
    """),
    code("""
    from modten_design.plotting.design import plot_design_case

    fig, axes = plt.subplots(1, len(design.cases), figsize=(6 * len(design.cases), 6))
    for i, (ax, case) in enumerate(zip(np.atleast_1d(axes), task.cases)):
        plot_design_case(design, i, ax=ax, case=case, view="planar")
    plt.show()
    """),
    md("""
    ## 3. Continuous first, then the catalog, and a warning about local minima

    Without the catalog the optimiser finds necks anywhere in 3–7 mm (here three section
    values); the catalog design is the best catalog combination near it, with the free
    tension re-tuned. The problem is a nonlinear program, solved by a local method (IPOPT):
    from a poor start it can settle in a local minimum far from the target. It then says so
    (`success=False` and a reason): never take a design without reading `success`.
    """),
    code("""
    t = time.perf_counter()
    d_cont = design_task(task, catalog=None, max_types=None, tolerance_report=False)
    print(f"continuous ({time.perf_counter() - t:.1f} s): success {d_cont.success}, section necks "
          f"{np.round(d_cont.necks_mm[[0, 3, 6]], 3).tolist()} mm, "
          f"T1 {d_cont.free_tensions['press']['T1']:.3f} N")
    print(f"catalog: necks {np.round(design.necks_mm[[0, 3, 6]], 2).tolist()} mm, "
          f"T1 {design.free_tensions['press']['T1']:.3f} N")

    uniform = task.robot.with_necks(np.full(task.robot.n_modules, 5 * MM))
    opts = {k: v for k, v in task.options.items() if k not in ("catalog", "max_types")}
    t = time.perf_counter()
    d_bad = design_necks(uniform, task.cases, **opts, tolerance_report=False)
    print(f"\\nfrom uniform 5 mm necks ({time.perf_counter() - t:.1f} s): success {d_bad.success}, "
          f"section necks {np.round(d_bad.necks_mm[[0, 3, 6]], 2).tolist()} mm")
    print("reason:", d_bad.reason)
    """),
    md("""
    ## 4. What the print tolerance does

    The nominal design meets its targets to hundredths of a millimetre. But every printed neck
    is off by up to ±0.1 mm, and one tendon drives the whole robot, so small stiffness errors
    add up along it. The tolerance report gives the sensitivity of each target to each neck
    (central differences of forward solves), the linearised worst case, and a Monte Carlo
    estimate from forward solves of randomly perturbed necks.
    """),
    code("""
    rep = design.tolerance
    print(rep.table())
    rows = rep.to_dict()["targets"]
    keepouts = {f"{c.name}/{t.name}" for c in task.cases for t in c.targets if t.kind == "keepout"}
    fig, ax = plt.subplots(figsize=(7, 3.5))
    joints = np.arange(1, task.robot.n_modules + 1)
    for row in rows:
        if row["target"] not in keepouts:
            ax.plot(joints, row["per_0.1mm"], "o-", label=f"{row['target']} [{row['unit']}]")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("joint whose neck grows by 0.1 mm")
    ax.set_ylabel("change of the target error")
    ax.set_title("sensitivity to each neck")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    plt.show()
    """),
    md("""
    ## 5. After printing: re-tune the free tension

    The free tension is a knob that survives printing: measure (or guess) the printed robot,
    and choose T1 again. We try it on eight simulated prints (each neck off by a uniform
    random ±0.1 mm; outside 3–7 mm the law is extrapolated by at most 0.1 mm) with a scalar
    minimisation of the design objective over T1, every evaluation a forward solve
    (`evaluate_design`). One knob cannot fix two targets at once (the touch point and the
    press direction) in general, so re-tuning cannot save every print; the table shows how
    many it saves here.
    """),
    code("""
    from scipy.optimize import minimize_scalar

    from modten_design.inverse import evaluate_design

    kw = dict(tolerance=task.options["tolerance"],
              direction_tolerance=task.options["direction_tolerance"])
    T_nominal = design.free_tensions["press"]["T1"]
    rng = np.random.default_rng(0)
    print(f"{'print':>5} {'as designed: mm / °':>21} {'re-tuned T1 N':>14} {'after: mm / °':>15} {'met':>4}")
    met = 0
    for trial in range(8):
        printed_necks = design.necks + rng.uniform(-0.1, 0.1, design.necks.size) * MM
        printed = design.robot.with_stiffnesses(law.stiffness(printed_necks, extrapolate=True))

        def objective(T, printed=printed):
            return evaluate_design(printed, task.cases, free_tensions={"press": {"T1": T}},
                                   **kw)[1]

        before = evaluate_design(printed, task.cases, free_tensions={"press": {"T1": T_nominal}},
                                 **kw)[0][0]
        # the objective has more than one minimum in T1 (the tip reaches the switch's plane,
        # then passes it): scan ±20 %, then refine around the best grid point
        grid = np.linspace(0.8, 1.2, 41) * T_nominal
        i = int(np.argmin([objective(T) for T in grid]))
        best = minimize_scalar(objective, bounds=(grid[max(i - 1, 0)], grid[min(i + 1, 40)]),
                               method="bounded", options={"xatol": 1e-6})
        after_all = evaluate_design(printed, task.cases, free_tensions={"press": {"T1": best.x}},
                                    **kw)
        after = after_all[0][0]
        met += bool(after_all[2])
        print(f"{trial + 1:5d} {before.max_error_mm:10.2f} / {np.degrees(before.max_direction_error):5.2f}"
              f" {best.x:14.4f} {after.max_error_mm:8.3f} / {np.degrees(after.max_direction_error):5.2f}"
              f" {str(bool(after_all[2])):>5}")
    print(f"all targets met after re-tuning in {met} of 8 simulated prints")
    """),
    md("""
    ## 6. Another task: wrap a sphere

    The paper's second demo grasps a sphere of about 12 cm. In `examples/grasp_sphere.toml`
    the sphere is a real obstacle of the load case (frictionless contact, no penetration) and
    the five distal segments must all touch it; the tension is free. Without a catalog the
    necks come out continuous: a stiff base that carries the robot to the sphere, a soft
    section that wraps.
    """),
    code("""
    grasp_task = load_task(EXAMPLES / "grasp_sphere.toml")
    print(grasp_task.description)
    t = time.perf_counter()
    grasp = design_task(grasp_task, tolerance_report=False, discrete="local")
    print(f"designed in {time.perf_counter() - t:.1f} s: success {grasp.success} {grasp.reason}")
    print("necks mm:", np.round(grasp.necks_mm, 2).tolist(), "| T1:",
          round(grasp.free_tensions["grasp"]["T1"], 3), "N")
    for c in grasp.cases[0].shape.contacts:
        print(f"  segment {c.module + 1} presses on the sphere with {c.magnitude:.3f} N")
    plot_design_case(grasp, 0, case=grasp_task.cases[0], view="planar")
    plt.show()
    """),
    md("""
    ## 7. Hand the design to printing

    The designed robot is a robot file like any other; notebook 04 turns it into STL files.
    Here we only write it to a temporary folder and list its joint set.
    """),
    code("""
    import tempfile

    from modten_design.cad import joint_set
    from modten_design.robot import save_robot

    with tempfile.TemporaryDirectory() as tmp:
        path = save_robot(design.robot, Path(tmp) / "reach_switch_design.toml")
        again = load_robot(path)
        print(joint_set(again).to_text())
    assert np.allclose(again.necks, design.necks)
    """),
    md("""
    ## What to take away

    - With one tendon and one planar shape, the necks follow in closed form; the optimiser is
      for everything else (contact, keep-outs, several cases, free tensions, catalogs).
    - The optimiser is local: read `success` and `reason`, and try another start when it fails.
    - A design that meets its targets to 0.02 mm nominally can miss them by centimetres after
      a ±0.1 mm print; keep a free tension to re-tune, and read the tolerance report before
      printing.
    """),
    FOOTER,
]


# =============================================================================================
# 04 from a design to printable joints
# =============================================================================================
NB04 = [
    md("""
    # 04 · From a design to printable joints

    **Goal.** Take the neck diameters of a robot (or of a design) to files a slicer accepts:
    mesh one joint, check that the mesh is printable and has the neck we asked for, make the
    whole joint set of the 10-module robot with counts and a build plate, and render it.

    **Assumptions.**
    - Every joint is the package's one parametric hourglass (`HourglassJoint`): a solid of
      revolution with a circular-arc waist, 12 mm ends, a 24 mm body and dovetail tabs. The
      paper did not publish its joint, so this reference geometry is a reconstruction
      (`modten_design.joint.reference_joint`).
    - FDM printing in TPU 95A at 100 % infill with a 0.4 mm nozzle: walls ≥ one nozzle width,
      overhangs over 45° from vertical need support, the neck is bent across the layers (the
      weak direction), so its peak strain at the bend limit (30°) is checked against the
      across-layer elongation at break (docs/references.md, "Printability").
    - The print tolerance (±0.1 mm on a neck, as in notebooks 01 and 03) is not modelled in the
      mesh; notebook 01 shows what it does to the stiffness, notebook 03 to a design.

    **Units.** The API is SI (m, rad). Meshes are in **mm**, because slicers expect mm; the
    print report's fields carry their unit in their name (`neck_measured_mm`, `mass_g`).
    """),
    SETUP,
    md("""
    ## 1. One joint: geometry first

    The geometry knows its own analytic properties: the volume of the part (body and both
    dovetail tabs, before the neck marking is engraved) and its mass, the overhang of its
    waist for an upright print, and the beam-theory peak strain at a bend angle.
    """),
    code("""
    from modten_design.joint import reference_joint
    from modten_design.units import DEG, MM

    joint = reference_joint(4.5)
    print(joint)
    print(f"analytic volume (body + tabs) {joint.volume() / MM**3:.1f} mm³, "
          f"mass {joint.mass() * 1e3:.2f} g, "
          f"waist overhang {joint.max_overhang_deg():.1f}° from vertical, "
          f"peak neck strain at 30°: {joint.peak_surface_strain(30 * DEG):.3f}")

    # the meridian r(z): the profile that is revolved
    z, r = joint.meridian(64).T
    fig, ax = plt.subplots(figsize=(3, 4))
    ax.plot(r / MM, z / MM, "k")
    ax.plot(-r / MM, z / MM, "k")
    ax.set_aspect("equal")
    ax.set_xlabel("r [mm]")
    ax.set_ylabel("z [mm]")
    ax.set_title("meridian, neck 4.5 mm")
    plt.show()
    """),
    md("""
    Unprintable geometries never get this far: the constructor refuses them with a
    `GeometryError` that says what is wrong.
    """),
    code("""
    from modten_design.errors import GeometryError

    for bad in (dict(neck_mm=0.6), dict(neck_mm=13.0)):
        try:
            reference_joint(**bad)
        except GeometryError as exc:
            print(f"{bad}: GeometryError: {exc}")
    """),
    md("""
    ## 2. Mesh it

    `mesh_joint` revolves the profile (sampled so that no facet strays more than the chord
    tolerance from the true surface), unites the dovetail tabs and engraves the neck diameter
    on both tabs, with manifold3d's exact booleans. The result is a `JointMesh` holding a
    `trimesh.Trimesh` in mm.
    """),
    code("""
    from modten_design.cad import mesh_joint
    from modten_design.plotting.joint import plot_joint_mesh

    t = time.perf_counter()
    jm = mesh_joint(joint)
    print(f"meshed in {time.perf_counter() - t:.2f} s: {len(jm.mesh.faces)} triangles, "
          f"{jm.circular_segments} sides, chord tolerance {jm.chord_tolerance / MM:.3f} mm, "
          f"marking {jm.marking!r}")
    # the one analytic volume of section 1, less the engraved marking, against the mesh
    print(f"mesh volume {jm.volume / MM**3:.1f} mm³ vs the analytic {joint.volume() / MM**3:.1f}"
          f" mm³ less the marking {jm.marking_volume / MM**3:.1f} mm³ = "
          f"{jm.expected_volume / MM**3:.1f} mm³ ({jm.volume / jm.expected_volume - 1:+.3%})")
    fig = plt.figure(figsize=(5, 5))
    plot_joint_mesh(jm, ax=fig.add_subplot(projection="3d"))
    plt.show()
    """),
    md("""
    ## 3. Check it for printing

    `check_print` measures the *mesh*, not the parameters: topology (watertight, wound, one
    body), the neck diameter measured back by slicing, the thinnest wall by ray casting, the
    overhangs for a print orientation, the volume and mass, and the strain check. Hard failures
    go to `problems`, things a slicer can live with (support) to `warnings`.
    """),
    code("""
    from modten_design.cad import check_print

    report = check_print(jm)
    print(report.to_text())
    assert report.ok and abs(report.neck_error_mm) < 0.05
    """),
    md("""
    The overhang warning comes from the tabs' flat undersides and the flaring waist. Printed on
    its side, the waist becomes a bridge: compare the two orientations. (Which to choose also
    depends on the layer direction: upright, the bending strain runs across the layers.)
    """),
    code("""
    for orientation in ("upright", "side"):
        rep = check_print(jm, orientation=orientation)
        print(f"{orientation:>8}: max overhang {rep.max_overhang_deg:5.1f}°, body "
              f"{rep.body_max_overhang_deg:5.1f}°, {rep.overhang_area_mm2:6.1f} mm² over 45°")
    """),
    md("""
    ## 4. The joint set of a robot

    A robot file lists necks per module (here the 10-module robot of the paper, three sections
    of 7, 5 and 3.5 mm; a design from notebook 03 gives the same kind of file). `joint_set`
    groups them into distinct parts with counts; `write_joint_set` meshes and checks each part,
    writes one STL per part, a build-plate layout and a JSON report. Everything goes into a
    temporary folder.
    """),
    code("""
    import json
    import tempfile

    from modten_design.cad import joint_set, write_joint_set
    from modten_design.robot import load_robot

    robot = load_robot(EXAMPLES / "modten10.toml")
    print(joint_set(robot).to_text())

    tmp = tempfile.TemporaryDirectory()
    outdir = Path(tmp.name)
    t = time.perf_counter()
    jset = write_joint_set(robot, outdir, plate=(180 * MM, 180 * MM))
    print(f"\\nwritten in {time.perf_counter() - t:.2f} s")
    print(jset.to_text())
    print("files:", sorted(p.name for p in outdir.iterdir()))
    report = json.loads(Path(jset.report_file).read_text())
    print("report: total", report["total_joints"], "joints,", report["distinct"], "distinct, ok:",
          report["ok"])
    """),
    md("""
    The STL can be read back to check that what a slicer will see is what we checked.
    """),
    code("""
    from modten_design.cad import load_mesh

    part = jset.parts[0]
    back = load_mesh(part.file)
    rep = check_print(back, part.joint)
    print(f"{Path(part.file).name}: watertight {back.is_watertight}, "
          f"neck measured {rep.neck_measured_mm:.3f} mm, ok {rep.ok}")

    plate = load_mesh(jset.plates[0]["file"])
    fig = plt.figure(figsize=(6, 5))
    plot_joint_mesh(plate, ax=fig.add_subplot(projection="3d"), title="build plate 1",
                    elev=55, azim=-60)
    plt.show()
    """),
    md("""
    ## 5. Render the assembly in a pose

    `preview_scene` builds a 3D scene of a solved shape: segments as cylinders, each joint's
    mesh bent with the pose, tendons as thin tubes; the joints are coloured by neck. (It is a
    picture: the mesh is coarser than for printing. `write_preview` saves the same scene as GLB
    for any glTF viewer.)
    """),
    code("""
    from modten_design.cad import preview_scene
    from modten_design.plotting.joint import plot_scene
    from modten_design.statics import solve_shape

    shape = solve_shape(robot, tensions={"T1": 1.0})
    print(f"T1 = 1 N: converged {shape.converged}, largest bend "
          f"{np.degrees(shape.lam.max()):.1f}°")
    scene = preview_scene(robot, shape)
    fig = plt.figure(figsize=(6, 6))
    plot_scene(scene, ax=fig.add_subplot(projection="3d"),
               title="modten-10 under T1 = 1 N", elev=5, azim=-90)
    plt.show()
    """),
    code("""
    tmp.cleanup()   # the temporary folder and its STLs go away
    """),
    md("""
    ## What to take away

    - The mesh is checked by measuring it: the neck is sliced back out, not assumed.
    - A joint set is a list of distinct parts with counts and the modules they go in; the
      files are named by neck, and the neck is engraved on the part.
    - Overhang and layer direction pull in different directions; the report gives both.
    """),
    FOOTER,
]


# =============================================================================================
# 05 comparing a predicted shape with measured joint angles
# =============================================================================================
NB05 = [
    md("""
    # 05 · Comparing a predicted shape with measured joint angles

    **Goal.** Read a table of per-joint angles, as the ModTen robot estimates them in situ from
    its accelerometers, predict the same pose with the statics model, and compare the two
    shapes the way the paper does: the position RMSE of the whole robot (the paper: 0.0255 m
    for a free planar curl, 0.0395 m for a curl blocked by an obstacle).

    **Assumptions.**
    - **The bundled `examples/measured_curl.csv` is synthetic, not a measurement**: the paper
      published no per-joint angles. It was made by solving the 10-module robot with joint
      stiffnesses from the paper's *published* trend (2 N·mm/deg at a 3 mm neck to 8 at 7 mm)
      under tendon T1 at 2 N and 4 N, then adding seeded noise of 2° per direction axis (its
      header says all this and gives the command that regenerates it). It teaches the
      workflow, it validates nothing.
    - Joint angles follow the ModTen convention: per joint, azimuth θ about the previous
      segment's +z from +x and colatitude λ (the bend), with no twist.
    - Both shapes go through the same forward kinematics (the statics model's), so the
      comparison measures the angles, not two different kinematic models.
    - The robot lies on the floor, so gravity is off (as in `modten10.toml`), and tendons are
      frictionless.

    **Units.** SI inside (m, rad, N, N·m/rad); the CSV is in degrees, reports in mm and deg,
    each named so.
    """),
    SETUP,
    md("""
    ## 1. Read the measured angles

    `read_measured_angles` reads the CSV (degrees; columns `pose, joint, theta_deg,
    lambda_deg`) and returns radians, one row per pose. Its comment lines are worth reading.
    """),
    code("""
    from modten_design.conventions import read_measured_angles

    csv_path = EXAMPLES / "measured_curl.csv"
    print("".join(line + "\\n" for line in csv_path.read_text().splitlines()
                  if line.startswith("#")))
    measured = read_measured_angles(csv_path)
    print("poses:", measured.poses, "| joints:", measured.n_joints)
    for label in measured.poses:
        th, la = measured.pose(label)
        print(f"{label}: λ = {np.round(np.degrees(la), 1).tolist()} deg")
    """),
    md("""
    ## 2. Predict the same poses

    The poses are "T1 at 2 N" and "T1 at 4 N". `solve_shape` finds the static equilibrium
    under those tensions. Two versions of the robot:

    - **A**, the file as it is: its joints are given by their necks, so their stiffness comes
      from the package's law fitted to *our* FE data (notebook 01);
    - **B**, the same robot with the stiffness of the published 2 → 8 N·mm/deg trend (a power
      law through those two points), i.e. the stiffness the synthetic "measurement" was made
      with.

    B should match to within the noise; A shows what a wrong stiffness law costs.
    """),
    code("""
    from modten_design.robot import load_robot
    from modten_design.stiffness import PUBLISHED_RANGE
    from modten_design.units import MM, NMM_PER_DEG

    robot_a = load_robot(EXAMPLES / "modten10.toml")
    (d3, d7), (k3, k7) = PUBLISHED_RANGE["neck_mm"], PUBLISHED_RANGE["k_nmm_per_deg"]
    n_pub = np.log(k7 / k3) / np.log(d7 / d3)
    k_pub = k3 * (robot_a.necks / MM / d3) ** n_pub * NMM_PER_DEG
    robot_b = robot_a.with_stiffnesses(k_pub)

    print(f"{'module':>6} {'neck mm':>8} {'A: our FE law':>14} {'B: published':>13}  [N·mm/deg]")
    for i, (dn, ka, kb) in enumerate(zip(robot_a.necks, robot_a.stiffnesses(),
                                         robot_b.stiffnesses()), start=1):
        print(f"{i:6d} {dn / MM:8.1f} {ka / NMM_PER_DEG:14.3f} {kb / NMM_PER_DEG:13.3f}")
    """),
    code("""
    from modten_design.errors import ConvergenceError
    from modten_design.statics import solve_shape

    import re


    def load_of(label):
        \"\"\"The pose labels say the load: "T1_4N" is tendon T1 at 4 N.\"\"\"
        m = re.fullmatch(r"(\w+?)_([0-9.]+)N", label)
        if m is None:
            raise ValueError(f"pose label {label!r} does not name a tendon load")
        return {m.group(1): float(m.group(2))}


    shapes = {"A": {}, "B": {}}
    for name, robot in (("A", robot_a), ("B", robot_b)):
        for label in measured.poses:
            try:
                s = solve_shape(robot, tensions=load_of(label))
            except ConvergenceError as exc:       # never returned as if converged
                # here the soft joints fold to ~95°, where T1's inner holes meet (the span's
                # length goes to 0) and the residual cannot drop below ~3e-10; the segment
                # faces would collide long before (the model has no self-contact). A looser
                # tol (N·m and N) shows that degenerate shape; it is not a physical answer.
                print(f"{name} {label}: ConvergenceError: {exc}; retrying with tol=1e-8 "
                      "(degenerate: holes meet)")
                s = solve_shape(robot, tensions=load_of(label), tol=1e-8)
            shapes[name][label] = s
            print(f"{name} {label}: converged {s.converged}, stable {s.stable}, "
                  f"residual {s.residual:.1e}, largest bend {np.degrees(s.lam.max()):.1f}°, "
                  f"tip {np.round(s.tip / MM, 1).tolist()} mm")
            for w in s.warnings:
                print("    warning:", w)
    """),
    md("""
    ## 3. Compare

    `compare_shape` runs the measured angles through the same forward kinematics and reports
    the position RMSE over the pivots and the tip (`shape_rmse`: root mean square of the point
    distances), the tip error, and the per-joint direction errors.
    """),
    code("""
    from modten_design.conventions import PAPER_RMSE_FREE, compare_shape

    results = {}
    print(f"{'robot':>5} {'pose':>6} {'RMSE mm':>8} {'tip mm':>7} {'dir RMSE °':>10}")
    for name, robot in (("A", robot_a), ("B", robot_b)):
        for label, s in shapes[name].items():
            c = compare_shape(robot, s, *measured.pose(label))
            results[name, label] = c
            print(f"{name:>5} {label:>6} {c.rmse / MM:8.1f} {c.tip_error / MM:7.1f} "
                  f"{np.degrees(c.direction_rmse):10.2f}")
    print(f"\\npaper, free curl (its pose estimator vs motion capture): "
          f"{PAPER_RMSE_FREE / MM:.1f} mm")
    """),
    md("""
    ## 4. Look at it

    Predicted shapes (lines) and the measured shape (dots) in the bending plane. For the
    published-stiffness robot the two lie on top of each other up to the noise; with our FE
    law the soft tip section curls far more than the "measurement", its joints bend far past
    the 30° up to which the law is known (the solver's warnings above say so), and at 4 N the
    curled tip may even pass through the segments below it: the statics model has no
    self-contact between segments. A converged equilibrium is not automatically a physical one.
    """),
    code("""
    from modten_design.conventions import robot_frames

    def plane_xz(points):
        return points[:, 0] / MM, points[:, 2] / MM

    fig, axes = plt.subplots(1, len(measured.poses), figsize=(5.5 * len(measured.poses), 5))
    for ax, label in zip(np.atleast_1d(axes), measured.poses):
        meas = robot_frames(robot_b, *measured.pose(label))
        ax.plot(*plane_xz(meas.points()), "ko", ms=5, label="measured (synthetic)")
        for name, style in (("A", "C3--"), ("B", "C0-")):
            if label in shapes[name]:
                c = results[name, label]
                ax.plot(*plane_xz(shapes[name][label].points()), style, lw=2,
                        label=f"{name}: RMSE {c.rmse / MM:.0f} mm")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("z [mm]")
        ax.set_title(f"pose {label}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    plt.show()
    """),
    code("""
    label = measured.poses[-1]
    c = results["B", label]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.5))
    joints = np.arange(1, measured.n_joints + 1)
    a1.bar(joints, np.degrees(c.direction_error))
    a1.set_xlabel("joint (1 = base)")
    a1.set_ylabel("direction error [deg]")
    a1.set_title(f"B, pose {label}: per-joint direction error")
    a2.plot(np.arange(1, len(c.point_errors) + 1), c.point_errors / MM, "o-")
    a2.set_xlabel("point (pivots 1..n, then the tip)")
    a2.set_ylabel("position error [mm]")
    a2.set_title("errors accumulate toward the tip")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    plt.show()
    """),
    md("""
    ## 5. How big is the noise's share?

    The "measurement" is the B prediction plus direction noise of 2° per axis
    (`perturb_angles`). Redoing that with other seeds shows the RMSE that noise alone produces
    on this robot: B's RMSE above should sit inside that spread, A's far outside it. The same
    reasoning on real data tells you whether a model error is larger than the sensing error.
    """),
    code("""
    from modten_design.conventions import perturb_angles

    label = measured.poses[-1]
    s = shapes["B"][label]
    noise_rmse = []
    for seed in range(20):
        th, la = perturb_angles(s.theta, s.lam, np.radians(2.0), seed=100 + seed)
        noise_rmse.append(compare_shape(robot_b, s, th, la).rmse)
    noise_rmse = np.array(noise_rmse)
    print(f"noise alone, pose {label}: RMSE {noise_rmse.mean() / MM:.1f} ± "
          f"{noise_rmse.std() / MM:.1f} mm over 20 seeds "
          f"(range {noise_rmse.min() / MM:.1f}–{noise_rmse.max() / MM:.1f} mm)")
    print(f"B vs the file: {results['B', label].rmse / MM:.1f} mm")
    if ("A", label) in results:
        print(f"A vs the file: {results['A', label].rmse / MM:.1f} mm")
    """),
    md("""
    ## What to take away

    - Compare shapes through one kinematic model; report the RMSE over the points, and the
      per-joint direction errors that explain it.
    - On this synthetic file the statics model with the right stiffness reproduces the pose to
      within the sensing noise, of the order of the paper's 25 mm; our FE law does not, because
      its stiffness trend differs from the published one (notebook 01). On real measurements the
      same comparison is how a stiffness law would be validated or calibrated.
    - The paper's RMSE is its *pose estimator* against motion capture; here both shapes come
      from angles, so the numbers are of the same kind but not the same experiment.
    """),
    FOOTER,
]


# =============================================================================================
# 06 calibrating a printed robot
# =============================================================================================
NB06 = [
    md("""
    # 06 · Calibrating a printed robot

    **Goal.** A robot is printed and assembled, and its shape under the tendons is not the
    predicted one. Fit the model's parameters to measured poses (here: a stiffness scale for
    the whole law, the material's E, and the capstan friction μ of the tendon holes), check
    the fit by leave-one-pose-out cross-validation, see what happens when the data cannot
    determine what we ask for, and re-tune the reach-switch task's tension for the printed
    robot.

    **Assumptions.**
    - **The measurements are synthetic**: the "printed robot" is `examples/modten10.toml` with
      hidden values (joints 15 % softer than the law, μ = 0.04), measured by independent
      forward solves plus joint-angle noise of 0.5° per axis. A real lab would write the
      same measurement-set file (`examples/measurements_example.toml` shows the format: poses
      with their loads, joint angles and/or marker positions with standard deviations).
    - The model is the package's statics model (pivot joints, capstan friction at the holes,
      no contact during the measured poses); calibration cannot fix what the model lacks.
    - The robot lies on the floor: no gravity, as in `modten10.toml`.
    - Noise is Gaussian and independent, with the standard deviations the file states.

    **Units.** SI inside (m, rad, N); files and reports in mm and degrees, each named so.
    """),
    SETUP,
    md("""
    ## 1. The printed robot and what was measured

    Six poses: tendon T1 pulled in at four tensions and T3 released at two (friction acts
    the other way when a tendon slides out). Each pose records all ten joints' angles in the
    ModTen convention, as the robot estimates them in situ.
    """),
    code("""
    import modten_design as mtd
    from modten_design.calibration import measurements_to_toml, synthetic_measurements
    from modten_design.units import DEG, MM

    designed = mtd.load_robot(EXAMPLES / "modten10.toml")
    HIDDEN = {"stiffness_scale": 0.85, "friction": 0.04}          # what the print really is
    printed = designed.with_stiffnesses(designed.stiffnesses() * HIDDEN["stiffness_scale"])

    SIGMA = 0.5 * DEG                                              # per axis of a direction
    loads = [{"name": f"T1 {t:.1f} N", "tensions": {"T1": t}} for t in (0.2, 0.4, 0.6, 0.8)]
    loads += [{"name": f"T3 {t:.1f} N released", "tensions": {"T3": t}, "sliding": "out"}
              for t in (0.3, 0.6)]
    measured = synthetic_measurements(printed, loads, angle_sd=SIGMA,
                                      friction=HIDDEN["friction"], seed=6)
    print(measured)
    print("\\n".join(measurements_to_toml(measured).splitlines()[:8]), "\\n...")
    """),
    md("""
    ## 2. Calibrate

    `mtd.calibrate` minimises the weighted squared differences between predicted and
    measured joint directions over the poses. Each iteration solves every pose's equilibrium
    (warm-started) and gets the exact Jacobian through it from the implicit function theorem,
    dq/dθ = −(∂F/∂q)⁻¹ ∂F/∂θ, with casadi derivatives of the same model the solver uses. The
    standard errors and correlations come from that Jacobian at the optimum.
    """),
    code("""
    cal = mtd.calibrate(designed, measured, ["stiffness_scale", "friction"])
    print(cal)
    for name in cal.names:
        v, s, u = cal.shown(name)
        print(f"{name:<16} fitted {v:.4f} ± {s:.4f}   hidden {HIDDEN[name]:.4f}   "
              f"({(v - HIDDEN[name]) / s:+.1f} standard errors)")
    print("correlation:\\n", cal.correlation.round(2))
    """),
    code("""
    from modten_design.plotting.calibration import plot_calibration

    fig = plot_calibration(cal, columns=3)
    plt.show()
    """),
    md("""
    ## 3. Does it predict poses it has not seen?

    Leave-one-pose-out cross-validation refits without each pose and predicts that pose.
    A model that fits well only because it has enough knobs predicts held-out poses badly;
    here the cross-validated error should sit at the noise floor: isotropic noise of σ per
    axis gives a direction error with RMS √2·σ.
    """),
    code("""
    print(f"{'pose':<20} {'after [deg]':>12} {'CV [deg]':>10}")
    for name, (pos, ang) in cal.cv.per_pose.items():
        print(f"{name:<20} {np.degrees(cal.rmse_after.per_pose[name][1]):>12.2f} "
              f"{np.degrees(ang):>10.2f}")
    print(f"overall: before {cal.rmse_before.angle / DEG:.2f}°, after "
          f"{cal.rmse_after.angle / DEG:.2f}°, CV {cal.cv.angle / DEG:.2f}°; noise alone "
          f"√2·{SIGMA / DEG:.1f}° = {np.sqrt(2) * SIGMA / DEG:.2f}°")
    """),
    md("""
    ## 4. When the data cannot tell

    Ask for a stiffness per joint (ten parameters) from one motion-capture marker on the tip
    in one pose (three numbers). Many combinations of stiffnesses put the tip there; the
    calibration says so, names the parameters involved and gives them infinite standard
    errors instead of a confident number. (`modten calibrate` then writes no calibrated file
    unless `--force-unidentifiable` is given.)
    """),
    code("""
    one = synthetic_measurements(printed, [{"name": "one pose", "tensions": {"T1": 0.6}}],
                                 markers=[(9, None)], marker_sd=0.5 * MM, seed=1)
    bad = mtd.calibrate(designed, one, ["joint_scale"], cv=False)
    print("identifiable:", bad.identifiable)
    print(*bad.warnings, sep="\\n")
    """),
    md("""
    ## 5. Re-tune the reach-switch task

    `examples/reach_switch.toml` asks the tip to press a switch behind a box with one tendon.
    The tension found for the robot as designed misses on the printed one. With the
    calibrated robot (and the fitted μ in the load case), `find_tensions`, the library side
    of `modten tensions`, finds the tension for the print: a scan of forward solves over the
    case's tension range, then IPOPT from the best few minima (the objective has several in
    T1). Both tensions are then checked on the hidden printed robot itself, by independent
    forward solves.
    """),
    code("""
    from modten_design.design import load_task
    from modten_design.inverse import LoadCase, evaluate_design, find_tensions

    task = load_task(EXAMPLES / "reach_switch.toml")
    press = task.cases[0]
    TOL = {"direction_tolerance": 2 * DEG}        # the task's [design] value
    nominal = find_tensions(designed, [press], tension_limit=10.0, **TOL)
    T_designed = nominal.tensions["press"]["T1"]
    # the task's own case (T1 free in 0.2-5 N) with the calibrated friction
    case = LoadCase("press", loads=press.loads.replace(friction=cal.values["friction"]),
                    free_tensions=press.free_tensions, targets=press.targets)
    retuned = find_tensions(cal.robot, [case], tension_limit=10.0, **TOL)
    print(retuned)
    T_retuned = retuned.tensions["press"]["T1"]

    for label, T in (("designed tension", T_designed), ("re-tuned tension", T_retuned)):
        check = LoadCase("press", tensions={"T1": T}, targets=press.targets, gravity=False,
                         friction=HIDDEN["friction"])
        ev = evaluate_design(printed, [check], **TOL)
        print(f"{label} {T:.3f} N on the printed robot: {ev.cases[0]}")
    """),
    md("""
    ## What to take away

    - Calibrated from six poses, the stiffness scale and μ land within a standard error or
      two of the hidden values, and the cross-validated error equals the noise floor: the
      model explains the data, and nothing more.
    - On the command line: `modten calibrate ROBOT.toml MEASUREMENTS.toml --fit
      stiffness_scale,friction -o calibrated.toml --plot fit.png`, then
      `modten tensions examples/reach_switch.toml --robot calibrated.toml`. The calibrated
      file records the fit in a `[calibration]` table; μ is not a property of a robot file,
      so the task's cases must state it (`friction`) for a re-tune with friction.
    - One tendon re-tuned the touch point to a fraction of a millimetre; the pressing
      direction stays a few degrees off, because friction changes how the bend is shared
      along the robot and one tension cannot correct two targets. That is the limit of
      re-tuning; the next step would be new necks.
    - Ask only for what the data determine: a parameter the poses do not excite is reported
      as not identifiable, never fitted to a confident, meaningless value.
    """),
    FOOTER,
]


NOTEBOOKS = {
    "01_fea_to_stiffness_law": NB01,
    "02_shapes_from_tendon_tension": NB02,
    "03_programming_a_shape": NB03,
    "04_printable_joints": NB04,
    "05_predicted_vs_measured": NB05,
    "06_calibrating_a_printed_robot": NB06,
}


def build(cells):
    """An nbformat v4 notebook from ``(kind, source)`` cells, without outputs."""
    import nbformat

    nb = nbformat.v4.new_notebook()
    nb.metadata = {
        "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
        "language_info": {"name": "python"},
    }
    for i, (kind, source) in enumerate(cells):
        cell = (nbformat.v4.new_markdown_cell(source) if kind == "markdown"
                else nbformat.v4.new_code_cell(source))
        cell["id"] = f"cell-{i:02d}"      # deterministic ids: same source, same file
        nb.cells.append(cell)
    nbformat.validate(nb)
    return nb


def main(argv=None) -> int:
    import nbformat

    args = list(sys.argv[1:] if argv is None else argv)
    check = "--check" in args
    prefixes = [a for a in args if a != "--check"]
    status = 0
    for name, cells in NOTEBOOKS.items():
        if prefixes and not any(name.startswith(p) for p in prefixes):
            continue
        path = HERE / f"{name}.ipynb"
        text = nbformat.writes(build(cells)) + "\n"
        if check:
            same = path.is_file() and path.read_text() == text
            print(f"{'ok  ' if same else 'DIFF'} {path.name}")
            status |= 0 if same else 1
        else:
            path.write_text(text)
            print(f"wrote {path.name}")
    return status


if __name__ == "__main__":
    sys.exit(main())
