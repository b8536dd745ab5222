"""The layout's rules, read off the source: the import graph, what the math may import, class
sizes, and the autopilot running without the simulator installed (issue 9)."""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from processes import ENV, ROOT, stop

PACKAGES = ("autopilot", "sitl")
# The thesis math: pure functions and small stateful laws, no I/O of any kind.
MATH = ("autopilot.control", "autopilot.mission.references", "autopilot.frames",
        "autopilot.types", "autopilot.geodesy")
IO = ("autopilot.link", "autopilot.flight", "autopilot.logs", "autopilot.tools", "autopilot.cli",
      "autopilot.analysis", "sitl", "pymavlink", "socket", "select", "subprocess", "threading")
MAX_CLASS_LINES = 250

# Python with the simulator package made unimportable, as on a companion computer.
WITHOUT_SITL = """
import sys
class _NoSitl:
    def find_spec(self, name, path=None, target=None):
        if name == "sitl" or name.startswith("sitl."):
            raise ModuleNotFoundError(f"No module named {name!r} (hidden by the test)")
        return None
sys.meta_path.insert(0, _NoSitl())
"""


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(module: str, module_level: bool) -> set[str]:
    """Modules ``module`` imports: at module level only (what runs on import), or anywhere.

    ``from a.b import c`` counts as ``a.b.c`` when that is a module of ours, else ``a.b``.
    Imports under ``if TYPE_CHECKING:`` never run and do not count.
    """
    tree = ast.parse(MODULES[module].read_text())
    found: set[str] = set()

    def visit(nodes: list[ast.stmt]) -> None:
        for node in nodes:
            if isinstance(node, ast.Import):
                found.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                for a in node.names:
                    sub = f"{node.module}.{a.name}"
                    found.add(sub if sub in MODULES else node.module)
            elif isinstance(node, ast.If):
                if not _is_type_checking(node):
                    visit(node.body)
                    visit(node.orelse)
            elif isinstance(node, ast.Try):
                visit(node.body)
                for h in node.handlers:
                    visit(h.body)
                visit(node.orelse)
                visit(node.finalbody)
            elif not module_level:
                visit([c for c in ast.iter_child_nodes(node) if isinstance(c, ast.stmt)])

    visit(tree.body)
    return found


def _within(name: str, prefixes: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


@pytest.mark.unit
def test_the_import_graph_is_what_the_layout_says():
    graph = {m: _imports(m, module_level=True) for m in MODULES}
    assert len(MODULES) > 40 and sum(len(v) for v in graph.values()) > 100  # really parsed
    assert "autopilot.control.model" in graph["autopilot.control.allocation"]


@pytest.mark.unit
def test_autopilot_never_imports_sitl_at_module_level():
    offenders = {m: sorted(i for i in _imports(m, module_level=True) if _within(i, ("sitl",)))
                 for m in MODULES if m.startswith("autopilot")}
    assert {m: v for m, v in offenders.items() if v} == {}


@pytest.mark.unit
def test_no_import_circles():
    """Module-level imports form no cycle (Tarjan's strongly connected components)."""
    graph = {m: {i for i in _imports(m, module_level=True) if i in MODULES and i != m}
             for m in MODULES}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def strongconnect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in graph:
        if v not in index:
            strongconnect(v)
    assert cycles == []


@pytest.mark.unit
def test_the_math_does_no_io():
    """The model, laws, allocation, trim, references and frames import no MAVLink, sockets,
    processes, logs or simulator, not even lazily inside a function."""
    offenders = {m: sorted(i for i in _imports(m, module_level=False) if _within(i, IO))
                 for m in MODULES if _within(m, MATH)}
    assert any(_within(m, ("autopilot.control",)) for m in offenders)
    assert {m: v for m, v in offenders.items() if v} == {}


@pytest.mark.unit
def test_the_simulator_knows_nothing_of_the_control_model():
    """The plant is an independent model: nothing in sitl imports autopilot.control."""
    offenders = {m: sorted(i for i in _imports(m, module_level=False)
                           if _within(i, ("autopilot.control",)))
                 for m in MODULES if m.startswith("sitl")}
    assert {m: v for m, v in offenders.items() if v} == {}


@pytest.mark.unit
def test_no_class_is_over_about_250_lines():
    sizes = {}
    for m, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                sizes[f"{m}.{node.name}"] = node.end_lineno - node.lineno + 1
    assert len(sizes) > 30
    assert {k: v for k, v in sizes.items() if v > MAX_CLASS_LINES} == {}


@pytest.mark.process
def test_every_autopilot_module_imports_with_sitl_absent():
    names = sorted(m for m in MODULES if m.startswith("autopilot") and m != "autopilot.__main__")
    code = WITHOUT_SITL + f"""
import importlib
for name in {names!r}:
    importlib.import_module(name)
try:
    import sitl
except ModuleNotFoundError:
    pass
else:
    raise SystemExit("sitl still importable")
from autopilot.cli import build_parser, main
build_parser().parse_args(["fly", "x.yaml"])
assert main(["sim", "mission_files/pitch_hover_30.yaml"]) == 2
print("imported", len({names!r}))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV,
                       cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.split() == ["imported", str(len(names))]
    assert "sim needs the simulator" in r.stderr


@pytest.mark.process
def test_dualduct_fly_flies_with_sitl_absent(tmp_path):
    """The companion side without the simulator: a SITL started as its own program, and
    ``dualduct fly`` in a Python where ``import sitl`` fails."""
    from autopilot.link.addresses import free_udp_port

    mission = ROOT / "mission_files" / "pitch_hover_30.yaml"
    port = free_udp_port()
    sitl_dir = tmp_path / "sitl"
    sitl_dir.mkdir()
    sim = subprocess.Popen([sys.executable, "-m", "sitl", "--mission", str(mission),
                            "--companion", f"udpout:127.0.0.1:{port}", "--lockstep",
                            "--log", str(sitl_dir)], env=ENV, cwd=ROOT,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    run = tmp_path / "run"
    code = WITHOUT_SITL + f"""
from autopilot.cli import main
raise SystemExit(main(["fly", {str(mission)!r}, "--connect", "udpin:127.0.0.1:{port}",
                       "--log", {str(run)!r}, "--json", "--no-report"]))
"""
    try:
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env=ENV, cwd=ROOT, timeout=180)
    finally:
        stop(sim)
    assert r.returncode == 0, r.stderr[-3000:]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["passed"] and summary["completed"]
    assert summary["metrics"]["rms_position_m"] < 0.02


@pytest.mark.unit
def test_the_architecture_page_lists_every_module():
    page = (ROOT / "docs" / "architecture.md").read_text()
    table = page[page.index("## Modules"):]
    listed = set(re.findall(r"`([\w/]+\.py)`", table))
    wanted = {str(p.relative_to(ROOT)) for p in MODULES.values()
              if p.name not in ("__init__.py", "__main__.py")}
    assert len(wanted) > 60
    assert sorted(wanted - listed) == []
