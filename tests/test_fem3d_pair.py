"""3D FE of the reference sun-planet pair (fem.fe3d) at a coarse test mesh, and the slice model
(fem.slice) on the same in-plane meshes."""

from __future__ import annotations

import numpy as np
import pytest

from gearstiff.fem.convergence import QUALITIES
from gearstiff.fem.fe3d import Quality3D, build_fe3d_model, plane_reference
from gearstiff.fem.slice import slice_position
from gearstiff.fem.twobody import assemble_contact_model
from gearstiff.geometry.case import default_case
from gearstiff.geometry.errors import GearstiffError
from gearstiff.geometry.gearbox import rated_torque_Nm
from gearstiff.geometry.lead import LeadModification, Misalignment

#: Test mesh: in-plane twice the 2D "coarse" sizes, four quadratic elements across the face.
TEST_QUALITY = Quality3D("test", QUALITIES["coarse"].scaled(2.0), 4)


@pytest.fixture(scope="module")
def setup():
    case = default_case()
    pair = case.pair("sun_planet")
    T = rated_torque_Nm(case, "sun_planet")
    theta = 0.5 * sum(pair.single_zones[0])
    model = build_fe3d_model(pair, case.material, T, [theta], TEST_QUALITY)
    gA, gB = model.meta2d["bodies_2d"]
    meta = {k: v for k, v in model.meta2d.items() if k not in ("specs", "bodies_2d")}
    slices = slice_position(assemble_contact_model(pair, gA, gB, meta), theta, T)
    return case, pair, theta, model, slices


def _solve(model, theta, leads):
    model.leads = leads
    try:
        return model.solve(theta)
    finally:
        model.leads = (None, None, None)


def test_3d_stiffness_lies_between_plane_stress_and_plane_strain(setup) -> None:
    _, _, theta, model, _ = setup
    s = _solve(model, theta, (None, None, None))
    strain = plane_reference(model, theta, "strain").k
    stress = plane_reference(model, theta, "stress").k
    assert stress < s.k < strain
    assert s.share.sum() == pytest.approx(1.0, abs=1e-9)


def test_aligned_pair_loads_the_face_uniformly_away_from_the_ends(setup) -> None:
    _, pair, theta, model, _ = setup
    s = _solve(model, theta, (None, None, None))
    assert s.uniformity(margin_m=pair.driver.module) < 0.05
    assert abs(s.centroid_m) < 1e-9
    # consistent width weights: the load per width integrates to the normal load
    W = model.torque_Nm / pair.driver.base_radius
    assert float((s.load_N_m * model.width_weights_m).sum()) == pytest.approx(W, rel=1e-9)


def test_crowning_and_misalignment_move_the_load_as_their_gaps_say(setup) -> None:
    _, _, theta, model, _ = setup
    flat = _solve(model, theta, (None, None, None))
    crown = _solve(model, theta, (LeadModification(20e-6), None, None))
    mis = _solve(model, theta, (None, None, Misalignment(0.5e-3)))
    assert crown.k < flat.k and mis.k < flat.k
    q = crown.load_N_m.sum(axis=0)
    assert q[q.size // 2] == q.max() and np.allclose(q, q[::-1], rtol=1e-6)
    # the gap opens towards +z: the load moves to -z
    assert mis.centroid_m < -1e-4
    assert crown.nlte == pytest.approx(0.0, abs=1e-12)
    off = _solve(model, theta, (None, None, Misalignment(0.5e-3, 3e-6)))
    assert off.k == pytest.approx(mis.k, rel=1e-9)  # an offset only shifts the NLTE
    assert off.nlte - mis.nlte == pytest.approx(3e-6, rel=1e-6)


def test_the_model_solves_only_the_positions_it_was_built_for(setup) -> None:
    _, _, theta, model, _ = setup
    with pytest.raises(GearstiffError, match="not a position of the model"):
        model.solve(theta + 0.01)


def test_slice_model_of_an_aligned_pair_lies_between_plane_stress_and_plane_strain(setup) -> None:
    """Aligned, the face-width series leaves only its uniform term: the Kane-Mindlin thickness
    stretch, softer than plane strain and stiffer than plane stress; the Pasternak layer keeps
    the plane-strain 2D FE exactly. Both load the face uniformly."""
    _, _, theta, model, slices = setup
    strain = plane_reference(model, theta, "strain").k
    stress = plane_reference(model, theta, "stress").k
    past = slices.solve(40, coupling="pasternak")
    assert past.k == pytest.approx(strain, rel=1e-6)
    s = slices.solve(40)
    assert stress < s.k < strain
    for r in (s, past):
        q = r.load_N_m.sum(axis=0)
        assert np.ptp(q) < 1e-6 * q.mean()
    with pytest.raises(GearstiffError, match="coupling"):
        slices.solve(40, coupling="winkler")


def test_slice_model_follows_the_3d_fe_across_the_face(setup) -> None:
    """With 20 um of crowning and with a 10 um / 20 mm misalignment: total stiffness within 3 %,
    peak load per unit width within 10 % and the load centroid within 1 mm of the 3D FE's on
    the test mesh, the crowned distribution peaked at mid-face (the Pasternak layer peaks the
    crowned load 11 % above the 3D FE here)."""
    _, _, theta, model, slices = setup
    for leads in ((LeadModification(20e-6), None, None), (None, None, Misalignment(0.5e-3))):
        s3 = _solve(model, theta, leads)
        ss = slices.solve(40, leads[0], leads[1], leads[2])
        assert abs(ss.k - s3.k) < 0.03 * s3.k
        assert abs(ss.peak_N_m - s3.peak_N_m) < 0.10 * s3.peak_N_m
        assert abs(ss.centroid_m - s3.centroid_m) < 1e-3
        assert ss.k < slices.solve(40).k
    crowned = slices.solve(40, LeadModification(20e-6))
    q = crowned.load_N_m.sum(axis=0)
    assert q.argmax() in (19, 20) and q[0] < 0.5 * q.max()


def test_each_body_keeps_its_own_hertzian_share_of_the_2d_compliance(setup) -> None:
    """Body i's structural compliance is its share of the 2D secant less its own Weber term
    (its own depth h_i), so that the two bodies together give back the 2D compliance."""
    _, pair, _, _, slices = setup
    W = slices.torque_Nm / pair.driver.base_radius
    for j in np.flatnonzero(slices.loaded):
        w = np.array([slices._share2d[j] * W / slices.face_width_m])
        c_tot = float(np.interp(w[0], slices.levels_N_m[j], slices.secant[j]))
        h = [float(slices.hertz_compliance(j, w, body=i)[0]) for i in range(2)]
        # compliances are ~1e-11 m^2/N: no absolute tolerance
        assert h[0] + h[1] == pytest.approx(float(slices.hertz_compliance(j, w)[0]), rel=1e-12,
                                            abs=0.0)
        assert abs(h[0] - h[1]) > 1e-3 * h[0]  # sun and planet teeth differ in depth
        for i in range(2):
            assert slices.c_struct_m2_N[j, i] + h[i] == pytest.approx(
                slices.body_split[j, i] * c_tot, rel=1e-9, abs=0.0)
