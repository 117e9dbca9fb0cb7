#!/usr/bin/env python3
"""What validation during training costs (issue 15: under 10% of training time), A/B/C in one
sitting: the same training without validation, with blocking validation and with background
validation (`validation.background`).

    scripts/bench_validation.py [--bin target/release/hwmrl] [--config configs/hwm_nav.yaml] \\
        [--updates 150] [--every 50000] [--episodes 100] [--rounds 2] [--json OUT]

Each round trains `--updates` updates from seed 0 in the static stage (the first stage of the
navigation curricula) in the three modes, the order reversed every other round. Validations
this early are the dearest of a run (an untrained policy plays every episode to its step
limit), so the cost here is an upper bound for a whole run. Printed per mode: the median wall
seconds, the cost against no validation ((wall / wall_off) − 1, per round and median), the
sum of `time/val_s` and CPU use. Run it on a machine nothing else runs on.
"""

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

from bench_stages import run_one

MODES = {
    "off": ("validation.every_steps=0",),
    "blocking": ("validation.background=false",),
    "background": ("validation.background=true",),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default="target/release/hwmrl")
    ap.add_argument("--config", default="configs/hwm_nav.yaml")
    ap.add_argument("--updates", type=int, default=150)
    ap.add_argument("--every", type=int, default=50000)
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json", type=Path, help="also write every run's summary here")
    args = ap.parse_args()
    every = (f"validation.every_steps={args.every}", f"validation.episodes={args.episodes}")

    runs: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        for rnd in range(args.rounds):
            order = list(MODES) if rnd % 2 == 0 else list(MODES)[::-1]
            for mode in order:
                sets = every + MODES[mode]
                out = run_one(args.bin, args.config, "static", args.updates,
                              Path(tmp) / f"{rnd}-{mode}", sets)
                val_s = sum(r.get("time/val_s", 0.0) for r in out["rows"])
                vals = sum("val/sr" in r for r in out["rows"])
                runs.append({"round": rnd, "mode": mode, "wall": out["wall"],
                             "cpu": out["cpu"], "val_s": val_s, "validations": vals})
                print(f"round {rnd} {mode}: {out['wall']:.1f} s wall, {vals} validations "
                      f"({val_s:.1f} s), CPU {100 * out['cpu']:.0f}%", file=sys.stderr)

    def of(mode):
        return [r for r in runs if r["mode"] == mode]

    off = of("off")
    for mode in MODES:
        rs = of(mode)
        line = (f"{mode}: {statistics.median(r['wall'] for r in rs):.1f} s wall, "
                f"CPU {100 * statistics.median(r['cpu'] for r in rs):.0f}%, "
                f"time/val_s {statistics.median(r['val_s'] for r in rs):.1f} s")
        if mode != "off":
            costs = [r["wall"] / o["wall"] - 1 for r, o in zip(rs, off)]
            line += (f"; cost {100 * statistics.median(costs):.1f}% of training "
                     f"(per round: {', '.join(f'{100 * c:.1f}%' for c in costs)})")
        print(line)
    if args.json:
        args.json.write_text(json.dumps(runs, indent=1))


if __name__ == "__main__":
    main()
