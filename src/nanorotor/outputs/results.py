"""The output plan of a run and the results ``xarray.Dataset`` of its finished reductions.

:class:`OutputPlan` says what is reduced (``statistics``, ``final``, ``psd`` variables, the
PSD segment); :meth:`OutputPlan.chunk` turns one chunk's per-trajectory series into a
:class:`ChunkPartials` (one :class:`~.reduction.BlockedPartial` per variable and kind), which
merges with the others in any order, serialises to flat numpy arrays for the checkpoints and,
once every trajectory is in, gives the Dataset:

* ``<var>_mean``, ``<var>_std`` (ddof = 1), ``<var>_quantile`` (``quantile`` = 0.05, 0.5,
  0.95) over ``time``;
* ``<var>_final`` over ``trajectory``;
* ``<var>_psd`` over ``frequency`` (Hz), units (variable units)^2/Hz.

Variables: the series of :data:`nanorotor.variables.SERIES_VARIABLES` and the detector
traces :data:`.detector.DETECTOR_SIGNALS` (W). A series with components
(:data:`nanorotor.variables.REDUCIBLE_COMPONENT_VARIABLES`: ``occupation`` over ``mode``) is
reduced component by component (partials keyed ``<var>_<label>``) and its results get the
component dimension last: ``occupation_mean (time, mode)``, ``occupation_quantile (quantile,
time, mode)``, ``occupation_final (trajectory, mode)``, ``occupation_psd (frequency, mode)``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..system import System
from ..variables import COMPONENTS, REDUCIBLE_COMPONENT_VARIABLES, SERIES_VARIABLES, VARIABLE_ATTRS
from .detector import (
    DETECTOR_ATTRS,
    DETECTOR_SIGNALS,
    DetectorModel,
    detector_model,
    detector_traces,
)
from .final import FinalPartial
from .psd import PSDPartial, psd_frequencies, segment_samples
from .reduction import BLOCK, BlockedPartial
from .statistics import QUANTILES, MomentsPartial, QuantilePartial

if TYPE_CHECKING:
    import xarray as xr

    from ..rigid_system import RigidSystem

__all__ = [
    "OutputPlan",
    "ChunkPartials",
    "components",
    "output_attrs",
    "psd_units",
    "OUTPUT_VARIABLES",
]

#: variables the reductions accept
OUTPUT_VARIABLES: tuple[str, ...] = (*SERIES_VARIABLES, *DETECTOR_SIGNALS)

_SEP = "__"  # in the flat checkpoint names: <var>__<kind>__<field>


def output_attrs(name: str) -> dict[str, str]:
    """netCDF attrs (units, long_name) of a series variable or detector trace."""
    if name in DETECTOR_ATTRS:
        return dict(DETECTOR_ATTRS[name])
    if name in SERIES_VARIABLES:
        return dict(VARIABLE_ATTRS[name])
    raise ValueError(f"unknown output variable {name!r}; known: {', '.join(OUTPUT_VARIABLES)}")


def psd_units(units: str) -> str:
    """Units of a PSD of a quantity in ``units``: "<units>^2/Hz" ("1/Hz" if dimensionless)."""
    return "1/Hz" if units == "1" else f"{units}^2/Hz"


def components(name: str) -> tuple[str, tuple[str, ...]] | None:
    """(dimension, labels) of a variable reduced per component, None for one value a sample."""
    return COMPONENTS[name] if name in REDUCIBLE_COMPONENT_VARIABLES else None


def _width(name: str) -> int:
    c = components(name)
    return 1 if c is None else len(c[1])


def _keys(name: str) -> list[tuple[str, int | None]]:
    """The partials' variable keys of ``name`` with the component each takes (None: all)."""
    c = components(name)
    if c is None:
        return [(name, None)]
    return [(f"{name}_{label}", i) for i, label in enumerate(c[1])]


def _names(values: Iterable[str]) -> tuple[str, ...]:
    out = tuple(dict.fromkeys(values))
    for name in out:
        output_attrs(name)  # raises for unknown names
    return out


@dataclass(frozen=True)
class OutputPlan:
    """What a run reduces. ``trajectories``: N; ``sample_interval`` (s) and ``n_samples`` (S,
    including t = 0); ``psd_window``: Welch segment length (s), needed when ``psd`` is set."""

    trajectories: int
    sample_interval: float
    n_samples: int
    statistics: tuple[str, ...] = ()
    final: tuple[str, ...] = ()
    psd: tuple[str, ...] = ()
    psd_window: float | None = None
    #: [i0, i1) of the samples the PSD takes (None: all)
    psd_samples: tuple[int, int] | None = None
    block: int = BLOCK

    def __post_init__(self) -> None:
        for key in ("statistics", "final", "psd"):
            object.__setattr__(self, key, _names(getattr(self, key)))
        if self.trajectories < 1 or self.n_samples < 1 or not self.sample_interval > 0:
            raise ValueError(f"bad run shape {self.trajectories} x {self.n_samples}")
        if self.psd:
            if self.psd_window is None:
                raise ValueError("psd needs psd_window (s)")
            i0, i1 = self.psd_range
            if not (0 <= i0 < i1 <= self.n_samples):
                raise ValueError(f"psd samples [{i0}, {i1}) outside the run's {self.n_samples}")
            if self.nperseg > i1 - i0:
                raise ValueError(
                    f"psd_window {self.psd_window:g} s is longer than the span of the PSD "
                    f"({i1 - i0} samples of {self.sample_interval:g} s)"
                )

    @property
    def psd_range(self) -> tuple[int, int]:
        """[i0, i1) of the samples the PSD takes."""
        return (0, self.n_samples) if self.psd_samples is None else tuple(self.psd_samples)

    @property
    def nperseg(self) -> int:
        """Samples per Welch segment."""
        return segment_samples(self.psd_window, self.sample_interval)

    @property
    def variables(self) -> tuple[str, ...]:
        """Every variable whose per-trajectory series the reductions need."""
        return tuple(dict.fromkeys((*self.statistics, *self.final, *self.psd)))

    @property
    def detector_signals(self) -> tuple[str, ...]:
        """The detector traces needed (computed from n: :func:`.detector.detector_traces`)."""
        return tuple(v for v in self.variables if v in DETECTOR_SIGNALS)

    def _kinds(self) -> list[tuple[str, type[BlockedPartial], dict[str, float]]]:
        out: list[tuple[str, type[BlockedPartial], dict[str, float]]] = []
        for v in self.statistics:
            for k, _ in _keys(v):
                out += [(k, MomentsPartial, {}), (k, QuantilePartial, {})]
        out += [(k, FinalPartial, {}) for v in self.final for k, _ in _keys(v)]
        if self.psd:
            i0, i1 = self.psd_range
            psd = {
                "sample_interval": self.sample_interval,
                "nperseg": float(self.nperseg),
                "start": float(i0),
                "stop": float(i1),
            }
            out += [(k, PSDPartial, psd) for v in self.psd for k, _ in _keys(v)]
        return out

    def _sources(self) -> dict[str, tuple[str, int | None]]:
        """Partial key -> (series variable, component index or None)."""
        return {k: (v, c) for v in self.variables for k, c in _keys(v)}

    def series(
        self,
        n: np.ndarray,
        L: np.ndarray,
        system: System | RigidSystem,
        times: np.ndarray,
        *,
        indices: Iterable[int] | None = None,
        seed: int | None = None,
        detector: DetectorModel | None = None,
        noise_psd: float | Mapping[str, float] = 0.0,
    ) -> dict[str, np.ndarray]:
        """The series (n_traj, S) the reductions need, from a chunk's samples n, L (n_traj, S,
        3) at ``times`` (s) -- a general body's (q, pi), (n_traj, S, 4) and (n_traj, S, 3):
        :func:`nanorotor.observables.observables` (``rigid_observables``) for the results
        variables, :func:`.detector.detector_traces` for p45/px (``detector`` default:
        ``detector_model(system)``; ``noise_psd`` in W^2/Hz with ``seed`` and the trajectory
        ``indices``)."""
        from ..observables import observables, rigid_observables
        from ..rigid_system import RigidSystem

        observe = rigid_observables if isinstance(system, RigidSystem) else observables
        wanted = [v for v in self.variables if v in SERIES_VARIABLES]
        out = {k: v for k, v in observe(n, L, system, times, wanted).items() if k in wanted}
        if self.detector_signals:
            model = detector_model(system) if detector is None else detector
            out.update(
                detector_traces(
                    n,
                    model,
                    names=self.detector_signals,
                    noise_psd=noise_psd,
                    sample_interval=self.sample_interval,
                    seed=seed,
                    indices=indices,
                )
            )
        return out

    def empty(self) -> ChunkPartials:
        """Partials with no trajectory in (merge chunks into it)."""
        parts = {
            (v, cls.kind): cls(self.trajectories, block=self.block, **p)
            for v, cls, p in self._kinds()
        }
        return ChunkPartials(parts)

    def chunk(self, start: int, series: Mapping[str, np.ndarray]) -> ChunkPartials:
        """Partials of trajectories [start, start + n) from their series (n, S) per variable
        (``chunk_result`` output plus detector traces; extra keys are ignored). The series are
        handed over: the partials keep views of them, so they must not be modified after."""
        parts = self.empty()
        sources = self._sources()
        for (key, kind), part in parts.partials.items():
            v, c = sources[key]
            if v not in series:
                raise KeyError(f"chunk has no series {v!r} (needed for {kind})")
            rows = np.asarray(series[v])
            if c is not None:
                if rows.ndim != 3 or rows.shape[1:] != (self.n_samples, _width(v)):
                    raise ValueError(
                        f"{v}: expected (n, {self.n_samples}, {_width(v)}), got {rows.shape}"
                    )
                rows = np.ascontiguousarray(rows[:, :, c])  # a fresh array: handed over
            if rows.ndim != 2 or rows.shape[1] != self.n_samples:
                raise ValueError(f"{v}: expected (n, {self.n_samples}), got {rows.shape}")
            if kind == FinalPartial.kind:
                part.add_rows(start, rows[:, -1:])
            else:  # the chunk's own series, never modified: its blocks are kept as views
                part.add_rows(start, rows, copy=False)
        return parts

    def from_arrays(self, arrays: Mapping[str, np.ndarray]) -> ChunkPartials:
        """:meth:`ChunkPartials.to_arrays` back to partials, checked against this plan."""
        parts = ChunkPartials.from_arrays(arrays)
        if set(parts.partials) != set(self.empty().partials):
            raise ValueError(f"checkpoint holds {sorted(parts.partials)}, not this plan's outputs")
        return parts

    def dataset(self, partials: ChunkPartials, times: np.ndarray) -> xr.Dataset:
        """The results of complete ``partials`` as a Dataset (see module doc)."""
        import xarray as xr  # here: xarray (and pandas) take ~0.5 s to import

        times = np.asarray(times, dtype=np.float64)
        if times.shape != (self.n_samples,):
            raise ValueError(f"times must be ({self.n_samples},), got {times.shape}")
        data: dict[str, xr.DataArray] = {}
        coords: dict[str, xr.DataArray] = {
            "time": xr.DataArray(
                times, dims="time", attrs={"units": "s", "long_name": "time since the start"}
            )
        }

        def result(v: str, kind: str, field: str) -> tuple[np.ndarray, tuple[str, ...]]:
            """The field of ``v``'s partial, per component stacked along a last axis (its
            dimension returned, () for a variable of one value per sample)."""
            keys = _keys(v)
            if keys[0][1] is None:
                return partials[v, kind].result()[field], ()
            parts = [partials[k, kind].result()[field] for k, _ in keys]
            return np.stack(parts, axis=-1), (components(v)[0],)

        for v in self.statistics:
            attrs = output_attrs(v)
            mean, comp = result(v, MomentsPartial.kind, "mean")
            std, _ = result(v, MomentsPartial.kind, "std")
            q, _ = result(v, QuantilePartial.kind, "quantile")
            long = attrs.get("long_name", v)
            data[f"{v}_mean"] = xr.DataArray(
                mean,
                dims=("time", *comp),
                attrs={**attrs, "long_name": f"mean over trajectories of {long}"},
            )
            data[f"{v}_std"] = xr.DataArray(
                std,
                dims=("time", *comp),
                attrs={
                    **attrs,
                    "long_name": f"standard deviation (ddof=1) over trajectories of {long}",
                },
            )
            data[f"{v}_quantile"] = xr.DataArray(
                q,
                dims=("quantile", "time", *comp),
                attrs={**attrs, "long_name": f"quantiles over trajectories of {long} (exact)"},
            )
        if self.statistics:
            coords["quantile"] = xr.DataArray(
                np.array(QUANTILES), dims="quantile", attrs={"units": "1"}
            )
        for v in self.final:
            attrs = output_attrs(v)
            f, comp = result(v, FinalPartial.kind, "final")
            long = attrs.get("long_name", v)
            data[f"{v}_final"] = xr.DataArray(
                f,
                dims=("trajectory", *comp),
                attrs={**attrs, "long_name": f"{long} at the last sample"},
            )
        if self.final:
            coords["trajectory"] = xr.DataArray(
                np.arange(self.trajectories, dtype=np.int64), dims="trajectory"
            )
        for v in self.psd:
            attrs = output_attrs(v)
            psd, comp = result(v, PSDPartial.kind, "psd")
            data[f"{v}_psd"] = xr.DataArray(
                psd,
                dims=("frequency", *comp),
                attrs={
                    "units": psd_units(attrs["units"]),
                    "long_name": f"one-sided PSD of {v}, Welch (Hann), mean over trajectories",
                    "segment_length_s": self.psd_window,
                    "nperseg": self.nperseg,
                    # the samples it takes: t in [span_start_s, span_stop_s)
                    "span_start_s": self.psd_range[0] * self.sample_interval,
                    "span_stop_s": self.psd_range[1] * self.sample_interval,
                },
            )
        if self.psd:
            coords["frequency"] = xr.DataArray(
                psd_frequencies(self.nperseg, self.sample_interval),
                dims="frequency",
                attrs={"units": "Hz", "long_name": "frequency"},
            )
        for v in self.variables:
            c = components(v)
            if c is not None and c[0] not in coords:
                coords[c[0]] = xr.DataArray(
                    np.array(c[1]), dims=c[0], attrs={"long_name": f"components of {v}"}
                )
        return xr.Dataset(data, coords=coords)

    # ------------------------------------------------------------------ costs (bytes)
    #: bytes of a partial's bookkeeping arrays (kind, meta, params, lengths), an upper bound
    PARTIAL_OVERHEAD = 256

    def _count(self, names: tuple[str, ...]) -> int:
        """Reduced series of ``names``, each component counted."""
        return sum(_width(v) for v in names)

    def _n_partials(self) -> int:
        return 2 * self._count(self.statistics) + self._count(self.final) + self._count(self.psd)

    def _freqs(self) -> int:
        return self.nperseg // 2 + 1 if self.psd else 0

    def results_bytes(self) -> int:
        """Bytes of the reduced variables in the results file (data and coordinates, no
        headers): per statistics variable 5 S, per final N, per PSD F float64 values."""
        S, N, F = self.n_samples, self.trajectories, self._freqs()
        ns, nf, npsd = self._count(self.statistics), self._count(self.final), self._count(self.psd)
        data = ns * 5 * S + nf * N + npsd * F
        coords = S + (3 if self.statistics else 0) + (N if self.final else 0) + F
        return 8 * (data + coords)

    def checkpoint_bytes(self, n: int) -> int:
        """Upper bound of :attr:`ChunkPartials.nbytes` of a chunk of ``n`` trajectories (what
        its checkpoint stores): the exact quantiles keep all n x S rows; mean/std and PSD keep
        one summary per complete block plus the rows of the (at most two) partly covered
        blocks; final values one number per trajectory."""
        S, F = self.n_samples, self._freqs()
        full, edge = 0, 0
        for r in range(self.block):  # the chunk's start modulo the block size
            head = 0 if r == 0 else min(n, self.block - r)  # rows before the first full block
            f = (n - head) // self.block
            e = n - f * self.block
            if f * (2 * S + 1) + e * S > full * (2 * S + 1) + edge * S:
                full, edge = f, e
        full += 1  # a short last block, complete in the chunk, has a summary of its own
        moments = full * (2 * S + 1) + edge * S
        quantile = n * S
        psd = full * F + edge * S
        values = self._count(self.statistics) * (moments + quantile) + self._count(self.final) * n
        values += self._count(self.psd) * psd
        return 8 * values + self.PARTIAL_OVERHEAD * self._n_partials()

    def merged_bytes(self) -> int:
        """Upper bound of the bytes held once every chunk is merged (before the Dataset is
        made): dominated by the rows of the exact quantiles, N x S x 8 per variable."""
        S, N, F = self.n_samples, self.trajectories, self._freqs()
        values = self._count(self.statistics) * (2 * S + 1 + N * S) + self._count(self.final) * N
        values += self._count(self.psd) * F
        return 8 * values + self.PARTIAL_OVERHEAD * self._n_partials()


class ChunkPartials:
    """The partials of one chunk (or of merged chunks), keyed by (variable, kind)."""

    def __init__(self, partials: dict[tuple[str, str], BlockedPartial]) -> None:
        self.partials = partials

    def __getitem__(self, key: tuple[str, str]) -> BlockedPartial:
        return self.partials[key]

    def merge(self, other: ChunkPartials) -> ChunkPartials:
        """Add ``other`` (disjoint trajectories, same plan) in place; returns self."""
        if set(other.partials) != set(self.partials):
            raise ValueError(f"cannot merge {sorted(other.partials)} into {sorted(self.partials)}")
        for key, part in self.partials.items():
            part.merge(other.partials[key])
        return self

    @property
    def complete(self) -> bool:
        """Whether every trajectory of the run is in (an empty plan is always complete)."""
        return all(p.complete for p in self.partials.values())

    @property
    def nbytes(self) -> int:
        return sum(p.nbytes for p in self.partials.values())

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Flat dict of plain numpy arrays, keys ``<var>__<kind>__<field>`` (netCDF-safe)."""
        out: dict[str, np.ndarray] = {}
        for (v, kind), part in self.partials.items():
            for field, arr in part.to_arrays().items():
                out[_SEP.join((v, kind, field))] = arr
        return out

    @staticmethod
    def from_arrays(arrays: Mapping[str, np.ndarray]) -> ChunkPartials:
        """The partials that :meth:`to_arrays` gave."""
        grouped: dict[tuple[str, str], dict[str, np.ndarray]] = {}
        for key, arr in arrays.items():
            v, kind, field = key.split(_SEP, 2)
            grouped.setdefault((v, kind), {})[field] = np.asarray(arr)
        return ChunkPartials({k: BlockedPartial.from_arrays(a) for k, a in grouped.items()})
