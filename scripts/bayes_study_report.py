#!/usr/bin/env python3
"""The Bayesian-mechanism study's report (docs/bayes_study.md): every variant's runs under
<runs>/<variant>/ (scripts/bayes_study.sh), each a bdrl-launch run folder with summary.json and
episodes.csv, and its test evaluations <run>__eval<N> (through the selector, or a plain run's
policy) and <run>__eval<N>policy (a Bayes run's policy alone).

Writes <results>/bayes_study.md (one row per variant, task and algorithm: mean +- std over the
seeds found, with the seeds named) and <results>/success_<task>_<algo>.png (training success,
a 100-episode moving mean, against episodes; mean +- std over seeds per variant).
  scripts/bayes_study_report.py --runs runs/bayes_study --results results/bayes_study
      [--variants "plain default kept ..."] [--confirm bonus [--confirm-seeds "3 4 5"]]
  scripts/bayes_study_report.py --grid docs/data/grid docs/data/confirm --results ...
--grid reads flat folders of scripts/reproduce.sh runs (<task>__<algo>[_bayes]__<seed>, as
docs/data/ keeps them): a plain run is variant "plain", a Bayes run the variant its config.yaml
names as bayes_mechanism (the default's, "bonus", for the grid). Both may be given, so a study
folder's variants are set against the archive's plain runs:
  scripts/bayes_study_report.py --runs runs/screen --grid docs/data/grid --variants "plain policy"
      --seeds 1 --results ...
--seeds keeps only the runs of those seeds. With --confirm, a last section checks the study's
targets for that variant against plain on the confirmation seeds (targets()).
"""
import argparse
import csv
import json
import os
import statistics
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from reproduce_report import read_config  # noqa: E402  (one parser of run configs)

WINDOW = 100  # training episodes in the moving success rate


def truthy(v):
    return v in ("1", "true", "True")


def training_rows(path):
    """Standard-start training episodes in order; an episode a resumed run trained again keeps
    its last row (the one on the run's final timeline)."""
    by_episode = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            if truthy(r["evaluation"]) or truthy(r.get("grasped_start", "0")):
                continue
            by_episode[int(r["episode"])] = r
    return [by_episode[e] for e in sorted(by_episode)]


def moving_success(rows):
    out, acc = [], []
    for r in rows:
        acc.append(1.0 if truthy(r["success"]) else 0.0)
        window = acc[-WINDOW:]
        out.append(sum(window) / len(window))
    return out


def episodes_to(curve, level):
    """Training episodes until the moving success first reaches `level` (full windows only)."""
    for i, s in enumerate(curve):
        if i + 1 >= WINDOW and s >= level:
            return i + 1
    return None


def mean_of(rows, key, lo=0, hi=None, only_bayes=False):
    vals = []
    for r in rows[lo:hi]:
        if key not in r or r[key] == "":
            continue
        if only_bayes and float(r["bayes_action_fraction"]) <= 0.0:
            continue
        vals.append(float(r[key]))
    return statistics.mean(vals) if vals else None


def test_success(path):
    if not os.path.exists(path):
        return None
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return float(rows[-1]["success_rate"]) if rows else None


def read_run(variant_dir, name, eval_episodes):
    d = os.path.join(variant_dir, name)
    with open(os.path.join(d, "summary.json")) as f:
        s = json.load(f)
    rows = training_rows(os.path.join(d, "episodes.csv"))
    curve = moving_success(rows)
    tag = f"__eval{eval_episodes}"
    r = {
        "task": s["task"], "algorithm": s["algorithm"], "bayes": s["bayes"], "seed": s["seed"],
        "curve": curve,
        "ep50": episodes_to(curve, 0.5), "ep90": episodes_to(curve, 0.9),
        "return_all": s["mean_return_all"], "return_last100": s["mean_return_last100"],
        "minutes": s["wall_s"] / 60.0,
        "test": test_success(os.path.join(variant_dir, name + tag, "evaluation.csv")),
        "test_policy": test_success(os.path.join(variant_dir, name + tag + "policy",
                                                 "evaluation.csv")),
    }
    if s["bayes"]:
        n = len(rows)
        r["share"] = [mean_of(rows, "bayes_action_fraction", lo, hi)
                      for lo, hi in ((0, 1000), (1000, 2000), (2000, n))]
        for key in ("bayes_q_gap", "bayes_replaced_random", "bayes_replaced_noise"):
            r[key] = mean_of(rows, key, only_bayes=True)
        r["bayes_rank_corr"] = mean_of(rows, "bayes_rank_corr", 100)
    return r


def grid_variant(run_dir, summary):
    """The study variant a reproduce.sh run is (summary: its summary.json): "plain" with Bayes
    off, else its config's bayes_mechanism (None when the file does not name one)."""
    if not summary["bayes"]:
        return "plain"
    return read_config(os.path.join(run_dir, "config.yaml")).get("bayes_mechanism") or None


def run_folders(a):
    """(variant, folder holding the run, run name) for every finished run --runs and --grid
    name, of the seeds --seeds keeps (all when it is empty), in a stable order: --grid's
    folders first, then --runs' variants."""
    places = [(None, folder) for folder in a.grid or []]
    if a.runs:
        places += [(v, os.path.join(a.runs, v)) for v in sorted(os.listdir(a.runs))
                   if os.path.isdir(os.path.join(a.runs, v))]
    seeds = {int(x) for x in (a.seeds or "").split()}
    out = []
    for variant, folder in places:
        for name in sorted(os.listdir(folder)):
            d = os.path.join(folder, name)
            path = os.path.join(d, "summary.json")
            if "__eval" in name or not os.path.exists(path):
                continue
            with open(path) as f:
                summary = json.load(f)
            if seeds and summary["seed"] not in seeds:
                continue
            v = variant or grid_variant(d, summary)
            if v is not None:
                out.append((v, folder, name))
    return out


def read_cells(found, variants, eval_episodes):
    """{(task, algo): {variant: [runs]}} of the runs run_folders() found, for the variants
    named. A seed counts once per variant and cell: a second run of it (the same run in two
    folders named) is left out with a line on stderr."""
    cells, seen = {}, {}
    for v, folder, name in found:
        if v not in variants:
            continue
        r = read_run(folder, name, eval_episodes)
        key = (v, r["task"], r["algorithm"], r["seed"])
        if key in seen:
            print(f"bayes_study_report: {v} {name} in {folder} left out, already read from "
                  f"{seen[key]}", file=sys.stderr)
            continue
        seen[key] = folder
        cells.setdefault((r["task"], r["algorithm"]), {}).setdefault(v, []).append(r)
    return cells


def mean_std(vals):
    return statistics.mean(vals), (statistics.stdev(vals) if len(vals) > 1 else 0.0)


def targets(task, variant_runs, plain_runs, seeds, test_key="test_policy"):
    """The study's targets on the confirmation seeds (bayes_study.md, "Targets"), a variant's
    runs against plain's on the same seeds. PickAndPlace: mean final test success at least 75 %
    and at least 10 points above plain's. Push: mean episodes to 90 % training success at least
    20 % fewer than plain's, with mean final test success no lower. A plain run that never
    reaches 90 % counts as its whole budget (in plain's favour); a variant run that never
    reaches it fails the Push target. Returns None without a pair on every seed, else a dict:
    pairs [(seed, variant test, plain test, variant ep90, plain ep90)], means, diff (mean, std
    of the paired differences in test success), met (bool) and why (one line)."""
    v = {r["seed"]: r for r in variant_runs if r["seed"] in seeds}
    p = {r["seed"]: r for r in plain_runs if r["seed"] in seeds}
    if any(s not in v or s not in p for s in seeds):
        return None
    pairs = [(s, v[s].get(test_key), p[s]["test"], v[s]["ep90"], p[s]["ep90"]) for s in seeds]
    if any(x[1] is None or x[2] is None for x in pairs):  # a test not run
        return None
    vm, pm = statistics.mean(x[1] for x in pairs), statistics.mean(x[2] for x in pairs)
    diff = mean_std([x[1] - x[2] for x in pairs])
    out = {"pairs": pairs, "variant": vm, "plain": pm, "diff": diff}
    if "PickAndPlace" in task:
        out["met"] = vm >= 0.75 and vm - pm >= 0.10
        out["why"] = (f"test {100 * vm:.1f} % against plain {100 * pm:.1f} % "
                      f"(needs >= 75 % and >= +10 points)")
    elif "Push" in task:
        never = [x[0] for x in pairs if x[3] is None]
        if never:
            out["met"] = False
            out["why"] = f"seed(s) {' '.join(map(str, never))} never reached 90 %"
            return out
        budget = {s: len(p[s]["curve"]) for s in seeds}
        ve = statistics.mean(x[3] for x in pairs)
        pe = statistics.mean(x[4] if x[4] is not None else budget[x[0]] for x in pairs)
        out["met"] = ve <= 0.8 * pe and vm >= pm
        out["why"] = (f"episodes to 90 % {ve:.0f} against plain {pe:.0f} ({100 * (1 - ve / pe):.0f} "
                      f"% fewer, needs >= 20 %), test {100 * vm:.1f} % against {100 * pm:.1f} %")
    else:
        out["met"] = None
        out["why"] = "no target set for this task"
    return out


def targets_md(cells, variant, seeds, test_key):
    md = [f"## Targets on the confirmation seeds ({' '.join(map(str, seeds))}): `{variant}` "
          "against plain", "",
          "| task | algorithm | seed: variant / plain test % (ep to 90 %) | paired difference | "
          "target |", "|---|---|---|---|---|"]
    for (task, algo) in sorted(cells):
        vs = cells[(task, algo)]
        if variant not in vs or "plain" not in vs:
            continue
        t = targets(task, vs[variant], vs["plain"], seeds, test_key)
        if t is None:
            md.append(f"| {task} | {algo.upper()} | runs missing | – | not decided |")
            continue
        per_seed = "; ".join(
            f"{s}: {100 * vt:.1f} / {100 * pt:.1f} ({ve or 'never'} / {pe or 'never'})"
            for s, vt, pt, ve, pe in t["pairs"])
        verdict = {True: "met", False: "not met", None: "–"}[t["met"]]
        md.append(f"| {task} | {algo.upper()} | {per_seed} | {100 * t['diff'][0]:+.1f} ± "
                  f"{100 * t['diff'][1]:.1f} | {verdict}: {t['why']} |")
    return md + [""]


def fmt(values, f="{:.1f}", scale=1.0):
    vals = [v * scale for v in values if v is not None]
    missing = len(values) - len(vals)
    if not vals:
        return "–"
    text = f.format(vals[0]) if len(vals) == 1 else (f + " ± " + f).format(
        statistics.mean(vals), statistics.stdev(vals))
    return text + (f" ({missing} never)" if missing else "")


def plot(results, task, algo, series):
    """series: [(variant, [curves])]; mean +- std over seeds, each curve cut to the shortest."""
    data = os.path.join(results, f"success_{task}_{algo}.dat")
    cmds = []
    with open(data, "w") as f:
        for block, (variant, curves) in enumerate(series):
            n = min(len(c) for c in curves)
            for i in range(0, n, 10):
                vals = [c[i] for c in curves]
                m = statistics.mean(vals)
                sd = statistics.stdev(vals) if len(vals) > 1 else 0.0
                f.write(f"{i + 1} {100 * m:.2f} {100 * max(0.0, m - sd):.2f} "
                        f"{100 * min(1.0, m + sd):.2f}\n")
            f.write("\n\n")
            cmds.append(f"'{data}' index {block} using 1:3:4 with filledcurves "
                        f"fs transparent solid 0.15 lc {block + 1} notitle")
            cmds.append(f"'{data}' index {block} using 1:2 with lines lw 2 lc {block + 1} "
                        f"title '{variant} ({len(curves)} seeds)'")
    png = os.path.join(results, f"success_{task}_{algo}.png")
    script = (f"set terminal pngcairo size 900,520\nset output '{png}'\n"
              f"set title '{task} {algo.upper()}: training success ({WINDOW}-episode mean), "
              f"mean ± std over seeds'\nset xlabel 'training episode'\n"
              f"set ylabel 'success %'\nset yrange [0:100]\nset key left top\n"
              f"plot {', '.join(cmds)}\n")
    try:
        subprocess.run(["gnuplot"], input=script.encode(), check=True)
    except (OSError, subprocess.CalledProcessError) as e:
        print(f"bayes_study_report: no plot for {task} {algo}: {e}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", help="a bayes_study.sh folder: <runs>/<variant>/<run>")
    ap.add_argument("--grid", nargs="+", help="flat folders of reproduce.sh runs (docs/data/grid)")
    ap.add_argument("--seeds", default="", help="only the runs of these seeds (default: all)")
    ap.add_argument("--results", required=True)
    ap.add_argument("--variants", default="")
    ap.add_argument("--eval-episodes", type=int, default=300)
    ap.add_argument("--confirm", default="",
                    help="a variant whose targets against plain are checked on --confirm-seeds")
    ap.add_argument("--confirm-seeds", default="3 4 5")
    ap.add_argument("--confirm-test", default="policy", choices=("policy", "selector"),
                    help="the variant's test the targets read (the default tests the policy)")
    a = ap.parse_args()
    if not a.runs and not a.grid:
        ap.error("one of --runs or --grid is required")
    os.makedirs(a.results, exist_ok=True)
    found = run_folders(a)
    variants = a.variants.split() or sorted({v for v, _, _ in found})
    cells = read_cells(found, variants, a.eval_episodes)
    source = " ".join(([f"--runs {a.runs}"] if a.runs else []) +
                      ([f"--grid {' '.join(a.grid)}"] if a.grid else []) +
                      ([f'--seeds "{a.seeds}"'] if a.seeds else []))
    md = ["# The Bayesian-mechanism study: every variant's runs", "",
          f"Written by `scripts/bayes_study_report.py {source}`. Mean ± std over the seeds "
          "listed. *test*: success over the "
          f"{a.eval_episodes} deterministic test episodes, through the selector (Bayes) or the "
          "policy (plain); *policy alone*: a Bayes run's policy tested without the selector. "
          f"*ep to 50 % / 90 %*: training episodes until the {WINDOW}-episode moving training "
          "success first reaches it. *Bayes share*: fraction of training steps that executed "
          "the network's action, in episodes 1-1000 / 1001-2000 / 2001-end. *Q gap*: the agent "
          "critic's Q(s, a_executed) − Q(s, a_π) on the Bayesian steps. *rank corr*: Spearman "
          "correlation over an episode's steps of the return head's advantage g(â) and the "
          "critic's Q(s, â) − Q(s, a_π). *random*: share of the Bayesian steps whose a_π was a "
          "uniform random action; *noise ratio*: |a_π − μ| on Bayesian steps over all steps.", ""]
    for (task, algo) in sorted(cells):
        md += [f"## {task}, {algo.upper()}", "",
               "| variant | seeds | test % | policy alone % | ep to 50 % | ep to 90 % | "
               "return all | return last-100 | minutes | Bayes share % | Q gap | rank corr | "
               "random % | noise ratio |",
               "|" + "---|" * 14]
        series = []
        for v in variants:
            rs = cells[(task, algo)].get(v)
            if not rs:
                continue
            series.append((v, [r["curve"] for r in rs]))
            bayes = rs[0]["bayes"]
            share = "–"
            if bayes:
                share = " / ".join(fmt([r["share"][k] for r in rs], "{:.0f}", 100)
                                   for k in range(3))
            row = [v, " ".join(str(r["seed"]) for r in rs),
                   fmt([r["test"] for r in rs], scale=100),
                   fmt([r["test_policy"] for r in rs], scale=100) if bayes else "–",
                   fmt([r["ep50"] for r in rs], "{:.0f}"), fmt([r["ep90"] for r in rs], "{:.0f}"),
                   fmt([r["return_all"] for r in rs], "{:.2f}"),
                   fmt([r["return_last100"] for r in rs], "{:.2f}"),
                   fmt([r["minutes"] for r in rs], "{:.0f}"), share]
            for key, f, scale in (("bayes_q_gap", "{:.3f}", 1), ("bayes_rank_corr", "{:.2f}", 1),
                                  ("bayes_replaced_random", "{:.0f}", 100),
                                  ("bayes_replaced_noise", "{:.2f}", 1)):
                row.append(fmt([r.get(key) for r in rs], f, scale) if bayes else "–")
            md.append("| " + " | ".join(row) + " |")
        md += ["", f"![{task} {algo}](success_{task}_{algo}.png)", ""]
        plot(a.results, task, algo, series)
    if a.confirm:
        md += targets_md(cells, a.confirm, [int(x) for x in a.confirm_seeds.split()],
                         "test_policy" if a.confirm_test == "policy" else "test")
    with open(os.path.join(a.results, "bayes_study.md"), "w") as f:
        f.write("\n".join(md) + "\n")
    print(f"bayes_study_report: {os.path.join(a.results, 'bayes_study.md')}")


if __name__ == "__main__":
    main()
