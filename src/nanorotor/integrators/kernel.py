"""The compiled splitting kernel of the fast engine and its entry point.

State per trajectory: the unit symmetry axis ``n`` and the angular momentum ``L``
(PHYSICS.md Sec. 2, vector form)::

    n' = (L x n) / I_x
    L' = m(t) * (n x F(n)),   F = -grad U = 2A (cos^2 th n_x, sin^2 th n_y, 0)
    m  = max(0, 1 + chi(t) R^2 q q'),   q q' = g(n) . n'    (nanorotor.feedback.signals)

A step is a composition (nanorotor.integrators.compositions) of the exact drift and kick flows
(.flows). A step that ends with a drift has it merged into the leading drift of the next (exact: L
is constant during a drift), and a step that starts and ends with a kick (FSAL) has its last kick
merged into the next step's first (exact: n is fixed during a kick and the kick flow is
autonomous). Noise steps (.noise_step) are placed symmetrically around the deterministic steps.
Everything the kernel needs besides the states is one record, :class:`KernelParameters`.

chi(t) is piecewise constant and is evaluated at the start time of each step (breakpoints are
expected to lie on the step grid; a breakpoint within 1e-6 dt after a step start counts as at it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..feedback.compiled import g_detector, g_ideal, g_signal, kernel_form
from ..feedback.signals import MeasuredSignal, parse_signal
from . import compile_target  # noqa: F401  (numba's CPU target, before any compile)
from .compositions import Composition
from .compositions import composition as _composition
from .flows import SERIES_P2, drift, kick_exact, kick_series, rotate_series
from .history import delayed_weights, history_rows
from .noise_step import noise_step, ou_parameters, shot_parameters
from .rng import normal
from .step_rule import delay_in_steps

__all__ = ["KernelParameters", "integrate_ensemble"]

_LANES = 32  # trajectories per block: four 512-bit (eight 256-bit) registers per quantity
_FMV = {"contract", "nsz", "arcp"}  # no reassociation: lane results do not depend on neighbours


class KernelParameters(NamedTuple):
    """Everything the kernel needs besides the states (SI units; built by integrate_ensemble)."""

    inv_ix: float  #: 1 / I_x (1/(kg m^2))
    a2c2: float  #: 2 A cos^2 th (J): F_x = a2c2 n_x
    a2s2: float  #: 2 A sin^2 th (J): F_y = a2s2 n_y
    r2: float  #: R_f^2 (m^2)
    weights: np.ndarray  #: the ideal signal's term weights (feedback.compiled)
    det: np.ndarray  #: the detector signal's quadratic form, or zeros
    has_signal: bool  #: any signal at all
    chi_times: np.ndarray  #: breakpoints of chi(t) (s), chi_times[0] = 0
    chi_values: np.ndarray  #: chi on each interval (s/m^2)
    t0: float  #: time of the initial state (s)
    dt: float  #: step (s)
    steps_per_sample: int
    n_samples: int
    drift: np.ndarray  #: the composition's drift weights
    kick: np.ndarray  #: the composition's kick weights
    m_lo: float  #: lower bound of the modulation
    m_hi: float  #: upper bound of the modulation
    noise: int  #: 1 if gas or shot noise is on
    ou: np.ndarray  #: OU step parameters for dt (noise_step.ou_parameters)
    shot: np.ndarray  #: shot-noise step parameters for dt
    ou_half: np.ndarray  #: the same for dt / 2
    shot_half: np.ndarray
    det_sigma: float  #: standard deviation of the detection noise on q q' per step (1/s)
    delay: float  #: feedback delay in steps (0: none)


@njit(cache=True, fastmath=_FMV, parallel=True)
def _splitting_kernel(n0, L0, rng, out_n, out_L, p, noisy, lab):
    """Lane-vectorised splitting kernel (see module docstring).

    Each quantity of a block of _LANES trajectories lives in a short array, and every sub-flow
    is a branch-free loop over the lanes, which LLVM compiles to SIMD instructions. The rare
    cases that the branch-free forms do not cover (rotation angle >= 1/4 in one drift, kick
    exponent |x| >= 1e-2) are redone per lane with the exact scalar flows afterwards, from saved
    copies, so a lane's result never depends on its neighbours (bitwise reproducible whatever
    the chunking).

    p (KernelParameters) holds everything but the states. p.noise: 0 none, else an
    Ornstein-Uhlenbeck step for the gas and/or a shot-noise kick after every step (the trailing
    drift is then not merged); p.ou = (e_perp, s_perp, e_par, s_par), p.shot = (sigma,
    E0 cos th, E0 sin th); rng: (N, 4) uint64 xoshiro256+ states, advanced in place.

    Lab feedback: p.det_sigma > 0 adds white noise of standard deviation det_sigma (1/s) to the
    measured q q' once per step (held over the step); p.delay > 0 (in steps, >= the largest
    kick offset + 2) makes every kick use the measured signal of that long ago, interpolated
    (4-point Lagrange) from the step-start history; the modulation is then constant during
    each kick. Before the first delayed sample exists the laser is unmodulated.

    noisy, lab: compile-time gates, None or True. None (the feature is off) removes the code of
    the gas/shot noise (noisy), or of the detection noise, delay and detector signal (lab),
    before numba types the kernel (its dead-branch pruning of ``arg is None``): each feature
    set is its own specialisation, and the defaults compile in about a third of the time (the
    cold compile in docs/performance.md, "Start-up"). True keeps the code, and the runtime
    flags in p decide as before; the arithmetic of every path is unchanged.
    """
    inv_ix = p.inv_ix
    a2c2 = p.a2c2
    a2s2 = p.a2s2
    r2 = p.r2
    chi_times = p.chi_times
    chi_values = p.chi_values
    t0 = p.t0
    dt = p.dt
    sps = p.steps_per_sample
    nsamp = p.n_samples
    a = p.drift
    b = p.kick
    m_lo = p.m_lo
    m_hi = p.m_hi
    noise = p.noise
    ou = p.ou
    shot = p.shot
    ou_half = p.ou_half
    shot_half = p.shot_half
    det_sigma = p.det_sigma
    delay = p.delay
    det = p.det
    N = n0.shape[0]
    W = _LANES
    nblk = (N + W - 1) // W
    ns = b.shape[0]
    nchi = chi_times.shape[0]
    wpy = p.weights[0]
    wpz = p.weights[1]
    wxi = p.weights[2]
    weta = p.weights[3]
    has_signal = p.has_signal
    use_gas = ou[0] < 1.0
    use_shot = shot[0] > 0.0
    use_det = det_sigma > 0.0
    use_delay = delay > 0.0
    use_detq = det[10] != 0.0
    xi_family = wpy == 0.0 and wpz == 0.0  # signals of n_y, n_z only: a cheaper g(n)
    sync = noise != 0 or use_det or use_delay  # state needed at every step start
    nhist = history_rows(delay)
    # time offsets (in steps) of the kicks within a step: cumulative drift coefficients
    fsal = a[0] == 0.0 and a[ns] == 0.0
    koff = np.empty(ns)
    acc = 0.0
    for q in range(ns):
        acc += a[q]
        koff[q] = acc
    for blk in prange(nblk):
        i0 = blk * W
        m = min(W, N - i0)
        nx = np.empty(W)
        ny = np.empty(W)
        nz = np.empty(W)
        Lx = np.empty(W)
        Ly = np.empty(W)
        Lz = np.empty(W)
        ox = np.empty(W)
        oy = np.empty(W)
        oz = np.empty(W)
        p2a = np.empty(W)
        xa = np.empty(W)
        gxa = np.empty(W)
        gya = np.empty(W)
        gza = np.empty(W)
        st = np.empty((W, 4), dtype=np.uint64)
        eta = np.zeros(W)  # detection noise of the current step (1/s)
        spare = np.zeros(W)  # the second normal of a polar-method pair, kept for the next draw
        has = np.zeros(W, dtype=np.bool_)
        hist = np.zeros((nhist, W))  # measured q q' at step starts (delay)
        lanes = (nx, ny, nz, Lx, Ly, Lz)  # the state of the block, for the noise step
        gen = (st, spare, has)  # its random generator
        for l in range(W):
            i = i0 + l if l < m else i0
            nx[l] = n0[i, 0]
            ny[l] = n0[i, 1]
            nz[l] = n0[i, 2]
            Lx[l] = L0[i, 0]
            Ly[l] = L0[i, 1]
            Lz[l] = L0[i, 2]
            for q in range(4):
                st[l, q] = rng[i, q]
        for l in range(m):
            out_n[i0 + l, 0, 0] = nx[l]
            out_n[i0 + l, 0, 1] = ny[l]
            out_n[i0 + l, 0, 2] = nz[l]
            out_L[i0 + l, 0, 0] = Lx[l]
            out_L[i0 + l, 0, 1] = Ly[l]
            out_L[i0 + l, 0, 2] = Lz[l]
        j = 0
        step = 0
        pend = 0.0  # trailing drift of the previous step, merged into the next leading drift
        kpend = 0.0  # FSAL methods: last kick of the previous step, merged into the first kick
        for s in range(1, nsamp):
            for _k in range(sps):
                t = t0 + step * dt
                while j + 1 < nchi and chi_times[j + 1] <= t + 1e-6 * dt:
                    j += 1
                gain = chi_values[j] * r2 * inv_ix  # chi R^2 / I_x: m = 1 + gain L.(n x g)
                chir2 = chi_values[j] * r2
                plain = chir2 == 0.0 or not has_signal  # m = 1 in every kick of this step
                last = sync or _k == sps - 1
                # FSAL (first drift and last drift zero): the last kick of this step can be
                # merged into the first kick of the next (n is fixed between them and the kick
                # flow is autonomous) unless the state is needed at the step end or chi changes
                merge = fsal and not last
                if merge and j + 1 < nchi:
                    merge = chi_times[j + 1] > t + dt + 1e-6 * dt
                if noisy is not None and noise != 0 and _k == 0:
                    noise_step(lanes, gen, use_gas, use_shot, ou_half, shot_half)
                if lab is not None and use_det:
                    for l in range(W):
                        eta[l] = det_sigma * normal(st, spare, has, l)
                if lab is not None and use_delay:
                    hrow = step % nhist
                    for l in range(W):
                        x = nx[l]
                        y = ny[l]
                        z = nz[l]
                        gx, gy, gz = g_signal(x, y, z, wpy, wpz, wxi, weta, det)
                        hist[hrow, l] = (
                            inv_ix
                            * (
                                Lx[l] * (y * gz - z * gy)
                                + Ly[l] * (z * gx - x * gz)
                                + Lz[l] * (x * gy - y * gx)
                            )
                            + eta[l]
                        )
                for sub in range(ns + 1):
                    if sub < ns:
                        c = (a[sub] + pend) * dt * inv_ix
                        pend = 0.0
                    elif last:
                        c = a[ns] * dt * inv_ix
                    else:
                        pend = a[ns]
                        break
                    if c != 0.0:  # zero drifts (FSAL methods) are skipped
                        # ---- drift alone (Rodrigues, series; large angles redone exactly)
                        big = False
                        for l in range(W):
                            ux = Lx[l] * c
                            uy = Ly[l] * c
                            uz = Lz[l] * c
                            p2 = ux * ux + uy * uy + uz * uz
                            p2a[l] = p2
                            big |= p2 >= SERIES_P2
                            x = nx[l]
                            y = ny[l]
                            z = nz[l]
                            ox[l] = x
                            oy[l] = y
                            oz[l] = z
                            nx[l], ny[l], nz[l] = rotate_series(x, y, z, ux, uy, uz, p2)
                        if big:
                            for l in range(W):
                                if p2a[l] >= SERIES_P2:
                                    nx[l], ny[l], nz[l] = drift(
                                        ox[l], oy[l], oz[l], Lx[l], Ly[l], Lz[l], c
                                    )
                    if sub == ns:
                        break
                    tk = (b[sub] + kpend) * dt if sub == 0 else b[sub] * dt
                    kpend = 0.0
                    if merge and sub == ns - 1:
                        kpend = b[sub]
                        continue
                    if lab is not None and use_delay:
                        # ---- kick with the delayed measured signal: m constant over the kick
                        r0, r1, r2_, r3, w0, w1, w2, w3, have = delayed_weights(
                            step + koff[sub] - delay, nhist
                        )
                        for l in range(W):
                            x = nx[l]
                            y = ny[l]
                            z = nz[l]
                            fx = a2c2 * x
                            fy = a2s2 * y
                            sd = (
                                w0 * hist[r0, l]
                                + w1 * hist[r1, l]
                                + w2 * hist[r2_, l]
                                + w3 * hist[r3, l]
                            )
                            mm = 1.0 + chir2 * sd if have else 1.0
                            mm = min(max(mm, m_lo), m_hi)
                            f = tk * mm
                            Lx[l] += -z * fy * f
                            Ly[l] += z * fx * f
                            Lz[l] += (x * fy - y * fx) * f
                        continue
                    # ---- kick: exact flow of L' = m tau(n), m = clip(1 + c.L) in [m_lo, m_hi]
                    wide = False
                    if plain:  # no feedback: m = 1
                        for l in range(W):
                            x = nx[l]
                            y = ny[l]
                            z = nz[l]
                            fx = a2c2 * x
                            fy = a2s2 * y
                            Lx[l] += -z * fy * tk
                            Ly[l] += z * fx * tk
                            Lz[l] += (x * fy - y * fx) * tk
                        continue
                    if lab is None or not use_detq:  # ideal signal: g(n) inline
                        for l in range(W):
                            lx = Lx[l]
                            ly = Ly[l]
                            lz = Lz[l]
                            ox[l] = lx
                            oy[l] = ly
                            oz[l] = lz
                            x = nx[l]
                            y = ny[l]
                            z = nz[l]
                            if xi_family:  # g = (0, w_xi n_y, w_eta n_z)
                                gx, gy, gz = 0.0, wxi * y, weta * z
                            else:
                                gx, gy, gz = g_ideal(x, y, z, wpy, wpz, wxi, weta)
                            Lx[l], Ly[l], Lz[l], xx = kick_series(
                                x,
                                y,
                                z,
                                lx,
                                ly,
                                lz,
                                gx,
                                gy,
                                gz,
                                a2c2,
                                a2s2,
                                gain,
                                tk,
                                chir2 * eta[l],
                                m_lo,
                                m_hi,
                            )
                            xa[l] = xx
                            wide |= abs(xx) >= 1e-2
                    else:  # detector signal: g(n) first, in its own loop (vectorises)
                        for l in range(W):
                            gxa[l], gya[l], gza[l] = g_detector(nx[l], ny[l], nz[l], det)
                        for l in range(W):
                            lx = Lx[l]
                            ly = Ly[l]
                            lz = Lz[l]
                            ox[l] = lx
                            oy[l] = ly
                            oz[l] = lz
                            Lx[l], Ly[l], Lz[l], xx = kick_series(
                                nx[l],
                                ny[l],
                                nz[l],
                                lx,
                                ly,
                                lz,
                                gxa[l],
                                gya[l],
                                gza[l],
                                a2c2,
                                a2s2,
                                gain,
                                tk,
                                chir2 * eta[l],
                                m_lo,
                                m_hi,
                            )
                            xa[l] = xx
                            wide |= abs(xx) >= 1e-2
                    if wide:
                        for l in range(W):
                            if abs(xa[l]) >= 1e-2:
                                Lx[l], Ly[l], Lz[l] = kick_exact(
                                    nx[l],
                                    ny[l],
                                    nz[l],
                                    ox[l],
                                    oy[l],
                                    oz[l],
                                    tk,
                                    a2c2,
                                    a2s2,
                                    gain,
                                    wpy,
                                    wpz,
                                    wxi,
                                    weta,
                                    m_lo,
                                    m_hi,
                                    chir2 * eta[l],
                                    det,
                                )
                step += 1
                if noisy is not None and noise != 0:
                    # symmetric (Strang) placement: half a noise step before the first and after
                    # the last deterministic step of each sample, a full one (two merged halves,
                    # exact: n is fixed between them) between steps
                    half = _k == sps - 1
                    noise_step(
                        lanes,
                        gen,
                        use_gas,
                        use_shot,
                        ou_half if half else ou,
                        shot_half if half else shot,
                    )
            for l in range(W):
                x = nx[l]
                y = ny[l]
                z = nz[l]
                # cheap renormalisation once per sample (|n| is conserved up to rounding)
                r = 1.5 - 0.5 * (x * x + y * y + z * z)
                nx[l] = x * r
                ny[l] = y * r
                nz[l] = z * r
            for l in range(m):
                out_n[i0 + l, s, 0] = nx[l]
                out_n[i0 + l, s, 1] = ny[l]
                out_n[i0 + l, s, 2] = nz[l]
                out_L[i0 + l, s, 0] = Lx[l]
                out_L[i0 + l, s, 1] = Ly[l]
                out_L[i0 + l, s, 2] = Lz[l]
        for l in range(m):
            for q in range(4):
                rng[i0 + l, q] = st[l, q]


def integrate_ensemble(
    n0: np.ndarray,
    L0: np.ndarray,
    *,
    inertia_perp: float,
    inertia_axial: float,
    depth: float,
    ellipticity: float,
    feedback_length: float,
    signal: MeasuredSignal | str | None,
    chi_times: np.ndarray,
    chi_values: np.ndarray,
    dt: float,
    steps_per_sample: int,
    n_samples: int,
    composition: Composition | str | None = None,
    t0: float = 0.0,
    modulation_bounds: tuple[float, float] = (0.0, math.inf),
    gas_damping: tuple[float, float] = (0.0, 0.0),
    gas_kT: float = 0.0,
    shot_noise: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rng_state: np.ndarray | None = None,
    detection_noise: float = 0.0,
    delay: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate N rotors; returns (n, L) samples, each (N, n_samples, 3).

    Sample 0 is the initial state (at time ``t0``); sample j is at t0 + j steps_per_sample dt.
    ``signal``: a signal object (nanorotor.feedback.signals), a signal name, or None (no
    feedback). ``composition``: a :class:`Composition` or the name of one (default
    ``DEFAULT_COMPOSITION``, blanes-moan-6). ``t0`` is the time of the initial state, so a run can
    be continued in chunks: chi(t) is looked up at t0 + k dt. ``inertia_axial`` is not needed by
    the equations of motion in vector form (L.n is conserved and carries the spin); it is used by
    the gas noise.

    Noise (docs/noise.md): ``gas_damping`` = (Gamma_perp, Gamma_par) (1/s) with the gas at
    ``gas_kT`` (J) adds exact Ornstein-Uhlenbeck steps of L (n fixed), placed symmetrically (half
    before the first and after the last step of each sample, full ones between steps);
    ``shot_noise`` = (sqrt(2 K) (alpha_z - alpha_x), E0 cos th, E0 sin th), K = hbar k^3/(24 pi
    eps0), adds the photon-recoil kick. ``rng_state`` (N, 4) uint64 xoshiro256+ states (one
    stream per trajectory, nanorotor.streams) is required with noise and advanced in
    place. ``modulation_bounds`` = (m_min, m_max) clips the feedback modulation (m_min < 0, e.g.
    -inf: the modulation may go negative).
    ``detection_noise``: one-sided PSD (s^-2/Hz) of white noise on the measured q q' (held
    for a step, variance PSD / (2 dt)); ``delay`` (s): the modulation uses the signal measured
    that long before (0, or at least ``composition.min_delay_steps()`` steps).
    """
    n0 = np.ascontiguousarray(n0, dtype=np.float64)
    L0 = np.ascontiguousarray(L0, dtype=np.float64)
    if n0.ndim != 2 or n0.shape[1] != 3 or L0.shape != n0.shape:
        raise ValueError(f"n0 and L0 must both be (N, 3); got {n0.shape} and {L0.shape}")
    if not (inertia_perp > 0 and inertia_axial > 0 and depth >= 0 and feedback_length >= 0):
        raise ValueError("inertias must be positive, depth and feedback_length non-negative")
    if not (0.0 <= ellipticity < math.pi / 4):
        raise ValueError(f"ellipticity must be in [0, pi/4), got {ellipticity!r}")
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt must be positive, got {dt!r}")
    steps_per_sample = int(steps_per_sample)
    n_samples = int(n_samples)
    if steps_per_sample < 1 or n_samples < 1:
        raise ValueError("steps_per_sample and n_samples must be >= 1")
    if isinstance(signal, str):
        signal = parse_signal(signal)
    weights, det, has_signal = kernel_form(signal)
    chi_times = np.ascontiguousarray(chi_times, dtype=np.float64).ravel()
    chi_values = np.ascontiguousarray(chi_values, dtype=np.float64).ravel()
    if chi_times.size == 0:
        chi_times, chi_values = np.zeros(1), np.zeros(1)
    if chi_times.shape != chi_values.shape:
        raise ValueError("chi_times and chi_values must have the same length")
    if chi_times[0] != 0.0 or np.any(np.diff(chi_times) <= 0):
        raise ValueError("chi_times must start at 0 and increase strictly")
    if np.any(chi_values < 0) or not np.all(np.isfinite(chi_values)):
        raise ValueError("chi_values must be finite and >= 0")
    method = _composition(composition)
    m_lo, m_hi = (float(v) for v in modulation_bounds)
    if not (m_lo <= 1.0 <= m_hi):
        raise ValueError(f"modulation_bounds must satisfy min <= 1 <= max, got {modulation_bounds}")
    g_perp, g_par = (float(v) for v in gas_damping)
    if g_perp < 0 or g_par < 0 or gas_kT < 0:
        raise ValueError("gas damping rates and gas_kT must be >= 0")
    if detection_noise < 0 or delay < 0:
        raise ValueError("detection_noise and delay must be >= 0")
    delay_steps = delay_in_steps(delay, dt, method.min_delay_steps())
    N = n0.shape[0]
    out_n = np.empty((N, n_samples, 3))
    out_L = np.empty((N, n_samples, 3))
    if N == 0:
        return out_n, out_L

    def ou(h: float) -> np.ndarray:
        return ou_parameters(h, g_perp, g_par, gas_kT, inertia_perp, inertia_axial)

    ou_full, shot_full = ou(dt), shot_parameters(dt, shot_noise)
    noise = int(ou_full[0] < 1.0 or shot_full[0] > 0.0)
    det_sigma = math.sqrt(detection_noise / (2.0 * dt)) if detection_noise > 0 else 0.0
    if noise or det_sigma > 0:
        if rng_state is None or rng_state.shape != (N, 4) or rng_state.dtype != np.uint64:
            raise ValueError("noise needs rng_state, an (N, 4) uint64 array")
    else:
        rng_state = np.zeros((N, 4), dtype=np.uint64)
    a, b = method.arrays()
    c2 = math.cos(ellipticity) ** 2
    s2 = math.sin(ellipticity) ** 2
    params = KernelParameters(
        inv_ix=1.0 / inertia_perp,
        a2c2=2.0 * depth * c2,
        a2s2=2.0 * depth * s2,
        r2=float(feedback_length) ** 2,
        weights=weights,
        det=det,
        has_signal=has_signal,
        chi_times=chi_times,
        chi_values=chi_values,
        t0=float(t0),
        dt=float(dt),
        steps_per_sample=steps_per_sample,
        n_samples=n_samples,
        drift=a,
        kick=b,
        m_lo=m_lo,
        m_hi=m_hi,
        noise=noise,
        ou=ou_full,
        shot=shot_full,
        ou_half=ou(0.5 * dt),
        shot_half=shot_parameters(0.5 * dt, shot_noise),
        det_sigma=det_sigma,
        delay=delay_steps,
    )
    # compile-time gates (None prunes the code of a feature before numba types it, so a run
    # compiles only the features it uses): gas/shot noise; the lab's detection noise, delay and
    # detector signal. Each None implies the runtime flag the kernel tests is off as well.
    noisy = True if noise else None
    lab = True if (det_sigma > 0.0 or delay_steps > 0.0 or det[10] != 0.0) else None
    _splitting_kernel(n0, L0, rng_state, out_n, out_L, params, noisy, lab)
    return out_n, out_L
