"""Hyperelastic models and their fit to uniaxial tension tables (modten_design.fea)."""
import numpy as np
import pytest

from modten_design.errors import DataError, ParameterError
from modten_design.fea import (MooneyRivlin, NeoHookean, fit_hyperelastic,
                                        fit_uniaxial_csv, from_material, read_uniaxial_csv,
                                        uniaxial_stress)
from modten_design.joint import NINJAFLEX_85A, TPU_95A


def _random_rotation(rng):
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    return q if np.linalg.det(q) > 0 else -q


def test_small_strain_constants_of_a_material_come_back():
    for mat in (TPU_95A, NINJAFLEX_85A):
        m = from_material(mat)
        assert m.youngs_modulus == pytest.approx(mat.youngs_modulus, rel=1e-12)
        assert m.poisson == pytest.approx(mat.poisson, rel=1e-12)
        assert m.c10 == pytest.approx(mat.shear_modulus / 2, rel=1e-12)


def test_energy_zero_at_rest_objective_and_isochoric():
    rng = np.random.default_rng(7)
    m = MooneyRivlin(c10=3e6, c01=0.8e6, bulk_modulus=2e8)
    assert m.strain_energy(np.eye(3)) == pytest.approx(0.0, abs=1e-6)
    for _ in range(5):
        F = np.eye(3) + 0.3 * rng.standard_normal((3, 3))
        if np.linalg.det(F) <= 0.2:
            continue
        W = m.strain_energy(F)
        assert m.strain_energy(_random_rotation(rng) @ F) == pytest.approx(W, rel=1e-12)
        # pure dilatation changes only the volumetric term
        J = 1.05
        assert m.strain_energy(J ** (1 / 3) * np.eye(3)) == pytest.approx(
            0.5 * m.bulk_modulus * (J - 1) ** 2, rel=1e-10)


def test_numpy_and_casadi_energies_agree():
    import casadi as ca
    rng = np.random.default_rng(11)
    m = MooneyRivlin(c10=2e6, c01=-0.3e6, bulk_modulus=1e8)
    Fs = np.eye(3)[:, :, None] + 0.2 * rng.standard_normal((3, 3, 4))
    W_np = m.strain_energy(Fs)
    f = ca.SX.sym("F", 3, 3)
    fun = ca.Function("W", [f], [m.strain_energy(f)])
    for k in range(4):
        assert float(fun(Fs[:, :, k])) == pytest.approx(W_np[k], rel=1e-12)


def test_uniaxial_stress_initial_slope_is_youngs_modulus():
    # incompressible: dP/dλ at λ = 1 is 3μ = E
    m = MooneyRivlin(c10=3e6, c01=1e6, bulk_modulus=1e12)
    h = 1e-6
    slope = (uniaxial_stress(m, 1 + h) - uniaxial_stress(m, 1 - h)) / (2 * h)
    assert slope == pytest.approx(3 * m.shear_modulus, rel=1e-8)
    assert uniaxial_stress(m, 1.0) == 0.0


def test_uniaxial_stress_matches_the_energy():
    # incompressible uniaxial: P = dW/dλ with F = diag(λ, λ^-1/2, λ^-1/2)
    m = MooneyRivlin(c10=2e6, c01=0.5e6, bulk_modulus=1e9)

    def W(lam):
        return m.strain_energy(np.diag([lam, lam ** -0.5, lam ** -0.5]))

    for lam in (0.8, 1.3, 2.0):
        h = 1e-6
        assert (W(lam + h) - W(lam - h)) / (2 * h) == pytest.approx(
            uniaxial_stress(m, lam), rel=1e-6)


def test_fit_recovers_known_parameters():
    lam = np.linspace(1.0, 2.5, 16)
    nh = NeoHookean(c10=4.4e6, bulk_modulus=1e9)
    fit = fit_hyperelastic(lam, uniaxial_stress(nh, lam))
    assert fit.model.c10 == pytest.approx(4.4e6, rel=1e-12)
    assert fit.rms_residual < 1e-6 and fit.r_squared == pytest.approx(1.0, abs=1e-12)
    mr = MooneyRivlin(c10=3.1e6, c01=1.2e6, bulk_modulus=1e9)
    fit = fit_hyperelastic(lam, uniaxial_stress(mr, lam), model="mooney-rivlin", poisson=0.47)
    assert fit.model.c10 == pytest.approx(3.1e6, rel=1e-10)
    assert fit.model.c01 == pytest.approx(1.2e6, rel=1e-10)
    assert fit.model.poisson == pytest.approx(0.47, rel=1e-12)
    assert isinstance(fit.model, MooneyRivlin) and fit.model.kind == "mooney-rivlin"


def test_fit_with_noise_is_close():
    rng = np.random.default_rng(5)
    lam = np.linspace(1.02, 2.0, 40)
    mr = MooneyRivlin(c10=3e6, c01=1e6, bulk_modulus=1e9)
    p = uniaxial_stress(mr, lam)
    noisy = p + 0.01 * p.max() * rng.standard_normal(lam.size)
    fit = fit_hyperelastic(lam, noisy, model="mooney-rivlin")
    assert fit.model.shear_modulus == pytest.approx(mr.shear_modulus, rel=0.05)
    assert 0.9 < fit.r_squared < 1.0


def test_fit_errors():
    with pytest.raises(ParameterError, match="model"):
        fit_hyperelastic([1.1, 1.2], [1e5, 2e5], model="ogden")
    with pytest.raises(ParameterError, match="distinct stretches"):
        fit_hyperelastic([1.0, 1.2], [0.0, 2e5], model="mooney-rivlin")
    with pytest.raises(ParameterError, match="length"):
        fit_hyperelastic([1.1, 1.2], [1e5])
    with pytest.raises(ParameterError, match="poisson"):
        fit_hyperelastic([1.1, 1.2], [1e5, 2e5], poisson=0.5)
    # a curve that rises in tension but whose Mooney-Rivlin fit has mu = 2(C10 + C01) < 0
    lam = np.linspace(1.1, 1.5, 5)
    with pytest.raises(ParameterError, match="shear modulus"):
        fit_hyperelastic(lam, uniaxial_stress(MooneyRivlin(1e6, -1.05e6, 1e9), lam),
                         model="mooney-rivlin")
    with pytest.raises(ParameterError, match="c01"):
        NeoHookean(c10=1e6, c01=1e5, bulk_modulus=1e8)
    with pytest.raises(ParameterError, match="bulk_modulus"):
        NeoHookean(c10=1e6)


def test_read_and_fit_a_d412_table(tmp_path):
    mr = MooneyRivlin(c10=3e6, c01=1e6, bulk_modulus=1e9)
    strain_pct = np.arange(0, 101, 10.0)
    stress_mpa = uniaxial_stress(mr, 1 + strain_pct / 100) / 1e6
    path = tmp_path / "d412.csv"
    rows = ["# specimen: die C, 500 mm/min", "Strain [%],Force N,Stress [MPa]"]
    rows += [f"{e:g},0,{s:.12g}" for e, s in zip(strain_pct, stress_mpa)]
    path.write_text("\n".join(rows) + "\n")
    lam, stress = read_uniaxial_csv(path)
    assert np.allclose(lam, 1 + strain_pct / 100)
    assert np.allclose(stress, stress_mpa * 1e6, rtol=1e-10)
    fit = fit_uniaxial_csv(path, model="mooney-rivlin")
    assert fit.model.c10 == pytest.approx(3e6, rel=1e-8)
    assert "d412.csv" in fit.model.source


def test_reader_errors_name_file_line_and_column(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("strain,load\n0.1,3\n")
    with pytest.raises(DataError, match=r"bad\.csv.*stress_mpa"):
        read_uniaxial_csv(p)
    p.write_text("stretch,stress_mpa\n1.1,0.5\n1.2,oops\n")
    with pytest.raises(DataError, match=r"bad\.csv, line 3, column 'stress_mpa'"):
        read_uniaxial_csv(p)
    p.write_text("stretch,stress_mpa\n1.0,0\n1.1,0.5\n1.2,-1.0\n1.3,1.4\n")  # implausible
    with pytest.raises(DataError, match=r"bad\.csv, line 4: tension"):
        read_uniaxial_csv(p)
    p.write_text("stretch,stress_mpa\n1.1,0.5\n")               # too few for the model
    with pytest.raises(DataError, match=r"bad\.csv: a neo-hookean fit"):
        fit_uniaxial_csv(p)
    p.write_text("stretch,stress_mpa\n")
    with pytest.raises(DataError, match="no data rows"):
        read_uniaxial_csv(p)
    with pytest.raises(DataError, match="cannot read"):
        read_uniaxial_csv(tmp_path / "missing.csv")


def test_a_curve_needs_enough_tension_points_for_its_model():
    from modten_design.fea.hyperelastic import min_tension_points
    nh = NeoHookean(c10=4.4e6, bulk_modulus=1e9)
    for model, need in (("neo-hookean", 3), ("mooney-rivlin", 4)):
        assert min_tension_points(model) == need
        lam = np.linspace(1.05, 1.5, need)
        fit_hyperelastic(lam, uniaxial_stress(nh, lam), model=model)       # just enough
        # one fewer, even with extra points at stretch 1 or repeated stretches: refused
        short = np.r_[1.0, lam[:-1], lam[-2]]
        with pytest.raises(ParameterError, match=f"{model} fit .* at least {need} points in "
                                                 f"tension at distinct stretches > 1, got "
                                                 f"{need - 1}"):
            fit_hyperelastic(short, uniaxial_stress(nh, short), model=model)


def test_a_curve_must_rise_in_tension_within_the_noise():
    nh = NeoHookean(c10=4.4e6, bulk_modulus=1e9)
    lam = np.linspace(1.0, 1.8, 33)
    p = uniaxial_stress(nh, lam)
    # a drop of 4 % of the largest stress is scatter; the fit takes it
    wobbly = p.copy()
    wobbly[20] = p[19] - 0.04 * p.max()
    assert fit_hyperelastic(lam, wobbly).model.c10 == pytest.approx(4.4e6, rel=0.02)
    falling = p.copy()
    falling[25:] = p[24] - 0.1 * p.max()           # past a peak: not a hyperelastic curve
    with pytest.raises(ParameterError, match="stress must increase with stretch"):
        fit_hyperelastic(lam, falling)
    with pytest.raises(ParameterError, match=r"tension \(stretch > 1\) needs stress > 0"):
        fit_hyperelastic(lam, -p)
    with pytest.raises(ParameterError, match="compression"):
        fit_hyperelastic(np.r_[0.8, lam], np.r_[1e6, p])
    with pytest.raises(ParameterError, match="beyond any elastomer"):
        fit_hyperelastic(lam, p * 1e6)             # MPa read as Pa the other way round
    with pytest.raises(ParameterError, match="stretch 50 is outside"):
        fit_hyperelastic(np.r_[lam, 50.0], np.r_[p, 2 * p.max()])


def test_the_formats_page_states_the_points_each_model_needs():
    import re
    from pathlib import Path
    from modten_design.fea.hyperelastic import MODEL_CONSTANTS, min_tension_points
    page = (Path(__file__).resolve().parents[1] / "docs" / "formats.md").read_text()
    section = page.split("## Uniaxial tension test (CSV)", 1)[1].split("\n## ", 1)[0]
    rows = dict(re.findall(r"^\| `([\w-]+)` \| [^|]+ \| (\d+) \|$", section, re.M))
    assert rows == {m: str(min_tension_points(m)) for m in MODEL_CONSTANTS}
