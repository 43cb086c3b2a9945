"""The overhead of a Ray task against the same work in-process (issue 14: <= 5% for one
paper-default seed), in one run.

    target/venv/bin/python bench/ray_overhead.py [--quick] [--seed 1] [--repeats 2] [--threads 1]

The work is one sweep task (``templar.sweeps.run_task``: explore, contexts, train, evaluate,
write its files) at one training seed, on ``--threads`` rayon threads both ways:

* in-process: ``run_task`` called in this process;
* Ray: ``templar.sweep(..., backend="ray")`` on a local instance of ``--threads`` CPUs started
  once before (its start is reported apart, as a cluster's is paid once per session), timed
  from the call to its return: task submission, a worker process importing templar, the
  task, its result coming back, and the sweep's own statistics files.

The two alternate (Ray first) ``--repeats`` times, each into a fresh folder so nothing is
resumed; the overhead is the median Ray time over the median in-process time, less 1. The
first Ray task also pays the worker's start, so it is reported apart too. Prints one JSON
object.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="the spec of reproduce --quick (default: the paper's)")
    parser.add_argument("--seed", type=int, default=1, help="the training seed")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1, help="rayon threads (and Ray CPUs) for the task")
    args = parser.parse_args()
    # Before templar is imported: rayon sizes its pool at first use, and Ray's local workers
    # inherit this environment (the sweep's workers keep a value already set).
    os.environ["RAYON_NUM_THREADS"] = str(args.threads)

    import ray

    import templar
    from templar.sweeps import run_task

    spec = templar.Spec().quick() if args.quick else templar.Spec()
    name = "quick" if args.quick else "main"
    clock = time.perf_counter()
    ray.init(num_cpus=args.threads, include_dashboard=False, log_to_driver=False)
    ray_init = time.perf_counter() - clock

    in_process: list[float] = []
    on_ray: list[float] = []
    with tempfile.TemporaryDirectory(prefix="ray-overhead-") as scratch:
        root = Path(scratch)
        for repeat in range(args.repeats):
            out = root / f"ray-{repeat}"
            clock = time.perf_counter()
            result = templar.sweep({name: spec}, [args.seed], out=out, backend="ray", retries=0)
            on_ray.append(time.perf_counter() - clock)
            if result.failures:
                print(result.failures[0].error, file=sys.stderr)
                return 1
            (task,) = result.ran
            clock = time.perf_counter()
            run_task(task.record(), str(root / f"local-{repeat}"))
            in_process.append(time.perf_counter() - clock)
    ray.shutdown()
    local, remote = statistics.median(in_process), statistics.median(on_ray)
    report = {
        "spec": name,
        "seed": args.seed,
        "threads": args.threads,
        "cpus": os.cpu_count(),
        "load_average": os.getloadavg(),
        "ray_init_s": round(ray_init, 3),
        "in_process_s": [round(t, 3) for t in in_process],
        "ray_s": [round(t, 3) for t in on_ray],
        "ray_first_minus_rest_s": round(on_ray[0] - statistics.median(on_ray[1:]), 3) if len(on_ray) > 1 else None,
        "overhead_median": round(remote / local - 1.0, 4),
    }
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
