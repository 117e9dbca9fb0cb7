#!/usr/bin/env python3
"""How navigation episodes end, from an `hwmrl eval --trace` file of any agent.

Each episode is a success (STOP within the success distance of the goal, by the last step's
`geo_dist`), a STOP away from the goal, or a time-out; the failures are split by whether a
pedestrian stayed beside the robot at the end ("near": `d_obs` below --near metres on at least
--hold of the last --window steps). Also counted: episodes with a moving contact. (The oracle's
own reasons, `cut_off` and `yielded`, are scripts/oracle_failures.py's.) With --contacts, how
the contacts went: their onsets and length, the actions taken in contact and in the steps
before an onset, and for `hwm` traces the local model's risk straight ahead (`risk_dirs[0]`)
on the step before an onset against its mean over all steps. With --subgoals (`hwm` traces),
what the high level chose: the kind of node each decision picked and how far away it lay. With
--locks, the share of steps that turn in place and how the time-outs end (spin-locked,
wall-locked or otherwise).

    hwmrl eval --run-dir RUN --split val --scenario dense --episodes 200 --seed 1000 \
        --trace dense.jsonl --json > dense.json
    scripts/nav_failures.py dense.jsonl [--episodes] [--contacts] [--subgoals] [--locks]
"""
import argparse
import collections
import json
import math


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


ACTIONS = ["stop", "forward", "left", "right"]
TURNS = (ACTIONS.index("left"), ACTIONS.index("right"))


def in_contact(r):
    return r.get("contact_moving", 0) > 0


def risk_ahead(r):
    """hwm's predicted risk straight ahead; None in other agents' traces."""
    return (r.get("risk_dirs") or [None])[0]


def contacts(eps, before=3):
    """Onsets of moving contact, steps in contact, and the actions around them."""
    onsets, steps, total = 0, 0, 0
    during, lead = collections.Counter(), collections.Counter()
    risk_before, risk_all = [], []
    for rs in eps.values():
        for i, r in enumerate(rs):
            total += 1
            if risk_ahead(r) is not None:
                risk_all.append(risk_ahead(r))
            if not in_contact(r):
                continue
            steps += 1
            during[ACTIONS[r["action"]]] += 1
            if i > 0 and not in_contact(rs[i - 1]):
                onsets += 1
                lead.update(ACTIONS[q["action"]] for q in rs[max(0, i - before):i])
                if risk_ahead(rs[i - 1]) is not None:
                    risk_before.append(risk_ahead(rs[i - 1]))
    print(f"  steps in moving contact: {steps} of {total}, {onsets} onsets"
          + (f", {steps / onsets:.1f} steps each" if onsets else ""))
    share = lambda c: ", ".join(f"{k} {v / max(1, sum(c.values())):.2f}" for k, v in c.most_common())
    print(f"  actions in contact: {share(during)}")
    print(f"  actions in the {before} steps before an onset: {share(lead)}")
    if risk_before:
        mean = lambda v: sum(v) / len(v)
        print(f"  risk ahead on the step before an onset: {mean(risk_before):.3f} "
              f"(all steps: {mean(risk_all):.3f})")


def subgoals(eps):
    """The high level's decisions: the kind of node picked and its distance (m)."""
    kinds, dists = collections.Counter(), []
    for rs in eps.values():
        for r in rs:
            if r.get("decided") and r.get("node_kinds"):
                kinds[r["node_kinds"][r["subgoal"]]] += 1
                dists.append(r["subgoal_dist"])
    if not dists:
        print("  no high-level decisions in this trace")
        return
    dists.sort()
    q = lambda f: dists[min(len(dists) - 1, int(f * len(dists)))]
    print(f"  high-level decisions: {len(dists)}: "
          + ", ".join(f"{k} {v}" for k, v in kinds.most_common()))
    print(f"  sub-goal distance (m): median {q(0.5):.2f}, 10th-90th percentile "
          f"{q(0.1):.2f}-{q(0.9):.2f}")


def locks(eps, a):
    """The share of steps that turn, and how the time-outs end: in place (the robot stays
    within --radius metres over the last --lock-window steps) turning only ("spin-locked"), in
    place with contacts with walls ("wall-locked"), or anything else."""
    turns = sum(r["action"] in TURNS for rs in eps.values() for r in rs)
    steps = sum(len(rs) for rs in eps.values())
    kinds = collections.Counter()
    for rs in eps.values():
        if ACTIONS[rs[-1]["action"]] == "stop":
            continue
        tail = rs[-a.lock_window:]
        start = tail[0]["pose"][:2]
        in_place = all(math.dist(r["pose"][:2], start) < a.radius for r in tail)
        if in_place and all(r["action"] in TURNS for r in tail):
            kinds["spin-locked"] += 1
        elif in_place and any(r.get("contact_static", 0) > 0 for r in tail):
            kinds["wall-locked"] += 1
        else:
            kinds["other"] += 1
    print(f"  turning steps: {turns} of {steps} ({turns / max(1, steps):.3f})")
    n = len(eps)
    print("  time-outs: " + ", ".join(f"{k} {kinds[k]} ({kinds[k] / n:.3f})"
                                      for k in ("spin-locked", "wall-locked", "other")))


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
    ap.add_argument("--contacts", action="store_true", help="how the moving contacts went")
    ap.add_argument("--subgoals", action="store_true", help="what the high level chose (hwm)")
    ap.add_argument("--locks", action="store_true",
                    help="the share of turning steps, and time-outs spent in place")
    ap.add_argument("--lock-window", type=int, default=100)
    ap.add_argument("--radius", type=float, default=0.3)
    a = ap.parse_args()
    kinds = collections.Counter()
    contact = 0
    failed = []
    eps = episodes(a.trace)
    for key, rs in eps.items():
        kind = ending(rs, a)
        kinds[kind] += 1
        touched = any(in_contact(r) for r in rs)
        contact += touched
        if kind != "success":
            failed.append((key, kind, len(rs), rs[-1].get("geo_dist"), touched))
    total = sum(kinds.values())
    print(f"{total} episodes")
    for k, v in sorted(kinds.items()):
        print(f"  {k}: {v} ({v / total:.3f})")
    print(f"  with a moving contact: {contact} ({contact / total:.3f})")
    if a.contacts:
        contacts(eps)
    if a.subgoals:
        subgoals(eps)
    if a.locks:
        locks(eps, a)
    if a.episodes:
        for row in failed:
            print(row)


if __name__ == "__main__":
    main()
