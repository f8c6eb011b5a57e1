"""Reproduce the paper:
``nanorotor reproduce fig2|fig3|fig4|fig5|checks|noise|asymmetric|feedback|all``
(``asymmetric`` and ``feedback`` go beyond the paper: a triaxial body with three librations;
the measured feedback loop against its linear theory)."""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["TARGETS", "DEFAULT_TRAJECTORIES", "reproduce"]

#: target -> the module of this package that runs it
TARGET_MODULES = {
    "fig2": "fig2",
    "fig3": "fig3",
    "fig4": "fig4",
    "fig5": "fig5",
    "checks": "checks",
    "noise": "sec5_noise",  # Sec. V: gas and shot noise
    "asymmetric": "asymmetric",  # beyond the paper: a triaxial body, three librations
    "feedback": "feedback",  # beyond the paper: the measured loop vs its linear theory
}
TARGETS = tuple(TARGET_MODULES)
#: the paper's counts (Fig. 3: 12,000 runs; Fig. 4(b): 1000 per point; single trajectories)
DEFAULT_TRAJECTORIES = {
    "fig2": 1,
    "fig3": 12000,
    "fig4": 1000,
    "fig5": 1,
    "checks": 200,
    "noise": 1000,
    "asymmetric": 100,
    "feedback": 200,
}


def reproduce(
    target: str,
    out: Path,
    *,
    trajectories: int | None = None,
    seed: int = 1,
    workers: int | None = None,
    progress=None,
) -> dict:
    """Run one target (or "all"); write figures, data, summary.json and summary.md in ``out``."""
    import importlib

    names = TARGETS if target == "all" else (target,)
    for name in names:
        if name not in TARGETS:
            raise ValueError(f"target must be one of {', '.join(TARGETS)} or all; got {name!r}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    for name in names:
        mod = importlib.import_module(f".{TARGET_MODULES[name]}", __name__)
        n = trajectories if trajectories is not None else DEFAULT_TRAJECTORIES[name]
        s, figures = mod.run(out, trajectories=n, seed=seed, workers=workers, progress=progress)
        summary[name] = {"trajectories": n, "seed": seed, "figures": figures, "rows": s.rows}
        _write(summary, summary_path, out / "summary.md")
    return summary


def _write(summary: dict, json_path: Path, md_path: Path) -> None:
    from .common import Summary

    tmp = json_path.with_suffix(".tmp")
    tmp.write_text(json.dumps(summary, indent=1))
    tmp.replace(json_path)
    parts = ["# nanorotor: reproduction of Seberson & Robicheaux, PRA 99, 013821 (2019)", ""]
    for name in TARGETS:
        if name in summary:
            entry = summary[name]
            s = Summary(
                f"{name} ({entry['trajectories']} trajectories, seed {entry['seed']})",
                entry["rows"],
            )
            parts.append(s.markdown())
            parts.extend(f"![{name}]({f})\n" for f in entry["figures"])
    md_path.write_text("\n".join(parts))
