#!/usr/bin/env python3
"""Why oracle episodes fail, from an `hwmrl eval --trace` file of the oracle.

Per episode (env, episode): steps, how it ended (STOP or time-out), the share of steps on
which pedestrians cut every path (`cut_off`, blocked corridors), on which the guard refused
to step forward (`yielded`, pedestrians pinning the robot), the closest pedestrian gap and
the last goal distance. Prints a summary (and with --episodes one line per failed episode).

    hwmrl eval --config configs/baselines/oracle.yaml --split test --scenario dense \
        --episodes 1000 --seed 1 --trace oracle-dense.jsonl --json > oracle-dense.json
    scripts/oracle_failures.py oracle-dense.jsonl --max-steps 500
"""
import argparse
import collections

from nav_failures import episodes


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("trace")
    ap.add_argument("--max-steps", type=int, default=500)
    ap.add_argument("--episodes", action="store_true")
    a = ap.parse_args()
    eps = episodes(a.trace)
    kinds = collections.Counter()
    rows = []
    for key, rs in eps.items():
        n = len(rs)
        stop = rs[-1]["action"] == 0
        cut = sum(r.get("cut_off", False) for r in rs) / n
        yld = sum(r.get("yielded", False) for r in rs) / n
        gaps = [r["ped_gap"] for r in rs if r.get("ped_gap") is not None]
        touch = sum(g <= 0.02 for g in gaps)
        last = rs[-1].get("goal_dist")
        if stop:
            kind = "stop"
        elif n < a.max_steps:
            kind = "other-end"
        elif cut > 0.3:
            kind = "timeout: corridor cut off"
        elif yld > 0.3:
            kind = "timeout: pinned by pedestrians"
        else:
            kind = "timeout: other"
        kinds[kind] += 1
        rows.append((key, kind, n, cut, yld, min(gaps) if gaps else None, touch, last))
    total = len(rows)
    print(f"{total} episodes")
    for k, v in kinds.most_common():
        print(f"  {k}: {v} ({v / total:.3f})")
    touched = sum(1 for r in rows if r[6] > 0)
    print(f"  episodes with a step within 2 cm of a pedestrian: {touched} ({touched / total:.3f})")
    fails = [r for r in rows if r[1] != "stop"]
    if fails:
        mean = lambda i: sum(r[i] for r in fails) / len(fails)
        print(f"  failures: mean share cut off {mean(3):.2f}, yielded {mean(4):.2f}, "
              f"last goal distance {sum(r[7] or 0 for r in fails) / len(fails):.2f} m")
    if a.episodes:
        for r in fails:
            print(r)


if __name__ == "__main__":
    main()
