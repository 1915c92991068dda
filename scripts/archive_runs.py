#!/usr/bin/env python3
"""Copies what the reports read of finished runs into a folder small enough to commit, so a
study outlives the machine it ran on: per run its summary.json and config.yaml and its
episodes.csv cut to the columns scripts/reproduce_report.py and scripts/bayes_study_report.py
read; per test evaluation (<run>__eval<N>[policy]) its config.yaml and evaluation.csv. The
archive has the run folders' layout, so both reports read it as they read the runs:
  scripts/archive_runs.py --runs runs/grid --into docs/data/grid
  scripts/reproduce_report.py --runs docs/data/grid --results docs/figures
A run without summary.json (unfinished) is left out; a run already archived is copied again
only when its summary.json differs (a test's two small files are always copied), and a run
whose archived summary says another identity is refused. --seeds "1 2 3" archives only the runs
of those seeds (by their summary.json) and their tests, so that a grid's extra seeds can go to
another folder:
  scripts/archive_runs.py --runs runs/grid --into docs/data/confirm --seeds "4 5"""
import argparse, csv, json, os, shutil, sys

# The episodes.csv columns the reports read; other columns (losses, timings) stay behind.
COLUMNS = ("episode", "evaluation", "grasped_start", "success", "episode_return",
           "bayes_action_fraction", "bayes_q_gap", "bayes_rank_corr", "bayes_replaced_random",
           "bayes_replaced_noise")
IDENTITY = ("task", "algorithm", "bayes", "seed")


def cut_episodes(src, dst, bayes):
    """episodes.csv with only COLUMNS (those the source has; a plain run's Bayes columns, all
    zero, left out), rows in the source's order."""
    with open(src, newline="") as f:
        reader = csv.DictReader(f)
        keep = [c for c in COLUMNS if c in (reader.fieldnames or []) and
                (bayes or not c.startswith("bayes_"))]
        if "episode" not in keep or "episode_return" not in keep:
            raise ValueError(f"{src}: no episode or episode_return column")
        rows = [[r[c] for c in keep] for r in reader]
    with open(dst, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(keep)
        w.writerows(rows)


def copy_present(src, dst, names):
    """Copies the files of `names` that src has into dst."""
    for name in names:
        if os.path.exists(os.path.join(src, name)):
            shutil.copyfile(os.path.join(src, name), os.path.join(dst, name))


def archive(runs, into, seeds=None):
    """Archives every finished run and test evaluation of `runs` into `into` (with `seeds`, a
    set of ints, only the runs of those seeds and their tests); returns the names copied.
    Raises ValueError when an archived run's identity differs from the run's."""
    os.makedirs(into, exist_ok=True)
    copied = []
    chosen = set()  # finished runs of the chosen seeds: their tests <run>__eval<N> go along
    for name in sorted(os.listdir(runs)):
        src = os.path.join(runs, name)
        dst = os.path.join(into, name)
        summary = os.path.join(src, "summary.json")
        evaluation = os.path.join(src, "evaluation.csv")
        if os.path.exists(summary):
            with open(summary) as f:
                new = json.load(f)
            if seeds is not None and new.get("seed") not in seeds:
                continue
            chosen.add(name)
            old_path = os.path.join(dst, "summary.json")
            if os.path.exists(old_path):
                with open(old_path) as f:
                    old = json.load(f)
                if any(old.get(k) != new.get(k) for k in IDENTITY):
                    raise ValueError(f"{name}: archived as {[old.get(k) for k in IDENTITY]}, "
                                     f"the run is {[new.get(k) for k in IDENTITY]}")
                if old == new:
                    continue
            os.makedirs(dst, exist_ok=True)
            copy_present(src, dst, ("summary.json", "config.yaml"))
            episodes = os.path.join(src, "episodes.csv")
            if os.path.exists(episodes):
                cut_episodes(episodes, os.path.join(dst, "episodes.csv"), bool(new.get("bayes")))
            copied.append(name)
        elif os.path.exists(evaluation) and "__eval" in name:
            if seeds is not None and name.split("__eval")[0] not in chosen:
                continue
            with open(evaluation) as f:
                if len(f.read().splitlines()) < 2:  # header only: the test did not finish
                    continue
            os.makedirs(dst, exist_ok=True)
            copy_present(src, dst, ("config.yaml", "evaluation.csv"))
            copied.append(name)
    return copied


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", required=True, help="run folder (scripts/reproduce.sh --out)")
    ap.add_argument("--into", required=True, help="archive folder")
    ap.add_argument("--seeds", help='only the runs of these seeds, e.g. "1 2 3"')
    a = ap.parse_args()
    try:
        seeds = None if a.seeds is None else {int(x) for x in a.seeds.split()}
        copied = archive(a.runs, a.into, seeds)
    except (OSError, ValueError) as e:
        print(f"archive_runs.py: {e}", file=sys.stderr)
        return 1
    print(f"archive_runs.py: {len(copied)} run or test folders copied into {a.into}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
