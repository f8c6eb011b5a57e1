"""The reduction library of issue 15 (nanorotor.outputs): statistics, final values, PSDs and
detector traces, against numpy/scipy on the full array and bitwise independent of chunking.

Tolerances: the blocked Welford/Chan and the blocked PSD sums add in another order than
numpy's pairwise sums, so they agree with numpy to rounding: rtol 1e-12 (a few hundred ulp of
slack over the ~1e-15 seen) for std and PSD; the mean is compared with atol 1e-12 times the
data scale, since for zero-mean data (p_y) a relative comparison of a mean ~1e-3 of the
spread measures numpy's rounding, not ours. Exact quantiles and final values are compared
bitwise with numpy; chunkings with each other bitwise.
"""

from __future__ import annotations

import pickle
import random

import h5netcdf
import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from nanorotor.config import parse_config
from nanorotor.detection import axial_offset_force_balance, detector_signals
from nanorotor.ensemble import chunk_result, initial_states, integrate_states
from nanorotor.outputs import (
    BLOCK,
    QUANTILES,
    STREAM_DETECTOR,
    BlockedPartial,
    ChunkPartials,
    FinalPartial,
    MomentsPartial,
    OutputPlan,
    PSDPartial,
    QuantilePartial,
    detector_model,
    detector_traces,
)
from nanorotor.state import angles_from_axis
from nanorotor.streams import STREAM_INITIAL, STREAM_NOISE
from nanorotor.system import System

DT = 1e-5  # s
WINDOW = 32 * DT  # s: 32-sample Welch segments


def _data(N: int, S: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(S) * DT
    # energy-like (positive, drifting) and a zero-mean oscillation with noise
    energy = rng.exponential(size=(N, S)) * (1.0 + 0.5 * np.cos(2e3 * t))
    phase = rng.uniform(0, 2 * np.pi, size=(N, 1))
    p_y = 0.1 * np.sin(2 * np.pi * 7e3 * t + phase) + 0.02 * rng.normal(size=(N, S))
    return {"energy": energy, "p_y": p_y}


def _plan(N: int, S: int) -> OutputPlan:
    return OutputPlan(
        N,
        DT,
        S,
        statistics=("energy", "p_y"),
        final=("energy", "p_y"),
        psd=("p_y", "energy"),
        psd_window=WINDOW,
    )


def _reduce(plan: OutputPlan, data, cuts, order_seed=None):
    """Dataset of the chunks [cuts[i], cuts[i+1]), merged in a shuffled order."""
    chunks = [
        plan.chunk(a, {k: v[a:b] for k, v in data.items()})
        for a, b in zip(cuts[:-1], cuts[1:], strict=True)
    ]
    if order_seed is not None:
        random.Random(order_seed).shuffle(chunks)
    acc = plan.empty()
    for c in chunks:
        assert not acc.complete
        acc.merge(c)
    assert acc.complete
    return plan.dataset(acc, np.arange(plan.n_samples) * DT)


def _cuts(N: int, size: int) -> list[int]:
    return [*range(0, N, size), N]


def _assert_identical(a, b):
    assert set(a.data_vars) == set(b.data_vars)
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
        assert a[name].attrs == b[name].attrs
    for name in a.coords:
        np.testing.assert_array_equal(a[name].values, b[name].values)


N0, S0 = 300, 160  # 300 = 4 full blocks + 44: a short last block


@pytest.fixture(scope="module")
def data0():
    return _data(N0, S0)


@pytest.fixture(scope="module")
def whole0(data0):
    return _reduce(_plan(N0, S0), data0, [0, N0])


# --- against numpy / scipy on the full array -------------------------------------------------


def test_statistics_equal_numpy_on_the_full_array(data0, whole0):
    for v, x in data0.items():
        scale = np.max(np.abs(x))
        np.testing.assert_allclose(
            whole0[f"{v}_mean"], np.mean(x, axis=0), rtol=0, atol=1e-12 * scale
        )
        np.testing.assert_allclose(whole0[f"{v}_std"], np.std(x, axis=0, ddof=1), rtol=1e-12)
        # exact quantiles: bitwise numpy's
        np.testing.assert_array_equal(
            whole0[f"{v}_quantile"].values, np.quantile(x, QUANTILES, axis=0)
        )
        np.testing.assert_array_equal(whole0[f"{v}_final"].values, x[:, -1])
    assert whole0["quantile"].values.tolist() == [0.05, 0.5, 0.95]
    assert whole0["energy_quantile"].dims == ("quantile", "time")
    assert whole0["energy_final"].dims == ("trajectory",)


def test_psd_equals_scipy_welch_averaged_over_trajectories(data0, whole0):
    for v, x in data0.items():
        f, pxx = signal.welch(x, fs=1 / DT, window="hann", nperseg=32, axis=-1)
        np.testing.assert_allclose(whole0[f"{v}_psd"].values, pxx.mean(axis=0), rtol=1e-12)
        np.testing.assert_array_equal(whole0["frequency"].values, f)
    # the 7 kHz line of p_y is where it should be (frequency in Hz, not rad/s)
    peak = whole0["frequency"].values[np.argmax(whole0["p_y_psd"].values)]
    assert abs(peak - 7e3) <= 1 / WINDOW
    # Parseval: the PSD integrates to the variance of the series (Hann/Welch: to ~10 %)
    var = np.var(data0["p_y"], axis=1).mean()
    df = whole0["frequency"].values[1]
    assert np.sum(whole0["p_y_psd"].values) * df == pytest.approx(var, rel=0.1)


def test_units_and_names(whole0, tmp_path):
    # the Dataset goes to netCDF and back unchanged
    whole0.to_netcdf(tmp_path / "r.nc", engine="h5netcdf")
    with xr.open_dataset(tmp_path / "r.nc", engine="h5netcdf") as back:
        _assert_identical(back.load(), whole0)
    assert whole0["energy_mean"].attrs["units"] == "K"
    assert whole0["energy_std"].attrs["units"] == "K"
    assert whole0["energy_quantile"].attrs["units"] == "K"
    assert whole0["energy_psd"].attrs["units"] == "K^2/Hz"
    assert whole0["p_y_psd"].attrs["units"] == "1/Hz"
    assert whole0["frequency"].attrs["units"] == "Hz"
    assert whole0["time"].attrs["units"] == "s"
    assert whole0["p_y_psd"].dims == ("frequency",)
    plan = OutputPlan(3, DT, 64, statistics=("p45",), psd=("px",), psd_window=WINDOW)
    d = {"p45": np.ones((3, 64)), "px": np.ones((3, 64))}
    ds = plan.dataset(plan.chunk(0, d), np.arange(64) * DT)
    assert ds["p45_mean"].attrs["units"] == "W"
    assert ds["px_psd"].attrs["units"] == "W^2/Hz"
    with pytest.raises(ValueError, match="unknown output variable"):
        OutputPlan(3, DT, 64, statistics=("nonsense",))


# --- bitwise independence of the chunking ----------------------------------------------------


@pytest.mark.parametrize("size", [1, 7, 64, 100, N0])
def test_bitwise_identical_for_any_chunk_size_and_merge_order(data0, whole0, size):
    ds = _reduce(_plan(N0, S0), data0, _cuts(N0, size), order_seed=size)
    _assert_identical(ds, whole0)


def test_summation_order_is_visible_in_these_data(data0, whole0):
    """The data see a change of summation order (numpy's pairwise mean is not bitwise the
    blocked one), so the bitwise equalities of the chunkings are not vacuous."""
    x = data0["energy"]
    plain = np.mean(x, axis=0)
    assert not np.array_equal(plain, whole0["energy_mean"].values)


@settings(max_examples=25, deadline=None)
@given(
    N=st.integers(1, 3 * BLOCK + 5),
    fractions=st.lists(st.floats(0, 1), max_size=12),
    order_seed=st.integers(0, 2**31),
)
def test_bitwise_identical_for_random_chunkings(N, fractions, order_seed):
    S = 40
    data = _data(N, S, seed=N)
    plan = _plan(N, S)
    cuts = sorted({0, N, *(int(f * N) for f in fractions)})
    _assert_identical(_reduce(plan, data, cuts, order_seed), _reduce(plan, data, [0, N]))


# --- serialisation ---------------------------------------------------------------------------


def _partial_state(plan, data):
    """A merged state with everything in it: folded prefix, complete but unfolded blocks and
    pending rows of partly covered blocks (trajectories 0..69, 128..199, 250..251)."""
    acc = plan.empty()
    for a, b in ((0, 70), (128, 200), (250, 252)):
        acc.merge(plan.chunk(a, {k: v[a:b] for k, v in data.items()}))
    return acc


def _finish(plan, acc, data, ranges=((70, 128), (200, 250), (252, 300))):
    for a, b in ranges:
        acc.merge(plan.chunk(a, {k: v[a:b] for k, v in data.items()}))
    return plan.dataset(acc, np.arange(plan.n_samples) * DT)


def test_partial_round_trips_through_arrays_pickle_and_hdf5(tmp_path, data0, whole0):
    plan = _plan(N0, S0)
    state = _partial_state(plan, data0)
    m = state["energy", "moments"]
    assert m._folded == 1 and m._summaries and m._pending  # all three parts present
    arrays = state.to_arrays()
    assert all(isinstance(a, np.ndarray) for a in arrays.values())
    assert all(a.dtype.kind in "iuf" for a in arrays.values())

    def via_file(arrays, path):
        with h5netcdf.File(path, "w") as f:
            for name, a in arrays.items():
                dims = tuple(f"{name}_{i}" for i in range(a.ndim))
                f.dimensions.update(dict(zip(dims, a.shape, strict=True)))
                f.create_variable(name, dims, data=a)
        with h5netcdf.File(path, "r") as f:
            return {name: v[...] for name, v in f.variables.items()}

    from_file = via_file(arrays, tmp_path / "chunk.nc")
    # an aligned chunk (no pending rows: empty arrays) through a file too
    aligned = plan.chunk(0, {k: v[:64] for k, v in data0.items()})
    back = plan.from_arrays(via_file(aligned.to_arrays(), tmp_path / "aligned.nc"))
    _assert_identical(_finish(plan, back, data0, ((64, N0),)), whole0)
    for restored in (
        plan.from_arrays(arrays),
        plan.from_arrays(from_file),
        pickle.loads(pickle.dumps(state)),
    ):
        _assert_identical(_finish(plan, restored, data0), whole0)
    _assert_identical(_finish(plan, state, data0), whole0)


def test_serialised_empty_and_complete_partials():
    p = MomentsPartial(5)
    q = BlockedPartial.from_arrays(p.to_arrays())
    assert type(q) is MomentsPartial and not q.complete
    p.add_rows(0, np.arange(10.0).reshape(5, 2))
    r = BlockedPartial.from_arrays(p.to_arrays())
    np.testing.assert_array_equal(r.result()["std"], p.result()["std"])


# --- misuse is refused -----------------------------------------------------------------------


def test_overlapping_missing_and_mismatched_chunks_are_refused(data0):
    plan = _plan(N0, S0)
    a = plan.chunk(0, {k: v[:70] for k, v in data0.items()})
    with pytest.raises(ValueError, match="twice"):
        a.merge(plan.chunk(69, {k: v[69:80] for k, v in data0.items()}))
    with pytest.raises(ValueError, match="twice"):
        plan.empty().merge(plan.chunk(0, {k: v[:64] for k, v in data0.items()})).merge(
            plan.chunk(0, {k: v[:64] for k, v in data0.items()})
        )
    with pytest.raises(ValueError, match="not complete"):
        a["energy", "moments"].result()
    with pytest.raises(ValueError, match="different runs"):
        MomentsPartial(300).merge(MomentsPartial(301))
    with pytest.raises(ValueError, match="different runs"):
        PSDPartial(3, sample_interval=DT, nperseg=8, start=0, stop=64).merge(
            PSDPartial(3, sample_interval=DT, nperseg=16, start=0, stop=64)
        )
    with pytest.raises(TypeError):
        MomentsPartial(3).merge(QuantilePartial(3))
    with pytest.raises(ValueError, match="outside"):
        FinalPartial(3).add_rows(2, np.ones((2, 4)))
    with pytest.raises(ValueError, match="whole number"):
        OutputPlan(3, DT, 64, psd=("p_y",), psd_window=32.5 * DT)
    with pytest.raises(ValueError, match="longer than the span of the PSD"):
        OutputPlan(3, DT, 16, psd=("p_y",), psd_window=WINDOW)


def test_single_trajectory_std_is_nan():
    p = MomentsPartial.from_chunk(0, np.array([[1.0, 2.0]]), 1)
    r = p.result()
    np.testing.assert_array_equal(r["mean"], [1.0, 2.0])
    assert np.all(np.isnan(r["std"]))


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 80),
    S=st.integers(1, 40),
    scale=st.sampled_from([1e-12, 1.0, 3e7]),
    seed=st.integers(0, 2**32 - 1),
)
def test_compiled_welford_is_the_numpy_update_bitwise(n, S, scale, seed):
    """MomentsPartial's blocks use the compiled Welford pass; it must be the documented numpy
    update operation for operation (bitwise), for any block shape and magnitude."""
    from nanorotor.integrators.samples import welford_columns
    from nanorotor.outputs.statistics import welford

    rows = np.random.default_rng(seed).exponential(size=(n, S)) * scale
    count, mean, m2 = welford(rows)
    mean_c, m2_c = welford_columns(rows)
    assert count == n
    assert np.array_equal(mean, mean_c) and np.array_equal(m2, m2_c)


@settings(max_examples=60, deadline=None)
@given(
    N=st.integers(1, 400),
    T=st.integers(1, 30),
    kind=st.sampled_from(["smooth", "random", "ties", "constant", "special"]),
    seed=st.integers(0, 2**32 - 1),
)
def test_slab_quantiles_are_numpys_bitwise(N, T, kind, seed):
    """The bracketed order statistics + numpy's interpolation give numpy.quantile's numbers
    bitwise: rows that evolve slowly (brackets hold), independent rows (brackets fail, rows
    sorted), heavy ties, constant rows, and NaN / inf (NaN rows left to numpy)."""
    from nanorotor.integrators.samples import slab_quantiles

    rng = np.random.default_rng(seed)
    if kind == "smooth":
        s = rng.exponential(size=N) * np.exp(np.cumsum(rng.normal(0, 1e-3, size=(T, N)), axis=0))
    elif kind == "random":
        s = rng.normal(size=(T, N)) * 10.0 ** rng.integers(-5, 5)
    elif kind == "ties":
        s = rng.integers(0, 4, size=(T, N)).astype(float)
    elif kind == "constant":
        s = np.full((T, N), rng.normal())
    else:
        s = rng.normal(size=(T, N))
        s.flat[rng.integers(0, s.size, size=3)] = rng.choice([np.nan, np.inf, -np.inf], size=3)
    with np.errstate(invalid="ignore"):
        got = slab_quantiles(s, QUANTILES)
        want = np.quantile(s, QUANTILES, axis=1)
    assert got.shape == want.shape
    assert np.array_equal(got, want, equal_nan=True)


def test_handed_over_rows_are_kept_as_views_and_joined_without_copies():
    """plan.chunk hands a chunk's series over (copy=False): the quantile partial keeps views of
    it and its checkpoint array is the chunk's own rows (no copy); the results are those of
    copied rows, and rows that are not consecutive pieces of one array are concatenated."""
    from nanorotor.outputs.reduction import joined

    N, S = 3 * BLOCK, 7
    rows = np.random.default_rng(2).normal(size=(N, S))
    kept = QuantilePartial(N)
    kept.add_rows(0, rows, copy=False)
    copied = QuantilePartial.from_chunk(0, rows.copy(), N)
    arrays = kept.to_arrays()
    assert np.shares_memory(arrays["acc_rows"], rows)
    assert np.array_equal(arrays["acc_rows"], rows)
    assert not np.shares_memory(copied.to_arrays()["acc_rows"], rows)
    assert np.array_equal(kept.result()["quantile"], copied.result()["quantile"])
    apart = joined([rows[:2], rows[3:5]])
    assert not np.shares_memory(apart, rows)
    assert np.array_equal(apart, np.concatenate([rows[:2], rows[3:5]]))
    strided = rows[:, ::2]  # pieces of a non-contiguous view: copied
    assert np.array_equal(joined([strided[:4], strided[4:]]), strided)


# --- real short runs -------------------------------------------------------------------------


def _config(N: int):
    return parse_config(
        {
            "feedback": {"signal": "py", "strength": "1e9 s/m^2"},
            "environment": {"pressure": "1e-3 Pa"},
            "run": {"trajectories": N, "duration": "200 us", "seed": 3},
            "output": {"sample_interval": "1 us", "variables": ["energy", "p_y", "p_z"]},
        }
    )


def test_real_run_reduced_by_chunks_equals_numpy_and_is_chunking_independent():
    N = 70
    cfg = _config(N)
    S = cfg.n_samples
    plan = OutputPlan(
        N,
        cfg.output.sample_interval,
        S,
        statistics=("energy", "p_y"),
        final=("energy",),
        psd=("p_y",),
        psd_window=50e-6,
    )
    times = cfg.sample_times()
    full = chunk_result(cfg, np.arange(N))
    results = []
    for size in (9, 64, N):
        acc = plan.empty()
        bounds = _cuts(N, size)
        for a, b in reversed(list(zip(bounds[:-1], bounds[1:], strict=True))):
            acc.merge(plan.chunk(a, chunk_result(cfg, np.arange(a, b))))
        results.append(plan.dataset(acc, times))
    for ds in results[:-1]:
        _assert_identical(ds, results[-1])
    ds = results[-1]
    e = full["energy"]
    np.testing.assert_allclose(ds["energy_mean"], e.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(ds["energy_std"], e.std(axis=0, ddof=1), rtol=1e-12)
    np.testing.assert_array_equal(ds["energy_quantile"].values, np.quantile(e, QUANTILES, axis=0))
    np.testing.assert_array_equal(ds["energy_final"].values, e[:, -1])
    _, pxx = signal.welch(full["p_y"], fs=1 / cfg.output.sample_interval, nperseg=50)
    np.testing.assert_allclose(ds["p_y_psd"].values, pxx.mean(axis=0), rtol=1e-12)


# --- detector traces -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def axes():
    """Axis samples (N, S, 3) of a short real run, and its system."""
    cfg = _config(5)
    system = cfg.system()
    idx = np.arange(5)
    states = initial_states(cfg, system, idx)
    n, _ = integrate_states(cfg, system, states, cfg.sample_times(), indices=idx)
    return n, system, cfg.output.sample_interval


@pytest.mark.parametrize("method", ["dipole", "quadratic_form"])
def test_detector_traces_equal_the_detection_module(axes, method):
    n, system, _ = axes
    model = detector_model(system, method=method)
    assert model.method == method
    traces = detector_traces(n, model)
    alpha, beta = angles_from_axis(n)
    direct = detector_signals(
        alpha,
        beta,
        particle=system.particle,
        trap=system.trap,
        offset=axial_offset_force_balance(system.particle, system.trap),
    )
    for k in ("p45", "px"):
        # dipole route: the same calls; quadratic form: exact algebra, rounding of the scale
        scale = np.max(np.abs(direct[k]))
        np.testing.assert_allclose(traces[k], direct[k], rtol=0, atol=1e-12 * scale)
        assert scale > 0
    # signals near equilibrium ~ slope x p_y (docs/detection.md: 4.02e-5 W per unit p_y)
    py = n[..., 0] * n[..., 1]
    assert np.corrcoef(traces["p45"].ravel(), py.ravel())[0, 1] > 0.99


def test_detector_noise_is_white_at_its_psd_and_per_trajectory(axes):
    n, system, dt = axes
    model = detector_model(system)
    clean = detector_traces(n, model)
    psd = 1e-22  # W^2/Hz
    noisy = detector_traces(n, model, noise_psd=psd, sample_interval=dt, seed=7)
    assert STREAM_DETECTOR not in (STREAM_INITIAL, STREAM_NOISE)
    # trajectory k's noise depends on (seed, k) only: a chunk of trajectories 3..4
    part = detector_traces(n[3:], model, noise_psd=psd, sample_interval=dt, seed=7, indices=[3, 4])
    for k in ("p45", "px"):
        np.testing.assert_array_equal(part[k], noisy[k][3:])
    only = detector_traces(n, model, names=("px",), noise_psd=psd, sample_interval=dt, seed=7)
    np.testing.assert_array_equal(only["px"], noisy["px"])
    # the added noise has the variance psd / (2 dt) per sample (chi^2: SE sqrt(2/M) of M
    # samples) and a flat Welch PSD at psd (mean over 5 x 99 bins, within 4 empirical SE)
    pure = noisy["p45"] - clean["p45"]
    var = np.mean(pure**2) / (psd / (2 * dt))
    assert abs(var - 1) < 4 * np.sqrt(2 / pure.size)
    _, pxx = signal.welch(pure, fs=1 / dt, nperseg=200)
    level = pxx[:, 1:-1]
    se = level.std() / np.sqrt(level.size)
    assert abs(level.mean() - psd) < 4 * se
    assert se < 0.1 * psd
    # other seeds, other noise; p45 and px noises independent
    other = detector_traces(n, model, noise_psd=psd, sample_interval=dt, seed=8)
    assert not np.array_equal(other["p45"], noisy["p45"])
    c = np.corrcoef(pure.ravel(), (noisy["px"] - clean["px"]).ravel())[0, 1]
    assert abs(c) < 4 / np.sqrt(pure.size)


def test_detector_traces_reduce_like_series(axes):
    n, system, dt = axes
    N, S = n.shape[:2]
    model = detector_model(system)
    plan = OutputPlan(N, dt, S, statistics=("p45",), psd=("px",), psd_window=50 * dt)
    traces = detector_traces(n, model)
    whole = plan.dataset(plan.chunk(0, traces), np.arange(S) * dt)
    acc = plan.empty()
    for a in (4, 2, 0):
        acc.merge(plan.chunk(a, detector_traces(n[a : a + 2], model)))
    _assert_identical(plan.dataset(acc, np.arange(S) * dt), whole)
    np.testing.assert_allclose(whole["p45_mean"], traces["p45"].mean(axis=0), rtol=1e-12)


def test_detector_refuses_what_it_cannot_do():
    system = System()
    with pytest.raises(ValueError, match="quadratic form"):
        detector_model(system, method="quadratic_form", focal_field="angular_spectrum")
    model = detector_model(system)
    with pytest.raises(ValueError, match="sample_interval and seed"):
        detector_traces(np.ones((1, 2, 3)) / np.sqrt(3), model, noise_psd=1e-20)
    with pytest.raises(ValueError, match="detector signals"):
        detector_traces(np.ones((1, 2, 3)) / np.sqrt(3), model, names=("sum",))


def test_chunk_partials_reject_other_plans(data0):
    plan = _plan(N0, S0)
    arrays = plan.chunk(0, {k: v[:10] for k, v in data0.items()}).to_arrays()
    other = OutputPlan(N0, DT, S0, statistics=("energy",))
    with pytest.raises(ValueError, match="not this plan"):
        other.from_arrays(arrays)
    assert isinstance(ChunkPartials.from_arrays(arrays), ChunkPartials)


def test_stated_costs_bound_what_is_held(data0):
    """checkpoint_bytes bounds a chunk's partials for any alignment and is attained by the
    worst one (to a block summary); merged_bytes bounds the merged state; results_bytes is
    the Dataset's size."""
    plan = _plan(N0, S0)
    for n in (1, 5, 63, 64, 65, 150):
        held = [
            plan.chunk(a, {k: v[a : a + n] for k, v in data0.items()}).nbytes
            for a in range(0, N0 - n, 7)
        ]
        bound = plan.checkpoint_bytes(n)
        assert max(held) <= bound <= max(held) + 8 * 4 * (2 * S0 + 1) + 8 * 2 * 17
    acc = plan.empty()
    for a in range(0, N0, 50):
        acc.merge(plan.chunk(a, {k: v[a : a + 50] for k, v in data0.items()}))
    assert acc.nbytes <= plan.merged_bytes() <= 1.01 * acc.nbytes
    # the exact quantiles dominate: N x S x 8 per statistics variable
    assert plan.merged_bytes() >= 2 * N0 * S0 * 8
    assert plan.results_bytes() == plan.dataset(acc, np.arange(S0) * DT).nbytes


def test_nbytes_is_the_size_of_the_arrays(data0):
    plan = _plan(N0, S0)
    state = _partial_state(plan, data0)
    for part in state.partials.values():
        assert part.nbytes == sum(a.nbytes for a in part.to_arrays().values())


def test_quantiles_over_several_slabs_are_numpys():
    N, S = 70, 2 * QuantilePartial.SLAB + 17
    x = np.random.default_rng(5).normal(size=(N, S))
    acc = QuantilePartial(N)
    for a in (64, 0, 30):
        acc.merge(QuantilePartial.from_chunk(a, x[a : {64: N, 0: 30, 30: 64}[a]], N))
    np.testing.assert_array_equal(acc.result()["quantile"], np.quantile(x, QUANTILES, axis=0))


def test_plan_series_are_the_observables_and_traces_of_the_chunk():
    cfg = _config(6)
    system = cfg.system()
    idx = np.arange(2, 6)
    times = cfg.sample_times()
    n, L = integrate_states(cfg, system, initial_states(cfg, system, idx), times, indices=idx)
    plan = OutputPlan(
        6, cfg.output.sample_interval, cfg.n_samples, statistics=("energy", "p45"), final=("p_z",)
    )
    series = plan.series(n, L, system, times, indices=idx, seed=3, noise_psd=1e-22)
    assert set(series) == {"energy", "p45", "p_z"}
    want = chunk_result(cfg, idx)
    np.testing.assert_array_equal(series["energy"], want["energy"])
    np.testing.assert_array_equal(series["p_z"], want["p_z"])
    traces = detector_traces(
        n,
        detector_model(system),
        noise_psd=1e-22,
        sample_interval=cfg.output.sample_interval,
        seed=3,
        indices=idx,
    )
    np.testing.assert_array_equal(series["p45"], traces["p45"])
