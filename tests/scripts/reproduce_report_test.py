#!/usr/bin/env python3
"""scripts/reproduce_report.py: the two tests of a Bayes run read from hand-built run folders,
the Bayes-against-plain verdicts and their count, and the refusal to average two mechanisms."""
import csv
import importlib.util
import json
import os
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
spec = importlib.util.spec_from_file_location(
    "reproduce_report", os.path.join(ROOT, "scripts", "reproduce_report.py"))
report = importlib.util.module_from_spec(spec)
spec.loader.exec_module(report)


def write_config(path, **keys):
    with open(path, "w") as f:
        f.write("# written by a test\n")
        for k, v in keys.items():
            f.write(f'{k}: "{v}"  # help\n' if isinstance(v, str) else f"{k}: {v}  # help\n")


def make_run(root, task, algo, bayes, seed, last100, all_, tests=(), mechanism="bonus"):
    """A finished run folder, plus one test folder per (bayes_eval, success rate) in tests."""
    name = f"{task}__{algo}{'_bayes' if bayes else ''}__{seed}"
    os.makedirs(os.path.join(root, name))
    with open(os.path.join(root, name, "summary.json"), "w") as f:
        json.dump({"task": task, "algorithm": algo, "bayes": bayes, "seed": seed,
                   "episodes": 3000, "mean_return_all": all_, "mean_return_last100": last100,
                   "eval_success": 0.5, "eval_return": -20.0}, f)
    keys = {"task": task, "algorithm": algo, "bayes": "true" if bayes else "false",
            "seed": str(seed)}
    if bayes:
        keys["bayes_mechanism"] = mechanism
    write_config(os.path.join(root, name, "config.yaml"), **keys)
    for mode, rate in tests:
        test = os.path.join(root, f"{name}__eval300{'policy' if mode == 'policy' else ''}")
        os.makedirs(test)
        write_config(os.path.join(test, "config.yaml"), bayes_eval=mode, **keys)
        with open(os.path.join(test, "evaluation.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["episode", "success_rate", "num_episodes"])
            w.writerow([3000, rate, 300])


class Verdict(unittest.TestCase):
    def test_beyond_the_larger_standard_deviation(self):
        self.assertEqual(report.verdict([1.0, 2.0], [4.0, 5.0]), "better")  # +3 > 0.71
        self.assertEqual(report.verdict([4.0, 5.0], [1.0, 2.0]), "worse")
        # +1.0 against a Bayes spread of 1.41: level, though the mean is higher.
        self.assertEqual(report.verdict([1.0, 1.0], [1.0, 3.0]), "level")
        self.assertIsNone(report.verdict([1.0], [3.0, 4.0]))  # one seed has no spread


class Report(unittest.TestCase):
    def test_tests_verdicts_and_count(self):
        with tempfile.TemporaryDirectory() as d:
            for seed, (p, b) in enumerate([(0.40, 0.60), (0.42, 0.62), (0.44, 0.64)], 1):
                make_run(d, "FetchPush", "sac", False, seed, -20.0 - seed, -30.0,
                         [("selector", p)])
                make_run(d, "FetchPush", "sac", True, seed, -20.0 - seed, -31.0 - seed,
                         [("selector", 0.1), ("policy", b)])
            runs = report.load_runs([d])
            bayes = sorted(runs[("FetchPush", "sac", True)], key=lambda r: r["seed"])
            self.assertEqual(bayes[0]["tests"], {"selector": (0.1, 300), "policy": (0.6, 300)})
            self.assertEqual(bayes[0]["mechanism"], "bonus")
            # A plain run's test is its policy's, whatever its config's bayes_eval says.
            plain = runs[("FetchPush", "sac", False)]
            self.assertEqual(plain[0]["tests"], {"policy": (0.40, 300)})
            self.assertEqual(report.headline_test(bayes[0]), (0.6, 300))
            md = "\n".join(report.against_plain(runs, ["FetchPush"], ["sac"]))
        row = next(line for line in md.splitlines() if line.startswith("| FetchPush |"))
        # last-100 equal (level); all-episode 3 lower against spreads of 0 and 1 (worse);
        # success +20 points against spreads of 2 (better, judged on the policy-alone test).
        self.assertIn("| +0.00, level |", row)
        self.assertIn("| -3.00, worse |", row)
        self.assertIn("| +20.0 points, better |", row)
        self.assertIn("last-100 return 0 of 1; all-episode return 0 of 1; test success 1 of 1", md)

    def test_two_mechanisms_in_one_cell_are_refused(self):
        with tempfile.TemporaryDirectory() as d:
            make_run(d, "FetchPush", "sac", True, 1, -20.0, -30.0, mechanism="bonus")
            make_run(d, "FetchPush", "sac", True, 2, -20.0, -30.0, mechanism="selector")
            with self.assertRaises(SystemExit) as e:
                report.load_runs([d])
        self.assertIn("mixes the mechanisms bonus and selector", str(e.exception.code))


if __name__ == "__main__":
    unittest.main()
