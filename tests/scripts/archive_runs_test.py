#!/usr/bin/env python3
"""scripts/archive_runs.py: the archive keeps what the reports read (the report of the archive
equals the report of the runs), drops the other columns, leaves unfinished runs out, keeps only
the chosen seeds' runs and tests when asked, and refuses a run whose identity differs from the
archived one."""
import csv
import importlib.util
import json
import os
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def load(name):
    spec = importlib.util.spec_from_file_location(name, os.path.join(ROOT, "scripts", name + ".py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


archive_runs = load("archive_runs")
report = load("reproduce_report")


def make_run(root, seed, returns, finished=True, bayes=True):
    name = f"FetchPush__sac{'_bayes' if bayes else ''}__{seed}"
    d = os.path.join(root, name)
    os.makedirs(d)
    with open(os.path.join(d, "config.yaml"), "w") as f:
        f.write('task: "FetchPush"  # help\nalgorithm: "sac"  # help\n'
                f'bayes: {str(bayes).lower()}  # help\nseed: {seed}  # help\n'
                'bayes_mechanism: "bonus"  # help\n')
    with open(os.path.join(d, "episodes.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["episode", "evaluation", "grasped_start", "success", "episode_return",
                    "critic_loss", "bayes_action_fraction", "wall_s"])
        for i, ret in enumerate(returns):
            w.writerow([i, 0, 0, int(ret > -10), ret, 0.123 * i, 0.25, 1.5 * i])
        w.writerow([len(returns), 1, 0, 1, -3, 0.0, 0.0, 99.0])  # an evaluation episode
    if finished:
        with open(os.path.join(d, "summary.json"), "w") as f:
            json.dump({"task": "FetchPush", "algorithm": "sac", "bayes": bayes, "seed": seed,
                       "episodes": len(returns), "mean_return_all": sum(returns) / len(returns),
                       "mean_return_last100": returns[-1], "eval_success": 0.5,
                       "eval_return": -20.0, "wall_s": 60.0}, f)
        test = os.path.join(root, name + "__eval300policy")
        os.makedirs(test)
        with open(os.path.join(test, "config.yaml"), "w") as f:
            f.write('task: "FetchPush"  # help\nalgorithm: "sac"  # help\n'
                    f'bayes: {str(bayes).lower()}  # help\nseed: {seed}  # help\n'
                    'bayes_eval: "policy"  # help\n')
        with open(os.path.join(test, "evaluation.csv"), "w") as f:
            f.write(f"episode,success_rate,num_episodes\n{len(returns)},0.{seed},300\n")
    return name


class Archive(unittest.TestCase):
    def test_report_of_the_archive_equals_the_report_of_the_runs(self):
        with tempfile.TemporaryDirectory() as runs, tempfile.TemporaryDirectory() as into:
            make_run(runs, 1, [-50, -40, -9, -5])
            make_run(runs, 2, [-50, -50, -30, -8])
            plain = make_run(runs, 1, [-50, -20, -8, -4], bayes=False)
            unfinished = make_run(runs, 3, [-50], finished=False)
            copied = archive_runs.archive(runs, into)
            self.assertEqual(len(copied), 6)  # three runs, three tests
            self.assertFalse(os.path.exists(os.path.join(into, unfinished)))
            self.assertEqual(report.load_runs([runs]), report.load_runs([into]))
            with open(os.path.join(into, "FetchPush__sac_bayes__1", "episodes.csv")) as f:
                header = f.readline().strip().split(",")
            self.assertEqual(header, ["episode", "evaluation", "grasped_start", "success",
                                      "episode_return", "bayes_action_fraction"])
            with open(os.path.join(into, plain, "episodes.csv")) as f:  # no Bayes columns
                self.assertEqual(f.readline().strip(),
                                 "episode,evaluation,grasped_start,success,episode_return")
            # A second call copies only the tests again: the runs' summaries are unchanged.
            self.assertEqual(archive_runs.archive(runs, into),
                             ["FetchPush__sac__1__eval300policy",
                              "FetchPush__sac_bayes__1__eval300policy",
                              "FetchPush__sac_bayes__2__eval300policy"])

    def test_only_the_chosen_seeds_and_their_tests(self):
        with tempfile.TemporaryDirectory() as runs, tempfile.TemporaryDirectory() as into:
            for seed in (1, 4, 5):
                make_run(runs, seed, [-50, -9])
            make_run(runs, 6, [-50, -9], finished=False)
            # Seed 1 has a second test; it stays behind with its run, as seed 5 does.
            os.makedirs(os.path.join(runs, "FetchPush__sac_bayes__1__eval300"))
            with open(os.path.join(runs, "FetchPush__sac_bayes__1__eval300", "evaluation.csv"),
                      "w") as f:
                f.write("episode,success_rate,num_episodes\n2,0.4,300\n")
            copied = archive_runs.archive(runs, into, seeds={4, 6})
            self.assertEqual(copied, ["FetchPush__sac_bayes__4",
                                      "FetchPush__sac_bayes__4__eval300policy"])
            self.assertEqual(sorted(os.listdir(into)), copied)

    def test_refuses_a_run_archived_under_another_identity(self):
        with tempfile.TemporaryDirectory() as runs, tempfile.TemporaryDirectory() as into:
            name = make_run(runs, 1, [-50, -9])
            archive_runs.archive(runs, into)
            path = os.path.join(into, name, "summary.json")
            with open(path) as f:
                s = json.load(f)
            s["seed"] = 7
            with open(path, "w") as f:
                json.dump(s, f)
            with self.assertRaisesRegex(ValueError, name):
                archive_runs.archive(runs, into)


if __name__ == "__main__":
    unittest.main()
