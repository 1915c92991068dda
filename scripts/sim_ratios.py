#!/usr/bin/env python3
"""Simulation throughput targets from a bdrl-bench-sim JSON file (--benchmark_out=FILE, with
repetitions): the median env steps/s of each case, BM_EnvStep against BM_MjStep / 20 (target
>= 0.8) and every BM_LcmEnvStep case against BM_EnvStep of the same task (target >= 0.9), as a
Markdown table. Usage: scripts/sim_ratios.py bench.json"""
import json
import re
import statistics
import sys

TASKS = ["FetchReach", "FetchPush", "FetchPickAndPlace", "FetchSlide"]


def main(path):
    with open(path) as f:
        data = json.load(f)
    rates = {}  # run name without repetition suffix -> list of items/s
    medians = {}  # the same from Google Benchmark's own median aggregate, when reported
    for b in data["benchmarks"]:
        if "items_per_second" not in b:
            continue
        name = re.sub(r"/min_time:[0-9.]+|/real_time", "", b["run_name"])
        if b.get("run_type") == "aggregate":
            if b.get("aggregate_name") == "median":
                medians[name] = b["items_per_second"]
        else:
            rates.setdefault(name, []).append(b["items_per_second"])
    med = {k: statistics.median(v) for k, v in rates.items()}
    med.update(medians)
    print(f"medians of the repetitions ({data['context'].get('date', '')})\n")
    print("| task | MjStep / 20 | EnvStep (ratio) | case | LCM env steps/s | LCM / EnvStep |")
    print("|---|---|---|---|---|---|")
    for t, task in enumerate(TASKS):
        env = med.get(f"BM_EnvStep/{t}")
        mj = med.get(f"BM_MjStep/{t}")
        head = f"{mj / 20:.0f}" if mj else "-"
        env_s = f"{env:.0f} ({env / (mj / 20):.2f})" if env and mj else (f"{env:.0f}" if env else "-")
        first = True
        for name in sorted(med):
            m = re.fullmatch(rf"BM_LcmEnvStep/{t}/(\d+)/(\d)/(\d)", name)
            l = re.fullmatch(rf"BM_EnvStepLockstep/{t}/(\d+)", name)
            if not m and not l:
                continue
            if m:
                envs, batch, pinned = m.groups()
                case = (f"LCM, {envs} envs, " + ("batched" if batch == "1" else "per env") +
                        (", one CPU" if pinned == "1" else ", unpinned"))
                ratio = f"{med[name] / env:.2f}" if env else "-"
            else:
                case = f"in process, {l.group(1)} envs in turn"
                ratio = f"({med[name] / env:.2f})" if env else "-"
            print(f"| {task if first else ''} | {head if first else ''} | {env_s if first else ''}"
                  f" | {case} | {med[name]:.0f} | {ratio} |")
            first = False


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
