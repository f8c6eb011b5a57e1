"""Write the golden results files of tests/golden/cases.py with the installed nanorotor.

python tests/golden/make_golden.py [OUTDIR] [CASE ...]   (default: tests/golden/data, every case)

Name the cases to write only those (a new case beside files that must not be rewritten).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from cases import CASES, SWEEP_BASE, SWEEP_SPEC  # noqa: E402

from nanorotor import parse_config, run_ensemble  # noqa: E402


def main(outdir: Path, names: list[str]) -> None:
    from nanorotor.sweeps import run_sweep

    unknown = sorted(set(names) - set(CASES) - {"sweep"})
    if unknown:
        raise SystemExit(f"unknown golden cases {unknown}; known: {sorted(CASES)} and sweep")
    outdir.mkdir(parents=True, exist_ok=True)
    for name, data in CASES.items():
        if names and name not in names:
            continue
        run_ensemble(parse_config(data, name), outdir / f"{name}.nc", workers=1)
        print("wrote", outdir / f"{name}.nc")
    if not names or "sweep" in names:
        run_sweep(SWEEP_BASE, SWEEP_SPEC, outdir / "sweep.nc", workers=1)
        print("wrote", outdir / "sweep.nc")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(Path(args[0]) if args else Path(__file__).parent / "data", args[1:])
