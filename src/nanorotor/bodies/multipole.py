"""Quasi-static polarizability of a cluster of spheres by coupled multipoles (solid harmonics).

Method (Mackowski 1995; the classical Rayleigh-limit multipole method, here with exact
translation theorems):

* Outside sphere i (centre c_i, radius a_i) the potential is the applied one plus the field of
  irregular solid harmonics centred on every sphere,
  ``phi = -E.r + sum_i sum_{n>=1,m} O^i_nm Y_n^m(theta_i, phi_i) / r_i^(n+1)``
  (units with ``1/(4 pi eps0) = 1``, so a point dipole p has ``O_1 = p / (4 pi eps0)``).
* Near sphere j all sources but its own are re-expanded in regular harmonics
  ``sum L^j_nm r_j^n Y_n^m`` with the exact multipole-to-local translation theorem
  (L. Greengard and V. Rokhlin, Acta Numerica 6, 229 (1997); H. Cheng, L. Greengard and
  V. Rokhlin, J. Comput. Phys. 155, 468 (1999); harmonics
  ``Y_n^m = sqrt((n-|m|)!/(n+|m|)!) P_n^|m|(cos theta) e^(i m phi)`` without the Condon-Shortley
  phase; the translation is verified numerically in tests/test_bodies.py).
* Continuity of the potential and of eps dphi/dr on sphere j, for each (n, m), gives
  ``O^j_nm = -gamma_n a_j^(2n+1) L^j_nm`` with ``gamma_n = n (eps - 1) / (n eps + n + 1)``
  (gamma_1 a^3 is the Clausius-Mossotti polarizability of an isolated sphere).
  A perfect conductor has ``gamma_n = 1`` for n >= 1; conductors in contact form one body whose
  spheres exchange charge: then a monopole term (n = 0) per sphere, a common potential per
  connected set and zero net charge per set are added.
* Truncating at degree ``n <= lmax`` leaves a dense linear system in the scaled unknowns
  ``u_nm = O_nm / a^(n+1)``; the total dipole moment p = sum_i (dipole of O^i_1m + q_i c_i) gives
  the polarizability tensor, ``p = alpha E``.

Convergence in lmax is exponential for separated spheres (the rate is set by (a_i + a_j) /
|c_i - c_j|). For touching dielectric spheres the field is singular at the contact point and the
convergence slows as the contrast grows; measured for two equal touching spheres (relative error
of the tensor against lmax = 800, docs/bodies.md): eps = 1.458^2: 7e-4 at lmax = 4, 4e-7 at 16,
5e-10 at 32, 4e-14 at 64; eps = 10: 5e-5 at 32, 2e-9 at 128; eps = 100: 7e-4 at 128, 5e-6 at 400.
Touching perfect conductors that share charge converge at once (1e-8 at lmax = 25, against
4 zeta(3) and 3 zeta(3)/2). :func:`polarizability_converged` therefore refines lmax until two
truncations agree. Clusters whose centres lie on one line (all dimers) are axisymmetric: the
system splits by azimuthal order m and only m = 0 (field along the line) and m = 1 (across) are
needed, which makes lmax of several hundred cheap. Other clusters use the full (n, m) system
(dense, N (lmax + 1)^2 unknowns, capped at 4000).

Reference for the method: D. W. Mackowski, "Electrostatics analysis of radiative absorption by
sphere clusters in the Rayleigh limit: application to soot particles", Appl. Opt. 34, 3535
(1995).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .log_gamma import gammaln  # scipy's floats, without importing scipy.special

__all__ = [
    "MultipoleSolution",
    "solve_polarizability",
    "ConvergedPolarizability",
    "polarizability_converged",
    "translation_matrix",
    "solid_harmonic_basis",
    "collinear_axis",
]


# --------------------------------------------------------------------------------------------
# harmonics and translation
# --------------------------------------------------------------------------------------------


def solid_harmonic_basis(n, m, theta, phi) -> np.ndarray:
    """Y_n^m(theta, phi) = sqrt((n-|m|)!/(n+|m|)!) P_n^|m|(cos theta) e^(i m phi) (no
    Condon-Shortley phase; Y_n^-m = conj(Y_n^m)), from scipy's orthonormal harmonics."""
    from scipy.special import sph_harm_y  # here: a dimer's translations are on its axis

    n = np.asarray(n)
    m = np.asarray(m)
    sign = np.where(m > 0, (-1.0) ** np.abs(m), 1.0)
    return np.sqrt(4.0 * np.pi / (2 * n + 1)) * sign * sph_harm_y(n, m, theta, phi)


def _spherical(v: np.ndarray) -> tuple[float, float, float]:
    r = float(np.linalg.norm(v))
    theta = math.acos(max(-1.0, min(1.0, v[2] / r)))
    phi = math.atan2(v[1], v[0])
    return r, theta, phi


def translation_matrix(
    offset,
    radius_source: float,
    radius_target: float,
    target_nm: np.ndarray,
    source_nm: np.ndarray,
) -> np.ndarray:
    """Scaled multipole-to-local matrix T with v = T u (dimensionless, complex).

    ``offset`` = c_source - c_target; rows are the local orders (j, k) at the target, columns the
    multipole orders (n, m) of the source, both as integer arrays of shape (K, 2). Scaling:
    ``u_nm = O_nm / a_s^(n+1)``, ``v_jk = L_jk a_t^j``. Greengard & Rokhlin (1997):
    ``L_jk = sum O_nm i^(|k-m|-|k|-|m|) A_n^m A_j^k Y_(j+n)^(m-k)(alpha, beta)
    / ((-1)^n A_(j+n)^(m-k) rho^(j+n+1))``, ``A_n^m = (-1)^n / sqrt((n-m)! (n+m)!)``.
    """
    rho, alpha, beta = _spherical(np.asarray(offset, dtype=float))
    J = target_nm[:, 0][:, None]
    K = target_nm[:, 1][:, None]
    N = source_nm[:, 0][None, :]
    M = source_nm[:, 1][None, :]
    NN = J + N
    MU = M - K
    log_mag = (
        0.5
        * (
            gammaln(NN - MU + 1)
            + gammaln(NN + MU + 1)
            - gammaln(N - M + 1)
            - gammaln(N + M + 1)
            - gammaln(J - K + 1)
            - gammaln(J + K + 1)
        )
        + J * math.log(radius_target)
        + (N + 1) * math.log(radius_source)
        - (NN + 1) * math.log(rho)
    )
    phase = (1j) ** (np.abs(K - M) - np.abs(K) - np.abs(M)) * (-1.0) ** N
    if abs(math.sin(alpha)) < 1e-14:  # on the axis: Y_N^mu = delta_mu0 (+-1)^N
        pole = 1.0 if math.cos(alpha) > 0 else -1.0
        harm = np.where(MU == 0, pole**NN, 0.0)
    else:  # tabulate the (N, mu) values once, then gather
        nmax = int(NN.max())
        n_tab, mu_tab = np.meshgrid(np.arange(nmax + 1), np.arange(-nmax, nmax + 1), indexing="ij")
        valid = np.abs(mu_tab) <= n_tab
        table = np.zeros(n_tab.shape, dtype=complex)
        table[valid] = solid_harmonic_basis(n_tab[valid], mu_tab[valid], alpha, beta)
        harm = table[NN, MU + nmax]
    return np.exp(log_mag) * phase * harm


# --------------------------------------------------------------------------------------------
# the linear system
# --------------------------------------------------------------------------------------------


def _gamma(n: np.ndarray, permittivity: float) -> np.ndarray:
    if math.isinf(permittivity):
        return np.where(n >= 1, 1.0, 0.0)
    return n * (permittivity - 1.0) / (n * permittivity + n + 1.0)


def collinear_axis(centers: np.ndarray, rel_tol: float = 1e-12) -> np.ndarray | None:
    """Unit vector of the line through all centres, or None if they are not collinear
    (one sphere: z)."""
    c = np.asarray(centers, dtype=float)
    if len(c) == 1:
        return np.array([0.0, 0.0, 1.0])
    d = c - c[0]
    k = int(np.argmax(np.linalg.norm(d, axis=1)))
    u = d[k] / np.linalg.norm(d[k])
    scale = float(np.linalg.norm(d[k]))
    perp = d - np.outer(d @ u, u)
    if np.max(np.linalg.norm(perp, axis=1)) > rel_tol * scale:
        return None
    return u


def _frame_with_z(u: np.ndarray) -> np.ndarray:
    """A rotation matrix whose third row is u (rows: new axes in old coordinates)."""
    u = u / np.linalg.norm(u)
    helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = helper - (helper @ u) * u
    x /= np.linalg.norm(x)
    y = np.cross(u, x)
    return np.array([x, y, u])


def _components(centers: np.ndarray, radii: np.ndarray, touch_tol: float) -> list[int]:
    """Label of the connected set (touching within touch_tol relative) of each sphere."""
    n = len(radii)
    label = list(range(n))

    def find(i: int) -> int:
        while label[i] != i:
            label[i] = label[label[i]]
            i = label[i]
        return i

    for i in range(n):
        for j in range(i + 1, n):
            d = float(np.linalg.norm(centers[i] - centers[j]))
            s = radii[i] + radii[j]
            if d <= s * (1.0 + touch_tol):
                label[find(i)] = find(j)
    roots = [find(i) for i in range(n)]
    uniq = {r: k for k, r in enumerate(dict.fromkeys(roots))}
    return [uniq[r] for r in roots]


@dataclass(frozen=True)
class MultipoleSolution:
    """Polarizability from one truncation ``lmax``: ``tensor`` (3x3, in units of
    4 pi eps0 x length^3 of the input coordinates; real for real permittivity)."""

    tensor: np.ndarray
    lmax: int
    unknowns: int


def _orders(lmax: int, m_values: tuple[int, ...] | None, with_monopole: bool) -> np.ndarray:
    nmin = 0 if with_monopole else 1
    rows = []
    for n in range(nmin, lmax + 1):
        ms = range(-n, n + 1) if m_values is None else [m for m in m_values if abs(m) <= n]
        rows.extend((n, m) for m in ms)
    return np.array(rows, dtype=int)


def _solve_block(
    centers: np.ndarray,
    radii: np.ndarray,
    permittivity: float,
    orders: np.ndarray,
    rhs_fields: list[np.ndarray],
    components: list[int] | None,
) -> list[np.ndarray]:
    """Solve for the scaled multipole coefficients u (per sphere, stacked) for each applied
    field in ``rhs_fields`` (each a 3-vector in the solver's frame). Returns the list of u."""
    ns = len(radii)
    K = len(orders)
    n_idx = orders[:, 0]
    gam = _gamma(n_idx, permittivity)
    size = ns * K
    n_comp = 0 if components is None else max(components) + 1
    A = np.zeros((size + n_comp, size + n_comp), dtype=complex)
    # rows: u_i + gamma (v0_i + sum_k T_ik u_k) = 0   (n >= 1)
    for i in range(ns):
        sl_i = slice(i * K, (i + 1) * K)
        A[sl_i, sl_i] += np.eye(K)
        for k in range(ns):
            if k == i:
                continue
            T = translation_matrix(centers[k] - centers[i], radii[k], radii[i], orders, orders)
            A[sl_i, k * K : (k + 1) * K] += gam[:, None] * T
    if components is not None:
        # n = 0 rows of a conductor: u_0 + v_0 - V_c = 0 (gamma_0 was set to 0 above, so
        # add the translation part with weight 1), and sum over a set of a_i u_0^i = 0.
        zero = np.flatnonzero(n_idx == 0)[0]
        for i in range(ns):
            row = i * K + zero
            for k in range(ns):
                if k == i:
                    continue
                T = translation_matrix(
                    centers[k] - centers[i], radii[k], radii[i], orders[zero : zero + 1], orders
                )
                A[row, k * K : (k + 1) * K] += T[0]
            A[row, size + components[i]] = -1.0
            A[size + components[i], row] = radii[i]
    b_all = []
    for E in rhs_fields:
        Ex, Ey, Ez = (float(e) for e in E)
        b = np.zeros(size + n_comp, dtype=complex)
        for i in range(ns):
            # the applied potential -E.(c_i + r) about centre i, scaled (v_nm = L_nm a^n):
            # n = 0: -E.c_i; n = 1: -E.r = -(Ez r Y_1^0 + (Ex - i Ey)/sqrt2 r Y_1^1 + c.c. part)
            v0 = np.zeros(K, dtype=complex)
            for r, (n, m) in enumerate(orders):
                if n == 0:
                    v0[r] = -float(np.dot(E, centers[i]))
                elif n == 1:
                    coeff = {0: Ez, 1: (Ex - 1j * Ey) / math.sqrt(2.0)}
                    coeff[-1] = (Ex + 1j * Ey) / math.sqrt(2.0)
                    v0[r] = -coeff[int(m)] * radii[i]
            weight = gam.astype(complex)
            if components is not None:
                weight = np.where(n_idx == 0, 1.0, gam).astype(complex)
            b[i * K : (i + 1) * K] = -weight * v0
        b_all.append(b)
    sol = np.linalg.solve(A, np.array(b_all).T)
    return [sol[:size, c] for c in range(len(rhs_fields))]


def _dipole(
    u: np.ndarray, orders: np.ndarray, centers: np.ndarray, radii: np.ndarray
) -> np.ndarray:
    """Total dipole p / (4 pi eps0) from the scaled coefficients (O_1m = a^2 u_1m,
    q = O_00 = a u_00)."""
    K = len(orders)
    p = np.zeros(3, dtype=complex)
    for i, a in enumerate(radii):
        ui = u[i * K : (i + 1) * K]
        o = {(int(n), int(m)): a ** (n + 1) * ui[r] for r, (n, m) in enumerate(orders) if n <= 1}
        o10, o11, o1m = o.get((1, 0), 0.0), o.get((1, 1), 0.0), o.get((1, -1), 0.0)
        p += np.array([(o11 + o1m) / math.sqrt(2.0), 1j * (o11 - o1m) / math.sqrt(2.0), o10])
        if (0, 0) in o:
            p += o[(0, 0)] * centers[i]
    return p


def solve_polarizability(
    centers,
    radii,
    permittivity: float,
    lmax: int,
    *,
    connected_conductor: bool = False,
    touch_tol: float = 1e-9,
    axisymmetric: bool | None = None,
) -> MultipoleSolution:
    """Polarizability tensor of spheres (``centers`` (N, 3), ``radii`` (N,), any consistent
    length unit) of relative permittivity ``permittivity`` (``math.inf``: perfect conductor),
    truncated at degree ``lmax``. Returns the tensor in units of 4 pi eps0 x length^3.

    ``connected_conductor`` (only with ``permittivity=inf``): spheres that touch (within
    ``touch_tol`` relative to the sum of radii) form one conductor and exchange charge; else
    every sphere is a separate neutral conductor. ``axisymmetric``: use the split-by-m solver
    for centres on one line (default: whenever they are); False forces the full system.
    """
    centers = np.asarray(centers, dtype=float).reshape(-1, 3)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if connected_conductor and not math.isinf(permittivity):
        raise ValueError("connected_conductor needs permittivity=inf")
    comps = _components(centers, radii, touch_tol) if connected_conductor else None
    axis = collinear_axis(centers) if axisymmetric in (None, True) else None
    if axisymmetric and axis is None:
        raise ValueError("axisymmetric=True needs centres on one line")
    if axis is not None:
        rot = _frame_with_z(axis)
        c_rot = centers @ rot.T
        # m = 0 block: field along the line; m = 1 block: field across (x of the rotated frame)
        o0 = _orders(lmax, (0,), comps is not None)
        u0 = _solve_block(c_rot, radii, permittivity, o0, [np.array([0, 0, 1.0])], comps)[0]
        p_par = _dipole(u0, o0, c_rot, radii)[2]
        o1 = _orders(lmax, (-1, 1), False)
        u1 = _solve_block(c_rot, radii, permittivity, o1, [np.array([1.0, 0, 0])], None)[0]
        p_perp = _dipole(u1, o1, c_rot, radii)[0]
        local = np.diag([p_perp, p_perp, p_par])
        tensor = rot.T @ local @ rot
        unknowns = len(radii) * (len(o0) + len(o1))
    else:
        orders = _orders(lmax, None, comps is not None)
        fields = [np.eye(3)[k] for k in range(3)]
        us = _solve_block(centers, radii, permittivity, orders, fields, comps)
        tensor = np.array([_dipole(u, orders, centers, radii) for u in us]).T
        unknowns = len(radii) * len(orders)
    if not np.iscomplexobj(permittivity) and np.max(np.abs(tensor.imag)) <= 1e-9 * np.max(
        np.abs(tensor.real)
    ):
        tensor = tensor.real
    tensor = 0.5 * (tensor + tensor.T)
    return MultipoleSolution(tensor=tensor, lmax=lmax, unknowns=unknowns)


#: lmax sequences: axisymmetric (split by m, cheap) and full systems.
_LMAX_AXISYMMETRIC = (8, 16, 32, 64, 128, 256)
_LMAX_GENERAL = (4, 6, 8, 11, 14, 18, 22, 26, 30)
#: the full system is not grown beyond this many unknowns (dense LU, O(n^3)).
_MAX_UNKNOWNS = 4000


@dataclass(frozen=True)
class ConvergedPolarizability:
    """A polarizability refined in lmax until it settled: ``tensor`` (units of 4 pi eps0 x
    length^3), ``lmax`` reached, ``error`` = max |change| between the last two truncations
    relative to the largest eigenvalue (an upper estimate of the truncation error when the
    convergence is geometric, as measured here), ``history`` of (lmax, tensor)."""

    tensor: np.ndarray
    lmax: int
    error: float
    converged: bool
    history: tuple[tuple[int, np.ndarray], ...]


def polarizability_converged(
    centers,
    radii,
    permittivity: float,
    *,
    rtol: float = 1e-7,
    connected_conductor: bool = False,
    axisymmetric: bool | None = None,
) -> ConvergedPolarizability:
    """Solve at increasing lmax until the tensor changes by less than ``rtol`` (relative to its
    largest eigenvalue) between two truncations. Returns the last one with that change as its
    error estimate; ``converged`` is False if the lmax sequence ran out first."""
    centers = np.asarray(centers, dtype=float).reshape(-1, 3)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    axial = collinear_axis(centers) is not None if axisymmetric is None else axisymmetric
    sequence = _LMAX_AXISYMMETRIC if axial else _LMAX_GENERAL
    history: list[tuple[int, np.ndarray]] = []
    error = math.inf
    for lmax in sequence:
        if not axial and len(radii) * (lmax + 1) ** 2 > _MAX_UNKNOWNS and history:
            break
        sol = solve_polarizability(
            centers,
            radii,
            permittivity,
            lmax,
            connected_conductor=connected_conductor,
            axisymmetric=axial,
        )
        if history:
            scale = float(np.max(np.abs(np.linalg.eigvalsh(sol.tensor.real))))
            error = float(np.max(np.abs(sol.tensor - history[-1][1]))) / scale
        history.append((lmax, sol.tensor))
        if error < rtol:
            break
    return ConvergedPolarizability(
        tensor=history[-1][1],
        lmax=history[-1][0],
        error=error,
        converged=error < rtol,
        history=tuple(history),
    )
