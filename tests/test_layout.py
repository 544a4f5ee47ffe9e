"""The package layout: no import cycle, small modules, old import paths kept."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "skeegvid"
MAX_LINES = 450


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Every skeegvid module that ``path`` imports, at module level or inside functions."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("skeegvid"):
                out.add(target)
                for alias in node.names:  # "from . import x" imports a submodule
                    candidate = f"{target}.{alias.name}"
                    if _exists(candidate):
                        out.add(candidate)
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("skeegvid")}
    return {m for m in out if _exists(m) and m != name}


def _exists(module: str) -> bool:
    rel = Path(*module.split("."))
    root = PACKAGE.parent
    return (root / rel).with_suffix(".py").is_file() or (root / rel / "__init__.py").is_file()


def _graph() -> dict[str, set[str]]:
    graph = {}
    for path in PACKAGE.rglob("*.py"):
        graph[_module_name(path)] = _imports(path)
    # A package's __init__ re-exporting its submodules is not a cycle with them:
    # importing a submodule runs the __init__ first anyway.
    for module, deps in graph.items():
        graph[module] = {d for d in deps if not module.startswith(d + ".")}
    return graph


def test_no_import_cycle():
    graph = _graph()
    state: dict[str, int] = {}
    cycles = []

    def visit(node, stack):
        state[node] = 1
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                cycles.append(stack[stack.index(dep) :] + [dep])
            elif dep not in state:
                visit(dep, stack + [dep])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_persistence_imports_no_estimator():
    deps = _graph()["skeegvid.persistence"]
    assert not deps & {"skeegvid.classifier", "skeegvid.pretrain", "skeegvid._base"}


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: p.name)
def test_modules_are_small(path):
    n_lines = len(path.read_text().splitlines())
    assert n_lines <= MAX_LINES, f"{path.relative_to(PACKAGE)} has {n_lines} lines"


@pytest.mark.parametrize(
    ("module", "names"),
    [
        ("skeegvid", ["CandidateSelector", "EEGVIDClassifier", "TLPPretrainer", "make_pipeline"]),
        ("skeegvid.selection", ["CandidateSelector", "masks_to_cells", "cell_index_map"]),
        ("skeegvid.segmenters", ["ClassicalSegmenter", "SAMSegmenter"]),
        ("skeegvid.protocols", ["pooled_cross_session", "within_subject", "load_dataset"]),
        ("skeegvid.baselines", ["WindowedClassifier", "make_ts_lr", "make_csp_lda"]),
        ("skeegvid.benchmark", ["run_benchmark", "make_report", "make_estimator"]),
        ("skeegvid.checkpoint", ["TrainingCheckpoint"]),
        ("skeegvid.callbacks", ["EMAUpdate", "TrainingCheckpoint"]),
        ("skeegvid.preprocessing", ["make_preprocessing", "BandPassFilter", "NonFiniteWarning"]),
        ("skeegvid.validation", ["check_trials", "to_windows"]),
        ("skeegvid.nn.backbone", ["build_backbone", "resolve_backbone_class"]),
        ("skeegvid.classifier", ["EEGVIDClassifier", "DECISIONS", "calibrate"]),
    ],
)
def test_public_names_of_today_still_import(module, names):
    mod = importlib.import_module(module)
    for name in names:
        assert hasattr(mod, name), f"{module}.{name}"


def test_python_dash_m_skeegvid():
    out = subprocess.run(
        [sys.executable, "-m", "skeegvid", "--help"], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert "benchmark" in out.stdout and "demo" in out.stdout


def test_no_module_switches_the_matplotlib_backend():
    offenders = [
        str(p.relative_to(PACKAGE))
        for p in PACKAGE.rglob("*.py")
        if "matplotlib.use(" in p.read_text() or "pyplot.switch_backend" in p.read_text()
    ]
    assert not offenders
