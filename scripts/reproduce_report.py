#!/usr/bin/env python3
"""Report of scripts/reproduce.sh: results/table2.md (Table II beside the paper's numbers),
Fig. 4-style learning curves and Fig. 5-style success bars, drawn with gnuplot (pngcairo).
Inputs: <runs>/<run>/{summary.json,episodes.csv,config.yaml} (task, algorithm, Bayes and seed
are the summary's, the Bayes mechanism the config's) and the test evaluations
<runs>/<run>__eval<N>/evaluation.csv (whose run is named by their config.yaml). A Bayes run has
two tests: through the selector and by the policy alone (bayes_eval: policy); both are shown.
"Bayes against plain" gives each cell's verdict: better or worse where the means differ by more
than the larger of the two standard deviations, level otherwise."""
import argparse, csv, json, os, statistics, subprocess, sys

TASKS = ["FetchReach", "FetchPush", "FetchPickAndPlace", "FetchSlide"]
ALGOS = ["ddpg", "td3", "sac", "ppo"]
# Zheng et al., Table II: average episode reward, mean ± std; (plain, with Bayes) per algorithm.
PAPER = {
    "FetchReach": {"ddpg": ("-24.16±5.21", "-20.05±4.20"), "td3": ("-23.93±9.08", "-21.80±4.45"),
                   "sac": ("-7.49±3.83", "-5.84±1.04"), "ppo": ("-15.49±4.83", "-10.49±3.23")},
    "FetchPush": {"ddpg": ("-26.13±5.46", "-24.05±4.87"), "td3": ("-26.25±8.18", "-23.80±5.32"),
                  "sac": ("-11.86±12.64", "-9.30±9.14"), "ppo": ("-19.94±6.27", "-12.34±4.12")},
    "FetchPickAndPlace": {"ddpg": ("-27.32±6.79", "-23.64±5.01"),
                          "td3": ("-25.20±8.12", "-23.61±5.98"),
                          "sac": ("-13.86±9.97", "-10.45±8.63"),
                          "ppo": ("-23.55±8.73", "-17.54±5.93")},
    # The paper prints TD3 Slide as "-30.13.93±14.59".
    "FetchSlide": {"ddpg": ("-29.16±9.78", "-26.01±7.32"), "td3": ("-30.13.93±14.59", "-23.17±8.66"),
                   "sac": ("-17.62±6.15", "-14.67±5.24"), "ppo": ("-21.09±8.91", "-9.82±5.57")},
}
WINDOW = 20  # moving average of each seed's curve before mean ± std over seeds


def parse_name(name):  # summaries written before they carried the run's identity
    parts = name.split("__")
    if len(parts) != 3:
        return None
    task, algo, seed = parts
    bayes = algo.endswith("_bayes")
    return task, algo[:-6] if bayes else algo, bayes, seed


def identity(summary, name):
    """(task, algorithm, bayes, seed) of a finished run, from its summary.json."""
    if all(k in summary for k in ("task", "algorithm", "bayes", "seed")):
        return summary["task"], summary["algorithm"], bool(summary["bayes"]), str(summary["seed"])
    return parse_name(name)


def read_config(path):
    """The flat `key: value  # help` lines of a run's config.yaml (bdrl-agent writes it)."""
    out = {}
    with open(path) as f:
        for line in f:
            if line.startswith("#") or ": " not in line:
                continue
            key, value = line.rstrip("\n").split(": ", 1)
            value = value.split("  # ", 1)[0].strip()
            out[key] = value[1:-1] if len(value) >= 2 and value[0] == value[-1] == '"' else value
    return out


def test_runs(root):
    """(task, algo, bayes, seed) -> {"policy" | "selector": (success rate, episodes)}: the test
    evaluations in root, the runs named with the tag eval<N> (scripts/reproduce.sh, bdrl-agent
    --eval N). A plain run's test is its policy's; a Bayes run's follows its bayes_eval."""
    out = {}
    for d in sorted(os.listdir(root)):
        parts = d.split("__")
        config, path = os.path.join(root, d, "config.yaml"), os.path.join(root, d, "evaluation.csv")
        if len(parts) != 4 or not parts[3].startswith("eval") or not os.path.exists(path):
            continue
        with open(path) as f:
            rows = list(csv.DictReader(f))
        if not rows:
            continue
        mode = "selector"
        if os.path.exists(config):
            c = read_config(config)
            key = (c.get("task"), c.get("algorithm"), c.get("bayes") == "true", c.get("seed"))
            if c.get("bayes_eval") == "policy":
                mode = "policy"
        else:
            key = parse_name("__".join(parts[:3]))
        if key and not key[2]:
            mode = "policy"
        tests = out.setdefault(key, {})
        tests.setdefault(mode, (float(rows[-1]["success_rate"]), int(rows[-1]["num_episodes"])))
    return out


def mechanism(root, name, bayes):
    """The Bayes mechanism a run trained with (its config.yaml's bayes_mechanism); runs from
    before the key existed used the selector."""
    if not bayes:
        return ""
    path = os.path.join(root, name, "config.yaml")
    return read_config(path).get("bayes_mechanism", "selector") if os.path.exists(path) else "selector"


def headline_test(r):
    """The test a run is judged by: a plain run's; a Bayes run's policy-alone test where it has
    one (the default's test), else its selector test."""
    return r["tests"].get("policy") or r["tests"].get("selector")


def verdict(plain, bayes):
    """Bayes against plain on one metric (higher is better): better or worse when the means
    differ by more than the larger standard deviation, level otherwise; None below two seeds."""
    if len(plain) < 2 or len(bayes) < 2:
        return None
    diff = statistics.mean(bayes) - statistics.mean(plain)
    spread = max(statistics.stdev(plain), statistics.stdev(bayes))
    if diff > spread:
        return "better"
    if -diff > spread:
        return "worse"
    return "level"


def load_runs(roots):
    """(task, algo, bayes) -> finished runs (their summary.json, with seed, name, curve, tests
    and mechanism). Exits with a message when one cell mixes two Bayes mechanisms."""
    runs = {}
    for root in roots:
        tests = test_runs(root)
        for name in sorted(os.listdir(root)):
            summary = os.path.join(root, name, "summary.json")
            if not os.path.exists(summary):
                continue
            with open(summary) as f:
                r = json.load(f)
            key = identity(r, name)
            if not key:
                continue
            task, algo, bayes, seed = key
            r["seed"], r["name"] = seed, name
            csv_path = os.path.join(root, name, "episodes.csv")
            r["curve"] = returns_of(csv_path) if os.path.exists(csv_path) else []
            r["tests"] = tests.get((task, algo, bayes, seed), {})
            r["mechanism"] = mechanism(root, name, bayes)
            runs.setdefault((task, algo, bayes), []).append(r)
    for (task, algo, bayes), rs in runs.items():
        kinds = sorted({r["mechanism"] for r in rs})
        if len(kinds) > 1:
            names = ", ".join(f"{r['name']} ({r['mechanism']})" for r in rs)
            sys.exit(f"reproduce_report.py: {task} {algo} + Bayes mixes the mechanisms "
                     f"{' and '.join(kinds)}: {names}; report them from separate --runs")
    return runs


def against_plain(runs, tasks, algos):
    """The "Bayes against plain" section: per cell, the differences of the means (Bayes minus
    plain) of the last-100 and all-episode returns and of the test success, each with its
    verdict, then the count of cells Bayes wins on each."""
    metrics = (("last-100 return", lambda r: r["mean_return_last100"], "{:+.2f}"),
               ("all-episode return", lambda r: r["mean_return_all"], "{:+.2f}"),
               ("test success", lambda r: 100 * headline_test(r)[0] if headline_test(r) else None,
                "{:+.1f} points"))
    md = ["## Bayes against plain", "",
          "Bayes minus plain, difference of the means over seeds; *better* / *worse* where it",
          "exceeds the larger of the two standard deviations, *level* otherwise (a cell needs two",
          "seeds on each side). Test success: the Bayes run's policy-alone test where it has one.",
          "", "| task | algorithm | mechanism | " + " | ".join(m[0] for m in metrics) + " |",
          "|---|---|---|" + "---|" * len(metrics)]
    wins = [0] * len(metrics)
    judged = [0] * len(metrics)
    for t in tasks:
        for x in algos:
            plain, bayes = runs.get((t, x, False), []), runs.get((t, x, True), [])
            if not plain or not bayes:
                continue
            cells = []
            for i, (_, value, fmt) in enumerate(metrics):
                p = [v for v in map(value, plain) if v is not None]
                b = [v for v in map(value, bayes) if v is not None]
                if not p or not b:
                    cells.append("–")
                    continue
                v = verdict(p, b)
                text = fmt.format(statistics.mean(b) - statistics.mean(p))
                cells.append(f"{text}, {v}" if v else f"{text} (under 2 seeds)")
                judged[i] += v is not None
                wins[i] += v == "better"
            md.append(f"| {t} | {x.upper()} | {bayes[0]['mechanism']} | " + " | ".join(cells) + " |")
    if md[-1].startswith("|---"):  # no row
        return md[:2] + ["No cell has both plain and Bayes runs.", ""]
    md += ["", "Cells where Bayes beats plain beyond one standard deviation: " +
           "; ".join(f"{m[0]} {w} of {j}" for m, w, j in zip(metrics, wins, judged)) + ".", ""]
    return md


def cell(values, fmt="{:.2f}"):
    if not values:
        return "–"
    if len(values) == 1:
        return fmt.format(values[0]) + " (1 seed)"
    return (fmt + " ± " + fmt).format(statistics.mean(values), statistics.stdev(values))


def returns_of(path):
    rows = []
    with open(path) as f:
        for r in csv.DictReader(f):
            # grasped starts (grasp_start, HER paper's aid) are not standard-task returns
            if r["evaluation"] in ("0", "false") and r.get("grasped_start", "0") in ("0", "false"):
                rows.append((int(r["episode"]), float(r["episode_return"])))
    rows.sort()
    out, acc = [], []
    for _, ret in rows:
        acc.append(ret)
        window = acc[-WINDOW:]
        out.append(sum(window) / len(window))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", required=True, nargs="+",
                    help="run folders (several: e.g. Reach at 300 episodes beside the rest)")
    ap.add_argument("--results", required=True)
    ap.add_argument("--eval-episodes", type=int, default=300)
    a = ap.parse_args()
    os.makedirs(a.results, exist_ok=True)
    runs = load_runs(a.runs)
    if not runs:
        print("reproduce_report.py: no finished runs in " + " ".join(a.runs), file=sys.stderr)
        return 1
    tasks = [t for t in TASKS if any(k[0] == t for k in runs)]
    algos = [x for x in ALGOS if any(k[1] == x for k in runs)]

    md = ["# Table II, reproduced", "",
          "Average episode return (each episode's return in [-50, 0]), mean ± std over seeds.",
          "*last-100*: mean training return of each run's last 100 episodes; *all*: mean over",
          "every training episode (the paper does not say which it reports); *paper*: Zheng et",
          "al., Table II. *det. success*: deterministic success after training (the run's final",
          f"evaluation; in brackets the {a.eval_episodes}-episode tests of Fig. 5 where run:",
          "a Bayes run's by the policy alone and through the selector).",
          "*deterministic return*: the final evaluation's mean return, without exploration.", ""]
    def grid(title, cell_of):  # one table: a row per task, a column per (algorithm, variant)
        rows = [f"## {title}", "",
                "| task | " + " | ".join(f"{x.upper()} | {x.upper()} + Bayes" for x in algos) + " |",
                "|---" * (1 + 2 * len(algos)) + "|"]
        for t in tasks:
            cells = [cell_of(t, x, b, runs.get((t, x, b), [])) for x in algos for b in (False, True)]
            rows.append(f"| {t} | " + " | ".join(cells) + " |")
        return rows + [""]

    for title, field in (("last-100 training episodes", "mean_return_last100"),
                         ("all training episodes", "mean_return_all")):
        md += grid(f"Return, {title}", lambda t, x, b, rs, field=field:
                   f"{cell([r[field] for r in rs])} "
                   f"(paper {PAPER.get(t, {}).get(x, ('–', '–'))[int(b)]})")

    def success(t, x, b, rs):
        c = cell([100 * r["eval_success"] for r in rs], "{:.0f} %")
        parts = []
        for mode in ("policy", "selector"):
            tests = [100 * r["tests"][mode][0] for r in rs if mode in r["tests"]]
            if tests:
                parts.append((f"{mode} " if b else "") + cell(tests, "{:.0f} %"))
        return c + f" [{', '.join(parts)}]" if parts else c

    def seeds(t, x, b, rs):
        rs = sorted(rs, key=lambda r: int(r["seed"]))
        if not rs:
            return "–"
        kind = f"; {rs[0]['mechanism']}" if b else ""
        return f"seeds {', '.join(r['seed'] for r in rs)}; {rs[0]['episodes']} ep.{kind}"

    md += grid("Deterministic success", success)
    # Training returns include the policy's exploration noise; an executed Bayesian action
    # carries B_phi's aleatoric sigma instead, which shrinks as it fits, so Bayes can raise them
    # with the same policy. The final evaluation's return has no exploration in either.
    md += grid("Return, deterministic (the final evaluation)",
               lambda t, x, b, rs: cell([r["eval_return"] for r in rs if "eval_return" in r]))
    md += grid("Seeds and episodes per cell", seeds)
    md += against_plain(runs, tasks, algos)
    with open(os.path.join(a.results, "table2.md"), "w") as f:
        f.write("\n".join(md))
    print("wrote " + os.path.join(a.results, "table2.md"))

    pngs = []
    for t in tasks:
        for x in algos:
            series = {b: [r["curve"] for r in runs.get((t, x, b), []) if r["curve"]]
                      for b in (False, True)}
            if not any(series.values()):
                continue
            dat = os.path.join(a.results, f"fig4_{t}_{x}.dat")
            n = max(len(c) for cs in series.values() for c in cs)
            with open(dat, "w") as f:
                f.write("# episode mean_plain std_plain mean_bayes std_bayes\n")
                for i in range(n):
                    row = [str(i)]
                    for b in (False, True):
                        v = [c[i] for c in series[b] if i < len(c)]
                        row += [f"{statistics.mean(v):.3f}" if v else "NaN",
                                f"{statistics.pstdev(v):.3f}" if v else "NaN"]
                    f.write(" ".join(row) + "\n")
            png = os.path.join(a.results, f"fig4_{t}_{x}.png")
            gp = f"""set terminal pngcairo size 800,500
set output '{png}'
set title '{t}: {x.upper()} vs {x.upper()} + Bayes (mean ± std over seeds, {WINDOW}-episode average)'
set xlabel 'episode'; set ylabel 'return'; set yrange [-52:2]; set key below horizontal
set style fill transparent solid 0.25 noborder
plot '{dat}' using 1:($2-$3):($2+$3) with filledcurves lc rgb '#d62728' notitle, \\
     '' using 1:2 with lines lw 2 lc rgb '#d62728' title '{x.upper()}', \\
     '' using 1:($4-$5):($4+$5) with filledcurves lc rgb '#1f77b4' notitle, \\
     '' using 1:4 with lines lw 2 lc rgb '#1f77b4' title '{x.upper()} + Bayes'
"""
            subprocess.run(["gnuplot"], input=gp, text=True, check=True)
            pngs.append(png)

    # Fig. 5: SAC's test success per task; Bayes by the policy alone and through the selector.
    columns = (("SAC", False, "policy", "#d62728"), ("SAC + Bayes, policy", True, "policy", "#1f77b4"),
               ("SAC + Bayes, selector", True, "selector", "#9ecae1"))
    bars = []
    for t in tasks:
        row = [t]
        for _, b, mode, _ in columns:
            v = [100 * r["tests"][mode][0] for r in runs.get((t, "sac", b), [])
                 if mode in r["tests"]]
            row += [f"{statistics.mean(v):.2f}" if v else "NaN",
                    f"{statistics.stdev(v):.2f}" if len(v) > 1 else "0"]
        bars.append(row)
    if any(r[i] != "NaN" for r in bars for i in range(1, len(r), 2)):
        dat = os.path.join(a.results, "fig5_success.dat")
        with open(dat, "w") as f:
            f.write("# task sac std bayes_policy std bayes_selector std "
                    "(success %, deterministic test episodes)\n")
            for r in bars:
                f.write(" ".join(r) + "\n")
        png = os.path.join(a.results, "fig5_success.png")
        # Only the columns that have test results: gnuplot rejects an all-NaN histogram column.
        clauses = []
        for i, (title, _, _, colour) in enumerate(columns):
            col = 2 + 2 * i
            if any(r[col - 1] != "NaN" for r in bars):
                src = f"'{dat}'" if not clauses else "''"
                xtic = ":xtic(1)" if not clauses else ""
                clauses.append(f"{src} using {col}:{col + 1}{xtic} lc rgb '{colour}' "
                               f"title '{title}'")
        plots = ", \\\n     ".join(clauses)
        gp = f"""set terminal pngcairo size 800,500
set output '{png}'
set title 'Deterministic success, {a.eval_episodes} test episodes: SAC vs SAC + Bayes'
set ylabel 'success rate (%)'; set yrange [0:105]; set key top right
set style data histograms; set style histogram errorbars gap 1 lw 1
set style fill solid 0.8 border -1
plot {plots}
"""
        subprocess.run(["gnuplot"], input=gp, text=True, check=True)
        pngs.append(png)
    for p in pngs:
        print("wrote " + p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
