"""Steps/s of ``hwmrl.NavVectorEnv`` against the Rust ``hwmrl bench-env`` on the same config,
alternated ``--rounds`` times (the machine may be shared: medians of each side).

    python python/bench/bench_vector_env.py [--config configs/envs/nav_static.yaml] [--rounds 3]

``bench-env`` steps ``max(2 * threads, 8)`` envs (8 for 2 threads) and reports the median of
0.25 s windows; the Python side is timed the same way with random actions of the same mix
(mostly forward), once with 16 envs (the configs' ``num_envs``) and once with bench-env's 8.
"""

import argparse
import json
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np

import hwmrl

REPO = Path(__file__).resolve().parents[2]
#: bench-env's action mix: stop 1 %, forward 60 %, left 20 %, right 19 %.
MIX = [0.01, 0.60, 0.20, 0.19]


def python_steps_per_s(config: str, num_envs: int, threads: int, seconds: float) -> float:
    env = hwmrl.NavVectorEnv(config, num_envs=num_envs, threads=threads)
    env.reset(seed=7)
    rng = np.random.default_rng(3)
    rates, start = [], time.perf_counter()
    while time.perf_counter() - start < seconds or len(rates) < 3:
        t0, n = time.perf_counter(), 0
        while time.perf_counter() - t0 < 0.25:
            env.step(rng.choice(4, size=num_envs, p=MIX))
            n += num_envs
        rates.append(n / (time.perf_counter() - t0))
    return statistics.median(rates)


def rust_steps_per_s(binary: str, config: str, threads: int, seconds: float) -> float:
    # bench-env spends 60 % of its time stepping.
    out = subprocess.run([binary, "bench-env", "--config", config, "--threads", str(threads),
                          "--seconds", str(seconds / 0.6), "--json"],
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout)["steps_per_s"]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default=str(REPO / "configs/envs/nav_static.yaml"))
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seconds", type=float, default=4.0, help="stepping time per measurement")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--binary", default=str(REPO / "target/release/hwmrl"))
    a = p.parse_args()
    runs = {"python, 16 envs": [], "python, 8 envs": [], "rust bench-env, 8 envs": []}
    for _ in range(a.rounds):
        runs["rust bench-env, 8 envs"].append(rust_steps_per_s(a.binary, a.config, a.threads, a.seconds))
        runs["python, 16 envs"].append(python_steps_per_s(a.config, 16, a.threads, a.seconds))
        runs["python, 8 envs"].append(python_steps_per_s(a.config, 8, a.threads, a.seconds))
    rust = statistics.median(runs["rust bench-env, 8 envs"])
    print(f"{a.config}, {a.threads} threads, {a.rounds} alternated rounds (medians):")
    for name, rates in runs.items():
        m = statistics.median(rates)
        print(f"  {name:24s} {m:8.0f} steps/s  ({m / rust - 1:+.1%} vs Rust; rounds: "
              f"{', '.join(f'{r:.0f}' for r in rates)})")


if __name__ == "__main__":
    main()
