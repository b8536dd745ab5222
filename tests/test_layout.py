"""The layout's rules, read off the source: the import graph (what the simulator, the autopilot
and the harness may reach, no circles), what the math may import, class sizes, and the
autopilot running without the simulator and the harness installed."""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from processes import ENV, ROOT, stop

PACKAGES = ("autopilot", "sitl", "harness")
# What the simulator may use of the autopilot: the vocabulary both sides share (plain types and
# frames, config loading, geodesy, the airframe and actuator model, the MAVLink wire, the
# child-process contract of dualduct sim, the files a real flight controller runs for us, the
# mission's initial: block).
SHARED = ("autopilot.types", "autopilot.frames", "autopilot.config", "autopilot.geodesy",
          "autopilot.vehicle", "autopilot.wire", "autopilot.processes", "autopilot.fc_files",
          "autopilot.mission.initial")
# The one edge from the autopilot into the harness: dualduct commands that need the simulator
# import the harness inside the command function (never at module level).
LAZY_CLI_EDGE = ("autopilot.cli", "harness")
# The thesis math: pure functions and small stateful laws, no I/O of any kind.
MATH = ("autopilot.control", "autopilot.mission.references", "autopilot.frames",
        "autopilot.types", "autopilot.geodesy")
IO = ("autopilot.link", "autopilot.wire", "autopilot.flight", "autopilot.logs", "autopilot.tools",
      "autopilot.cli", "autopilot.analysis", "sitl", "harness", "pymavlink", "socket", "select",
      "subprocess", "threading")
MAX_CLASS_LINES = 250

# Python with the simulator and the harness made unimportable, as on a companion computer.
WITHOUT_SIMULATOR = """
import sys
class _NoSimulator:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("sitl", "harness"):
            raise ModuleNotFoundError(f"No module named {name!r} (hidden by the test)")
        return None
sys.meta_path.insert(0, _NoSimulator())
"""


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(module: str, module_level: bool, type_checking: bool = False) -> set[str]:
    """Modules ``module`` imports: at module level only (what runs on import), or anywhere.

    ``from a.b import c`` counts as ``a.b.c`` when that is a module of ours, else ``a.b``.
    Imports under ``if TYPE_CHECKING:`` never run and count only with ``type_checking``.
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
                if type_checking or not _is_type_checking(node):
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


def _within(name: str, prefixes: tuple[str, ...] | str) -> bool:
    prefixes = (prefixes,) if isinstance(prefixes, str) else prefixes
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def _packages_of(module: str) -> list[str]:
    """The packages whose ``__init__`` runs before ``module``: ``a`` and ``a.b`` of ``a.b.c``."""
    parts = module.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


# Every import that runs, at module level or inside a function, TYPE_CHECKING aside; an import
# of a.b.c also runs the packages a and a.b.
RUNS = {m: {d for i in _imports(m, module_level=False) if i in MODULES
            for d in (i, *_packages_of(i)) if d in MODULES and d != m} for m in MODULES}


def _reached(start: set[str], graph: dict[str, set[str]]) -> dict[str, str]:
    """Every module reachable from ``start``, each with a module that imports it."""
    via: dict[str, str] = {}
    todo = [(s, s) for s in sorted(start)]
    while todo:
        module, parent = todo.pop()
        if module in via:
            continue
        via[module] = parent
        todo += [(i, module) for i in sorted(graph[module])]
    return via


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import circles of ``graph``: its strongly connected components of more than one
    module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def strongconnect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strongconnect(v)
    return sorted(cycles)


@pytest.mark.unit
def test_the_import_graph_is_what_the_layout_says():
    graph = {m: _imports(m, module_level=True) for m in MODULES}
    assert len(MODULES) > 40 and sum(len(v) for v in graph.values()) > 100  # really parsed
    assert "autopilot.control.model" in graph["autopilot.control.allocation"]
    assert "harness.sitl_command" in RUNS["autopilot.cli.flights"]  # function-level, counted
    assert "autopilot.wire" in RUNS["autopilot.wire.endpoint"]  # a package's door runs first


@pytest.mark.unit
def test_the_checks_see_a_circle_and_a_path():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _cycles(graph) == [["a", "b", "c"]]
    assert set(_reached({"d"}, graph)) == {"a", "b", "c", "d"}


@pytest.mark.unit
def test_the_simulator_reaches_only_the_shared_vocabulary():
    """Nothing of the autopilot's control, flight, link or analysis code runs in the simulator,
    not even through a function's import or a shared module's: sitl reaches of the autopilot
    only the shared vocabulary (and the packages that hold it), and never the harness."""
    via = _reached({m for m in MODULES if _within(m, "sitl")}, RUNS)
    allowed = {p for m in MODULES if _within(m, SHARED) for p in (m, *_packages_of(m))}
    offenders = {m: via[m] for m in via if not _within(m, "sitl") and m not in allowed}
    assert any(_within(m, "autopilot.vehicle") for m in via)  # the walk really left sitl
    assert offenders == {}


@pytest.mark.unit
def test_autopilot_reaches_neither_the_simulator_nor_the_harness():
    """Only one edge leaves the autopilot for the harness, the dualduct commands that need the
    simulator, and only inside their functions; none leaves it for sitl."""
    def leaves(m: str, i: str) -> bool:
        return _within(i, ("sitl", "harness")) and not _within(m, ("sitl", "harness"))

    lazy = {(m, i) for m in MODULES for i in RUNS[m]
            if _within(m, LAZY_CLI_EDGE[0]) and _within(i, LAZY_CLI_EDGE[1])}
    assert lazy  # the stated edge exists: the check below really removes something
    module_level = {(m, i) for m, i in lazy if i in _imports(m, module_level=True)}
    assert module_level == set()
    without_lazy = {m: {i for i in RUNS[m] if (m, i) not in lazy} for m in MODULES}
    via = _reached({m for m in MODULES if _within(m, "autopilot")}, without_lazy)
    offenders = {m: via[m] for m in via if _within(m, ("sitl", "harness"))}
    assert offenders == {}
    assert {(m, i) for m in MODULES for i in RUNS[m] if leaves(m, i)} == lazy


@pytest.mark.unit
def test_no_import_circles():
    """No circle among the modules of the three packages: imports at module level, inside
    functions and under TYPE_CHECKING alike (a circle of types is a circle of the design)."""
    graph = {m: {i for i in _imports(m, module_level=False, type_checking=True)
                 if i in MODULES and i != m} for m in MODULES}
    assert _cycles(graph) == []


@pytest.mark.unit
def test_the_math_does_no_io():
    """The model, laws, allocation, trim, references and frames import no MAVLink, sockets,
    processes, logs or simulator, not even lazily inside a function."""
    offenders = {m: sorted(i for i in _imports(m, module_level=False) if _within(i, IO))
                 for m in MODULES if _within(m, MATH)}
    assert any(_within(m, ("autopilot.control",)) for m in offenders)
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
def test_every_autopilot_module_imports_with_the_simulator_absent():
    names = sorted(m for m in MODULES if m.startswith("autopilot") and m != "autopilot.__main__")
    code = WITHOUT_SIMULATOR + f"""
import importlib
for name in {names!r}:
    importlib.import_module(name)
for hidden in ("sitl", "harness"):
    try:
        importlib.import_module(hidden)
    except ModuleNotFoundError:
        pass
    else:
        raise SystemExit(hidden + " still importable")
from autopilot.cli import build_parser, main
build_parser().parse_args(["fly", "x.yaml"])
try:
    build_parser().parse_args(["sitl"])
except SystemExit:
    pass
else:
    raise SystemExit("dualduct sitl offered without the simulator")
assert main(["sim", "mission_files/pitch_hover_30.yaml"]) == 2
assert main(["campaign", "campaigns/pitch_hover_30.yaml"]) == 2
assert main(["tune", "mission_files/pitch_hover_30.yaml", "--law", "pid"]) == 2
print("imported", len({names!r}))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV,
                       cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.split() == ["imported", str(len(names))]
    assert "sim needs the simulator" in r.stderr
    assert "campaign needs the simulator" in r.stderr and "tune needs the simulator" in r.stderr


@pytest.mark.process
def test_dualduct_fly_flies_with_the_simulator_absent(tmp_path):
    """The companion side without the simulator: a SITL started as its own program, and
    ``dualduct fly`` in a Python where ``import sitl`` and ``import harness`` fail."""
    from autopilot.wire.addresses import free_udp_port

    mission = ROOT / "mission_files" / "pitch_hover_30.yaml"
    port = free_udp_port()
    sitl_dir = tmp_path / "sitl"
    sitl_dir.mkdir()
    sim = subprocess.Popen([sys.executable, "-m", "sitl", "--mission", str(mission),
                            "--companion", f"udpout:127.0.0.1:{port}", "--lockstep",
                            "--log", str(sitl_dir)], env=ENV, cwd=ROOT,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    run = tmp_path / "run"
    code = WITHOUT_SIMULATOR + f"""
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

