"""Write the golden results files of tests/golden/cases.py with the installed nanorotor.

python tests/golden/make_golden.py [OUTDIR]     (default: tests/golden/data)
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from cases import CASES, SWEEP_BASE, SWEEP_SPEC  # noqa: E402

from nanorotor import parse_config, run_ensemble  # noqa: E402


def main(outdir: Path) -> None:
    from nanorotor.sweeps import run_sweep

    outdir.mkdir(parents=True, exist_ok=True)
    for name, data in CASES.items():
        run_ensemble(parse_config(data, name), outdir / f"{name}.nc", workers=1)
        print("wrote", outdir / f"{name}.nc")
    run_sweep(SWEEP_BASE, SWEEP_SPEC, outdir / "sweep.nc", workers=1)
    print("wrote", outdir / "sweep.nc")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent / "data")
