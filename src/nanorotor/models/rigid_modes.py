"""Small-angle theory and thermal states of a general rigid body (docs/rigid_body.md Eqs.
R8-R11): the equilibria, the potential's Hessian and the lab inertia there, the libration modes
about lab x, y, z (frequencies and shapes), the linearised dynamics with spin, the mode energies of
a state, and canonical sampling. Pure numpy, SI units (energies in K where stated). Part of the
general body's model (re-exported by nanorotor.models.rigid).
"""

from __future__ import annotations

import math
from itertools import permutations

import numpy as np

from .. import constants as sc
from ..streams import initial_generator
from .quaternions import quaternion_from_matrix, rotation_matrix
from .rigid import RigidRotor, lab_polarizability, parse_rigid_signal, potential_excess

__all__ = [
    "equilibrium_rotations",
    "potential_hessian",
    "lab_inertia",
    "libration_frequencies",
    "libration_modes",
    "closed_form_libration_frequencies",
    "linearised_matrix",
    "normal_mode_frequencies",
    "small_rotation",
    "mode_energies",
    "signal_gradients",
    "mode_cooling_coefficients",
    "FREE_AXIS_RATIO",
    "thermal_states",
    "HAAR_ACCEPTANCE_FLOOR",
    "canonical_mean_potential",
]


# --------------------------------------------------------------------------------------------
# Small-angle theory
# --------------------------------------------------------------------------------------------

_GENERATORS = np.array(
    [
        [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
        [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]],
        [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
    ]
)  # [e_x]_x, [e_y]_x, [e_z]_x


#: the rotations by pi about lab x, y, z (and 1): the symmetries of U that map equilibria
_FLIPS = np.array(
    [np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])]
)


def equilibrium_rotations(rotor: RigidRotor) -> np.ndarray:
    """The four minima of U (4, 3, 3) for 0 <= th < pi/4 (Eq. R8): R0 = E^T (e1 -> x, e2 -> y,
    e1 x e2 -> z) and its images under the rotations by pi about lab x, y, z (the potential's
    symmetry: e1 -> +-x, e2 -> +-y). For a degenerate alpha there are more (a continuum)."""
    R0 = rotor.polarizability_axes.T
    return np.array([f @ R0 for f in _FLIPS])


def potential_hessian(rotor: RigidRotor, R: np.ndarray | None = None) -> np.ndarray:
    """K_ij = d^2 U(exp([phi]_x) R) / d phi_i d phi_j at phi = 0 (3x3, J/rad^2): the Hessian of U
    with respect to small lab-frame rotations phi (Eq. R9), at R (default: the equilibrium).

    With A = alpha_lab, G_i = [e_i]_x and X = [phi]_x, exp(X) A exp(-X) = A + [X, A]
    + 1/2 [X, [X, A]] + ..., so K_ij = -sum_k w_k e_k^T 1/2 ([G_i, [G_j, A]] + [G_j, [G_i, A]])
    e_k. At equilibrium this is

        K = (E0^2/2) diag((a2 - a3) sin^2 th, (a1 - a3) cos^2 th, (a1 - a2) cos 2th),

    for any body (the lab alpha is diagonal there)."""
    if R is None:
        R = equilibrium_rotations(rotor)[0]
    A = lab_polarizability(rotor, R)
    wx, wy = rotor.field_weights
    W = np.diag([wx, wy, 0.0])
    K = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            Gi, Gj = _GENERATORS[i], _GENERATORS[j]
            inner = Gj @ A - A @ Gj
            nested = Gi @ inner - inner @ Gi  # [G_i, [G_j, A]]
            K[i, j] = -np.trace(W @ nested)
    return 0.5 * (K + K.T)


def lab_inertia(rotor: RigidRotor, R: np.ndarray | None = None) -> np.ndarray:
    """I_lab = R I R^T (3x3, kg m^2), at R (default: the equilibrium)."""
    if R is None:
        R = equilibrium_rotations(rotor)[0]
    return R @ rotor.inertia_tensor @ R.T


def _assign_to_axes(vectors: np.ndarray) -> list[int]:
    """The permutation p (p[axis] = column) that matches each lab axis to the mode vector with
    the largest product of |components| (for decoupled modes: the axis each mode rotates about)."""
    mag = np.abs(vectors) / np.linalg.norm(vectors, axis=0)
    best = max(permutations(range(3)), key=lambda p: np.prod([mag[a, p[a]] for a in range(3)]))
    return list(best)


def libration_modes(rotor: RigidRotor) -> tuple[np.ndarray, np.ndarray]:
    """(omega, V): libration frequencies (3,) (rad/s) and mode vectors V (3x3, columns, lab
    rotation components, V^T I_lab V = 1) of I_lab phi'' = -K phi (Eq. R10), ordered as rotations
    about lab x, y, z (each mode assigned to the lab axis it rotates about most)."""
    K = potential_hessian(rotor)
    J = lab_inertia(rotor)
    # generalised symmetric eigenproblem K v = w^2 J v via J = C C^T
    C = np.linalg.cholesky(J)
    Ci = np.linalg.inv(C)
    w2, Y = np.linalg.eigh(Ci @ K @ Ci.T)
    V = Ci.T @ Y
    p = _assign_to_axes(V)
    w2, V = w2[p], V[:, p]
    return np.sqrt(np.clip(w2, 0.0, None)), V


def libration_frequencies(rotor: RigidRotor) -> tuple[float, float, float]:
    """(omega_x, omega_y, omega_z) (rad/s): sqrt(eig(I_lab^-1 K)) at equilibrium, the small-angle
    libration frequencies about lab x, y, z (0 for a free axis), Eq. (R10)."""
    w, _ = libration_modes(rotor)
    return tuple(float(x) for x in w)


def closed_form_libration_frequencies(rotor: RigidRotor) -> tuple[float, float, float]:
    """(omega_x, omega_y, omega_z) (rad/s) when the principal axes of alpha and of inertia
    coincide (Eq. R11):

        omega_x^2 = E0^2 (a2 - a3) sin^2 th / (2 I'_x),
        omega_y^2 = E0^2 (a1 - a3) cos^2 th / (2 I'_y),
        omega_z^2 = E0^2 (a1 - a2) cos 2th / (2 I'_z),

    I'_x, I'_y, I'_z the moments about the body axes that lie along lab x, y, z at equilibrium
    (the a1, a2, a3 axes). ValueError when the axes do not coincide."""
    E = rotor.polarizability_axes
    alpha = rotor.polarizability_tensor
    if np.max(np.abs(alpha - np.diag(np.diag(alpha)))) > 1e-12 * np.max(np.abs(alpha)):
        raise ValueError(
            "closed-form libration frequencies need alpha diagonal in the principal frame of "
            f"inertia; got {alpha.tolist()!r}"
        )
    moments = np.abs(E.T) @ rotor.inertia  # moment about e1, e2, e3 (E is a signed permutation)
    a1, a2, a3 = rotor.principal_polarizabilities
    e2 = rotor.field_amplitude**2
    th = rotor.ellipticity
    wx2 = e2 * (a2 - a3) * math.sin(th) ** 2 / (2.0 * moments[0])
    wy2 = e2 * (a1 - a3) * math.cos(th) ** 2 / (2.0 * moments[1])
    wz2 = e2 * (a1 - a2) * math.cos(2.0 * th) / (2.0 * moments[2])
    return tuple(math.sqrt(max(w, 0.0)) for w in (wx2, wy2, wz2))


def linearised_matrix(rotor: RigidRotor, spin_rate: float = 0.0) -> np.ndarray:
    """The 6x6 matrix B of d/dt (phi, dL) = B (phi, dL) (Eq. R12): the equations linearised about
    the equilibrium spinning at ``spin_rate`` (rad/s) about the long axis e1 (lab x), with phi
    the small lab rotation and dL the lab angular momentum deviation:

        phi' = J^-1 (dL + L0 x phi),     dL' = -K phi,     L0 = J Omega0,

    J = I_lab, K the Hessian of U. A steady spin needs e1 to be a principal axis of inertia with
    the other two moments equal, and alpha uniaxial about e1 (else the linearisation is
    time-periodic and ValueError is raised); with spin_rate = 0 it holds for any body."""
    J = lab_inertia(rotor)
    K = potential_hessian(rotor)
    L0 = np.zeros(3)
    if spin_rate != 0.0:
        a1, a2, a3 = rotor.principal_polarizabilities
        off = np.abs(J[0, 1:])
        same = abs(J[1, 1] - J[2, 2]) <= 1e-12 * J[1, 1] and abs(J[1, 2]) <= 1e-12 * J[1, 1]
        if np.any(off > 1e-12 * J[0, 0]) or not same or abs(a2 - a3) > 1e-12 * abs(a1):
            raise ValueError(
                "a steady spin about the long axis needs a symmetric top about it (two equal "
                "moments about the other axes) and alpha uniaxial about it"
            )
        L0 = J @ np.array([spin_rate, 0.0, 0.0])
    Ji = np.linalg.inv(J)
    L0x = np.array([[0.0, -L0[2], L0[1]], [L0[2], 0.0, -L0[0]], [-L0[1], L0[0], 0.0]])
    B = np.zeros((6, 6))
    B[:3, :3] = Ji @ L0x
    B[:3, 3:] = Ji
    B[3:, :3] = -K
    return B


def normal_mode_frequencies(rotor: RigidRotor, spin_rate: float = 0.0) -> np.ndarray:
    """The three non-negative normal-mode frequencies (rad/s, descending) of the linearised
    motion about the equilibrium spinning at ``spin_rate`` about the long axis: |Im| of the
    eigenvalues of :func:`linearised_matrix` (they come in pairs +-i omega). For the symmetric
    top these are (omega_+, omega_-, 0), paper Eqs. (8)-(9) and Appendix C."""
    ev = np.linalg.eigvals(linearised_matrix(rotor, spin_rate))
    w = np.sort(np.abs(ev.imag))[::-1]
    return w[::2].copy()


def _nearest_equilibrium(
    rotor: RigidRotor, R: np.ndarray, free_axis: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(e, phi): the index of the nearest equilibrium R0_e = F_e R0 and the rotation vector phi
    with R = exp([phi]_x) R0_e.

    ``free_axis`` k (a body with a free rotation about lab axis k at equilibrium, a symmetric
    top's spin): the rotation about that axis is unbounded, so phi is the swing part alone --
    the least rotation exp([phi]_x) that carries e_k to R R0_e^T e_k (phi . e_k = 0; the
    swing-twist decomposition R R0_e^T = exp([phi]_x) twist(e_k)) -- and the nearest
    equilibrium is the one whose axis k is nearest."""
    R = np.asarray(R, dtype=float)
    eq = equilibrium_rotations(rotor)
    Q = np.einsum("...ij,ekj->...eik", R, eq)  # R R0_e^T for each equilibrium e
    if free_axis is not None:
        k = free_axis
        e = np.argmax(Q[..., :, k, k], axis=-1)
        Qn = np.take_along_axis(Q, e[..., None, None, None], axis=-3)[..., 0, :, :]
        u = Qn[..., :, k]  # where e_k went
        c = np.cross(np.eye(3)[k], u)
        s = np.linalg.norm(c, axis=-1)
        angle = np.arctan2(s, u[..., k])
        ok = s > 1e-300
        return e, c * np.where(ok, angle / np.where(ok, s, 1.0), 1.0)[..., None]
    e = np.argmax(np.trace(Q, axis1=-2, axis2=-1), axis=-1)
    Qn = np.take_along_axis(Q, e[..., None, None, None], axis=-3)[..., 0, :, :]
    tr_n = np.trace(Qn, axis1=-2, axis2=-1)
    angle = np.arccos(np.clip(0.5 * (tr_n - 1.0), -1.0, 1.0))
    axis2 = np.stack(
        [
            Qn[..., 2, 1] - Qn[..., 1, 2],
            Qn[..., 0, 2] - Qn[..., 2, 0],
            Qn[..., 1, 0] - Qn[..., 0, 1],
        ],
        axis=-1,
    )
    sin = np.sin(angle)
    ok = sin > 1e-8
    scale = np.where(ok, angle / np.where(ok, 2.0 * sin, 1.0), 0.5 + angle**2 / 12.0)
    return e, axis2 * scale[..., None]


def small_rotation(rotor: RigidRotor, R: np.ndarray) -> np.ndarray:
    """phi (..., 3) (rad): the lab rotation vector with R = exp([phi]_x) R0 for the nearest of
    the four equilibria R0 (the rotation of least angle)."""
    return _nearest_equilibrium(rotor, R)[1]


#: a mode slower than this fraction of the fastest is a free rotation (mode_energies)
FREE_AXIS_RATIO = 1e-6


def mode_energies(rotor: RigidRotor, q: np.ndarray, pi: np.ndarray) -> np.ndarray:
    """Small-angle energies of the three libration modes (..., 3) (K), ordered as rotations about
    lab x, y, z (Eq. R10'). The state is first mapped onto the principal equilibrium R0 by the
    symmetry F_e of U (a rotation by pi about a lab axis, R -> F_e R, phi -> F_e phi); then, with
    V from :func:`libration_modes`, a = V^-1 phi, a' = V^-1 (R0 Omega) and
    E_k = (a_k'^2 + omega_k^2 a_k^2)/2 / k_B. R0 Omega (the body angular velocity carried to the
    equilibrium) makes the kinetic part exact, sum_k a_k'^2 / 2 = T, so the sum of the E_k is eps
    up to the anharmonic part of U, O(k_B T / K) relative.

    A body with one free axis (omega_k = 0: a symmetric top's spin about its axis, a collinear
    cluster) has no bounded angle about it: phi is then the swing of that axis alone
    (:func:`_nearest_equilibrium`), so the other two modes are its librations and E_k of the
    free mode is the kinetic energy of the spin (constant without torque about the axis)."""
    R = rotation_matrix(q)
    w, V = libration_modes(rotor)
    Vi = np.linalg.inv(V)
    free = np.flatnonzero(w <= FREE_AXIS_RATIO * np.max(w))
    e, phi = _nearest_equilibrium(rotor, R, int(free[0]) if free.size == 1 else None)
    phi = phi * np.diagonal(_FLIPS[e], axis1=-2, axis2=-1)
    R0 = equilibrium_rotations(rotor)[0]
    om = (np.asarray(pi, dtype=float) / rotor.inertia) @ R0.T
    a = phi @ Vi.T
    ad = om @ Vi.T
    return 0.5 * (ad**2 + (w**2) * a**2) / sc.k


def signal_gradients(rotor: RigidRotor, signal: str) -> np.ndarray:
    """g_t (len(terms), 3) (1/rad): the signal terms linearised about the principal equilibrium
    R0, q_t(exp([phi]) R0) = g_t . phi + O(phi^2) with phi the small lab rotation (Eq. R12).
    With n0 = R0 e1 = x and m0 = R0 e2 = y (dn = phi x n0): xi = n_y -> n0 x y, eta = n_z -> n0 x
    z, zeta = m_z -> m0 x z, py = n_x n_y -> n0_y (n0 x x) + n0_x (n0 x y), pz likewise."""
    R0 = equilibrium_rotations(rotor)[0]
    n0, m0 = R0 @ rotor.long_axis, R0 @ rotor.middle_axis
    ex, ey, ez = np.eye(3)
    table = {
        "xi": np.cross(n0, ey),
        "eta": np.cross(n0, ez),
        "zeta": np.cross(m0, ez),
        "py": n0[1] * np.cross(n0, ex) + n0[0] * np.cross(n0, ey),
        "pz": n0[2] * np.cross(n0, ex) + n0[0] * np.cross(n0, ez),
    }
    terms = parse_rigid_signal(signal)
    return np.array([table[t] for t in terms]).reshape(len(terms), 3)


def mode_cooling_coefficients(rotor: RigidRotor, signal: str) -> np.ndarray:
    """c_k (3,) (1/(kg m^2)), modes about lab x, y, z: the cycle-averaged parametric feedback
    power into mode k oscillating alone is <dE_k/dt> = -chi R_f^2 c_k E_k^2 (E_k in J; Eq. R13),
    so one trajectory's mode energy falls as E_k(t) = E_k(0) / (1 + chi R_f^2 c_k E_k(0) t).

    Derivation (docs/rigid_body.md, "Parametric cooling per mode"): with phi = V a (V from
    :func:`libration_modes`, V^T J V = 1, V^T K V = diag omega^2) and the linearised signal
    (:func:`signal_gradients`), q q' = sum_t (g_t . phi)(g_t . phi') = a^T G a' with
    G = V^T (sum_t g_t g_t^T) V; the modulated potential adds the force -chi R_f^2 (q q')
    omega_k^2 a_k on mode k, whose power averages, for a_k = A cos(omega_k t) alone, to
    -chi R_f^2 G_kk omega_k^4 A^4 / 8 = -chi R_f^2 (G_kk / 2) E_k^2. So c_k = G_kk / 2 (0 for a
    free axis). It holds to first order in chi and in the angles, for a mode whose frequency
    differs from the others' (with two equal frequencies -- a symmetric top in linear light --
    the modes exchange energy through the feedback and the cross terms of the symmetric top's
    theory, nanorotor.models.small_angle, enter)."""
    w, V = libration_modes(rotor)
    g = signal_gradients(rotor, signal)
    G = V.T @ (g.T @ g) @ V
    c = 0.5 * np.diag(G)
    return np.where(w > FREE_AXIS_RATIO * np.max(w), c, 0.0)


# --------------------------------------------------------------------------------------------
# Thermal states
# --------------------------------------------------------------------------------------------

_BATCH = 1024


#: below this expected acceptance of the Haar proposal thermal_states proposes from the
#: harmonic Gaussian instead (a cold ensemble: the Haar proposal would almost never hit)
HAAR_ACCEPTANCE_FLOOR = 1e-6
#: the harmonic proposal's widths are this factor times the thermal ones (its envelope)
_WIDEN = 1.2


def _haar_acceptance(rotor: RigidRotor, kT: float) -> float:
    """The expected acceptance exp(-(U - U_min)/k_B T) of a Haar-uniform orientation, to
    harmonic order: the wells (4 minima; 2 circles of them about a free axis) x prod_k
    sqrt(2 pi k_B T / K_k) (confined) x 2 pi (a free axis) / (8 pi^2) (the volume of SO(3) in
    exponential coordinates)."""
    K = np.linalg.eigvalsh(potential_hessian(rotor))
    conf = K > FREE_AXIS_RATIO**2 * np.max(K)
    widths = np.sqrt(2.0 * math.pi * kT / K[conf])
    one_free = np.count_nonzero(~conf) == 1
    wells, free = (2.0, 2.0 * math.pi) if one_free else (4.0, 1.0)
    return min(1.0, wells * float(np.prod(widths)) * free / (8.0 * math.pi**2))


def _exp_rotation(phi: np.ndarray) -> np.ndarray:
    """exp([phi]_x) (..., 3, 3) by Rodrigues' formula."""
    th = np.linalg.norm(phi, axis=-1)[..., None, None]
    X = np.zeros((*phi.shape[:-1], 3, 3))
    X[..., 0, 1], X[..., 0, 2], X[..., 1, 2] = -phi[..., 2], phi[..., 1], -phi[..., 0]
    X = X - np.swapaxes(X, -1, -2)
    safe = np.where(th > 0, th, 1.0)
    a = np.where(th > 1e-8, np.sin(safe) / safe, 1.0 - th**2 / 6.0)
    b = np.where(th > 1e-8, (1.0 - np.cos(safe)) / safe**2, 0.5 - th**2 / 24.0)
    return np.eye(3) + a * X + b * (X @ X)


def _harmonic_orientations(rotor: RigidRotor, rng, kT: float) -> tuple[np.ndarray, np.ndarray]:
    """A batch of proposals R = exp([phi]_x) R_free R0_e and the log of their acceptance for the
    canonical orientation distribution exp(-(U - U_min)/k_B T) dHaar (docs/rigid_body.md,
    "Cold thermal states"): phi ~ N(0, w^2 k_B T K^+) in the confined directions (K the Hessian
    at R0, w = _WIDEN), R0_e one of the equilibria F_e R0 at random, R_free a uniform rotation
    about a free lab axis k if the body has one. The proposal's density relative to Haar is
    N(phi) / J(phi) with J = 2(1 - cos|phi|)/|phi|^2 (no free axis) or sin|phi|/|phi| (the swing
    of a free axis: the sphere's area element); so log a = -dU/k_B T + phi^T K phi/(2 w^2 k_B T)
    + log J <= 0 wherever dU >= phi^T K phi/(2 w^2), i.e. for |phi| <~ 1 rad, where all but
    a fraction ~exp(-(1 rad)^2/(2 w^2 sigma^2)) of proposals fall at the temperatures that use it
    (sigma < ~0.02 rad); a (vanishing) excess over 1 is clipped."""
    K = potential_hessian(rotor)
    lam, U = np.linalg.eigh(K)
    conf = lam > FREE_AXIS_RATIO**2 * np.max(lam)
    n = _BATCH
    z = rng.standard_normal((n, 3))
    scale = np.where(conf, _WIDEN * np.sqrt(kT / np.where(conf, lam, 1.0)), 0.0)
    phi = (z * scale) @ U.T
    eq = equilibrium_rotations(rotor)[rng.integers(0, 4, n)]
    mag = np.linalg.norm(phi, axis=1)
    if np.count_nonzero(~conf) == 1:
        axis = U[:, ~conf][:, 0]
        psi = rng.uniform(0.0, 2.0 * math.pi, n)
        R_free = _exp_rotation(axis[None, :] * psi[:, None])
        R = _exp_rotation(phi) @ R_free @ eq
        logJ = np.log(np.where(mag > 1e-8, np.sin(mag) / np.where(mag > 0, mag, 1.0), 1.0))
    else:
        R = _exp_rotation(phi) @ eq
        safe = np.where(mag > 0, mag, 1.0)
        logJ = np.log(np.where(mag > 1e-4, 2.0 * (1.0 - np.cos(safe)) / safe**2, 1.0))
    quad = np.einsum("ni,ij,nj->n", phi, K, phi) / (2.0 * _WIDEN**2 * kT)
    log_a = -potential_excess(rotor, R) / kT + quad + logJ
    return R, np.minimum(log_a, 0.0)


def thermal_states(
    rotor: RigidRotor, indices, seed: int, temperature: float
) -> tuple[np.ndarray, np.ndarray]:
    """Canonical states at ``temperature`` (K) for trajectories ``indices``: (q (N, 4), pi (N, 3)).

    Trajectory k draws from nanorotor.streams.initial_generator(seed, k) only, so its state
    depends on (seed, k) alone. Orientation: uniform (Haar) quaternions, q = g/|g| with g ~ N(0,
    1_4), accepted with probability exp(-(U - U_min)/k_B T) (rejection sampling, Eq. R13), in
    batches of 1024; for a cold ensemble, where that acceptance would be below
    :data:`HAAR_ACCEPTANCE_FLOOR` (about 3e-5 K on the paper's dumbbell, where a Haar batch
    would almost never hit), proposals from the harmonic Gaussian about the equilibria instead,
    with the exact acceptance of :func:`_harmonic_orientations` (the same distribution);
    momentum: pi_i = sqrt(k_B T I_i) N(0, 1) in the body frame."""
    if not (math.isfinite(temperature) and temperature > 0):
        raise ValueError(f"temperature must be positive (K), got {temperature!r}")
    kT = sc.k * temperature
    idx = np.atleast_1d(np.asarray(indices, dtype=np.int64))
    sig = np.sqrt(kT * rotor.inertia)
    qs = np.empty((idx.size, 4))
    ps = np.empty((idx.size, 3))
    cold = _haar_acceptance(rotor, kT) < HAAR_ACCEPTANCE_FLOOR
    for row, k in enumerate(idx):
        rng = initial_generator(seed, int(k))
        while True:
            if cold:
                R, log_a = _harmonic_orientations(rotor, rng, kT)
                hits = np.flatnonzero(np.log(rng.random(_BATCH)) < log_a)
                if hits.size:
                    qs[row] = np.reshape(quaternion_from_matrix(R[hits[0]]), 4)
                    break
                continue
            g = rng.standard_normal((_BATCH, 4))
            g /= np.linalg.norm(g, axis=1, keepdims=True)
            du = potential_excess(rotor, rotation_matrix(g))
            hits = np.flatnonzero(rng.random(_BATCH) < np.exp(-du / kT))
            if hits.size:
                qs[row] = g[hits[0]]
                break
        ps[row] = sig * rng.standard_normal(3)
    return qs, ps


def canonical_mean_potential(
    rotor: RigidRotor, temperature: float, n_polar: int = 200, n_azimuth: int = 128
) -> float:
    """<U - U_min> (J) in the canonical orientation distribution at ``temperature`` (K), by
    quadrature over SO(3) (Eq. R14).

    U depends on R only through u = R^T x and v = R^T y written in the alpha axes (u, v the
    first two rows of M = R E). Under the Haar measure u is uniform on the sphere and v uniform
    on the circle normal to u: u = (cos t, sin t cos p, sin t sin p), v = cos s f1 + sin s f2
    with f1 = du/dt, f2 = (du/dp)/sin t, measure sin t dt dp ds / (8 pi^2). Gauss-Legendre in t
    on [0, pi] (``n_polar`` nodes), trapezoid (spectrally accurate for periodic integrands) in p
    and s (``n_azimuth`` each); converged when the nodes resolve the widths sqrt(k_B T / K_ii).
    """
    kT = sc.k * temperature
    a1, a2, a3 = rotor.principal_polarizabilities
    wx, wy = rotor.field_weights
    x, wts = np.polynomial.legendre.leggauss(n_polar)
    t = 0.5 * math.pi * (x + 1.0)
    wt = 0.5 * math.pi * wts * np.sin(t)
    ang = 2.0 * math.pi * np.arange(n_azimuth) / n_azimuth
    p = ang[:, None]
    s = ang[None, :]
    num = 0.0
    den = 0.0
    for ti, wi in zip(t, wt, strict=True):
        ct, st = math.cos(ti), math.sin(ti)
        u2, u3 = st * np.cos(p), st * np.sin(p)
        # v = cos s (-sin t, cos t cos p, cos t sin p) + sin s (0, -sin p, cos p)
        v1 = -np.cos(s) * st + 0.0 * p
        v3 = np.cos(s) * ct * np.sin(p) + np.sin(s) * np.cos(p)
        du = wx * ((a1 - a2) * u2**2 + (a1 - a3) * u3**2) + wy * (
            (a2 - a3) * v3**2 - (a1 - a2) * v1**2
        )
        b = np.exp(-du / kT)
        num += wi * float(np.sum(du * b))
        den += wi * float(np.sum(b))
    return num / den
