"""The package reads like the pipeline: each folder imports only the folders before it, no module imports
itself back through others, and the light commands load no torch."""
import ast
import subprocess
import sys
from pathlib import Path

import networkx as nx

from tests.conftest import LAYOUTS, SAMPLE

ROOT = Path(__file__).resolve().parents[1]
ORDER = ["alfred", "dataset", "sim", "env", "planners", "eval"]   # roblm/cli.py comes last


def _imports() -> dict[str, set[str]]:
    """roblm module -> the roblm modules it imports (at top level and inside functions)."""
    out = {}
    for f in (ROOT / "roblm").rglob("*.py"):
        mod = ".".join(f.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        deps = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("roblm"):
                deps.add(node.module)
                deps.update(f"{node.module}.{a.name}" for a in node.names)   # `from roblm.alfred import camera`
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name.startswith("roblm"))
        out[mod] = deps
    return {m: {d for d in ds if d in out and d != m} for m, ds in out.items()}


def test_folders_import_only_earlier_folders():
    wrong = []
    for mod, deps in _imports().items():
        parts = mod.split(".")
        if len(parts) < 3 or parts[1] not in ORDER:
            continue
        for d in deps:
            dp = d.split(".")
            if len(dp) >= 2 and dp[1] in ORDER and ORDER.index(dp[1]) > ORDER.index(parts[1]):
                wrong.append(f"{mod} imports {d}")
    assert not wrong, wrong


def test_no_import_circles():
    """No module reaches itself again through what it imports, at the top or inside a function (a module importing
    its own package's __init__ aside)."""
    g = nx.DiGraph()
    for mod, deps in _imports().items():
        g.add_edges_from((mod, d) for d in deps if not mod.startswith(d + "."))
    assert list(nx.simple_cycles(g)) == []


def test_one_digest_module_hashes_everything():
    """Content hashes (a run's, an actor's, a cached answer's, a URI's) come from roblm.digest alone."""
    users = set()
    for f in (ROOT / "roblm").rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) else []
            if "hashlib" in names:
                users.add(str(f.relative_to(ROOT)))
    assert users == {"roblm/digest.py"}


def test_benchmarks_use_roblm_not_the_tests():
    """A measurement stands on the package alone: nothing under benchmarks/ imports tests/."""
    users = set()
    for f in (ROOT / "benchmarks").rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            if any(n == "tests" or n.startswith("tests.") for n in names):
                users.add(str(f.relative_to(ROOT)))
    assert not users, sorted(users)


def test_help_simulate_and_report_load_no_torch(tmp_path):
    code = f"""
import sys
from roblm.cli import main
try:
    main(["--help"])
except SystemExit:
    pass
run = {str(tmp_path / 'sim')!r}
assert main(["simulate", "--alfred", {str(SAMPLE)!r}, "--layouts", {str(LAYOUTS)!r}, "--splits", "valid_seen",
             "--out", run, "--no-progress", "--workers", "1"]) == 0
assert main(["report", run]) == 0
print("TORCH", "torch" in sys.modules, "transformers" in sys.modules)
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "TORCH False False" in r.stdout


def test_one_run_configuration():
    """The run's configuration is one tree: EvalConfig is its option groups (ConfigOptions, LoopOptions,
    GenerationConfig) with the LLM's and THOR's nested, declaring no field of its own beside them, and no other
    dataclass copies ten or more of its options (a second config class, the bug of issue 43)."""
    classes = {}
    for f in (ROOT / "roblm").rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ClassDef) and any("dataclass" in ast.unparse(d) for d in node.decorator_list):
                classes[node.name] = ({s.target.id for s in node.body if isinstance(s, ast.AnnAssign)},
                                      [ast.unparse(b) for b in node.bases])
    assert classes["EvalConfig"] == ({"llm", "thor"}, ["ConfigOptions", "LoopOptions", "GenerationConfig"])
    groups, todo = set(), ["EvalConfig"]
    while todo:   # the groups EvalConfig is made of, and theirs
        todo += [b for b in classes[todo.pop()][1] if b in classes and b not in groups]
        groups |= set(todo)
    options = set().union(*(classes[g][0] for g in groups))
    assert len(options) > 45
    copies = {name: sorted(fs & options) for name, (fs, _) in classes.items()
              if name not in groups | {"EvalConfig"} and len(fs & options) >= 10}
    assert copies == {}, copies


def test_no_function_over_60_lines():
    long = []
    for f in (ROOT / "roblm").rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno >= 60:
                long.append(f"{f.relative_to(ROOT)}:{node.lineno} {node.name} ({node.end_lineno - node.lineno + 1})")
    assert long == []
