#!/usr/bin/env python3
"""Training throughput per curriculum stage, A/B between hwmrl builds (issue 17's benchmark).

    scripts/bench_stages.py --bin before=PATH[@DIR] --bin after=target/release/hwmrl \\
        [--config configs/hwm_nav.yaml --config configs/ppo_nav.yaml] \\
        [--stages static,mild,dense] [--updates 200] [--rounds 2] [--skip 5] [--json OUT]

Each round trains every (config, stage) from scratch with every build, the builds' order
reversed every other round (ABBA), seed 0, `--updates N`, the stage's obstacle preset as the
first curriculum stage and TensorBoard off. Per run: env-steps/s is the median over its updates
(after the first `--skip`, and only those still in the first stage) of steps / (rollout +
update seconds); the phases are the medians of `time/env_s`, rollout − env (the agent's act)
and `time/update_s`, in ms per update (builds that do not log `time/env_s` give the rollout
whole); CPU is the process's (user + sys) / wall. A build given as PATH@DIR runs in DIR, so
that `--config` paths name that checkout's own configs (an old build cannot read today's
keys); the default DIR is the working directory. Printed per
(config, stage, build): the median over rounds; per (config, stage) the ratio of every build to
the first one, overall and per round. Run it on a machine nothing else runs on.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run_one(binary: str, cwd: str | None, config: str, stage: str, updates: int,
            run_dir: Path) -> dict:
    cmd = [
        binary, "train", "--config", config, "--seed", "0", "--updates", str(updates),
        "--run-dir", str(run_dir),
        "--set", f"curriculum.stages.0.env.nav.obstacles.preset={stage}",
        "--set", "logging.tensorboard=false",
        "--set", "logging.progress=lines",
    ]
    start = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.monotonic() - start
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{proc.stderr.read().decode()}")
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").open()]
    return {"rows": rows, "cpu": (usage.ru_utime + usage.ru_stime) / wall}


def summarise(rows: list[dict], skip: int) -> dict:
    prev = [0] + [r["env_steps"] for r in rows]
    kept = [
        (r, r["env_steps"] - p)
        for r, p in list(zip(rows, prev))[skip:]
        if r["curriculum/stage"] == 0
    ]
    if not kept:
        sys.exit("no update left in the first stage after --skip")
    med = lambda f: statistics.median(f(r, n) for r, n in kept)
    out = {
        "updates": len(kept),
        "steps_per_s": med(lambda r, n: n / (r["time/rollout_s"] + r["time/update_s"])),
        "rollout_ms": 1e3 * med(lambda r, n: r["time/rollout_s"]),
        "update_ms": 1e3 * med(lambda r, n: r["time/update_s"]),
    }
    if all("time/env_s" in r for r, _ in kept):
        out["env_ms"] = 1e3 * med(lambda r, n: r["time/env_s"])
        out["act_ms"] = 1e3 * med(lambda r, n: r["time/rollout_s"] - r["time/env_s"])
    return out


def phases(m: dict) -> str:
    if "env_ms" in m:
        return f"env / act / update {m['env_ms']:.0f} / {m['act_ms']:.0f} / {m['update_ms']:.0f}"
    return f"rollout / update {m['rollout_ms']:.0f} / {m['update_ms']:.0f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", action="append", required=True, metavar="NAME=PATH")
    ap.add_argument("--config", action="append")
    ap.add_argument("--stages", default="static,mild,dense")
    ap.add_argument("--updates", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--skip", type=int, default=5)
    ap.add_argument("--json", type=Path, help="also write every run's summary here")
    args = ap.parse_args()
    if any("=" not in b for b in args.bin):
        ap.error("--bin takes NAME=PATH[@DIR]")
    bins = []
    for b in args.bin:
        name, path = b.split("=", 1)
        path, _, cwd = path.partition("@")
        bins.append((name, str(Path(path).resolve()), cwd or None))
    configs = args.config or ["configs/hwm_nav.yaml", "configs/ppo_nav.yaml"]
    stages = args.stages.split(",")

    runs: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        for rnd in range(args.rounds):
            order = bins if rnd % 2 == 0 else bins[::-1]
            for config in configs:
                for stage in stages:
                    for name, path, cwd in order:
                        run_dir = Path(tmp) / f"{rnd}-{Path(config).stem}-{stage}-{name}"
                        out = run_one(path, cwd, config, stage, args.updates, run_dir)
                        s = summarise(out["rows"], args.skip) | {"cpu": out["cpu"]}
                        runs.append({"round": rnd, "config": config, "stage": stage,
                                     "build": name} | s)
                        print(f"round {rnd} {config} {stage} {name}: "
                              f"{s['steps_per_s']:.0f} env-steps/s, CPU {100 * s['cpu']:.0f}%",
                              file=sys.stderr)

    def of(config, stage, build):
        return [r for r in runs if (r["config"], r["stage"], r["build"]) == (config, stage, build)]

    first = bins[0][0]
    for config in configs:
        for stage in stages:
            print(f"{config} {stage}")
            base = of(config, stage, first)
            for name, _, _ in bins:
                rs = of(config, stage, name)
                m = {k: statistics.median(r[k] for r in rs) for k in rs[0] if k not in
                     ("round", "config", "stage", "build")}
                line = (f"  {name}: {m['steps_per_s']:.0f} env-steps/s, CPU {100 * m['cpu']:.0f}%, "
                        f"{phases(m)} ms per update")
                if name != first:
                    by_round = [r["steps_per_s"] / b["steps_per_s"] for r, b in zip(rs, base)]
                    ratio = m["steps_per_s"] / statistics.median(b["steps_per_s"] for b in base)
                    line += (f"; {ratio:.2f}x {first} (per round: "
                             f"{', '.join(f'{x:.2f}' for x in by_round)})")
                print(line)
    if args.json:
        args.json.write_text(json.dumps(runs, indent=1))


if __name__ == "__main__":
    main()
