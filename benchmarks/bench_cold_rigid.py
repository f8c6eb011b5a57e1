"""The first job of the general engine with an empty numba cache (issue 26, item 4).

    python benchmarks/bench_cold_rigid.py [--n 1000] [--ms 1.0] [--repeat 1] [--warm]

Each repeat runs, in a fresh subprocess with ``NUMBA_CACHE_DIR`` pointing at a fresh
temporary folder (``--warm``: a shared folder, filled by an unmeasured first run), the job of
``benchmarks/peer_diffrax.py`` on the example body: ``--n`` thermal states (300 K, seed 26) of
``models.rigid.EXAMPLE_BODY`` over ``--ms`` ms through ``integrate_rigid_fast`` at the default
step, two numba threads, no noise, no feedback. It prints the wall time of the whole process
(interpreter start to the end states), of the first call (compile and run), and each function
numba compiled (``numba:compile`` events: inclusive time of the outermost compiles, and the
number of signatures compiled per function), with the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = r"""
import json, math, sys, time
t_start = float(sys.argv[4])  # time.time() when the parent started this process
n, ms = int(sys.argv[2]), float(sys.argv[3])
from numba.core import event
compiles = []
stack = []
class Rec(event.Listener):
    def on_start(self, ev):
        stack.append(time.perf_counter())
    def on_end(self, ev):
        t = stack.pop()
        d = ev.data['dispatcher']
        compiles.append({'name': d.py_func.__module__.split('.')[-1] + '.' + d.py_func.__qualname__,
                         'sig': str(ev.data['args']), 'depth': len(stack),
                         'seconds': time.perf_counter() - t})
event.register('numba:compile', Rec())
import numpy as np
from nanorotor.models import rigid as rg
from nanorotor.integrators.fast_rigid import integrate_rigid_fast
t_imp = time.time()
rotor = rg.RigidRotor(**rg.EXAMPLE_BODY)
q0, pi0 = rg.thermal_states(rotor, range(n), 26, 300.0)
times = np.linspace(0.0, ms * 1e-3, 11)
t0 = time.perf_counter()
q, pi = integrate_rigid_fast(rotor, None, q0, pi0, times, workers=2)
t1 = time.perf_counter()
print(json.dumps({'import_s': t_imp - t_start, 'call_s': t1 - t0,
                  'checksum': float(np.sum(pi[:, -1] ** 2)), 'compiles': compiles}))
"""


def loadavg() -> str:
    return Path("/proc/loadavg").read_text().split()[0]


def once(n: int, ms: float, cache: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    t = time.time()
    out = subprocess.run(
        [sys.executable, "-c", CHILD, "0", str(n), str(ms), repr(t)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    r = json.loads(out.stdout.strip().splitlines()[-1])
    r["wall_s"] = time.time() - t
    return r


def report(r: dict, load0: str) -> None:
    outer = [c for c in r["compiles"] if c["depth"] == 0]
    total = sum(c["seconds"] for c in outer)
    print(
        f"wall {r['wall_s']:.2f} s (start and imports {r['import_s']:.2f} s), first call "
        f"{r['call_s']:.2f} s, compile (outermost) "
        f"{total:.2f} s, load {load0} -> {loadavg()}, checksum {r['checksum']:.17g}"
    )
    per: dict[str, list] = {}
    for c in r["compiles"]:
        per.setdefault(c["name"], []).append(c)
    rows = sorted(per.items(), key=lambda kv: -max(c["seconds"] for c in kv[1]))
    for name, cs in rows[:25]:
        sigs = {c["sig"] for c in cs}
        print(
            f"  {max(c['seconds'] for c in cs):7.3f} s  x{len(sigs)}  depth "
            f"{min(c['depth'] for c in cs)}  {name}"
        )
    print(
        f"  ({len(per)} functions, {sum(len({c['sig'] for c in v}) for v in per.values())} "
        "signatures)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--ms", type=float, default=1.0)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--warm", action="store_true")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    results = []
    with tempfile.TemporaryDirectory() as shared:
        if args.warm:
            once(2, 0.01, shared)
        for _ in range(args.repeat):
            load0 = loadavg()
            with tempfile.TemporaryDirectory() as cold:
                r = once(args.n, args.ms, shared if args.warm else cold)
            r["load"] = load0
            report(r, load0)
            results.append(r)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
