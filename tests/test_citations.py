"""Citations in the repository point at things that exist.

* A path that starts at a top-level entry of the repository (``sitl/...``, ``docs/...``,
  ``tests/...``) names a file or folder that exists; a glob must match something; a
  ``page.md#anchor`` names a heading of that page. A bare module name (``px4_outputs.py``, as
  the docs/firmware pages cite the simulator) names a tracked file somewhere in the tree.
* A firmware rule id (``PX4-OB-5``, ``AP-ARM-3``) cited anywhere is defined (``**ID**``) on a
  page under docs/firmware/, once; cited with a page named on the same line, on that page.
* No tracked text file holds an absolute path of a development machine.

The directories are read at test time (``git ls-files``), so moving a package keeps the test
meaningful: a citation left at the old place fails.
"""

from __future__ import annotations

import fnmatch
import os
import re
import subprocess
from pathlib import Path

import pytest

pytestmark = pytest.mark.process  # runs `git ls-files`, a child process

ROOT = Path(__file__).resolve().parents[1]
FIRMWARE_DOCS = "docs/firmware"
RULE = re.compile(r"\b((?:PX4|AP)-[A-Z]+-\d+)\b")
DEFINED = re.compile(r"\*\*((?:PX4|AP)-[A-Z]+-\d+)\*\*")
PAGE = re.compile(r"\bdocs/firmware/([a-z0-9_-]+\.md)|\b([a-z0-9_-]+\.md)\b")
ABSOLUTE = re.compile(r"(?<![\w.~-])(?:/(?:work|tmp|home|root|Users)/|[A-Za-z]:\\Users\\)")
BARE_MODULE = re.compile(r"(?<![\w./-])([a-z_][a-z0-9_]*\.py)\b")
IGNORE_LISTS = {".gitignore", ".dockerignore"}
BINARY = (".png", ".npz", ".npy", ".ulg", ".bin", ".tlog", ".gz", ".zip", ".pdf", ".jpg")


def tracked() -> list[str]:
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True)
    return [p for p in out.stdout.decode().split("\0") if p and (ROOT / p).is_file()]


def text_files(files: list[str]) -> dict[str, str]:
    texts = {}
    for path in files:
        if path.endswith(BINARY):
            continue
        try:
            texts[path] = (ROOT / path).read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
    return texts


def repo_path_pattern(files: list[str]) -> re.Pattern[str]:
    """Paths that start at a top-level folder of the repository, as tracked now."""
    tops = sorted({p.split("/", 1)[0] for p in files if "/" in p})
    return re.compile(r"(?<![\w./-])((?:" + "|".join(map(re.escape, tops))
                      + r")/[\w./*{}-]*[\w*}])(#[\w-]+)?")


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    return {slug(m.group(1)) for m in re.finditer(r"^#+\s+(.*)$", page.read_text(), re.M)}


def is_placeholder(path: str) -> bool:
    """``campaigns/MISSION.yaml``, ``campaigns/x.yaml``: a name the reader fills in."""
    stem = Path(path).stem
    return stem.isupper() or len(stem) == 1


def missing_paths(texts: dict[str, str], files: list[str]) -> list[str]:
    pattern = repo_path_pattern(files)
    tracked_set = set(files)
    basenames = {Path(p).name for p in files}
    bad = []
    for source, text in texts.items():
        if Path(source).name in IGNORE_LISTS:  # patterns of what is never tracked
            continue
        for m in pattern.finditer(text):
            path, anchor = os.path.normpath(m.group(1).rstrip(".")), m.group(2)
            if "{" in path or is_placeholder(path):
                continue
            where = f"{source}: {m.group(1)}{anchor or ''}"
            if "*" in path:
                if not fnmatch.filter(files, path):
                    bad.append(where)
            elif path not in tracked_set and not any(f.startswith(path + "/") for f in files):
                bad.append(where)
            elif anchor and path.endswith(".md") and anchor[1:] not in anchors(ROOT / path):
                bad.append(where)
        if source.startswith(FIRMWARE_DOCS + "/"):
            for m in BARE_MODULE.finditer(text):
                if m.group(1) not in basenames:
                    bad.append(f"{source}: {m.group(1)}")
    return bad


def rule_pages(files: list[str]) -> dict[str, list[str]]:
    """Each rule id and the docs/firmware pages that define it."""
    pages: dict[str, list[str]] = {}
    for path in files:
        if path.startswith(FIRMWARE_DOCS + "/") and path.endswith(".md"):
            for rule in DEFINED.findall((ROOT / path).read_text()):
                pages.setdefault(rule, []).append(Path(path).name)
    return pages


def bad_rule_citations(texts: dict[str, str], pages: dict[str, list[str]]) -> list[str]:
    bad = []
    for source, text in texts.items():
        for number, line in enumerate(text.splitlines(), 1):
            named = {a or b for a, b in PAGE.findall(line)} & {p for v in pages.values()
                                                                 for p in v}
            for rule in RULE.findall(line):
                where = f"{source}:{number}: {rule}"
                if rule not in pages:
                    bad.append(f"{where} is defined on no page under {FIRMWARE_DOCS}/")
                elif len(named) == 1 and next(iter(named)) not in pages[rule]:
                    bad.append(f"{where} is not on {next(iter(named))}")
    return bad


@pytest.fixture(scope="module")
def files() -> list[str]:
    return tracked()


@pytest.fixture(scope="module")
def texts(files: list[str]) -> dict[str, str]:
    return text_files(files)


def test_cited_repository_paths_exist(files, texts):
    assert missing_paths(texts, files) == []


def test_every_rule_is_defined_once(files):
    pages = rule_pages(files)
    assert pages, f"no numbered rules under {FIRMWARE_DOCS}/"
    assert {rule: where for rule, where in pages.items() if len(where) > 1} == {}


def test_cited_rules_are_on_their_page(files, texts):
    assert bad_rule_citations(texts, rule_pages(files)) == []


def test_no_development_machine_paths(texts):
    found = [f"{path}:{text.count(chr(10), 0, m.start()) + 1}: {m.group(0)}"
             for path, text in texts.items() for m in ABSOLUTE.finditer(text)]
    assert found == []


def test_the_checks_catch_planted_citations(files, texts):
    """A bad path, an undefined rule, a rule on the wrong page and a machine path are found."""
    pages = rule_pages(files)
    some_rule = next(r for r in pages if r.startswith("AP-"))
    # built from pieces, so that this file itself cites nothing bad
    sitl, page, no_rule = "sitl/", "docs/firmware/px4.md", "PX4-" + "ZZ-99"
    planted = {"planted.py": f"# {sitl}no_such_module.py {page}#no-such-heading\n"
                             f"# {page} {no_rule}\n"
                             f"# {page} {some_rule}\n",
               f"{FIRMWARE_DOCS}/planted.md": "SITL: `no_such_module" + ".py`.\n"}
    assert len(missing_paths(planted, files)) == 3
    assert len(bad_rule_citations(planted, pages)) == 2
    assert ABSOLUTE.search("see " + "/ho" + "me/user/notes.md")
    assert not ABSOLUTE.search("https://example.org/home/x and ~/work/ and " + sitl + "tmp/")
