"""The slice model's couplings against plate theory and their own limits, and ISO 6336-1's face
load factor."""

from __future__ import annotations

import numpy as np
import pytest

from gearstiff.fem.elasticity import ElasticBody
from gearstiff.fem.mesh import Loop, MeshRequest, mesh_domain
from gearstiff.fem.slice import _series_compliance, pasternak_shear, prismatic_energies
from gearstiff.geometry.errors import GearstiffError
from gearstiff.geometry.specs import Material
from gearstiff.rom.stiffness.iso_face_load import (
    face_load_factor_from_distribution,
    iso_face_load_factor,
)

STEEL = Material("steel", 200e9, 0.3, 7800)


def _strip_shear(h: float, t: float) -> tuple[float, float]:
    loop = Loop(np.array([[0.0, 0.0], [h, 0.0], [h, t], [0.0, t]]),
                ("bottom", "tip", "top", "clamp"))
    mesh = mesh_domain(MeshRequest((loop,), size_max=t / 4), use_cache=False)
    body = ElasticBody(mesh, STEEL, ["clamp"], thickness_m=1.0)
    d = np.unique(body.basis.get_dofs(body.skmesh.boundaries["tip"]).flatten())
    d = d[body.dof_comp[d] == 1]
    f = np.zeros(body.n_dofs)
    f[d] = 1.0 / d.size
    u = body.solve(f)
    defl = float(u @ (body.K @ u))  # unit load: the work-conjugate deflection
    D = 200e9 * t**3 / (12 * (1 - 0.3**2))
    return pasternak_shear(body, u / defl) / (D / h), (1.0 / defl) / (3 * D / h**3)


def test_shear_layer_of_a_thin_cantilever_strip_tends_to_kirchhoff_plate_theory() -> None:
    """Kirchhoff plate, w = f(x) g(z), f the cantilever tip-load shape: k_s = D (12/5 - 3 nu)/h;
    the 3D reduction lies below it (Kirchhoff's u_z is one admissible V) and its error falls
    like the thickness ratio t / h."""
    exact = 12 / 5 - 3 * 0.3
    e20, _ = _strip_shear(0.02, 0.001)
    e40, kw40 = _strip_shear(0.02, 0.0005)
    assert e20 < e40 < exact
    assert exact - e40 < 0.03 * exact
    assert (exact - e20) / (exact - e40) == pytest.approx(2.0, rel=0.25)
    assert kw40 == pytest.approx(1.0, rel=0.005)  # Euler-Bernoulli tip stiffness 3 D / h^3


def _strip(h: float, t: float, width: float, plane: str = "strain"):
    loop = Loop(np.array([[0.0, 0.0], [h, 0.0], [h, t], [0.0, t]]),
                ("bottom", "tip", "top", "clamp"))
    mesh = mesh_domain(MeshRequest((loop,), size_max=t / 4), use_cache=False)
    body = ElasticBody(mesh, STEEL, ["clamp"], thickness_m=width, plane=plane)
    d = np.unique(body.basis.get_dofs(body.skmesh.boundaries["tip"]).flatten())
    d = d[body.dof_comp[d] == 1]
    f = np.zeros(body.n_dofs)
    f[d] = 1.0 / d.size
    return body, f


def test_face_width_harmonics_tend_to_the_pasternak_layer_at_long_waves() -> None:
    """The Kantorovich reduction is exact to second order in the wavenumber (the mode's change
    is O(k^2), its energy O(k^4)): 1/d(k) = k_w + k_s k^2 + O(k^4), with d(k) the energy
    deflection of harmonic k = m pi / b and k_s the Pasternak coefficient of the same field.
    (On a gear tooth loaded at its flank the series falls below the layer already at the
    tooth's own wavenumber: ``benchmarks/fe3d.py``.)"""
    b = 1.0  # k h = 0.06 and 0.13 for m = 1, 2 on a 20 mm strip
    body, f = _strip(0.02, 0.002, b)
    e = prismatic_energies(body, f, n_harmonics=2)[:, 0]
    u = body.solve(f)
    ks = pasternak_shear(body, u / e[0])  # per unit width for a unit structural deflection
    k1, k2 = np.pi / b, 2 * np.pi / b
    s1, s2 = (1 / e[2] - 1 / e[0]) / k1**2 / b, (1 / e[3] - 1 / e[0]) / k2**2 / b
    # Richardson: remove the k^4 term
    assert (4 * s1 - s2) / 3 == pytest.approx(ks, rel=2e-3)
    # the next term is the strip's plate bending along the face: stiffer than the layer
    assert ks < s1 < s2
    assert e[2] < e[0] and e[3] < e[2]


def test_thickness_stretch_tends_to_plane_stress_when_thin_and_plane_strain_when_wide() -> None:
    """Kane-Mindlin's u_z = s W(x, y): the shear term mu b^2/12 |grad W|^2 vanishes for a thin
    body (W free: sigma_zz = 0, plane stress) and pins W = 0 for a wide one (plane strain)."""
    h, t = 0.02, 0.002
    for width, plane in ((1e-5, "stress"), (50.0, "strain")):
        body, f = _strip(h, t, width)
        e_ps, e_km = prismatic_energies(body, f, n_harmonics=0)[:, 0]
        ref, fr = _strip(h, t, width, plane)
        e_ref = float(fr @ ref.solve(fr))
        assert e_km == pytest.approx(e_ref, rel=2e-3, abs=0.0)
    body, f = _strip(h, t, 0.01)
    e_ps, e_km = prismatic_energies(body, f, n_harmonics=0)[:, 0]
    st, fs = _strip(h, t, 0.01, "stress")
    assert e_ps < e_km < float(fs @ st.solve(fs))


def test_series_compliance_uniform_term_and_local_limit() -> None:
    """A uniform slice load deflects by c_0 w; equal compliances in every term are a local
    (diagonal) compliance; the matrix is symmetric positive semi-definite, of the rank of its
    positive terms when the tail is not local (Weber's term makes the slice matrix definite)."""
    b, n = 0.02, 40
    z = -0.5 * b + b / n * (np.arange(n) + 0.5)
    c = np.array([3e-11, 1.5e-11, 0.6e-11, 0.2e-11, -0.1e-11])
    C = _series_compliance(c, b, z)
    W = 1.0e4
    assert C @ np.full(n, W / n) == pytest.approx(np.full(n, c[0] * W / b), rel=1e-9,
                                                  abs=0.0)
    ev = np.linalg.eigvalsh(C)
    assert np.allclose(C, C.T) and ev.min() > -1e-12 * ev.max()
    assert int(np.sum(ev > 1e-9 * ev.max())) == 4
    assert np.allclose(_series_compliance(np.full(6, 2e-11), b, z), np.eye(n) * 2e-11 * n / b)


def test_iso_face_load_factor_method_c_by_hand() -> None:
    # w = 500 N/mm, c_gamma_alpha = 20 -> c_gamma_beta = 17; f_ma = 10 um, no modification:
    # F_betax = 10 (min 2.5), K = 1 + 10 * 17 / 1000
    r = iso_face_load_factor(500.0, 20.0, 10.0)
    assert r.K_H_beta == pytest.approx(1.17)
    assert r.whole_face_in_contact
    # crowning halves f_ma (B2 = 0.5); the minimum 0.005 w = 2.5 um then rules for 4 um
    assert iso_face_load_factor(500.0, 20.0, 4.0, modification="crowning").F_beta_x_um == 2.5
    # beyond K = 2 the load does not cover the face: sqrt(2 F c / w)
    big = iso_face_load_factor(100.0, 20.0, 30.0)
    assert big.K_H_beta == pytest.approx(np.sqrt(2 * 30 * 17 / 100))
    assert not big.whole_face_in_contact
    with pytest.raises(GearstiffError, match="modification"):
        iso_face_load_factor(500.0, 20.0, 4.0, modification="twist")


def test_face_load_factor_of_a_distribution_is_peak_over_mean() -> None:
    z = np.linspace(-1, 1, 5)
    assert face_load_factor_from_distribution(np.array([1, 2, 3, 2, 1.0]), z) == \
        pytest.approx(3 / 1.8)
