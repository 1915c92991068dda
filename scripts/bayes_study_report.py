#!/usr/bin/env python3
"""The Bayesian-mechanism study's report (docs/bayes_study.md): every variant's runs under
<runs>/<variant>/ (scripts/bayes_study.sh), each a bdrl-launch run folder with summary.json and
episodes.csv, and its test evaluations <run>__eval<N> (through the selector, or a plain run's
policy) and <run>__eval<N>policy (a Bayes run's policy alone).

Writes <results>/bayes_study.md (one row per variant, task and algorithm: mean +- std over the
seeds found, with the seeds named) and <results>/success_<task>_<algo>.png (training success,
a 100-episode moving mean, against episodes; mean +- std over seeds per variant).
  scripts/bayes_study_report.py --runs runs/bayes_study --results results/bayes_study
      [--variants "plain default kept ..."]
"""
import argparse
import csv
import json
import os
import statistics
import subprocess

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
    rows = list(csv.DictReader(open(path)))
    return float(rows[-1]["success_rate"]) if rows else None


def read_run(variant_dir, name, eval_episodes):
    d = os.path.join(variant_dir, name)
    s = json.load(open(os.path.join(d, "summary.json")))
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
    ap.add_argument("--runs", required=True)
    ap.add_argument("--results", required=True)
    ap.add_argument("--variants", default="")
    ap.add_argument("--eval-episodes", type=int, default=300)
    a = ap.parse_args()
    os.makedirs(a.results, exist_ok=True)
    variants = a.variants.split() or sorted(os.listdir(a.runs))
    cells = {}  # (task, algo) -> {variant: [runs]}
    for v in variants:
        vdir = os.path.join(a.runs, v)
        if not os.path.isdir(vdir):
            continue
        for name in sorted(os.listdir(vdir)):
            if "__eval" in name or not os.path.exists(os.path.join(vdir, name, "summary.json")):
                continue
            r = read_run(vdir, name, a.eval_episodes)
            cells.setdefault((r["task"], r["algorithm"]), {}).setdefault(v, []).append(r)
    md = ["# The Bayesian-mechanism study: every variant's runs", "",
          f"Written by `scripts/bayes_study_report.py --runs {a.runs}`. Mean ± std over the seeds "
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
    with open(os.path.join(a.results, "bayes_study.md"), "w") as f:
        f.write("\n".join(md) + "\n")
    print(f"bayes_study_report: {os.path.join(a.results, 'bayes_study.md')}")


if __name__ == "__main__":
    main()
