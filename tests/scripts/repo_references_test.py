#!/usr/bin/env python3
"""The repository stands alone: every relative link of its Markdown files reaches a file of the
repository (and, with #anchor, a heading of that file, by GitHub's anchor rule), and every
repository path a source file names exists."""
import functools
import os
import re
import subprocess
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# Top-level folders whose paths source comments cite; a path naming one of them must exist.
# (#include lines are the compiler's to check: their paths are relative to include dirs.)
TOP = ("agent_service", "bench", "cmake", "common", "configs", "dashboard", "docs", "launcher",
       "lcmtypes", "logger", "render_service", "review", "rl", "scripts", "sim_service", "tests",
       "uncertainty_service")
CITED = re.compile(r"(?<![\w./-])((?:%s)/[A-Za-z0-9_./-]*[A-Za-z0-9_]\.(?:md|h|cc|py|sh|yaml|lcm|txt|xml))"
                   r"(?![\w/-])" % "|".join(TOP))
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^\s*(```|~~~)")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def tracked_files():
    """The files git tracks (a clean checkout's tree); every file below ROOT without git."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True,
                             capture_output=True).stdout
        return [p for p in out.decode().split("\0") if p]
    except (OSError, subprocess.CalledProcessError):
        files = []
        for d, dirs, names in os.walk(ROOT):
            dirs[:] = [x for x in dirs if not x.startswith((".", "build"))]
            files += [os.path.relpath(os.path.join(d, n), ROOT) for n in names]
        return files


def slug(heading):
    """GitHub's anchor of a heading: link text kept, lower case, punctuation but - and _
    dropped, each space a hyphen."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading).strip().lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def outside_code(lines):
    """The lines of a Markdown file outside fenced code blocks."""
    fenced = False
    for i, line in enumerate(lines, 1):
        if FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            yield i, line


@functools.lru_cache(maxsize=None)  # a file is parsed once, however many links name it
def anchors(path):
    seen, out = {}, set()
    with open(path, encoding="utf-8") as f:
        for _, line in outside_code(f.read().splitlines()):
            m = HEADING.match(line)
            if not m:
                continue
            s = slug(m.group(2))
            n = seen.get(s, 0)
            seen[s] = n + 1
            out.add(s if n == 0 else f"{s}-{n}")
    return out


def folders(files):
    """Every folder that holds a file of `files` (a link may name a folder)."""
    out = set()
    for f in files:
        d = os.path.dirname(f)
        while d and d not in out:
            out.add(d)
            d = os.path.dirname(d)
    return out


def broken_links(md, files, dirs=None):
    """(line, target, why) for each relative link of md that does not resolve."""
    dirs = folders(files) if dirs is None else dirs
    bad = []
    with open(os.path.join(ROOT, md), encoding="utf-8") as f:
        lines = f.read().splitlines()
    for i, line in outside_code(lines):
        for target in LINK.findall(re.sub(r"`[^`]*`", "", line)):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            dest = os.path.normpath(os.path.join(os.path.dirname(md), path)) if path else md
            if dest not in files and dest not in dirs:
                bad.append((i, target, "no such file in the repository"))
            elif anchor and dest.endswith(".md") and anchor not in anchors(os.path.join(ROOT, dest)):
                bad.append((i, target, "no heading with that anchor"))
    return bad


class RepoReferencesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.files = set(tracked_files())
        cls.dirs = folders(cls.files)

    def test_slug_follows_github(self):
        self.assertEqual(slug("The Bayes cells with the default `--bayes on` (`bonus`)"),
                         "the-bayes-cells-with-the-default---bayes-on-bonus")
        self.assertEqual(slug("What `--bayes on` does (`bayes_mechanism`)"),
                         "what---bayes-on-does-bayes_mechanism")
        self.assertEqual(slug("PPO: [link](x.md) and ± 1"), "ppo-link-and--1")

    def test_a_broken_link_is_found(self):
        md = "docs/results.md"
        self.assertIn(md, self.files)
        self.assertEqual(broken_links(md, self.files - {"docs/journal.md"})[0][1], "journal.md")

    def test_markdown_links_resolve(self):
        bad = []
        for md in sorted(f for f in self.files if f.endswith(".md")):
            bad += [f"{md}:{i}: ({t}) {why}" for i, t, why in broken_links(md, self.files, self.dirs)]
        self.assertEqual(bad, [], "\n".join(bad))

    def test_paths_named_in_sources_exist(self):
        bad = []
        for src in sorted(self.files):
            if not src.endswith((".h", ".cc", ".py", ".sh", ".yaml", ".txt", ".lcm", ".md")):
                continue
            with open(os.path.join(ROOT, src), encoding="utf-8", errors="replace") as f:
                for i, line in enumerate(f, 1):
                    if line.lstrip().startswith("#include"):
                        continue
                    for path in CITED.findall(line):
                        if path not in self.files:
                            bad.append(f"{src}:{i}: {path}")
        self.assertEqual(bad, [], "paths named but not in the repository:\n" + "\n".join(bad))


if __name__ == "__main__":
    unittest.main()
