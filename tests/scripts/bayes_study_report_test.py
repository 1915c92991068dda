#!/usr/bin/env python3
"""scripts/bayes_study_report.py: episodes to a training-success level read from a hand-built run
folder, the variants a flat folder of grid runs is read as (beside a study folder, a seed
filter, a seed counted once), and the study's target verdicts on hand-built pairs of runs."""
import argparse
import csv
import importlib.util
import json
import os
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
spec = importlib.util.spec_from_file_location(
    "bayes_study_report", os.path.join(ROOT, "scripts", "bayes_study_report.py"))
report = importlib.util.module_from_spec(spec)
spec.loader.exec_module(report)


def run(seed, test, ep90, test_policy=None, episodes=3000):
    return {"seed": seed, "test": test, "test_policy": test_policy, "ep90": ep90,
            "curve": [0.0] * episodes}


class EpisodesTo(unittest.TestCase):
    def test_levels_from_a_run_folder(self):
        with tempfile.TemporaryDirectory() as d:
            run_dir = os.path.join(d, "FetchPush__sac__7")
            os.makedirs(run_dir)
            with open(os.path.join(run_dir, "summary.json"), "w") as f:
                json.dump({"task": "FetchPush", "algorithm": "sac", "bayes": False, "seed": 7,
                           "mean_return_all": -40.0, "mean_return_last100": -20.0,
                           "wall_s": 600}, f)
            with open(os.path.join(run_dir, "episodes.csv"), "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(["episode", "evaluation", "grasped_start", "success"])
                for e in range(1, 201):  # failures, then successes from episode 101
                    w.writerow([e, 0, 0, 1 if e > 100 else 0])
                    if e % 50 == 0:  # evaluation rows are not training episodes
                        w.writerow([e, 1, 0, 0])
                w.writerow([150, 0, 0, 1])  # a resumed run's repeat keeps its last row
            r = report.read_run(d, "FetchPush__sac__7", 300)
        # The moving mean over 100 episodes at episode i > 100 is (i - 100) / 100.
        self.assertEqual(r["ep50"], 150)
        self.assertEqual(r["ep90"], 190)
        self.assertEqual(len(r["curve"]), 200)
        self.assertIsNone(r["test"])


class GridFolder(unittest.TestCase):
    def make(self, d, name, bayes, config_lines, finished=True):
        run_dir = os.path.join(d, name)
        os.makedirs(run_dir)
        with open(os.path.join(run_dir, "config.yaml"), "w") as f:
            f.write("".join(line + "\n" for line in config_lines))
        if finished:
            with open(os.path.join(run_dir, "summary.json"), "w") as f:
                json.dump({"bayes": bayes, "seed": int(name.split("__")[2])}, f)

    def test_variants_of_reproduce_runs(self):
        with tempfile.TemporaryDirectory() as d:
            self.make(d, "FetchPush__sac__4", False, ['bayes_mechanism: "bonus"  # default'])
            self.make(d, "FetchPush__sac_bayes__4", True,
                      ["bayes: true", 'bayes_mechanism: "bonus"  # what --bayes on does'])
            self.make(d, "FetchPush__ppo_bayes__4", True, ['bayes_mechanism: "selector"'])
            self.make(d, "FetchPush__td3_bayes__4", True, ["bayes: true"])  # names none
            self.make(d, "FetchPush__sac_bayes__5", True, [], finished=False)
            os.makedirs(os.path.join(d, "FetchPush__sac_bayes__4__eval300policy"))
            found = report.run_folders(argparse.Namespace(grid=[d], runs=None, seeds=""))
        self.assertEqual(found, [("selector", d, "FetchPush__ppo_bayes__4"),
                                 ("plain", d, "FetchPush__sac__4"),
                                 ("bonus", d, "FetchPush__sac_bayes__4")])

    def test_study_variants_beside_the_archive_and_a_seed_filter(self):
        with tempfile.TemporaryDirectory() as d:
            grid, runs = os.path.join(d, "grid"), os.path.join(d, "runs")
            self.make(grid, "FetchPush__sac__1", False, [])
            self.make(grid, "FetchPush__sac__2", False, [])
            # A study run names its variant by its folder, not by its config.
            self.make(os.path.join(runs, "upper"), "FetchPush__sac_bayes__1", True,
                      ['bayes_mechanism: "selector"'])
            self.make(os.path.join(runs, "upper"), "FetchPush__sac_bayes__2", True,
                      ['bayes_mechanism: "selector"'])
            found = report.run_folders(argparse.Namespace(grid=[grid], runs=runs, seeds="1"))
        self.assertEqual(found, [("plain", grid, "FetchPush__sac__1"),
                                 ("upper", os.path.join(runs, "upper"),
                                  "FetchPush__sac_bayes__1")])

    def test_a_seed_in_two_folders_counts_once(self):
        with tempfile.TemporaryDirectory() as d:
            for folder, ret in (("a", -30.0), ("b", -40.0)):
                run_dir = os.path.join(d, folder, "FetchPush__sac__1")
                os.makedirs(run_dir)
                with open(os.path.join(run_dir, "summary.json"), "w") as f:
                    json.dump({"task": "FetchPush", "algorithm": "sac", "bayes": False,
                               "seed": 1, "mean_return_all": ret, "mean_return_last100": ret,
                               "wall_s": 60}, f)
                with open(os.path.join(run_dir, "episodes.csv"), "w") as f:
                    f.write("episode,evaluation,grasped_start,success\n1,0,0,0\n")
            found = report.run_folders(argparse.Namespace(
                grid=[os.path.join(d, "a"), os.path.join(d, "b")], runs=None, seeds=""))
            self.assertEqual(len(found), 2)
            cells = report.read_cells(found, ["plain"], 300)
        runs = cells[("FetchPush", "sac")]["plain"]
        self.assertEqual([r["return_all"] for r in runs], [-30.0])  # the first folder's


class Targets(unittest.TestCase):
    seeds = [3, 4, 5]

    def pnp(self, variant, plain):
        v = [run(s, 0.0, None, test_policy=x) for s, x in zip(self.seeds, variant)]
        p = [run(s, x, None) for s, x in zip(self.seeds, plain)]
        return report.targets("FetchPickAndPlace", v, p, self.seeds)

    def test_pick_and_place_needs_75_percent_and_10_points(self):
        self.assertTrue(self.pnp([0.8, 0.8, 0.8], [0.6, 0.6, 0.6])["met"])
        self.assertFalse(self.pnp([0.8, 0.8, 0.8], [0.75, 0.75, 0.75])["met"])  # +5 points
        self.assertFalse(self.pnp([0.7, 0.7, 0.7], [0.4, 0.4, 0.4])["met"])  # below 75 %
        t = self.pnp([0.9, 0.6, 0.9], [0.5, 0.5, 0.5])
        self.assertAlmostEqual(t["variant"], 0.8)
        self.assertAlmostEqual(t["diff"][0], 0.3)
        self.assertAlmostEqual(t["diff"][1], 0.17320508, places=6)

    def push(self, variant_ep90, plain_ep90, variant_test=0.95, plain_test=0.95):
        v = [run(s, 0.0, e, test_policy=variant_test) for s, e in zip(self.seeds, variant_ep90)]
        p = [run(s, plain_test, e) for s, e in zip(self.seeds, plain_ep90)]
        return report.targets("FetchPush", v, p, self.seeds)

    def test_push_needs_20_percent_fewer_episodes_and_no_lower_success(self):
        self.assertTrue(self.push([1600] * 3, [2000] * 3)["met"])
        self.assertFalse(self.push([1700] * 3, [2000] * 3)["met"])  # 15 % fewer
        self.assertFalse(self.push([1600] * 3, [2000] * 3, variant_test=0.9)["met"])
        never = self.push([1000, None, 1000], [2000] * 3)
        self.assertFalse(never["met"])
        self.assertIn("never", never["why"])
        # A plain run that never gets there counts as its whole budget (3000).
        self.assertTrue(self.push([2000] * 3, [None] * 3)["met"])
        self.assertFalse(self.push([2500] * 3, [None] * 3)["met"])

    def test_a_missing_seed_decides_nothing(self):
        v = [run(s, 0.0, 1000, test_policy=0.9) for s in (3, 4)]
        p = [run(s, 0.9, 2000) for s in self.seeds]
        self.assertIsNone(report.targets("FetchPush", v, p, self.seeds))
        v.append(run(5, 0.0, 1000))  # run there, its policy test not
        self.assertIsNone(report.targets("FetchPush", v, p, self.seeds))


if __name__ == "__main__":
    unittest.main(verbosity=2)  # exits 1 on a failure
