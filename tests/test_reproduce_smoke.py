"""`nanorotor reproduce all` end to end with a handful of trajectories (the README's main job):
every target runs through the command line, writes its figures and data, and the summary
writer lists every target with its rows. The physics of each target is checked elsewhere
(test_reproduce.py, test_noise_dynamics.py, ...); this is the smoke run that no other test does."""

from __future__ import annotations

import json
import math

from typer.testing import CliRunner

from nanorotor.cli import app
from nanorotor.reproduce import TARGETS


def test_reproduce_all_with_three_trajectories(tmp_path):
    out = tmp_path / "repro"
    res = CliRunner().invoke(app, ["reproduce", "all", "--trajectories", "3", "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert sorted(summary) == sorted(TARGETS)
    md = (out / "summary.md").read_text()
    for name in TARGETS:
        entry = summary[name]
        assert entry["trajectories"] == 3 and entry["rows"], name
        assert f"### {name} (3 trajectories" in md
        for fig in entry["figures"]:
            png = out / fig
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", fig
        # numbers are finite where given (an escaped trajectory's median may be None)
        for row in entry["rows"]:
            assert row["ours"] is None or math.isfinite(row["ours"]), (name, row)
    # the Fig. 3 ensembles start thermal: the initial mean energy is a few hundred kelvin
    rows = {r["quantity"]: r["ours"] for r in summary["fig3"]["rows"]}
    initial = [v for k, v in rows.items() if "initial" in k.lower() or "t = 0" in k]
    assert initial and all(50.0 < v < 3000.0 for v in initial), rows
    assert list(out.glob("*.nc")), "no data files written"


def test_reproduce_feedback_writes_its_figure_and_summary(tmp_path, monkeypatch):
    """`nanorotor reproduce feedback` with 3 trajectories and short runs: the figure, the
    summary's per-point rows (eta, law, gain, theory, simulated, SE, z) and the notes on
    parametric feedback and Gao et al. (the agreement itself is tested elsewhere)."""
    from nanorotor.reproduce import feedback

    monkeypatch.setattr(feedback, "EFFICIENCIES", (0.1, 1.0))
    monkeypatch.setattr(feedback, "SWEEP_DAMPING", (1e3, 1e4))
    monkeypatch.setattr(feedback, "ASYMMETRIC_EFFICIENCIES", (0.3,))
    monkeypatch.setattr(feedback, "THEORY_POINTS", 3)
    monkeypatch.setattr(feedback, "ASYMMETRIC_THEORY_POINTS", 2)
    monkeypatch.setattr(feedback, "DURATION_RANGE", (2e-4, 4e-4))
    monkeypatch.setattr(feedback, "PARAMETRIC_DURATION", 2e-4)
    out = tmp_path / "repro"
    args = ["reproduce", "feedback", "--trajectories", "3", "--out", str(out)]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    entry = json.loads((out / "summary.json").read_text())["feedback"]
    assert entry["figures"] == ["feedback.png"]
    assert (out / "feedback.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    points = [r for r in entry["rows"] if "law" in r]
    assert len(points) == 2 * 2 + 2 + 3  # (a) two laws, (b), (c) the three librations
    assert {r["axis"] for r in points if "axis" in r} == {"x", "y", "z"}
    assert {(r["eta"], r["law"]) for r in points} >= {(0.1, "lqg"), (1.0, "cold-damping")}
    for r in points:
        assert r["theory"] > 0 and math.isfinite(r["simulated"]) and r["se"] > 0, r
        assert math.isfinite(r["z"]) and r["gain"] > 0, r
    notes = " ".join(r["quantity"] + r["note"] for r in entry["rows"])
    assert "parametric feedback" in notes and "on the record at eta = 0.005" in notes
    assert "2402.19245" in notes
    assert "### feedback (3 trajectories" in (out / "summary.md").read_text()
