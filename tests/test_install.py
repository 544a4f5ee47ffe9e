"""What ``pip install -e .`` brings is what skeegvid imports.

A static check: every third-party module that skeegvid imports, at module
level or inside a function, is a core dependency in ``pyproject.toml``,
unless it is listed in ``OPTIONAL`` below, in which case the code imports it
lazily and a missing package raises an ImportError that says what to
install. An extra that a default path (demo, benchmark CLI, estimators,
save/load, protocols, plots) needs is not optional: make it core.

The pins are checked the same way: ``pyproject.toml`` states ranges, the
constraints file the exact tested set, and ``.ci/run`` runs the README's
commands.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "skeegvid"
CONSTRAINTS = ROOT / "requirements" / "constraints.txt"

#: Import name -> distribution name, where they differ beyond ``_`` / ``-``.
DISTRIBUTION = {
    "sklearn": "scikit-learn",
    "skimage": "scikit-image",
    "segment_anything": "segment-anything",
    "mne_lsl": "mne-lsl",
    "yaml": "pyyaml",
    "PIL": "pillow",
    "cv2": "opencv-python",
}

#: Modules of this checkout, not distributions: the package, and every helper
#: module beside the tests (``tests/_data.py``, ``tests/_recorders.py``, ...), found
#: on disk so that a new helper is not mistaken for a missing distribution.
_FIRST_PARTY = {"skeegvid", "__future__", "conftest"} | {
    helper.stem for helper in (ROOT / "tests").rglob("_*.py")
}
#: Imports of the tests that the README's test command need not install: each
#: test that uses one skips, or checks the error, when it is missing.
TESTS_OPTIONAL = {"segment_anything"}

#: Truly optional imports: import name -> (extra, text the ImportError must contain).
OPTIONAL = {
    "segment_anything": ("sam", "segment-anything"),
    "mne_lsl": ("online", "mne-lsl"),
    "distributed": ("dist", "skeegvid[dist]"),  # skeegvid benchmark --scheduler
}

pytestmark = pytest.mark.skipif(
    not (ROOT / "pyproject.toml").is_file(), reason="needs the source checkout"
)


def _toml():
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        tomllib = pytest.importorskip("tomli")
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def _name(requirement: str) -> str:
    """Normalised distribution name of a PEP 508 requirement string."""
    name = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", requirement).group(1)
    return re.sub(r"[-_.]+", "-", name).lower()


def _specifier(requirement: str) -> str:
    rest = requirement.split(";")[0]
    rest = re.sub(r"^\s*[A-Za-z0-9][A-Za-z0-9._-]*(\[[^\]]*\])?", "", rest)
    return rest.strip()


def _core() -> dict[str, str]:
    return {_name(r): _specifier(r) for r in _toml()["project"]["dependencies"]}


def _extras() -> dict[str, list[str]]:
    return _toml()["project"].get("optional-dependencies", {})


def _distribution(module: str) -> str:
    return re.sub(r"[-_.]+", "-", DISTRIBUTION.get(module, module)).lower()


def _imports(root: Path = PACKAGE) -> dict[str, list[str]]:
    """Top-level third-party module -> ``file:line`` of each import under ``root``."""
    found: dict[str, list[str]] = {}
    for file in sorted(root.rglob("*.py")):
        tree = ast.parse(file.read_text(encoding="utf-8"), filename=str(file))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            elif (
                isinstance(node, ast.Call)
                and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
                and node.args
                and isinstance(node.args[0], ast.Constant)
                and isinstance(node.args[0].value, str)
                and not node.args[0].value.startswith(".")
            ):
                names = [node.args[0].value]
            for name in names:
                top = name.split(".")[0]
                if top in sys.stdlib_module_names or top in _FIRST_PARTY:
                    continue
                where = f"{file.relative_to(ROOT)}:{node.lineno}"
                found.setdefault(top, []).append(where)
    return found


def _module_level(module: str) -> list[str]:
    """``file:line`` of imports of ``module`` at module level (not inside a function)."""
    out = []
    for file in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(file.read_text(encoding="utf-8"))
        stack = list(tree.body)
        while stack:
            node = stack.pop()
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                continue
            if isinstance(node, ast.Import) and any(
                a.name.split(".")[0] == module for a in node.names
            ):
                out.append(f"{file.relative_to(ROOT)}:{node.lineno}")
            elif (
                isinstance(node, ast.ImportFrom)
                and node.level == 0
                and (node.module or "").split(".")[0] == module
            ):
                out.append(f"{file.relative_to(ROOT)}:{node.lineno}")
            stack.extend(ast.iter_child_nodes(node))
    return out


# --------------------------------------------------------------------------- imports
def test_the_scan_sees_the_imports():
    found = _imports()
    for module in ("torch", "braindecode", "sklearn", "skimage", "matplotlib"):
        assert module in found, f"the AST scan missed {module}: {sorted(found)}"


def test_every_import_is_a_core_dependency_or_declared_optional():
    core = _core()
    missing = {
        module: where
        for module, where in _imports().items()
        if module not in OPTIONAL and _distribution(module) not in core
    }
    assert not missing, (
        "skeegvid imports these outside a declared optional path, but `pip install -e .` "
        "does not install them; add them to [project] dependencies in pyproject.toml "
        f"(or, if truly optional, to OPTIONAL in this test with a guarded import): {missing}"
    )


def test_every_import_of_the_tests_is_installed_by_the_readme_test_command():
    # The README's test command installs ".[dev]": what the tests import must be
    # core or dev, or a test passes on a machine that had it by hand and fails
    # on a fresh one (numpydoc did: only the docs extra had it).
    installed = set(_core()) | {_name(r) for r in _extras()["dev"]}
    missing = {
        module: where[:3]
        for module, where in _imports(ROOT / "tests").items()
        if module not in TESTS_OPTIONAL and _distribution(module) not in installed
    }
    assert not missing, f"add these to the [dev] extra in pyproject.toml: {missing}"


@pytest.mark.parametrize("module", sorted(OPTIONAL))
def test_optional_import_is_lazy_and_has_an_extra(module):
    extra, _ = OPTIONAL[module]
    assert not _module_level(module), f"{module} is imported at module level"
    assert module not in {m.replace("-", "_") for m in _core()}, f"{module} is core"
    requirements = [_name(r) for r in _extras().get(extra, [])]
    assert _distribution(module) in requirements, f"extra [{extra}] lacks {module}"


def test_scene_segmentation_is_core():
    # The demo's candidate selection uses scikit-image (issue 10 §1).
    assert "scikit-image" in _core()
    assert "scikit-image" in [_name(r) for r in _extras()["scene"]]


def test_missing_segment_anything_says_what_to_install(tmp_path, monkeypatch):
    from skeegvid.segmenters import SAMSegmenter

    checkpoint = tmp_path / "sam.pth"
    checkpoint.write_bytes(b"")
    monkeypatch.setitem(sys.modules, "segment_anything", None)  # import fails
    extra, hint = OPTIONAL["segment_anything"]
    with pytest.raises(ImportError) as info:
        SAMSegmenter(checkpoint=checkpoint)
    message = str(info.value)
    assert hint in message or f"skeegvid[{extra}]" in message, message


# --------------------------------------------------------------------------- pins
def test_dependencies_are_ranges_not_pins():
    pinned = {name: spec for name, spec in _core().items() if "==" in spec or "===" in spec}
    assert not pinned, f"pin exact versions in {CONSTRAINTS.name}, not in pyproject: {pinned}"
    unbounded = {name for name, spec in _core().items() if ">=" not in spec}
    assert not unbounded, f"state a lower bound for {unbounded}"


def test_torch_and_torchaudio_stay_on_2_9():
    packaging = pytest.importorskip("packaging.specifiers")
    core = _core()
    for name in ("torch", "torchaudio"):
        spec = packaging.SpecifierSet(core[name])
        assert "2.9.1" in spec and "2.9.0" in spec, (name, spec)
        assert "2.10.0" not in spec and "2.8.0" not in spec, (name, spec)


def _constraints() -> dict[str, str]:
    pins = {}
    for line in CONSTRAINTS.read_text(encoding="utf-8").splitlines():
        line = line.split("#")[0].strip()
        if line:
            assert "==" in line, f"constraints must pin exactly: {line!r}"
            name, version = line.split("==")
            pins[_name(name)] = version.split(";")[0].strip()
    return pins


def test_constraints_pin_every_dependency_inside_its_range():
    packaging = pytest.importorskip("packaging.specifiers")
    pins = _constraints()
    assert "skeegvid" not in pins, "the constraints must not pin skeegvid itself"
    wanted = dict(_core())
    for name in ("dev", "scene", "dist", "docs"):
        wanted.update({_name(r): _specifier(r) for r in _extras().get(name, [])})
    for name, spec in wanted.items():
        assert name in pins, f"{name} is not pinned in {CONSTRAINTS.name}"
        assert pins[name] in packaging.SpecifierSet(spec), (name, pins[name], spec)


def test_ci_runs_the_readme_commands():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    block = re.search(r"```bash\n(.*?)```", readme, re.S).group(1)
    commands = [line.strip() for line in block.splitlines() if line.strip().startswith("pip ")]
    assert commands[0] == "pip install -e . && skeegvid demo", commands
    test_command = commands[1]
    assert "-c requirements/constraints.txt" in test_command
    assert test_command in ci, f".ci/run must run the README's test command: {test_command}"
    assert "skeegvid demo --smoke" in ci
