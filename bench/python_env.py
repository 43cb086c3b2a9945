"""The cost of templar's environments from Python (issue 13), in one run.

    target/venv/bin/python bench/python_env.py [--quick]

1. One ``NavigationEnv.step`` from Python against the same step inside Rust
   (``templar._core.rust_step_seconds``): the overhead of the Python crossing (target <= 10 us).
2. ``NavigationVectorEnv`` with 64 worlds: steps per second (target >= 200k on 2 cores), in
   fresh seeded worlds (a new world generated and planned at every autoreset) and, to tell
   the dispatch from the worlds' cost, with all 64 in world WORLD (the Rust step's world, its
   plan reused at each autoreset as in (1)).
3. The native vector env against ``gymnasium.vector.SyncVectorEnv`` over 64 single envs, as a
   ratio of steps per second.

Every figure is the best of ``--repeats`` runs (the machine is shared); one fixed world for
(1), seeded worlds and actions for (2) and (3).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any, Callable

import gymnasium
import numpy as np

import templar
from templar import _core
from templar.env import NavigationEnv
from templar.vector import NavigationVectorEnv

WORLD = 5


def best(repeats: int, run: Callable[[], float]) -> float:
    """The smallest of `repeats` timings."""
    return min(run() for _ in range(repeats))


def single_step_seconds(env: Any, steps: int) -> float:
    """Seconds for `steps` steps of actions `k % 17` in world WORLD, resetting when over."""
    env.reset(seed=0, options={"world": WORLD})
    start = time.perf_counter()
    for k in range(steps):
        _, _, terminated, truncated, _ = env.step(k % 17)
        if terminated or truncated:
            env.reset(options={"world": WORLD})
    return time.perf_counter() - start


def vector_steps_per_second(vector: Any, steps: int, seed: int = 0, options: Any = None) -> float:
    """World-steps per second of `steps` vector steps with seeded random actions."""
    n = vector.num_envs
    actions = np.random.default_rng(seed).integers(17, size=(steps, n))
    vector.reset(seed=seed, options=options)
    start = time.perf_counter()
    for row in actions:
        vector.step(row)
    return steps * n / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps (a smoke run)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--worlds", type=int, default=64)
    args = parser.parse_args()
    steps = 2_000 if args.quick else 20_000
    vector_steps = 100 if args.quick else 1_000
    sync_steps = 20 if args.quick else 200

    rust = best(args.repeats, lambda: _core.rust_step_seconds(WORLD, steps)) / steps
    raw = best(args.repeats, lambda: single_step_seconds(NavigationEnv(), steps)) / steps
    made = gymnasium.make("templar/Navigation-v0")
    wrapped = best(args.repeats, lambda: single_step_seconds(made, steps)) / steps

    native = NavigationVectorEnv(args.worlds)
    native_rate = max(vector_steps_per_second(native, vector_steps) for _ in range(args.repeats))
    one_world = {"world": WORLD}
    world_rate = max(vector_steps_per_second(native, vector_steps, 0, one_world) for _ in range(args.repeats))
    sync = gymnasium.vector.SyncVectorEnv([lambda: NavigationEnv() for _ in range(args.worlds)])
    sync_rate = max(vector_steps_per_second(sync, sync_steps) for _ in range(args.repeats))

    figures = {
        "templar": templar.__version__,
        "cores": os.cpu_count(),
        "rust_step_us": rust * 1e6,
        "python_step_us": raw * 1e6,
        "python_overhead_us": (raw - rust) * 1e6,
        "gymnasium_make_step_us": wrapped * 1e6,
        "gymnasium_make_overhead_us": (wrapped - rust) * 1e6,
        "vector_worlds": args.worlds,
        "vector_steps_per_s": native_rate,
        "vector_one_world_steps_per_s": world_rate,
        # Under RAYON_NUM_THREADS=1, this against rust_step_us is the dispatch's cost per world.
        "vector_one_world_us_per_world_step": 1e6 / world_rate,
        "sync_vector_steps_per_s": sync_rate,
        "native_over_sync": native_rate / sync_rate,
    }
    print(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()
