"""``nanorotor reproduce feedback``: the measured feedback loop against its linear theory
(beyond the paper; issue 23, docs/feedback.md).

The paper's dumbbell (1550 nm, 500 mW, NA 0.45, linear polarisation; librations about lab y and
z at omega = 2.19e6 rad/s, the spin about its axis free) in N2 at PRESSURE = 1e-6 Pa and 300 K:
gas heating (~760 phonons/s) and measurement backaction (~1830 phonons/s at any efficiency, the
record's shot noise) are both present. The record is at the quantum limit of efficiency eta
(``[measurement] efficiency``), the estimate a Kalman filter, the torque ideal.

(a) The occupation against eta (EFFICIENCIES) for cold damping at its optimal gamma_fb and for
LQG at its optimal control cost: the linear theory (``steady_state(...).occupation`` at the
kernel's step, lines) and the simulation (points, mean over trajectories of each trajectory's
time average over the second half of the run, 3-SE bars), with the weak-measurement limit
(sqrt(Gamma_tot/Gamma_meas) - 1)/2 dashed.

(b) The occupation against the cold-damping gain gamma_fb at eta = SWEEP_EFFICIENCY.

(c) The asymmetric example body (models.rigid.EXAMPLE_BODY: a ``shape = "rigid"`` body in
1.4e7 V/m at ellipticity 0.39, three librations) under LQG at its optimum against eta, each mode
against its own theory and weak-measurement limit. A body given by its tensors has no gas model:
its damping is the dumbbell's at PRESSURE on every axis (ASYMMETRIC_DAMPING).

Each point starts thermal at (n_theory + 1/2) hbar omega / k_B (near its steady state) and runs
for SETTLE / gamma_ref, clipped to DURATION_RANGE, with gamma_ref = 4 sqrt(Gamma_tot Gamma_meas)
(the weak-measurement optimum of cold damping, at which the Kalman estimate settles) or the
cold-damping gain where lower. The optimal gains themselves are strong (cold damping on the
Kalman estimate is best at gamma_fb ~ 1.5 omega, where it is close to LQG). The two confined
modes (y, z) have the same theory; a point's value per trajectory is their mean.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import constants as sc
from ..config import Config
from ..models import rigid
from ..plots import plt
from .common import Summary, paper_config, run_to_file

__all__ = [
    "PRESSURE",
    "EFFICIENCIES",
    "SWEEP_EFFICIENCY",
    "SWEEP_DAMPING",
    "GAO",
    "feedback_config",
    "run",
]

PRESSURE = 1e-6  #: Pa (N2 at GAS_TEMPERATURE): gas and backaction heating both present
GAS_TEMPERATURE = 300.0  #: K
EFFICIENCIES = (0.005, 0.02, 0.1, 0.3, 1.0)  #: (a)
SWEEP_EFFICIENCY = 0.1  #: (b)
SWEEP_DAMPING = (300.0, 1000.0, 3000.0, 1e4, 3e4, 3e5)  #: (b): gamma_fb (1/s)
SETTLE = 10.0  #: the run's length in 1/gamma_ref (the second half is averaged)
DURATION_RANGE = (4e-3, 20e-3)  #: s
SAMPLE_INTERVAL = 20e-6  #: s
LAWS = ("cold-damping", "lqg")

#: Gao et al., arXiv:2402.19245 (2024), from its abstract (the only part found): parametric
#: feedback on all three librations (all below 16 mK), one at 1.3 mK = 84 phonons, measurement
#: efficiency 0.5 % (backward scattering). Particle, pressure, power and frequencies: not found.
GAO = {"efficiency": 0.005, "occupation": 84.0, "temperature": 1.3e-3}

#: (c): the asymmetric example body (models.rigid.EXAMPLE_BODY, as tests/test_rigid_lab.py's
#: table body but with its diagonal polarizability) in its field, 1.4e7 V/m, ellipticity 0.39
ASYMMETRIC_BODY = {
    "shape": "rigid",
    "mass": "2.06e-17 kg",
    "moments_of_inertia": list(rigid.EXAMPLE_BODY["moments_of_inertia"]),
    "polarizability": list(rigid.EXAMPLE_BODY["polarizability"]),
    "feedback_length": "85 nm",
}
#: 1/s: a body given by its tensors has no gas model; the dumbbell's gas damping at PRESSURE
#: (4.25e-5 1/s) on every axis
ASYMMETRIC_DAMPING = 4.25e-5
ASYMMETRIC_EFFICIENCIES = EFFICIENCIES
#: the theory lines' eta grids (log, 0.003 .. 1): the optimal gains cost ~0.6 s per point
THEORY_POINTS = 17
ASYMMETRIC_THEORY_POINTS = 9


def feedback_config(
    efficiency: float,
    law: str,
    gain: float | str = "optimal",
    *,
    temperature: float = 3e-5,
    duration: float = 4e-3,
    trajectories: int = 100,
    seed: int = 1,
    body: str = "dumbbell",
) -> Config:
    """The set-up above: ``law`` "cold-damping" (``gain`` gamma_fb in 1/s) or "lqg" (``gain``
    the control cost rho), "optimal" for the law's optimum; ``temperature`` the initial thermal
    states' (K); ``body`` "dumbbell" (the paper's) or "asymmetric" (:data:`ASYMMETRIC_BODY`)."""
    fb = {"signal": "none", "strength": 0.0, "law": law, "estimator": "kalman"}
    fb["damping" if law == "cold-damping" else "control_cost"] = gain
    if body == "asymmetric":
        from ..config import parse_config

        ex = rigid.EXAMPLE_BODY
        data = {
            "particle": ASYMMETRIC_BODY,
            "trap": {
                "field_amplitude": f"{ex['field_amplitude']:g} V/m",
                "ellipticity": ex["ellipticity"],
            },
            "feedback": {k: v for k, v in fb.items() if k not in ("signal", "strength")},
            "measurement": {"efficiency": efficiency},
            "environment": {
                "temperature": temperature,
                "gas_temperature": GAS_TEMPERATURE,
                "pressure": PRESSURE,
                "rotational_damping": [ASYMMETRIC_DAMPING] * 3,
            },
            "run": {"trajectories": trajectories, "duration": duration, "seed": seed},
            "output": {"sample_interval": SAMPLE_INTERVAL, "variables": ["occupation"]},
        }
        return parse_config(data, "(reproduce feedback, asymmetric)")
    return paper_config(
        feedback=fb,
        measurement={"efficiency": efficiency},
        environment={
            "temperature": temperature,
            "gas_temperature": GAS_TEMPERATURE,
            "pressure": PRESSURE,
        },
        run={"trajectories": trajectories, "duration": duration, "seed": seed},
        output={"sample_interval": SAMPLE_INTERVAL, "variables": ["occupation"]},
    )


def _step(config: Config) -> float:
    """The kernel's step dt (s): the loop's sample and hold time."""
    from ..integrators.fast_rigid import rigid_step

    s = config.system()
    dt, _ = rigid_step(
        s.rotor, s.feedback, config.output.sample_interval, temperature=s.temperature
    )
    return dt


def _theory(config: Config, dt: float) -> dict:
    """Per loop mode: the linear theory's occupation, the weak-measurement limit and the gain
    the loop designs (gamma_fb for cold damping, rho for LQG; the optimum where not given)."""
    from ..control import linear

    loop = config.system().loop
    out = {}
    for m in loop.modes:
        model = m.model(dt)
        est, L = loop.design(m, dt)
        if m.gain is not None:
            gain = m.gain
        elif loop.law == "cold-damping":
            gain = linear.optimal_damping(model, loop.estimator)
        else:
            gain = linear.optimal_control_cost(model)
        out[m.axis] = {
            "occupation": linear.steady_state(model, est, L).occupation,
            "limit": linear.weak_measurement_limit(model),
            "gain": float(gain),
            "frequency": m.frequency,
            "model": model,
        }
    return out


def _curves(
    model, efficiencies: np.ndarray, dampings: np.ndarray, base_eta: float, laws=LAWS
) -> dict:
    """The theory lines: ``laws`` at their optima (cold damping, LQG) and the weak-measurement
    limit against eta (the imprecision at the quantum limit scales as 1/eta), and cold damping
    against gamma_fb at ``base_eta`` (the eta of ``model``)."""
    from dataclasses import replace

    from ..control import linear

    cd, lqg, lim = [], [], []
    for eta in efficiencies:
        m = replace(model, imprecision=model.imprecision * base_eta / eta)
        est = linear.kalman(m)
        if "cold-damping" in laws:
            L = linear.cold_damping_gain(m, linear.optimal_damping(m))
            cd.append(linear.steady_state(m, est, L).occupation)
        if "lqg" in laws:
            L = linear.lqr_gain(m, linear.optimal_control_cost(m))
            lqg.append(linear.steady_state(m, est, L).occupation)
        lim.append(linear.weak_measurement_limit(m))
    est = linear.kalman(model)
    sweep = []
    for g in dampings:
        try:
            n = linear.steady_state(model, est, linear.cold_damping_gain(model, g)).occupation
        except (ValueError, np.linalg.LinAlgError):
            n = math.nan
        sweep.append(n)
    return {
        "cold-damping": np.array(cd),
        "lqg": np.array(lqg),
        "limit": np.array(lim),
        "sweep": np.array(sweep),
    }


def _rate(theory: dict, gain) -> float:
    """gamma_ref (1/s): the rate the run's length is measured in, 4 sqrt(Gamma_tot Gamma_meas)
    (the optimal cold-damping rate of a weakly measured mode, Eq. F21; the Kalman estimate
    settles at about this rate) or a lower cold-damping gain."""
    m = next(iter(theory.values()))["model"]
    rate = 4.0 * math.sqrt(m.heating_rate * m.measurement_rate)
    return min(rate, float(gain)) if isinstance(gain, int | float) else rate


def _simulate(
    efficiency, law, gain, out: Path, name, trajectories, seed, workers, progress, body="dumbbell"
):
    """One point: (theory per mode, per-trajectory time averages (trajectory, mode) of the
    confined modes in the theory's order, duration, initial temperature, dt)."""
    probe = feedback_config(efficiency, law, gain, body=body)
    dt = _step(probe)
    theory = _theory(probe, dt)
    duration = float(np.clip(SETTLE / _rate(theory, gain), *DURATION_RANGE))
    duration = SAMPLE_INTERVAL * math.ceil(duration / SAMPLE_INTERVAL - 1e-9)
    temperature = float(
        np.mean(
            [(t["occupation"] + 0.5) * sc.hbar * t["frequency"] / sc.k for t in theory.values()]
        )
    )
    cfg = feedback_config(
        efficiency,
        law,
        gain,
        temperature=temperature,
        duration=duration,
        trajectories=trajectories,
        seed=seed,
        body=body,
    )
    ds = run_to_file(cfg, out / f"feedback_{name}.nc", workers=workers, progress=progress)
    occ = ds["occupation"].values  # (trajectory, time, mode)
    axes = [list(ds["mode"].values).index(a) for a in theory]
    half = occ.shape[1] // 2
    per_traj = occ[:, half:, :][:, :, axes].mean(axis=1)
    ds.close()
    return theory, per_traj, duration, temperature, dt


def _point(theory: dict, per_traj: np.ndarray) -> dict:
    """Mean, SE and z of the per-trajectory values (trajectory,) against the mean theory."""
    n = per_traj.size
    mean = float(per_traj.mean())
    se = float(per_traj.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    th = float(np.mean([t["occupation"] for t in theory.values()]))
    z = (mean - th) / se if se > 0 else math.nan
    return {"theory": th, "mean": mean, "se": se, "z": z}


#: parametric feedback on the record (docs/feedback.md): the paper's signal py+pz, chi, the loop
#: at 40 samples per period (the hold of m over a sample costs cooling at the default step)
PARAMETRIC = {"signal": "py+pz", "strength": 1e12, "steps_per_period": 40}
PARAMETRIC_TEMPERATURE = 1.5e-3  #: K, the initial states (near the steady state, ~100 phonons)
PARAMETRIC_DURATION = 8e-3  #: s (the last half averaged)


def parametric_config(efficiency: float | None, trajectories: int, seed: int) -> Config:
    """Parametric feedback (:data:`PARAMETRIC`) on the dumbbell at 1e-6 Pa: on the Kalman
    estimate of the record at ``efficiency``, or (None) on the ideal signal with the same shot
    noise."""
    fb = {"signal": PARAMETRIC["signal"], "strength": PARAMETRIC["strength"]}
    extra = {}
    if efficiency is None:
        extra["noise"] = {"shot_noise": True}
    else:
        fb["estimator"] = "kalman"
        extra["measurement"] = {"efficiency": efficiency}
    from ..config import parse_config
    from ..rigid_system import symmetric_top_trap

    base = paper_config()
    # the field E0 that gives the paper's omega (the general engine's, whose shot noise follows
    # from it; noise.shot_noise with trap.angular_frequency is refused there)
    e0 = symmetric_top_trap(base.particle.build(), base.trap.build()).field_amplitude
    data = base.to_toml_dict()
    for key in ("angular_frequency", "power", "numerical_aperture"):
        data["trap"].pop(key, None)
    data["trap"]["field_amplitude"] = e0
    data["feedback"] = fb
    data["environment"].update(
        temperature=PARAMETRIC_TEMPERATURE, gas_temperature=GAS_TEMPERATURE, pressure=PRESSURE
    )
    data["run"].update(
        trajectories=trajectories,
        duration=PARAMETRIC_DURATION,
        seed=seed,
        engine="general",
        steps_per_period=PARAMETRIC["steps_per_period"],
    )
    data["output"] = {"sample_interval": SAMPLE_INTERVAL, "variables": ["occupation"]}
    data.update(extra)
    return parse_config(data, "(reproduce feedback, parametric)")


def _parametric_points(s: Summary, out: Path, trajectories, seed, workers, progress) -> None:
    """Summary rows: parametric feedback on the ideal signal and on the record at Gao et al.'s
    eta = 0.5 % and at 1, the steady occupation of the librations (mean of y and z)."""
    for eta in (None, 1.0, GAO["efficiency"]):
        cfg = parametric_config(eta, trajectories, seed)
        name = "ideal" if eta is None else f"eta{eta:g}"
        ds = run_to_file(cfg, out / f"feedback_parametric_{name}.nc", workers=workers,
                         progress=progress)  # fmt: skip
        occ = ds["occupation"].values[:, :, 1:]  # modes y, z (x is the free spin)
        ds.close()
        per = occ[:, occ.shape[1] // 2 :].mean(axis=(1, 2))
        se = float(per.std(ddof=1) / math.sqrt(per.size)) if per.size > 1 else math.nan
        label = "the ideal signal" if eta is None else f"the record at eta = {eta:g}"
        s.add(
            f"parametric feedback (py+pz, chi = {PARAMETRIC['strength']:g} s/m^2) on {label}",
            float(per.mean()),
            se,
            unit="phonons",
            note=(
                f"dumbbell at {PRESSURE:g} Pa, {PARAMETRIC_DURATION * 1e3:g} ms from "
                f"{PARAMETRIC_TEMPERATURE * 1e3:g} mK, the last half averaged; "
                f"{PARAMETRIC['steps_per_period']} loop samples per period"
            ),
        )


def run(out: Path, trajectories: int = 200, seed: int = 1, workers=None, progress=None):
    out.mkdir(parents=True, exist_ok=True)
    s = Summary("feedback")
    points = []
    # (a) occupation against the efficiency, both laws at their optima
    for eta in EFFICIENCIES:
        for law in LAWS:
            name = f"eta{eta:g}_{law}"
            theory, per_traj, duration, temp, dt = _simulate(
                eta, law, "optimal", out, name, trajectories, seed, workers, progress
            )
            p = _point(theory, per_traj.mean(axis=1))
            gain = float(np.mean([t["gain"] for t in theory.values()]))
            limit = float(np.mean([t["limit"] for t in theory.values()]))
            points.append({"panel": "a", "eta": eta, "law": law, "gain": gain, **p})
            _add(s, "(a)", eta, law, gain, p, duration, temp, limit)
    # (b) occupation against the cold-damping gain at one efficiency
    for g in SWEEP_DAMPING:
        name = f"eta{SWEEP_EFFICIENCY:g}_gamma{g:g}"
        theory, per_traj, duration, temp, dt = _simulate(
            SWEEP_EFFICIENCY, "cold-damping", g, out, name, trajectories, seed, workers, progress
        )
        p = _point(theory, per_traj.mean(axis=1))
        limit = float(np.mean([t["limit"] for t in theory.values()]))
        points.append(
            {"panel": "b", "eta": SWEEP_EFFICIENCY, "law": "cold-damping", "gain": g, **p}
        )
        _add(s, "(b)", SWEEP_EFFICIENCY, "cold-damping", g, p, duration, temp, limit)
    # (c) the asymmetric body: LQG at its optimum, each libration against its own theory
    asym = []
    for eta in ASYMMETRIC_EFFICIENCIES:
        theory, per_traj, duration, temp, dt_a = _simulate(
            eta, "lqg", "optimal", out, f"asymmetric_eta{eta:g}", trajectories, seed, workers,
            progress, body="asymmetric",
        )  # fmt: skip
        for j, (axis, th) in enumerate(theory.items()):
            p = _point({axis: th}, per_traj[:, j])
            asym.append({"panel": "c", "eta": eta, "law": "lqg", "axis": axis, "gain": th["gain"],
                         "frequency": th["frequency"], **p})  # fmt: skip
            _add(s, f"(c) asymmetric body, mode {axis}:", eta, "lqg", th["gain"], p, duration,
                 temp, th["limit"])  # fmt: skip
            s.rows[-1]["axis"] = axis
    a_cfg = feedback_config(SWEEP_EFFICIENCY, "lqg", body="asymmetric")
    a_theory = _theory(a_cfg, _step(a_cfg))
    # the theory lines
    base_cfg = feedback_config(SWEEP_EFFICIENCY, "cold-damping")
    dt = _step(base_cfg)
    base = next(iter(_theory(base_cfg, dt).values()))
    model = base["model"]
    etas = np.geomspace(0.003, 1.0, THEORY_POINTS)
    dampings = np.geomspace(100.0, 1e7, 51)
    curves = _curves(model, etas, dampings, SWEEP_EFFICIENCY)
    a_etas = np.geomspace(0.003, 1.0, ASYMMETRIC_THEORY_POINTS)
    a_curves = {
        axis: _curves(th["model"], a_etas, dampings[:1], SWEEP_EFFICIENCY, laws=("lqg",))
        for axis, th in a_theory.items()
    }
    _figure(
        out / "feedback.png", points, etas, dampings, curves, base, trajectories, asym,
        (a_etas, a_curves),
    )  # fmt: skip
    points = points + asym
    # the context: heating rates, parametric feedback, Gao et al.
    gas = model.damping * sc.k * GAS_TEMPERATURE / (sc.hbar * model.frequency)
    s.add(
        "heating of each libration: gas / backaction (Gamma_tot = sum)",
        gas,
        unit="phonons/s",
        note=(
            f"backaction {model.heating_rate - gas:.4g} phonons/s; pressure {PRESSURE:g} Pa, "
            f"N2 at {GAS_TEMPERATURE:g} K; omega = {model.frequency:.4g} rad/s; loop step "
            f"dt = {dt:.4g} s"
        ),
    )
    z = np.array([p["z"] for p in points], dtype=float)
    z = z[np.isfinite(z)]
    s.add(
        "max |z| over the points (theory vs simulation)",
        float(np.max(np.abs(z))) if z.size else math.nan,
        note=f"{z.size} points, rms z {float(np.sqrt(np.mean(z**2))) if z.size else math.nan:.3g}",
    )
    _parametric_points(s, out, trajectories, seed, workers, progress)
    floor = 0.5 * (1.0 / math.sqrt(GAO["efficiency"]) - 1.0)
    dumbbell = float(np.interp(math.log(GAO["efficiency"]), np.log(etas), curves["lqg"]))
    w_gao = sc.k * GAO["temperature"] / (sc.hbar * (GAO["occupation"] + 0.5))
    s.add(
        "Gao et al. 2024 (arXiv:2402.19245): libration at eta = 0.5 %, parametric feedback",
        floor,
        paper=GAO["occupation"],
        unit="phonons",
        note=(
            "ours: the lowest occupation any linear feedback reaches at eta = 0.5 % without gas, "
            "(1/sqrt(eta) - 1)/2; the dumbbell here (1e-6 Pa, LQG) reaches "
            f"{dumbbell:.3g}. Their particle, pressure, power and frequencies were not found "
            "(only the abstract); 1.3 mK = 84 phonons implies omega ~ "
            f"{w_gao:.3g} rad/s (derived). Parametric feedback on the record: the rows above "
            "(the dumbbell's, not their particle)."
        ),
    )
    return s, ["feedback.png"]


def _add(s: Summary, panel, eta, law, gain, p, duration, temp, limit) -> None:
    unit = "1/s" if law == "cold-damping" else "(rho)"
    s.add(
        f"{panel} eta = {eta:g}, {law}, gain {gain:.4g} {unit}: occupation",
        p["mean"],
        p["se"],
        paper=p["theory"],
        unit="phonons",
        note=(
            f"paper column: linear theory; z = {p['z']:+.2f}; weak-measurement limit "
            f"{limit:.3g}; {duration * 1e3:.3g} ms from {temp:.3g} K"
        ),
    )
    s.rows[-1].update(
        eta=eta, law=law, gain=gain, theory=p["theory"], simulated=p["mean"], se=p["se"], z=p["z"]
    )
    for key in ("se", "z", "simulated"):
        v = s.rows[-1][key]
        if v is not None and not math.isfinite(v):
            s.rows[-1][key] = None


def _figure(
    path: Path, points, etas, dampings, curves, base, trajectories: int, asym, a_curves
) -> None:
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(18, 5))
    colors = {"cold-damping": "C0", "lqg": "C1"}
    for law in LAWS:
        ax.loglog(etas, curves[law], color=colors[law], label=f"{law}, theory (optimal gain)")
        pts = [p for p in points if p["panel"] == "a" and p["law"] == law]
        ax.errorbar(
            [p["eta"] * (1.04 if law == "lqg" else 1 / 1.04) for p in pts],
            [p["mean"] for p in pts],
            yerr=[3 * p["se"] if math.isfinite(p["se"]) else 0.0 for p in pts],
            fmt="o",
            color=colors[law],
            ms=4,
            capsize=3,
            label=f"{law}, simulation (3 SE)",
        )
    ax.loglog(etas, curves["limit"], "k--", lw=1, label="weak-measurement limit")
    ax.set_xlabel("measurement efficiency eta")
    ax.set_ylabel("occupation (phonons)")
    ax.set_title(
        f"(a) dumbbell, {PRESSURE:g} Pa: occupation vs efficiency ({trajectories} trajectories)",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    bx.loglog(dampings, curves["sweep"], color="C0", label="cold damping, theory")
    pts = [p for p in points if p["panel"] == "b"]
    bx.errorbar(
        [p["gain"] for p in pts],
        [p["mean"] for p in pts],
        yerr=[3 * p["se"] if math.isfinite(p["se"]) else 0.0 for p in pts],
        fmt="o",
        color="C0",
        ms=4,
        capsize=3,
        label="simulation (3 SE)",
    )
    bx.axhline(base["limit"], color="k", ls="--", lw=1, label="weak-measurement limit")
    bx.axvline(base["gain"], color="0.6", ls=":", lw=1, label="optimal gamma_fb")
    bx.set_xlabel("cold-damping gain gamma_fb (1/s)")
    bx.set_ylabel("occupation (phonons)")
    bx.set_title(f"(b) eta = {SWEEP_EFFICIENCY:g}: occupation vs gain", fontsize=9)
    bx.legend(fontsize=8)
    a_etas, a_curves = a_curves
    for k, (axis, c) in enumerate(a_curves.items()):
        color = f"C{k + 2}"
        cx.loglog(a_etas, c["lqg"], color=color, label=f"mode {axis}, LQG theory")
        cx.loglog(a_etas, c["limit"], color=color, ls="--", lw=0.8)
        pts = [p for p in asym if p["axis"] == axis]
        cx.errorbar(
            [p["eta"] for p in pts],
            [p["mean"] for p in pts],
            yerr=[3 * p["se"] if math.isfinite(p["se"]) else 0.0 for p in pts],
            fmt="o",
            color=color,
            ms=4,
            capsize=3,
            label=f"mode {axis} ({pts[0]['frequency']:.3g} rad/s), simulation (3 SE)",
        )
    cx.set_xlabel("measurement efficiency eta")
    cx.set_ylabel("occupation (phonons)")
    cx.set_title(
        "(c) asymmetric example body, LQG (optimal); dashed: weak-measurement limits", fontsize=9
    )
    cx.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
