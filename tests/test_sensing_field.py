"""The coil's closed-form field: against magpylib (the reference), and against physics that
needs neither (Bulirsch's cel vs Legendre's K and E, the on-axis solenoid, the far-field
dipole, Maxwell's div B = 0 and curl B = 0 outside the winding, radial convergence)."""
import numpy as np
import pytest
from scipy.special import ellipe, ellipk

from modten_design.sensing import CoilSpec, cel, coil_field, coil_field_at, solenoid_field
from modten_design.sensing.field import MU0

COIL = CoilSpec()
MM = 1e-3


def _outside_points(n=300, seed=0):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(4 * n, 3)) * 30 * MM
    rho, z = np.hypot(pts[:, 0], pts[:, 1]), pts[:, 2]
    outside = (rho > COIL.outer_radius + 1 * MM) | (np.abs(z) > COIL.height / 2 + 1 * MM)
    inside_bore = (rho < COIL.inner_radius - 1 * MM)
    return pts[outside | inside_bore][:n]


def test_the_closed_form_agrees_with_magpylib_to_1e_6():
    pytest.importorskip("magpylib", reason="the reference field needs the sensing extra "
                                           "(pip install '.[sensing]')")
    from modten_design.sensing import magpylib_field
    pts = _outside_points()
    for coil in (COIL, CoilSpec(6 * MM, 6 * MM, 10 * MM, 100, 1.0)):   # thick and thin
        ours, ref = coil_field(coil, pts), magpylib_field(coil, pts)
        rel = np.linalg.norm(ours - ref, axis=1) / np.linalg.norm(ref, axis=1)
        assert rel.max() < 1e-6


def test_the_thick_coil_agrees_with_magpylib_current_loops():
    """An independent discretisation: magpylib circular loops filling the winding."""
    magpy = pytest.importorskip("magpylib", reason="the reference field needs the sensing "
                                                   "extra (pip install '.[sensing]')")
    pts = _outside_points(40, seed=3)
    pts = pts[np.linalg.norm(pts, axis=1) > 25 * MM]
    nr, nz = 12, 24
    radii = COIL.inner_radius + (np.arange(nr) + 0.5) / nr * (COIL.outer_radius -
                                                               COIL.inner_radius)
    zs = -COIL.height / 2 + (np.arange(nz) + 0.5) / nz * COIL.height
    current = COIL.ampere_turns / (nr * nz)
    loops = [magpy.current.Circle(current=current, diameter=2 * r, position=(0, 0, z))
             for r in radii for z in zs]
    ref = magpy.Collection(*loops).getB(pts)
    rel = np.linalg.norm(coil_field(COIL, pts) - ref, axis=1) / np.linalg.norm(ref, axis=1)
    assert rel.max() < 2e-3                      # midpoint rule, O(h²)


def test_cel_is_legendres_complete_integrals():
    kc = np.linspace(0.01, 1.0, 50)
    m = 1 - kc ** 2
    np.testing.assert_allclose(cel(kc, 1.0, 1.0, 1.0), ellipk(m), rtol=1e-13)
    np.testing.assert_allclose(cel(kc, 1.0, 1.0, kc ** 2), ellipe(m), rtol=1e-13)


def test_a_thin_solenoid_on_its_axis():
    a, b, K = 5 * MM, 8 * MM, 1000.0
    z = np.linspace(-30, 30, 61) * MM
    br, bz = solenoid_field(a, b, K, np.zeros_like(z), z)
    exact = MU0 * K / 2 * ((z + b) / np.hypot(z + b, a) - (z - b) / np.hypot(z - b, a))
    np.testing.assert_allclose(bz, exact, rtol=1e-12)
    np.testing.assert_allclose(br, 0.0, atol=1e-18)


def test_far_away_the_coil_is_its_dipole():
    r1, r2 = COIL.inner_radius, COIL.outer_radius
    moment = COIL.ampere_turns * np.pi * (r2 ** 3 - r1 ** 3) / (3 * (r2 - r1))
    rng = np.random.default_rng(1)
    u = rng.normal(size=(20, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    d = 10.0                          # m: the next multipole is (size/d)² ≈ 1e-6 of it
    B = coil_field(COIL, u * d)
    dip = MU0 / (4 * np.pi) * moment * (3 * u * u[:, 2:3] - [0, 0, 1]) / d ** 3
    np.testing.assert_allclose(B, dip, rtol=1e-5, atol=1e-5 * np.abs(dip).max())


def test_maxwell_outside_the_winding():
    pts = _outside_points(30, seed=2)
    h = 1e-6
    grad = np.zeros((len(pts), 3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        grad[:, :, k] = (coil_field(COIL, pts + e) - coil_field(COIL, pts - e)) / (2 * h)
    scale = np.abs(grad).max(axis=(1, 2))
    div = np.trace(grad, axis1=1, axis2=2)
    curl = np.stack([grad[:, 2, 1] - grad[:, 1, 2], grad[:, 0, 2] - grad[:, 2, 0],
                     grad[:, 1, 0] - grad[:, 0, 1]], axis=1)
    assert np.all(np.abs(div) < 1e-6 * scale)
    assert np.all(np.linalg.norm(curl, axis=1) < 1e-6 * scale)


def test_the_radial_rule_converges():
    """Spectrally: 1 mm from the winding 6 nodes reach 1e-6, at a sensor's 20+ mm 1e-8."""
    pts = _outside_points(200, seed=4)
    fine = coil_field(COIL, pts, nodes=40)
    rel = [np.linalg.norm(coil_field(COIL, pts, nodes=n) - fine, axis=1)
           / np.linalg.norm(fine, axis=1) for n in (2, 4, 6)]
    err = [e.max() for e in rel]
    assert err[0] > err[1] > err[2] and err[2] < 1e-6
    assert rel[2][np.linalg.norm(pts, axis=1) > 20 * MM].max() < 1e-8


def test_a_moved_and_turned_coil_is_the_same_field_moved_and_turned():
    from scipy.spatial.transform import Rotation
    R = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
    c = np.array([0.01, -0.02, 0.005])
    pts = _outside_points(50, seed=5)
    moved = coil_field_at(COIL, c, R[:, 2], c + pts @ R.T, gain=np.full(len(pts), 1.1))
    np.testing.assert_allclose(moved, 1.1 * coil_field(COIL, pts) @ R.T, rtol=1e-10,
                               atol=1e-16)
