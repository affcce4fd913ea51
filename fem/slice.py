"""Thin-slice model of a gear pair across its face width, from the 2D FE.

The face is cut into ``n`` slices (Ajmi and Velex, "A model for simulating the quasi-static and
dynamic behaviour of solid wide-faced spur and helical gears", Mech. Mach. Theory 40, 2005:
the contact lines discretised into slices, each with the elastic behaviour of a plane tooth
section, coupled across the face). Each slice of each tooth pair carries

- a local **Hertzian** compliance, not coupled across the face: Weber's line-contact
  approach of a tooth (Weber, "The deformation of loaded gears and the effect on their
  load-carrying capacity", DSIR Sponsored Research (Germany) Report 3, 1949; the per-body form
  of Johnson, *Contact Mechanics*, 1985, eq. 5.36, with the depth the half tooth thickness at
  the contact), ``d_H,i / w = (2 (1 - nu^2) / (pi E)) (ln(2 h_i / a) - nu / (2 (1 - nu)))``,
  ``a = sqrt(4 w R* / (pi E*))``, secant in the slice's own line load w, and
- the **structural** compliance of each body (tooth bending, shear, fillet foundation, rim),
  from the 2D plane-strain FE of the pair at the position (:mod:`gearstiff.fem.twobody`, the
  same in-plane mesh as the 3D model): the 2D deflection split between the two bodies by their
  strain energies, less the Hertzian part.

The slices are coupled through the structural part, in one of two ways (``coupling``):

- ``"fourier"`` (default): influence coefficients across the face of each body, extruded
  through the width, by the **semi-analytical finite element method** for prismatic solids
  (Zienkiewicz and Taylor, *The Finite Element Method*, vol. 1, 5th ed., 2000, chapter 15,
  "Semi-analytical finite element processes"; Cheung, *Finite Strip Method in Structural
  Analysis*, 1976). With ``z'`` from one face, ``k_m = m pi / b`` and the ends held by
  frictionless diaphragms, ``u = (U_m cos k_m z', V_m sin k_m z')`` separates 3D elasticity
  into one 2D problem per harmonic on the section (scikit-fem, P2; bilinear form in
  :class:`_Prismatic`). Each body's response to a pair's own 2D contact forces f at harmonic m
  gives the energy deflection ``d_m = f^T K_m^-1 f / W^2``, and the structural compliance per
  unit width of the harmonic ``c_m = c_0 + b (d_m - d_0)`` (the local part of the nodal load
  cancels in the difference). The uniform term (m = 0) is not plane strain at free end faces:
  it takes the **thickness-stretch** mode of Kane and Mindlin ("High-frequency extensional
  vibrations of plates", J. Appl. Mech. 23, 1956), ``u = (U, s W)`` with s across the face,
  which tends to plane stress for a thin body and to plane strain for a wide one; its
  coupling to the even harmonics through the shear ``s grad W`` is neglected. A piecewise
  constant slice load is expanded in the cosines; the slice deflections are the slice means
  of the series. Harmonics above :data:`N_HARMONICS` keep the last one's compliance as a local
  term, and a harmonic's structural compliance is not taken below zero (at high wavenumber the
  2D field's own contact term shrinks too; Weber's term holds the local compliance).
- ``"pasternak"``: a **Winkler** stiffness per unit width ``1 / c_0`` with a **Pasternak shear
  layer** per body (Pasternak 1954; ``q = k_w d - k_s d''``) whose coefficient follows from the
  variational (Kantorovich) reduction of 3D elasticity of the extruded section (Vlasov and
  Leontiev, *Beams, Plates and Shells on Elastic Foundations*, 1966, chapter 1): with
  ``u = (U_x g(z), U_y g(z), V(x, y) g'(z))``, U the 2D plane-strain field normalised to a unit
  structural deflection,

      k_s = min_V  int_A mu |U + grad V|^2 - 2 lambda (div U) V  dA,   V = 0 on the support,

  a 2D scalar problem solved on the body's mesh (P2). For a thin cantilever strip of thickness
  t and length h under a tip load this gives Kirchhoff plate theory's ``k_s = D (12/5 - 3 nu)
  / h`` (``tests/test_slice_model.py``). It is exact only to second order in the wavenumber:
  a crowned load varies across the face on the scale of the tooth, where it over-stiffens the
  coupling and peaks the load (``benchmarks/fe3d.py`` records both against the 3D FE). Its
  aligned value is plane strain.

The two bodies of a pair act in series; the lead gaps (:func:`gearstiff.geometry.lead.
lead_gap`) and the pair's profile gap enter each slice's gap; the loads follow from the same
contact QP as the FE (:func:`gearstiff.fem.contact.solve_contact_qp`), with the rigid approach
on the line of action as its multiplier.

What it leaves out, stated: the coupling of two loaded tooth pairs through the gear bodies
beyond what the 2D secant stiffness of each pair at its 2D share contains; the end faces'
boundary layer beyond the linear thickness stretch.
"""

from __future__ import annotations

import logging
import math
import time
import weakref
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from gearstiff.fem.contact import solve_contact_qp
from gearstiff.geometry.errors import GearstiffError, SolverError
from gearstiff.geometry.lead import LeadModification, Misalignment, lead_gap

log = logging.getLogger(__name__)

__all__ = ["COUPLINGS", "N_HARMONICS", "SliceModel", "SlicePosition", "pasternak_shear",
           "prismatic_energies", "slice_position"]

#: Load levels (times the mean line load) at which the 2D FE is solved for the secant law.
_LOAD_LEVELS = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0)

#: Harmonics of the face-width series solved on the section (the structural compliance of
#: higher ones is taken as the last one's, local): on the reference sun-planet pair the
#: stiffness and the peak load change by < 0.2 % from 6 to 24 harmonics.
N_HARMONICS = 6

#: Ways of coupling the slices across the face (module docstring).
COUPLINGS = ("fourier", "pasternak")


def pasternak_shear(body, U: np.ndarray) -> float:
    """Pasternak shear-layer coefficient k_s (N) of a 2D body's displacement mode U.

    ``k_s = min_V int mu |U + grad V|^2 - 2 lambda div(U) V dA`` with V = 0 on the clamped
    boundary (module docstring), U a vector P2 field of the body's basis, dimensionless (a
    displacement per unit contact deflection). ``body`` is a plane-strain
    :class:`gearstiff.fem.elasticity.ElasticBody` (its lambda and mu are the 3D Lame
    constants).
    """
    from skfem import Basis, BilinearForm, ElementTriP2, ElementVector, Functional, LinearForm
    from skfem.helpers import div, dot, grad

    if body.plane != "strain":
        raise GearstiffError(f"body.plane = {body.plane!r}: the reduction starts from plane "
                             "strain (the long-wave limit of the extruded body)")
    lam, mu = body.lam, body.mu
    vb = Basis(body.skmesh, ElementVector(ElementTriP2()), intorder=4)
    if vb.N != U.size:
        raise GearstiffError(f"U has {U.size} values, the body's basis {vb.N}")
    sb = vb.with_element(ElementTriP2())
    Uh = vb.interpolate(U)
    A = BilinearForm(lambda u, v, w: mu * dot(grad(u), grad(v))).assemble(sb)
    rhs = LinearForm(lambda v, w: -mu * dot(w.U, grad(v)) + lam * div(w.U) * v).assemble(
        sb, U=Uh)
    fixed = np.unique(np.concatenate([sb.get_dofs(body.skmesh.boundaries[t]).flatten()
                                      for t in _fixed_tags(body)]))
    free = np.setdiff1d(np.arange(sb.N), fixed)
    V = np.zeros(sb.N)
    import scipy.sparse.linalg as spla

    V[free] = spla.spsolve(sp.csc_matrix(A[free][:, free]), rhs[free])
    Vh = sb.interpolate(V)
    val = Functional(lambda w: mu * dot(w.U + grad(w.V), w.U + grad(w.V))
                     - 2.0 * lam * div(w.U) * w.V).assemble(sb, U=Uh, V=Vh)
    return float(val)


def _fixed_tags(body) -> list[str]:
    bd = body.skmesh.boundaries
    tags = [t for t in ("bore", "outer_rim", "clamp") if t in bd]
    if not tags:
        raise GearstiffError(f"no clamped boundary among {sorted(bd)}")
    return tags


class _Prismatic:
    """Semi-analytical operators of a plane-strain body extruded through its width b.

    Per unit of ``b / 2`` (the z-integral of cos^2 and sin^2), with ``k = m pi / b``:

    - harmonic m >= 1, ``u = (U cos kz', V sin kz')``:
      ``a = int lambda (div U + k V)(div U' + k V') + 2 mu eps(U):eps(U') + 2 mu k^2 V V'
      + mu (grad V - k U).(grad V' - k U') dA`` (Zienkiewicz and Taylor 2000, ch. 15);
    - the uniform term with the thickness stretch ``u = (U, s W)``, s in [-b/2, b/2]:
      ``a = int lambda (div U + W)(div U' + W') + 2 mu eps(U):eps(U') + 2 mu W W'
      + mu (b^2 / 12) grad W . grad W' dA`` (Kane and Mindlin 1956),

    both times the body's thickness as its plane-strain K is. U and V (W) are held on the
    body's clamped boundary, at every z as in the 3D FE. Factorisations are kept per harmonic:
    they do not depend on the position.
    """

    def __init__(self, body) -> None:
        from skfem import Basis, BilinearForm, ElementTriP2, ElementVector
        from skfem.helpers import div, dot, grad

        if body.plane != "strain":
            raise GearstiffError(f"body.plane = {body.plane!r}: the prismatic harmonics start "
                                 "from plane strain (the 3D Lame constants)")
        if body.cyclic is not None:
            raise GearstiffError("a cyclic sector has no prismatic harmonics here: the slice "
                                 "model takes whole gear bodies")
        lam, mu, t = body.lam, body.mu, body.thickness_m
        vb = Basis(body.skmesh, ElementVector(ElementTriP2()), intorder=4)
        if vb.N != body.n_dofs:
            raise GearstiffError(f"the body's basis has {body.n_dofs} DOFs, P2 {vb.N}")
        sb = vb.with_element(ElementTriP2())
        self.b = t
        self.K0 = body.K.tocsr()
        self.UU2 = BilinearForm(lambda u, v, w: mu * dot(u, v)).assemble(vb) * t
        self.UV1 = BilinearForm(lambda u, v, w: lam * div(u) * v
                                - mu * dot(u, grad(v))).assemble(vb, sb) * t
        self.VV0 = BilinearForm(lambda u, v, w: mu * dot(grad(u), grad(v))).assemble(sb) * t
        self.VV2 = BilinearForm(lambda u, v, w: (lam + 2.0 * mu) * u * v).assemble(sb) * t
        self.UW = BilinearForm(lambda u, v, w: lam * div(u) * v).assemble(vb, sb) * t
        nU, nV = vb.N, sb.N
        fixV = np.unique(np.concatenate([sb.get_dofs(body.skmesh.boundaries[tag]).flatten()
                                         for tag in _fixed_tags(body)]))
        free = np.ones(nU + nV, dtype=bool)
        free[body.fixed] = False
        free[nU + fixV] = False
        self.free = np.flatnonzero(free)
        self.nU = nU
        self.body = body
        self._factors: dict = {}

    def _factor(self, key):
        import scipy.sparse.linalg as spla

        f = self._factors.get(key)
        if f is None:
            if key == "km":
                VV = self.VV2 + (self.b**2 / 12.0) * self.VV0
                K = sp.bmat([[self.K0, self.UW.T], [self.UW, VV]])
            else:
                k = key * math.pi / self.b
                K = sp.bmat([[self.K0 + k * k * self.UU2, k * self.UV1.T],
                             [k * self.UV1, self.VV0 + k * k * self.VV2]])
            K = sp.csc_matrix(K)[self.free][:, self.free]
            # symmetric positive definite: SuperLU in symmetric mode, as fem.factor does (only
            # solves are needed here, not its sparse half-solves)
            f = self._factors[key] = spla.splu(K.tocsc(), permc_spec="MMD_AT_PLUS_A",
                                               diag_pivot_thresh=0.0,
                                               options={"SymmetricMode": True})
        return f

    def energies(self, F: np.ndarray, key) -> np.ndarray:
        """``f^T K^-1 f`` per column of F (N, n) of in-plane nodal forces: ``key`` "ps" plane
        strain, "km" the thickness stretch, an integer m >= 1 the harmonic m."""
        if key == "ps":
            X = self.body.solve(F)
            return np.einsum("ij,ij->j", F, X)
        rhs = np.zeros((self.free.size, F.shape[1]))
        sel = self.free < self.nU
        rhs[sel] = F[self.free[sel]]
        X = self._factor(key).solve(rhs)
        return np.einsum("ij,ij->j", rhs, X)


_PRISMATIC: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def prismatic_energies(body, F: np.ndarray, n_harmonics: int = N_HARMONICS) -> np.ndarray:
    """Energy deflections ``f^T K^-1 f`` (m/N times N^2) of ``body`` under the columns of F.

    Rows: plane strain, the Kane-Mindlin thickness stretch, then harmonics 1..n_harmonics
    (class :class:`_Prismatic`). The operators of a body are assembled and factorised once
    per process and reused at every position.
    """
    F = np.asarray(F, dtype=float)
    if F.ndim == 1:
        F = F[:, None]
    op = _PRISMATIC.get(body)
    if op is None:
        op = _PRISMATIC[body] = _Prismatic(body)
    keys = ["ps", "km", *range(1, int(n_harmonics) + 1)]
    return np.array([op.energies(F, key) for key in keys])


@dataclass(frozen=True, eq=False)
class SlicePosition:
    """One position of the slice model (fields as :class:`gearstiff.fem.fe3d.Fe3dPosition`).

    Attributes
    ----------
    theta, k, lte, nlte : float
    share : ndarray (n_pairs,)
    z_m : ndarray (n,)
        Slice centres, m from mid-face.
    load_N_m : ndarray (n_pairs, n)
        Load per unit face width per tooth pair, N/m.
    peak_N_m, centroid_m : float
    centroid_pair_m : ndarray (n_pairs,)
    k_w_N_m2, k_s_N : ndarray (n_pairs, 2)
        Structural Winkler stiffness per unit width and shear-layer coefficient of the driver
        and driven body per tooth pair (0 where the pair carries no 2D load).
    iterations : int
        Fixed-point iterations of the load-dependent Hertzian compliance.
    solve_time_s : float
        Wall time of the slice solve (the 2D data excluded).
    coupling : str
        How the slices were coupled (:data:`COUPLINGS`).
    """

    theta: float
    k: float
    lte: float
    nlte: float
    share: np.ndarray
    z_m: np.ndarray
    load_N_m: np.ndarray
    peak_N_m: float
    centroid_m: float
    centroid_pair_m: np.ndarray
    k_w_N_m2: np.ndarray
    k_s_N: np.ndarray
    iterations: int
    solve_time_s: float
    coupling: str = "fourier"


@dataclass(eq=False)
class SliceModel:
    """The 2D data of one position, ready for slice solves with any lead gaps.

    Attributes
    ----------
    pair : GearPair
    theta : float
    face_width_m : float
    torque_Nm : float
    loaded : ndarray of bool (n_pairs,)
        Tooth pairs that carry load in the 2D solution (the others stay open).
    profile_gap_m : ndarray (n_pairs,)
        Rigid no-load gap of each pair's profiles at theta, m.
    secant : ndarray (n_pairs, n_levels)
        2D deflection per unit line load of each pair at the load levels, m^2/N.
    levels_N_m : ndarray (n_pairs, n_levels)
        Each pair's own line load at the levels of the secant table, N/m.
    body_split : ndarray (n_pairs, 2)
        Fraction of the pair's deflection in the driver and in the driven body (from the
        strain energies of the position's 2D fields; the same for every pair).
    k_s_N : ndarray (n_pairs, 2)
        Pasternak shear-layer coefficient of each body per tooth pair, N.
    c_struct_m2_N : ndarray (n_pairs, 2)
        Plane-strain structural compliance per unit width of each body per pair, m^2/N.
    c_harmonic_m2_N : ndarray (n_pairs, 2, N_HARMONICS + 1)
        Structural compliance per unit width of each body per pair for the uniform term (with
        the thickness stretch) and the harmonics 1.. of the face-width series, m^2/N (module
        docstring; not clipped).
    """

    pair: object
    theta: float
    face_width_m: float
    torque_Nm: float
    loaded: np.ndarray
    profile_gap_m: np.ndarray
    secant: np.ndarray
    levels_N_m: np.ndarray
    body_split: np.ndarray
    k_s_N: np.ndarray
    tooth_pairs: list
    c_struct_m2_N: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    hertz: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    on_path: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    timings: dict = field(default_factory=dict)
    c_harmonic_m2_N: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 1)))

    def hertz_compliance(self, j: int, w: np.ndarray, body: int | None = None) -> np.ndarray:
        """Local Hertzian deflection per unit line load of pair j at line loads ``w`` (N/m),
        m^2/N (module docstring): of the driver (``body`` 0), of the driven gear (1), or of
        both (None)."""
        R, e_star, k, nu = self.hertz[j, 0], self.hertz[j, 1], self.hertz[j, 2], self.hertz[j, 3]
        depths = tuple(self.depths_m[j]) if body is None else (self.depths_m[j][body],)
        out = np.zeros(np.shape(w))
        if not self.on_path[j]:
            # a pair outside the rigid path touches under load only (a tip corner of an
            # internal pair): no line contact, its 2D secant holds its whole local compliance
            return out
        a = np.sqrt(4.0 * np.maximum(w, 1e-12) * R / (math.pi * e_star))
        for h in depths:
            out = out + (2.0 * k / math.pi) * (np.log(2.0 * h / a) - nu / (2.0 * (1.0 - nu)))
        return out

    def solve(self, n_slices: int = 40, driver_lead: LeadModification | None = None,
              driven_lead: LeadModification | None = None,
              misalignment: Misalignment | None = None, max_iter: int = 30,
              tol: float = 1e-6, coupling: str = "fourier") -> SlicePosition:
        """Load distribution across the face (module docstring), milliseconds per call."""
        if int(n_slices) != n_slices or n_slices < 2:
            raise GearstiffError(f"n_slices = {n_slices!r} must be an integer >= 2")
        if coupling not in COUPLINGS:
            raise GearstiffError(f"coupling = {coupling!r} is not one of {COUPLINGS}")
        t0 = time.perf_counter()
        n = int(n_slices)
        b = self.face_width_m
        dz = b / n
        z = -0.5 * b + dz * (np.arange(n) + 0.5)
        pair = self.pair
        lead = lead_gap(z, driver_lead, pair.driver.face_width, driven_lead,
                        pair.driven.face_width, misalignment)
        jl = np.flatnonzero(self.loaded)
        W = self.torque_Nm / pair.driver.base_radius
        Lap = sp.diags([np.r_[1.0, 2.0 * np.ones(n - 2), 1.0], -np.ones(n - 1), -np.ones(n - 1)],
                       [0, 1, -1]).toarray()
        gap = np.concatenate([self.profile_gap_m[j] + lead for j in jl])
        w_line = np.full((jl.size, n), W / b / max(jl.size, 1))
        for j_i, j in enumerate(jl):  # start from the 2D shares
            w_line[j_i] = self._share2d[j] * W / b
        structural = []  # load-independent: built once
        for j in jl:
            Cs = np.zeros((n, n))
            for bi in range(2):
                if coupling == "pasternak":
                    K = (np.diag(np.full(n, dz / self.c_struct_m2_N[j, bi]))
                         + (self.k_s_N[j, bi] / dz) * Lap)
                    Cs += np.linalg.inv(K)
                else:
                    Cs += _series_compliance(self.c_harmonic_m2_N[j, bi], b, z)
            structural.append(Cs)
        it = 0
        F = None
        for it in range(1, max_iter + 1):
            blocks = []
            for j_i, j in enumerate(jl):
                floor = 1e-3 * W / b  # an unloaded slice: the secant of a very small load
                Cj = structural[j_i] + np.diag(
                    self.hertz_compliance(j, np.maximum(w_line[j_i], floor)) / dz)
                blocks.append(Cj)
            C = _block_diag(blocks)
            sol = solve_contact_qp(C, gap, np.ones(gap.size), W)
            Fn = sol.force_N.reshape(jl.size, n)
            new = Fn / dz
            if F is not None and np.max(np.abs(new - w_line)) <= tol * W / b:
                w_line = new
                F = Fn
                break
            w_line = 0.5 * (w_line + new) if it > 10 else new
            F = Fn
        else:
            raise SolverError(f"slice model at theta = {self.theta!r} rad: the load-dependent "
                              f"stiffness did not settle in {max_iter} iterations")
        npairs = len(self.tooth_pairs)
        load = np.zeros((npairs, n))
        load[jl] = F / dz
        nlte = float(np.min(gap)) if gap.size else 0.0
        lte = float(sol.approach)
        if not lte - nlte > 0:
            raise SolverError(f"slice model at theta = {self.theta!r} rad: LTE - NLTE = "
                              f"{lte - nlte!r} m is not positive")
        tot = load.sum(axis=0)
        cp = np.full(npairs, np.nan)
        for j in jl:
            if load[j].sum() > 0:
                cp[j] = float(load[j] @ z / load[j].sum())
        with np.errstate(divide="ignore"):
            kw = np.where(self.c_struct_m2_N > 0, 1.0 / self.c_struct_m2_N, 0.0)
        return SlicePosition(
            theta=self.theta, k=W / (lte - nlte), lte=lte, nlte=nlte,
            share=load.sum(axis=1) * dz / W, z_m=z, load_N_m=load, peak_N_m=float(load.max()),
            centroid_m=float(tot @ z / tot.sum()), centroid_pair_m=cp, k_w_N_m2=kw,
            k_s_N=self.k_s_N.copy(), iterations=it, solve_time_s=time.perf_counter() - t0,
            coupling=coupling)


def _series_compliance(c: np.ndarray, b: float, z: np.ndarray) -> np.ndarray:
    """Slice compliance matrix (m/N) of a structural compliance per unit width given per term
    of the cosine series across the face (``c[0]`` uniform, ``c[m]`` harmonic m), for slices
    of equal width centred at z: ``C_st = sum_m alpha_m c_m phi_m(s) phi_m(t) / b`` with
    ``phi_m`` the slice mean of ``cos(m pi z' / b)`` and ``alpha`` 1 for m = 0, else 2; the
    harmonics beyond ``c``'s last keep its value as a local term ``c_inf / dz``."""
    n = z.size
    dz = b / n
    c = np.asarray(c, dtype=float)
    c_inf = max(float(c[-1]), 0.0)
    cc = np.maximum(c - c_inf, 0.0)
    m = np.arange(c.size)
    kk = m * math.pi / b
    lo, hi = z + 0.5 * b - 0.5 * dz, z + 0.5 * b + 0.5 * dz
    phi = np.ones((m.size, n))
    phi[1:] = (np.sin(kk[1:, None] * hi) - np.sin(kk[1:, None] * lo)) / (kk[1:, None] * dz)
    alpha = np.where(m == 0, 1.0, 2.0)
    return (phi.T * (alpha * cc / b)) @ phi + np.eye(n) * (c_inf / dz)


def _block_diag(blocks: list[np.ndarray]) -> np.ndarray:
    n = sum(b.shape[0] for b in blocks)
    out = np.zeros((n, n))
    i = 0
    for b in blocks:
        m = b.shape[0]
        out[i:i + m, i:i + m] = b
        i += m
    return out


def slice_position(model2d, theta: float, torque_Nm: float | None = None) -> SliceModel:
    """The slice model's 2D data at ``theta`` from a 2D contact model built in this process.

    ``model2d`` is a plane-strain :class:`gearstiff.fem.twobody.TwoBodyContact` whose bodies
    keep their factorisations (``processes=1``): the pair's 2D solution at the torque gives the
    shares; the 2D solution at the torques of :data:`_LOAD_LEVELS` gives each loaded pair's
    secant deflection per unit of its own line load; the displacement fields at the torque give
    the split between the bodies and each body's shear-layer coefficient
    (:func:`pasternak_shear`). With two loaded pairs both take the fields of the whole position
    (their modes are not separated).
    """
    t0 = time.perf_counter()
    A, B = model2d.driver, model2d.driven
    if A.body is None or B.body is None:
        raise GearstiffError("the slice model needs the 2D bodies' factorisations: build the 2D "
                             "model with processes=1")
    if A.plane != "strain":
        raise GearstiffError(f"the slice model starts from plane strain, not {A.plane!r}")
    pair = model2d.pair
    T = model2d.torque_Nm if torque_Nm is None else float(torque_Nm)
    t = float(min(pair.driver.face_width, pair.driven.face_width))
    W = T / pair.driver.base_radius
    base = model2d.solve(float(theta), torque_Nm=T)
    npairs = len(model2d.tooth_pairs)
    share = np.asarray(base.share, dtype=float)
    loaded = share > 1e-9
    if not loaded.any():
        raise SolverError(f"theta = {theta!r} rad: no tooth pair carries load in 2D")
    profile = np.full(npairs, np.inf)
    for c, g in pair.flank_gaps(float(theta)):
        for j, (ka, kb) in enumerate(model2d.tooth_pairs):
            if (ka, kb) == (c.driver_tooth, c.driven_tooth):
                profile[j] = float(g)
    # a pair off the rigid path that touches under load (the tip corners of an internal
    # pair): its no-load gap is the rigid rotation closing it at the 2D model's flank nodes
    off = np.flatnonzero(loaded & ~np.isfinite(profile))
    if off.size:
        geo = model2d.geometry(float(theta))
        ok = np.isfinite(geo.gap) & (geo.lever > 0)
        z1 = pair.driver.teeth
        for j in off:
            sel = ok & (A.surf_tooth == model2d.tooth_pairs[j][0] % z1)
            if sel.any():
                profile[j] = float(np.min(geo.gap[sel] / geo.lever[sel])) \
                    * pair.driver.base_radius
    factors = np.array(_LOAD_LEVELS)
    secant = np.zeros((npairs, factors.size))
    wl = np.zeros((npairs, factors.size))
    gmin = float(np.min(profile[loaded]))
    for li, f in enumerate(factors):
        s = model2d.solve(float(theta), torque_Nm=f * T)
        for j in np.flatnonzero(loaded):
            wl[j, li] = max(float(s.share[j]), 1e-12) * f * W / t
            # every loaded pair closes to the same rigid approach
            secant[j, li] = (s.lte - s.nlte - (profile[j] - gmin)) / wl[j, li]
    # body split and shear layers from the displacement fields at the torque: the deflection
    # of each body in the energy sense, d_b = u_b^T K_b u_b / W (Clapeyron), and the mode
    # U_b = u_b / d_b (a unit contact deflection)
    s = model2d.solve(float(theta), torque_Nm=T, with_fields=True)
    d = np.array([float(s.u_driver @ (A.body.K @ s.u_driver)) / W,
                  float(s.u_driven @ (B.body.K @ s.u_driven)) / W])
    if not np.all(d > 0):
        raise SolverError(f"theta = {theta!r} rad: a body's contact deflection is not positive")
    split = np.tile(d / d.sum(), (npairs, 1))
    out = SliceModel(pair, float(theta), t, T, loaded, np.where(np.isfinite(profile), profile,
                                                                  0.0),
                     secant, wl, split, np.zeros((npairs, 2)), list(model2d.tooth_pairs),
                     timings={})
    out._share2d = share  # type: ignore[attr-defined]
    _hertz_parameters(out, model2d, float(theta))
    c_struct = np.zeros((npairs, 2))
    ks = np.zeros((npairs, 2))
    mode_ks = np.array([pasternak_shear(A.body, s.u_driver / d[0]),
                        pasternak_shear(B.body, s.u_driven / d[1])])
    spread = []
    for j in np.flatnonzero(loaded):
        w_own = share[j] * W / t
        c_tot = float(np.interp(w_own, wl[j], secant[j]))
        for i in range(2):
            cH = float(out.hertz_compliance(j, np.array([w_own]), body=i)[0])
            c_struct[j, i] = split[j, i] * c_tot - cH
            if not c_struct[j, i] > 0:
                raise SolverError(f"theta = {theta!r} rad: the Hertzian compliance of body {i} "
                                  f"of pair {model2d.tooth_pairs[j]} exceeds its 2D compliance")
            # the mode normalised to a unit structural deflection: d_s = d c_s / c_total,i
            ks[j, i] = mode_ks[i] * (split[j, i] * c_tot / c_struct[j, i]) ** 2
        # linear structure: the 2D table less the Hertz law should not depend on the load
        cs_levels = secant[j] - out.hertz_compliance(j, wl[j])
        spread.append(float(np.ptp(cs_levels) / np.mean(cs_levels)))
    out.c_struct_m2_N = c_struct
    out.k_s_N = ks
    t1 = time.perf_counter()
    out.c_harmonic_m2_N = _harmonic_compliances(model2d, out, s, share * W)
    out.timings["slice_harmonics_s"] = time.perf_counter() - t1
    out.timings.update({"slice_2d_s": time.perf_counter() - t0,
                        "structural_spread_rel": max(spread) if spread else float("nan")})
    return out


def _harmonic_compliances(model2d, out: SliceModel, s, load_N: np.ndarray) -> np.ndarray:
    """Structural compliance per unit width of each body per loaded pair, uniform term (with
    the thickness stretch) and harmonics of the face-width series, from each pair's own 2D
    contact forces on the body at the position (module docstring), m^2/N."""
    npairs = len(out.tooth_pairs)
    c = np.zeros((npairs, 2, N_HARMONICS + 1))
    jl = np.flatnonzero(out.loaded)
    for bi, (G, u) in enumerate(((model2d.driver, s.u_driver), (model2d.driven, s.u_driven))):
        body = G.body
        if abs(body.thickness_m - out.face_width_m) > 1e-9 * out.face_width_m:
            raise GearstiffError(f"face width {body.thickness_m!r} m of body {bi} is not the "
                                 f"pair's common width {out.face_width_m!r} m: the face-width "
                                 "series needs equal widths")
        f = body.K @ u
        F = np.zeros((f.size, jl.size))
        for col, j in enumerate(jl):
            dofs = G.surf.dofs[G.surf_tooth == out.tooth_pairs[j][bi] % G.gear.teeth].ravel()
            F[dofs, col] = f[dofs]
        e = prismatic_energies(body, F) / load_N[jl] ** 2 * body.thickness_m
        for col, j in enumerate(jl):
            c[j, bi] = out.c_struct_m2_N[j, bi] + (e[1:, col] - e[0, col])
    return c


def _hertz_parameters(out: SliceModel, model2d, theta: float) -> None:
    """R*, E*, (1 - nu^2)/E, nu and the two depths (half tooth thicknesses at the contact)
    of each candidate pair at theta (Weber's formula, module docstring)."""
    pair = model2d.pair
    mat = model2d.driver.material
    E, nu = float(mat.youngs_modulus_Pa), float(mat.poisson_ratio)
    k = (1.0 - nu**2) / E
    e_star = 1.0 / (2.0 * k)
    n = len(model2d.tooth_pairs)
    hz = np.zeros((n, 4))
    depth = np.zeros((n, 2))
    on_path = np.zeros(n, dtype=bool)
    rb1, rb2 = pair.driver.base_radius, pair.driven.base_radius
    contacts = {c.driver_tooth: c for c in pair.contacts(theta)}
    for j, (ka, _kb) in enumerate(model2d.tooth_pairs):
        c = contacts.get(ka)
        if c is None:  # not in rigid contact: the start of the path
            s1 = pair.path_start
            r1, r2 = math.hypot(rb1, s1), math.hypot(rb2, pair.driven_roll(s1))
        else:
            r1, r2 = c.r_driver, c.r_driven
            on_path[j] = True
        rho1 = math.sqrt(max(r1 * r1 - rb1 * rb1, 0.0))
        rho2 = math.sqrt(max(r2 * r2 - rb2 * rb2, 0.0))
        inv_r = 1.0 / rho1 + (-1.0 if getattr(pair, "internal", False) else 1.0) / rho2
        hz[j] = (1.0 / inv_r, e_star, k, nu)
        depth[j] = (r1 * math.sin(float(pair.driver.half_angle(r1))),
                    r2 * math.sin(float(pair.driven.half_angle(r2))))
    out.hertz = hz
    out.on_path = on_path
    out.depths_m = depth  # type: ignore[attr-defined]


