"""760 Torr (gas + shot noise), p_y feedback: the mean energy of the trapped particles over
1-2 ms for chi = 1e7 ... 1e11 s/m^2 (reproduce's values and 3e10), with the modulation
clipped at 0 (the default) and with ``clip_modulation = false`` (m = 1 + chi R^2 q q' allowed
below 0), from the same initial states and noise streams. The same reduction as
``reproduce noise`` (reproduce/sec5_noise.py). Results: docs/reproduction.md.

    python benchmarks/unclipped_760torr.py [trajectories=250] [out=/tmp/unclipped_760]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from scipy import constants as sc

from nanorotor.reproduce.common import mean_sem, paper_config, run_to_file
from nanorotor.reproduce.sec5_noise import CHIS_ATM


def main(trajectories: int = 250, out: Path = Path("/tmp/unclipped_760")) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for clip in (True, False):
        for chi in sorted({*CHIS_ATM, 3e10}):
            cfg = paper_config(
                run={"trajectories": trajectories, "seed": 1, "duration": "2 ms"},
                environment={"pressure": "760 Torr"},
                noise={"shot_noise": True},
                feedback={"strength": chi, "clip_modulation": clip},
                output={"sample_interval": "0.1 ms", "variables": ["energy"]},
            )
            t0 = time.perf_counter()
            ds = run_to_file(cfg, out / f"chi{chi:.0e}_clip{int(clip)}.nc", workers=1)
            e = ds["energy"].isel(time=slice(10, None)).values
            barrier = cfg.system().depth / sc.k
            escaped = float(np.mean(~(e[:, -1] < barrier)))
            m, se = mean_sem(e[e < barrier])
            print(
                f"clip={clip!s:5} chi={chi:.0e}: <eps> 1-2 ms (trapped) = {m:.1f} +- {se:.1f} K, "
                f"escaped {escaped:.3f}, {time.perf_counter() - t0:.0f} s",
                flush=True,
            )


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 250
    main(n, Path(sys.argv[2]) if len(sys.argv) > 2 else Path("/tmp/unclipped_760"))
