#!/usr/bin/env python3
"""How navigation episodes end, from an `hwmrl eval --trace` file of any agent.

Each episode is a success (STOP within the success distance of the goal, by the last step's
`geo_dist`), a STOP away from the goal, or a time-out; the failures are split by whether a
pedestrian stayed beside the robot at the end ("near": `d_obs` below --near metres on at least
--hold of the last --window steps). Also counted: episodes with a moving contact. (The oracle's
own reasons, `cut_off` and `yielded`, are scripts/oracle_failures.py's.)

    hwmrl eval --run-dir RUN --split val --scenario dense --episodes 200 --seed 1000 \
        --trace dense.jsonl --json > dense.json
    scripts/nav_failures.py dense.jsonl [--episodes]
"""
import argparse
import collections
import json


def episodes(path):
    eps = collections.OrderedDict()
    with open(path) as f:
        for line in f:
            try:
                r = json.loads(line)
            except json.JSONDecodeError:  # a trace still being written ends mid-line
                continue
            eps.setdefault((r["env"], r["episode"]), []).append(r)
    return eps


def ending(rs, a):
    last = rs[-1]
    if last["action"] == 0:
        if last.get("geo_dist", float("inf")) <= a.success_distance:
            return "success"
        kind = "STOP away from goal"
    else:
        kind = "timeout"
    tail = rs[-a.window:]
    near = sum(r.get("d_obs", float("inf")) < a.near for r in tail) >= min(a.hold, len(tail))
    return f"{kind}, {'pedestrian beside' if near else 'other'}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("trace")
    ap.add_argument("--success-distance", type=float, default=0.36)
    ap.add_argument("--near", type=float, default=0.5)
    ap.add_argument("--window", type=int, default=20)
    ap.add_argument("--hold", type=int, default=15)
    ap.add_argument("--episodes", action="store_true", help="one line per failed episode")
    a = ap.parse_args()
    kinds = collections.Counter()
    contact = 0
    failed = []
    for key, rs in episodes(a.trace).items():
        kind = ending(rs, a)
        kinds[kind] += 1
        touched = any(r.get("contact_moving", 0) > 0 for r in rs)
        contact += touched
        if kind != "success":
            failed.append((key, kind, len(rs), rs[-1].get("geo_dist"), touched))
    total = sum(kinds.values())
    print(f"{total} episodes")
    for k, v in sorted(kinds.items()):
        print(f"  {k}: {v} ({v / total:.3f})")
    print(f"  with a moving contact: {contact} ({contact / total:.3f})")
    if a.episodes:
        for row in failed:
            print(row)


if __name__ == "__main__":
    main()
