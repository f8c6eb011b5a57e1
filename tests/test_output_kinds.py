"""Issue 15: the ``[output]`` reductions (statistics, final, psd, detector traces, precision)
wired into the run: equal to numpy/scipy on the per-trajectory series of the same run, bitwise
independent of workers, chunk size and --resume, counted in the sizes before work, refused
before work when they do not fit, and bad keys refused with exit 2."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from scipy.signal import welch
from typer.testing import CliRunner

from nanorotor import parse_config, run_ensemble, safety
from nanorotor.cli import app
from nanorotor.config import DEFAULT_CONFIG_TOML, ConfigError
from nanorotor.describe import file_sizes

N, DT, S, NPERSEG = 70, 2e-6, 101, 20  # 70 trajectories: one full canonical block + 6


def _data(**output) -> dict:
    d = tomllib.loads(DEFAULT_CONFIG_TOML)
    d["run"].update(trajectories=N, duration="0.2 ms", seed=3)
    d["output"].update(sample_interval="2 us", **output)
    return d


REDUCE = {
    "statistics": ["energy", "p45"],
    "final": ["energy"],
    "psd": ["p_y", "px"],
    "psd_window": "40 us",
}
FULL = _data(variables=["energy", "p_y", "p45", "px"], **REDUCE)
REDUCED_ONLY = _data(variables=[], **REDUCE)
REDUCED_NAMES = [
    "energy_mean",
    "energy_std",
    "energy_quantile",
    "p45_mean",
    "p45_std",
    "p45_quantile",
    "energy_final",
    "p_y_psd",
    "px_psd",
]


def _open(path: Path) -> xr.Dataset:
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


@pytest.fixture(scope="module")
def full(tmp_path_factory) -> xr.Dataset:
    out = tmp_path_factory.mktemp("full") / "full.nc"
    return _open(run_ensemble(parse_config(FULL), out, workers=1, chunk_size=N))


@pytest.fixture(scope="module")
def reduced(tmp_path_factory) -> xr.Dataset:
    out = tmp_path_factory.mktemp("red") / "red.nc"
    return _open(run_ensemble(parse_config(REDUCED_ONLY), out, workers=1, chunk_size=N))


def test_statistics_and_psd_equal_numpy_and_scipy_of_the_series(full):
    ds = full
    assert ds.sizes == {"trajectory": N, "time": S, "quantile": 3, "frequency": NPERSEG // 2 + 1}
    for v in ("energy", "p45"):
        x = ds[v].values
        assert x.shape == (N, S) and float(x.std()) > 0
        scale = np.abs(x).max()
        np.testing.assert_allclose(
            ds[f"{v}_mean"].values, np.mean(x, axis=0), rtol=0, atol=1e-12 * scale
        )
        np.testing.assert_allclose(ds[f"{v}_std"].values, np.std(x, axis=0, ddof=1), rtol=1e-12)
        q = np.quantile(x, [0.05, 0.5, 0.95], axis=0)
        assert np.array_equal(ds[f"{v}_quantile"].values, q)  # exact
        assert ds[f"{v}_mean"].attrs["units"] == ds[v].attrs["units"]
    assert np.array_equal(ds["energy_final"].values, ds["energy"].values[:, -1])
    for v in ("p_y", "px"):
        f, p = welch(
            ds[v].values,
            fs=1 / DT,
            window="hann",
            nperseg=NPERSEG,
            noverlap=NPERSEG // 2,
            detrend="constant",
            scaling="density",
            axis=-1,
        )
        np.testing.assert_allclose(ds["frequency"].values, f, rtol=1e-15)
        np.testing.assert_allclose(ds[f"{v}_psd"].values, p.mean(axis=0), rtol=1e-12)
        assert float(ds[f"{v}_psd"].values[1:].max()) > 0
    assert ds["p_y_psd"].attrs["units"] == "1/Hz" and ds["px_psd"].attrs["units"] == "W^2/Hz"
    assert ds["frequency"].attrs["units"] == "Hz"
    assert ds["p45"].attrs["units"] == "W"  # detector traces as series


def test_psd_over_a_time_span_is_welch_of_those_samples(tmp_path, full):
    """psd_span = [start, stop) takes samples start <= t < stop only: scipy's Welch of that
    slice of the same run's series, mean over trajectories."""
    cfg = parse_config(
        _data(variables=["p_y"], psd=["p_y"], psd_window="40 us", psd_span=["60 us", "160 us"])
    )
    ds = _open(run_ensemble(cfg, tmp_path / "span.nc", workers=1, chunk_size=N))
    x = full["p_y"].values[:, 30:80]  # t = 60 us .. 158 us
    assert np.array_equal(ds["p_y"].values, full["p_y"].values)
    f, p = welch(x, fs=1 / DT, window="hann", nperseg=NPERSEG, axis=-1)
    np.testing.assert_allclose(ds["p_y_psd"].values, p.mean(axis=0), rtol=1e-12)
    whole = welch(full["p_y"].values, fs=1 / DT, nperseg=NPERSEG, axis=-1)[1].mean(axis=0)
    assert np.max(np.abs(ds["p_y_psd"].values / whole - 1)) > 1e-3  # the span matters
    assert ds["p_y_psd"].attrs["span_start_s"] == pytest.approx(60e-6)
    for span, says in (
        (["160 us", "60 us"], "start < stop"),
        (["60 us", "250 us"], "after the end"),
        (["61 us", "160 us"], "whole number"),
        (["60 us", "90 us"], "longer than output.psd_span"),
    ):
        with pytest.raises(ConfigError, match=says):
            parse_config(_data(psd=["p_y"], psd_window="40 us", psd_span=span))


def test_reductions_without_series_are_those_with_them(full, reduced):
    """variables = [] writes no series; the reductions are bitwise those of the run that also
    writes them (the series are computed for the reductions either way)."""
    assert not {"energy", "p_y", "p45", "px"} & set(reduced.data_vars)
    for name in REDUCED_NAMES + ["omega3", "clip_count"]:
        assert np.array_equal(reduced[name].values, full[name].values, equal_nan=True), name


def _interrupt_after(n_done: int):
    class Stop(Exception):
        pass

    def progress(done, total):
        if done >= n_done:
            raise Stop

    return Stop, progress


def test_bitwise_independent_of_workers_chunk_size_and_resume(tmp_path, reduced):
    cfg = parse_config(REDUCED_ONLY)
    for workers, size in ((2, 7), (1, 64), (2, 1 + N // 2)):
        out = run_ensemble(
            cfg, tmp_path / f"w{workers}_c{size}.nc", workers=workers, chunk_size=size
        )
        ds = _open(out)
        for name in REDUCED_NAMES:
            assert np.array_equal(ds[name].values, reduced[name].values), (workers, size, name)
    out = tmp_path / "resumed.nc"
    Stop, progress = _interrupt_after(30)
    with pytest.raises(Stop):
        run_ensemble(cfg, out, workers=1, chunk_size=9, progress=progress)
    chunks = sorted((tmp_path / "resumed.nc.chunks").glob("chunk_*.ckpt"))
    assert 0 < len(chunks) < 8 and not out.exists()
    from nanorotor.io import layout, planned_bytes
    from nanorotor.outputs import wiring
    from nanorotor.outputs.wiring import size_kwargs

    assert layout._PARTIAL_PREFIX == wiring.PARTIAL_PREFIX  # the checkpoint's packed partials
    planned = planned_bytes([], 9, S, **size_kwargs(cfg))  # the space check's estimate
    for c in chunks:
        assert c.stat().st_size <= planned <= 3 * c.stat().st_size, (c.name, planned)
    run_ensemble(cfg, out, workers=2, chunk_size=9, resume=True)
    ds = _open(out)
    for name in REDUCED_NAMES:
        assert np.array_equal(ds[name].values, reduced[name].values), name


@pytest.mark.parametrize("keep", [0, 100_000])
def test_chunks_kept_in_memory_or_read_back_give_the_same_file(
    tmp_path, reduced, monkeypatch, keep
):
    """A run keeps its series-less chunks in memory for the merge up to io.store.KEEP_BYTES and
    reads the rest back from their checkpoints: nothing kept (0) or the first two of eight
    chunks (100 kB; 45 kB a chunk) gives the same numbers as keeping all."""
    from nanorotor.io import store

    monkeypatch.setattr(store, "KEEP_BYTES", keep)
    out = run_ensemble(parse_config(REDUCED_ONLY), tmp_path / "k.nc", workers=1, chunk_size=9)
    ds = _open(out)
    for name in REDUCED_NAMES:
        assert np.array_equal(ds[name].values, reduced[name].values), name


def test_float32_series_reduced_from_float64(tmp_path, full):
    cfg = parse_config(_data(variables=["energy"], precision="float32", **REDUCE))
    ds = _open(run_ensemble(cfg, tmp_path / "f32.nc", workers=1, chunk_size=32))
    assert ds["energy"].dtype == np.float32 and ds["energy_mean"].dtype == np.float64
    assert np.array_equal(ds["energy"].values, full["energy"].values.astype(np.float32))
    for name in REDUCED_NAMES:
        assert np.array_equal(ds[name].values, full[name].values), name


def test_sizes_before_work_bound_the_files(tmp_path, full):
    """The first line of `run` and `info` count the reductions; the estimate is not below the
    file (nor far above it), and float32 halves the series' share."""
    path = tmp_path / "full.nc"
    cfg = parse_config(FULL)
    run_ensemble(cfg, path, workers=1, chunk_size=N)
    est, _ = file_sizes(cfg)
    size = path.stat().st_size
    assert size <= est <= 1.2 * size + 60_000, (size, est)
    series = file_sizes(parse_config(_data(variables=["energy", "p_y", "p45", "px"])))[0]
    reduced = file_sizes(parse_config(REDUCED_ONLY))[0]
    assert reduced < est and est - reduced >= 4 * N * S * 8  # the four series
    assert est > series  # the reductions add their share
    half = file_sizes(parse_config(_data(variables=["energy"] * 1, precision="float32")))[0]
    dbl = file_sizes(parse_config(_data(variables=["energy"])))[0]
    assert dbl - half >= N * S * 4 - 1000


def _cli(*args: str):
    res = CliRunner().invoke(app, [str(a) for a in args])
    return res, " ".join(res.output.split())


def test_a_run_that_cannot_fit_is_refused_naming_size_free_space_and_keys(tmp_path, monkeypatch):
    cfg = tmp_path / "r.toml"
    cfg.write_text(DEFAULT_CONFIG_TOML + 'variables = ["energy"]\nstatistics = ["energy"]\n')
    out = tmp_path / "r.nc"
    monkeypatch.setattr(safety, "free_bytes", lambda path: 100_000)
    res, text = _cli("run", cfg, "-o", out, "--no-figures")
    assert res.exit_code == 2, text
    config = parse_config(tomllib.loads(cfg.read_text()))
    results, checkpoints = file_sizes(config)
    first = text.split("error:")[0]  # the run's first line gives the size before work
    assert f"about {safety.format_bytes(results)}" in first
    assert f"checkpoints {safety.format_bytes(checkpoints)}" in first
    assert "100 kB free" in text and "results file" in text
    assert f"needs about {safety.format_bytes(results + checkpoints)}" in text
    for key in ("sample_interval", "variables", "precision", "statistics"):
        assert f"[output] {key}" in text, key
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.toml"]


@pytest.mark.parametrize(
    ("output", "says"),
    [
        ('statistics = ["enrgy"]', ["output.statistics.0", "'enrgy'", "'energy'", "'p45'"]),
        ('final = ["p_x"]', ["output.final.0", "'p_x'", "'px'"]),
        ('psd = ["p_y"]', ["output.psd_window", "output.psd needs"]),
        ('psd = ["p_y"]\npsd_window = "3.5 us"', ["output.psd_window", "whole number"]),
        ('psd = ["p_y"]\npsd_window = "2 ms"', ["output.psd_window", "longer than"]),
        ('precision = "float16"', ["output.precision", "'float16'", "'float32'"]),
        ('statistics = ["energy", "energy"]', ["output.statistics", "more than once"]),
    ],
)
def test_bad_output_keys_exit_2_naming_key_value_and_allowed(tmp_path, output, says):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(DEFAULT_CONFIG_TOML + output + "\n")
    res, text = _cli("run", cfg, "-o", tmp_path / "x.nc", "-q", "--no-figures")
    assert res.exit_code == 2, text
    for s in says:
        assert s in text, (s, text)
    with pytest.raises(ConfigError):
        parse_config(tomllib.loads(cfg.read_text()))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_config_without_the_new_keys_resolves_as_before():
    d = tomllib.loads(DEFAULT_CONFIG_TOML)
    assert set(parse_config(d).to_toml_dict()["output"]) == {"sample_interval", "variables"}


def test_detection_noise_of_the_config_reaches_the_traces():
    """feedback.detection_noise S (s^-2/Hz, on the measured q q') -> white noise
    S k^2 / omega^2 (W^2/Hz) on each trace, k = dP/dq its calibration slope (docs/outputs.md);
    chunk_outputs adds exactly that noise, from the trajectories' own detector streams."""
    from nanorotor.outputs.detector import detector_model, detector_traces
    from nanorotor.outputs.wiring import chunk_outputs, trace_noise_psd

    data = _data(variables=["p45", "px"])
    data["feedback"]["detection_noise"] = "1e2 1/s^2/Hz"
    cfg = parse_config(data)
    system = cfg.system()
    model = detector_model(system)
    level = trace_noise_psd(system, model)
    for name, (form, _) in model.forms.items():
        assert level[name] == pytest.approx(1e2 / system.omega**2 / form[-1] ** 2, rel=1e-15)
        assert level[name] > 0
    quiet = trace_noise_psd(parse_config(_data()).system(), model)
    assert quiet == {"p45": 0.0, "px": 0.0}
    rng = np.random.default_rng(1)
    n = rng.normal(size=(5, S, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    L = rng.normal(size=(5, S, 3)) * 1e-30
    idx = np.arange(40, 45)
    got = chunk_outputs(cfg, system, n, L, cfg.sample_times(), idx)
    want = detector_traces(
        n, model, noise_psd=level, sample_interval=DT, seed=cfg.run.seed, indices=idx
    )
    clean = detector_traces(n, model)
    for name in ("p45", "px"):
        assert np.array_equal(got[name], want[name])
        assert not np.array_equal(got[name], clean[name])


def test_a_sweep_stores_the_statistics_per_point(tmp_path):
    """Each point's reductions are those of the run of that point's config, bitwise."""
    from nanorotor.sweeps import plan_sweep, run_sweep

    base = _data(variables=["energy"], statistics=["energy"], final=["energy"])
    base["run"]["trajectories"] = 20
    spec = {"feedback.strength": ["1e6 s/m^2", "1e7 s/m^2"]}
    out = run_sweep(base, spec, tmp_path / "s.nc", workers=1, chunk_size=8)
    ds = _open(out)
    assert ds["energy_mean"].dims == ("feedback.strength", "time")
    assert ds["energy_quantile"].dims == ("feedback.strength", "quantile", "time")
    assert ds["energy_final"].dims == ("feedback.strength", "trajectory")
    for i, point in enumerate(plan_sweep(base, spec).points):
        one = _open(run_ensemble(point, tmp_path / f"p{i}.nc", workers=1, chunk_size=20))
        for name in ("energy_mean", "energy_std", "energy_quantile", "energy_final"):
            assert np.array_equal(ds[name].values[i], one[name].values), (i, name)
        assert np.array_equal(ds["energy"].values[i], one["energy"].values)


@pytest.mark.parametrize("key", ["statistics", "final", "psd", "psd_window", "precision"])
def test_a_sweep_may_not_vary_the_output_kinds(key):
    from nanorotor.sweeps import SweepError, plan_sweep

    values = {"psd_window": ["40 us", "20 us"], "precision": ["float32", "float64"]}
    spec = {f"output.{key}": values.get(key, [["energy"], ["p_y"]])}
    with pytest.raises(SweepError, match=f"output.{key}.*cannot be swept"):
        plan_sweep(_data(), spec)


RIGID = {
    "particle": {
        "shape": "rigid",
        "mass": "2.06e-17 kg",
        "moments_of_inertia": [1.0e-31, 0.8e-31, 0.3e-31],
        "polarizability": [3.0e-32, 3.3e-32, 4.3e-32],
        "feedback_length": "85 nm",
    },
    "trap": {"field_amplitude": "1.4e7 V/m", "ellipticity": 0.39},
    "feedback": {"signal": "xi+eta+zeta", "strength": "1e9 s/m^2"},
    "environment": {"temperature": 30.0},
    "run": {"trajectories": 5, "duration": "20 us", "method": "reference"},
    "output": {"sample_interval": "2 us", "variables": ["energy", "quaternion"]},
}


def test_a_general_body_reduces_its_series_too(tmp_path):
    """The reductions of a general body (shape = "rigid", reference route) come from its own
    observables: equal to numpy of the written energy; quaternions are written as before."""
    data = {**RIGID, "output": {**RIGID["output"], "statistics": ["energy"], "final": ["energy"]}}
    ds = _open(run_ensemble(parse_config(data), tmp_path / "r.nc", workers=1, chunk_size=2))
    e = ds["energy"].values
    np.testing.assert_allclose(ds["energy_mean"].values, e.mean(0), rtol=0, atol=1e-12 * e.max())
    assert np.array_equal(ds["energy_quantile"].values, np.quantile(e, [0.05, 0.5, 0.95], axis=0))
    assert np.array_equal(ds["energy_final"].values, e[:, -1])
    assert ds["quaternion"].dims == ("trajectory", "time", "component")
    with pytest.raises(ConfigError, match="output.statistics.0"):
        parse_config({**RIGID, "output": {**RIGID["output"], "statistics": ["quaternion"]}})
    # the detector traces exist for every body since issue 22 (tests/test_rigid_detection.py)
    traces = parse_config({**RIGID, "output": {**RIGID["output"], "variables": ["p45"]}})
    assert traces.engine == "general"


def test_the_summary_figure_is_drawn_from_the_statistics(tmp_path, reduced):
    """A file with only the reductions (no series) gives the run's summary figure."""
    from nanorotor.plots import plot_run_summary

    assert "energy" not in reduced
    png = plot_run_summary(reduced, tmp_path / "s.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_reproduce_fig3_from_final_energies_gives_the_numbers_of_the_full_series(tmp_path):
    """fig3 writes final energies only (plus a one-sample run and a one-trajectory run): its
    numbers are bitwise those of the runs that write every energy series."""
    from nanorotor.reproduce import fig3
    from nanorotor.reproduce.common import THETA_ELLIPTICAL, paper_config, run_to_file

    s, figs = fig3.run(tmp_path, trajectories=6, workers=1)
    keys = {"run": {"trajectories": 6, "seed": 1}}
    lin = run_to_file(paper_config(**keys), tmp_path / "full_lin.nc", workers=1)
    ell = run_to_file(
        paper_config(**keys, trap={"ellipticity": THETA_ELLIPTICAL}, feedback={"signal": "xi+eta"}),
        tmp_path / "full_ell.nc",
        workers=1,
    )
    new = {n: _open(tmp_path / f"fig3_{n}.nc") for n in ("linear", "elliptical", "initial")}
    one = _open(tmp_path / "fig3_trajectory0.nc")
    assert "energy" not in new["linear"] and "energy" not in new["elliptical"]
    assert np.array_equal(new["linear"]["energy_final"], lin["energy"][:, -1])
    assert np.array_equal(new["elliptical"]["energy_final"], ell["energy"][:, -1])
    assert np.array_equal(new["initial"]["energy"][:, 0], lin["energy"][:, 0])
    assert np.array_equal(one["energy"][0], lin["energy"][0])
    from nanorotor.reproduce.common import _num, mean_sem

    rows = {r["quantity"]: r["ours"] for r in s.rows}
    assert rows["(c) mean final energy, linear, py"] == _num(mean_sem(lin["energy"][:, -1])[0])
    assert rows["(b) mean initial energy"] == _num(mean_sem(lin["energy"][:, 0])[0])
    lin.close()
    ell.close()


def test_reproduce_fig5_from_psd_outputs_gives_the_welch_of_the_full_series(tmp_path):
    """fig5's spectra come from [output] psd over psd_span (no series written); they are the
    Welch PSDs of the first and last 4 ms of the same trajectory's full p_y series."""
    from nanorotor.reproduce import fig5
    from nanorotor.reproduce.common import THETA_ELLIPTICAL, paper_config

    s, _ = fig5.run(tmp_path / "new")
    cfg = paper_config(
        run={"trajectories": 1, "seed": 1},
        trap={"ellipticity": THETA_ELLIPTICAL},
        feedback={"signal": "xi+eta"},
        output={"sample_interval": "0.5 us", "variables": ["p_y"]},
    )
    with xr.open_dataset(run_ensemble(cfg, tmp_path / "series.nc")) as ds:
        t, py = ds["time"].values, ds["p_y"].values[0]
    for label, sel in (("before", t < 4e-3), ("after", t > t[-1] - 4e-3)):
        with xr.open_dataset(tmp_path / "new" / f"fig5_elliptical_{label}.nc") as d:
            assert "p_y" not in d.data_vars
            got = d["p_y_psd"].values
        _, p = welch(py[sel], fs=1 / 0.5e-6, nperseg=4096)
        assert np.array_equal(got, p), label
    rows = [r for r in s.rows if r["quantity"].startswith("elliptical")]
    assert len(rows) == 4 and all(r["ours"] > 1e6 for r in rows)
