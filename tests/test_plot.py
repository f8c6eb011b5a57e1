"""nanorotor.plot: the helpers draw the dataset's numbers (the mean line is the file's mean, the
PSD the file's PSD or the reduction's own Welch of the series, the theory marks sit at the
package's libration frequencies, the Boltzmann law integrates to 1, the heat map holds the
sweep's array), refuse a missing variable by name, and importing them leaves matplotlib's
backend alone."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tomllib

import numpy as np
import pytest
import xarray as xr
from matplotlib.figure import Figure

from nanorotor import parse_config, plot, run_ensemble
from nanorotor.config import DEFAULT_CONFIG_TOML

N, DT, S, NPERSEG = 8, 2e-6, 101, 20


def _data() -> dict:
    d = tomllib.loads(DEFAULT_CONFIG_TOML)
    d["run"].update(trajectories=N, duration="0.2 ms", seed=4)
    d["trap"]["ellipticity"] = 0.3  # omega_xi != omega_eta: two distinct marks
    d["output"].update(
        sample_interval="2 us",
        variables=["energy", "p_y"],
        statistics=["energy"],
        final=["energy"],
        psd=["p_y"],
        psd_window="40 us",
    )
    return d


@pytest.fixture(scope="module")
def ds(tmp_path_factory) -> xr.Dataset:
    out = tmp_path_factory.mktemp("plot") / "run.nc"
    with xr.open_dataset(run_ensemble(parse_config(_data()), out, workers=1)) as f:
        return f.load()


def _ax():
    return Figure().subplots()


REDUCTIONS = ["energy_mean", "energy_std", "energy_quantile", "energy_final", "p_y_psd"]


def test_importing_leaves_the_backend_alone():
    code = (
        "import sys, matplotlib; matplotlib.use('svg'); "
        "import nanorotor, nanorotor.plot, nanorotor.plots; "
        "assert matplotlib.get_backend() == 'svg', matplotlib.get_backend(); "
        "assert 'matplotlib.pyplot' not in sys.modules"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_energy_draws_the_files_mean_and_band(ds):
    assert ds.sizes["time"] == S
    ax = plot.energy(ds, _ax())
    (line,) = ax.get_lines()
    np.testing.assert_array_equal(line.get_xdata(), ds["time"].values * 1e3)
    np.testing.assert_array_equal(line.get_ydata(), ds["energy_mean"].values)
    # the band: mean +- std / sqrt(N) from the file's std
    _, mean, lo, hi = plot.ensemble_band(ds, "energy", "sem")
    sem = ds["energy_std"].values / math.sqrt(N)
    np.testing.assert_array_equal(lo, mean - sem)
    np.testing.assert_array_equal(hi, mean + sem)
    y = np.concatenate([p.vertices[:, 1] for p in ax.collections[0].get_paths()])
    assert y.min() == pytest.approx((mean - sem).min()) and y.max() == pytest.approx(hi.max())
    _, _, qlo, qhi = plot.ensemble_band(ds, "energy", "quantile")
    np.testing.assert_array_equal(qlo, ds["energy_quantile"].values[0])
    np.testing.assert_array_equal(qhi, ds["energy_quantile"].values[-1])
    assert plot.energy(ds, _ax(), log=True).get_yscale() == "log"


def test_energy_from_the_series_equals_the_reductions(ds):
    series = ds.drop_vars(REDUCTIONS)
    scale = float(np.abs(ds["energy"].values).max())
    for band in ("sem", "std", "quantile"):
        got = plot.ensemble_band(series, "energy", band)
        want = plot.ensemble_band(ds, "energy", band)
        for g, w in zip(got[1:], want[1:], strict=True):
            np.testing.assert_allclose(g, w, rtol=0, atol=1e-12 * scale)
    (line,) = plot.energy(series, _ax(), band=None).get_lines()
    np.testing.assert_array_equal(line.get_ydata(), ds["energy"].values.mean(axis=0))


def test_spectrum_is_the_files_psd_with_marks_at_the_libration_frequencies(ds):
    ax = plot.spectrum(ds, "p_y", _ax())
    line = ax.get_lines()[0]
    f = ds["frequency"].values
    np.testing.assert_array_equal(line.get_xdata(), f[1:])
    np.testing.assert_array_equal(line.get_ydata(), ds["p_y_psd"].values[1:])
    assert ax.get_xscale() == ax.get_yscale() == "log"
    system = parse_config(_data()).system()
    w = (system.omega_eta, system.omega_xi)  # about lab y, z; the spin about x is free
    assert w[0] != w[1]
    marks = {ln.get_gid(): ln.get_xdata() for ln in ax.get_lines()[1:]}
    assert set(marks) == {"libration_y", "libration_z"}
    for axis, wk in zip("yz", w, strict=True):
        np.testing.assert_allclose(marks[f"libration_{axis}"], wk / (2 * math.pi), rtol=1e-15)
    assert len(plot.spectrum(ds, "p_y", _ax(), theory=False).get_lines()) == 1


def test_spectrum_from_the_series_is_the_reductions_welch(ds):
    series = ds.drop_vars(REDUCTIONS)  # the run's psd_window is taken from its config
    line = plot.spectrum(series, "p_y", _ax(), theory=False).get_lines()[0]
    np.testing.assert_allclose(line.get_ydata(), ds["p_y_psd"].values[1:], rtol=1e-12)
    f, p = plot.welch_spectrum(ds["p_y"].values, DT, 10)
    line = plot.spectrum(series, "p_y", _ax(), theory=False, segment=10 * DT).get_lines()[0]
    np.testing.assert_array_equal(line.get_ydata(), p[1:])
    assert f[1] == pytest.approx(1 / (10 * DT))


@pytest.mark.parametrize("dof", [2, 4, 6])
def test_boltzmann_density_integrates_to_one(dof):
    from scipy.integrate import quad

    T = 300.0
    norm, _ = quad(lambda e: plot.boltzmann_density(e, T, dof), 0, np.inf, epsabs=1e-13)
    mean, _ = quad(lambda e: e * plot.boltzmann_density(e, T, dof), 0, np.inf, epsrel=1e-12)
    assert norm == pytest.approx(1.0, abs=1e-10)
    assert mean == pytest.approx(dof / 2 * T, rel=1e-10)  # equipartition: k_B T/2 per DOF
    x = np.linspace(0, 20 * T, 1001)
    d = plot.boltzmann_density(x, T, dof)
    if dof == 4:  # the symmetric top's four cooled DOF: eps exp(-eps/T) / T^2
        np.testing.assert_allclose(d, x * np.exp(-x / T) / T**2, rtol=1e-12, atol=1e-300)


def test_histogram_draws_the_files_energies_beside_the_boltzmann_law(ds):
    assert plot.energy_dof(ds) == 4
    ax = plot.histogram(ds, time=[0, -1], ax=_ax())
    bars = [p for p in ax.patches]
    assert len(bars) == 2 * 39  # two histograms on 40 edges
    e0, e1 = ds["energy"].values[:, 0], ds["energy_final"].values
    hi = np.percentile(np.concatenate([e0, e1]), 99.5)
    edges = np.linspace(0, hi, 40)
    for k, values in enumerate((e0, e1)):
        want, _ = np.histogram(values, bins=edges, density=True)
        got = [b.get_height() for b in bars[39 * k : 39 * (k + 1)]]
        np.testing.assert_allclose(got, want, rtol=1e-12)
    (law,) = [ln for ln in ax.get_lines() if ln.get_gid() == "boltzmann_4"]
    x = law.get_xdata()
    T = parse_config(_data()).environment.temperature
    np.testing.assert_allclose(law.get_ydata(), x * np.exp(-x / T) / T**2, rtol=1e-12)
    ax = plot.histogram(ds, ax=_ax(), dof=(4, 2), temperature=10.0)
    assert {ln.get_gid() for ln in ax.get_lines()} == {"boltzmann_4", "boltzmann_2"}


def _sweep_ds(mode: str = "grid") -> xr.Dataset:
    """A sweep results file's per-point summaries, laid out as sweep.run_sweep writes them."""
    rng = np.random.default_rng(1)
    if mode == "grid":
        a, b = "trap.ellipticity", "feedback.strength"
        mean = rng.uniform(1, 10, (3, 2))
        ds = xr.Dataset(
            {
                "final_energy_mean": ((a, b), mean, {"units": "K"}),
                "final_energy_sem": ((a, b), 0.1 * mean, {"units": "K"}),
                "energy_mean": ((a, b, "time"), rng.uniform(1, 10, (3, 2, 5)), {"units": "K"}),
            },
            coords={
                a: (a, [0.0, 0.39, 0.785], {"units": "rad"}),
                b: (b, [1e7, 1e9], {"units": "s/m^2"}),
                "time": np.arange(5) * 1e-5,
            },
        )
        spec = {"start": 1e7, "stop": 1e9, "num": 2, "scale": "log"}
        params = [{"name": a, "spec": {}}, {"name": b, "spec": spec}]
        dims = [a, b]
    else:
        ds = xr.Dataset(
            {
                "final_energy_mean": ("point", [5.0, 7.0], {"units": "K"}),
                "final_energy_sem": ("point", [0.5, 0.25], {"units": "K"}),
            },
            coords={"point": [0, 1], "feedback.signal": ("point", ["py", "xi+eta"])},
        )
        params, dims = [{"name": "feedback.signal", "spec": ["py", "xi+eta"]}], ["point"]
    ds.attrs["sweep"] = json.dumps({"mode": mode, "dims": dims, "parameters": params})
    return ds


def test_sweep_map_heat_map_holds_the_sweeps_array():
    ds = _sweep_ds()
    ax = plot.sweep_map(ds, "final_energy_mean", _ax())
    (mesh,) = ax.collections
    np.testing.assert_array_equal(
        np.asarray(mesh.get_array()).reshape(3, 2), ds["final_energy_mean"].values
    )
    assert ax.get_xscale() == "log" and ax.get_yscale() == "linear"  # strength swept on log
    assert "feedback.strength" in ax.get_xlabel() and "rad" in ax.get_ylabel()
    # a list swept out of order: labelled cells in the file's order, not overlapping cells
    shuffled = ds.isel({"trap.ellipticity": [2, 0, 1]})
    ax = plot.sweep_map(shuffled, "final_energy_mean", _ax())
    np.testing.assert_array_equal(
        np.asarray(ax.collections[0].get_array()).reshape(3, 2),
        shuffled["final_energy_mean"].values,
    )
    assert [t.get_text() for t in ax.get_yticklabels()] == ["0.785", "0.0", "0.39"]
    # one key selected away: a line over the other, with the file's standard errors
    line = plot.sweep_map(ds.isel({"feedback.strength": 1}), ax=_ax()).get_lines()[0]
    np.testing.assert_array_equal(line.get_xdata(), ds["trap.ellipticity"].values)
    np.testing.assert_array_equal(line.get_ydata(), ds["final_energy_mean"].values[:, 1])
    ax = plot.sweep_map(ds, "energy_mean", _ax(), time=2)
    np.testing.assert_array_equal(
        np.asarray(ax.collections[0].get_array()).reshape(3, 2),
        ds["energy_mean"].values[:, :, 2],
    )


def test_one_dimensional_sweep_is_a_line_with_its_error_bars():
    ds = _sweep_ds("zip")
    ax = plot.sweep_map(ds, "final_energy_mean", _ax())
    line = ax.get_lines()[0]
    np.testing.assert_array_equal(line.get_ydata(), [5.0, 7.0])
    segs = ax.collections[0].get_segments()  # the error bars
    np.testing.assert_allclose([s[1, 1] - s[0, 1] for s in segs], [1.0, 0.5])
    assert [t.get_text() for t in ax.get_xticklabels()] == ["py", "xi+eta"]


def test_missing_variables_are_named(ds):
    bare = ds.drop_vars(["energy", *REDUCTIONS])
    with pytest.raises(ValueError, match=r"'energy_mean' or 'energy'.*the dataset has .*p_y"):
        plot.energy(bare, _ax())
    with pytest.raises(ValueError, match=r"'p_z_psd' or 'p_z'"):
        plot.spectrum(ds, "p_z", _ax())
    with pytest.raises(ValueError, match=r"'energy' or 'energy_final'"):
        plot.histogram(bare, ax=_ax())
    with pytest.raises(ValueError, match="no 'config' attribute"):
        plot.spectrum(xr.Dataset(ds.data_vars), "p_y", _ax())
    with pytest.raises(ValueError, match="'final_energy_mean'"):
        plot.sweep_map(ds, ax=_ax())
    with pytest.raises(ValueError, match="per trajectory"):
        plot.sweep_map(ds, "energy_final", _ax())


def test_helpers_make_their_own_figure_when_no_axes_are_given(ds):
    import matplotlib.pyplot as plt

    for ax in (plot.energy(ds), plot.spectrum(ds), plot.histogram(ds)):
        assert ax.figure.number in plt.get_fignums()  # a pyplot figure: shown inline
        plt.close(ax.figure)
