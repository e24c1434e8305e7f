"""Impact throughput on a shared machine: one process alone, and two at once, side by side.

The case of issue 19's measurement: the packed 5000-primary agglomerate at gamma = 0.02 J/m^2,
V = 1 m/s, dt = 1.1e-9 s (`impact_throughput.py --child` runs each process). For each OpenMP
set-up (agglodem's GOMP_SPINCOUNT, agglodem/threads.py, and libgomp's default 300 000 that
agglodem ran with before) it times: alone with 1 and 2 threads, then two copies at once with 2
threads each and with 1 thread each, in turn, `--repeats` times; medians of particle-steps/s
per process.

    python benchmarks/shared_machine.py

Nothing else may run on the machine meanwhile (it measures contention it makes itself).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_AGGLOMERATE = HERE.parent.parent / "shared" / "data" / "agglomerate_5000_lammps.txt"


def _child(agglomerate, steps, threads, spincount):
    cmd = [sys.executable, str(HERE / "impact_throughput.py"), "--agglomerate", str(agglomerate), "--child",
           "0.02", "1.0", "1.1e-9", str(steps), str(threads)]
    env = dict(os.environ)
    env.pop("GOMP_SPINCOUNT", None)
    if spincount is not None:
        env["GOMP_SPINCOUNT"] = spincount  # else agglodem's own (agglodem/threads.py)
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)


def _rates(procs):
    out = []
    for p in procs:
        stdout, _ = p.communicate()
        if p.returncode != 0:
            raise SystemExit(f"a benchmark process failed (exit {p.returncode})")
        out.append(json.loads(stdout.strip().splitlines()[-1])["particle_steps_per_s"])
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agglomerate", default=str(DEFAULT_AGGLOMERATE))
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--spincounts", nargs="+", default=None,
                        help="GOMP_SPINCOUNT values to time (default: agglodem's and libgomp's 300000)")
    args = parser.parse_args()
    from agglodem.threads import GOMP_SPINCOUNT

    codes = ([(f"spin {c}", c) for c in args.spincounts] if args.spincounts
             else [(f"spin {GOMP_SPINCOUNT}", None), ("spin 300000", "300000")])
    cases = (("alone, 1 thread", 1, 1), ("alone, 2 threads", 1, 2), ("two at once, 2 threads each", 2, 2),
             ("two at once, 1 thread each", 2, 1))
    results = {(c, k): [] for c, _ in codes for k, _, _ in cases}
    for _ in range(args.repeats):
        for name, spincount in codes:
            for label, copies, threads in cases:
                procs = [_child(args.agglomerate, args.steps, threads, spincount) for _ in range(copies)]
                results[(name, label)].extend(_rates(procs))
    print(f"# gamma = 0.02 J/m^2, V = 1 m/s, dt = 1.1e-9 s, {args.steps} steps; median over {args.repeats} repeats "
          f"(and both processes where two run); {os.cpu_count()} cores")
    print("GOMP_SPINCOUNT  case                          particle_steps_per_s_per_process")
    for name, _ in codes:
        for label, _, _ in cases:
            print(f"{name:15s} {label:29s} {statistics.median(results[(name, label)]):.3e}")


if __name__ == "__main__":
    main()
