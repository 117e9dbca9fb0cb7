#!/usr/bin/env python3
"""Training speed per curriculum stage, from run directories' metrics.jsonl.

    scripts/train_speed.py runs/hwm_s1 [runs/ppo_s1 ...] [--skip N]

First the env-steps/s over all counted updates (their steps over their summed rollout and
update wall time), then per stage: the number of updates, the median rollout and update wall
time, and the median env-steps/s of an update, steps / (time/rollout_s + time/update_s).
`--skip N` leaves out the first N updates (e.g. those before a resume).
"""

import argparse
import json
import statistics
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--skip", type=int, default=0)
    args = ap.parse_args()
    for run in args.runs:
        rows = [json.loads(line) for line in (run / "metrics.jsonl").open()]
        steps = [b["env_steps"] - a for a, b in zip([0] + [r["env_steps"] for r in rows], rows)]
        by_stage: dict[int, list[tuple[float, float, float]]] = {}
        total_s = 0.0
        for r, n in list(zip(rows, steps))[args.skip :]:
            roll, upd = r["time/rollout_s"], r["time/update_s"]
            total_s += roll + upd
            stage = by_stage.setdefault(int(r["curriculum/stage"]), [])
            stage.append((roll, upd, n / (roll + upd)))
        parts = []
        for stage, xs in sorted(by_stage.items()):
            med = [statistics.median(x[i] for x in xs) for i in range(3)]
            parts.append(
                f"stage {stage}: {len(xs)} updates, rollout {med[0]:.3f} s, update {med[1]:.3f} s, "
                f"{med[2]:.0f} env-steps/s"
            )
        n_updates, n_steps = len(steps[args.skip :]), sum(steps[args.skip :])
        print(f"{run}: {n_updates} updates, {n_steps / total_s:.0f} env-steps/s over them")
        for p in parts:
            print("  " + p)


if __name__ == "__main__":
    main()
