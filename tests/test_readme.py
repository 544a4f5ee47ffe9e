"""The README: its Python snippet runs, and its demo table is the committed demo run's.

The demo table is rendered from ``benchmarks/results/demo.json`` by
``benchmarks/demo_table.py``. The ``slow`` test reruns the demo at the same
settings (about 3 min of CPU) and compares; it runs only when asked for
(``python -m pytest tests/test_readme.py -m slow``), not in the default suite.
"""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DEMO_RESULTS = ROOT / "benchmarks" / "results" / "demo.json"
#: What the demo measures; timings and the machine may differ between runs.
METRICS = ("top1_window", "top5_window", "top1_trial", "top5_trial", "stage2_epochs")


def _demo_table_script():
    spec = importlib.util.spec_from_file_location("demo_table", ROOT / "benchmarks/demo_table.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_snippet_runs(capsys):
    text = README.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has no Python snippet"
    code = blocks[0]
    assert "max_epochs=20" in code and "torch.set_num_threads(1)" in code
    import torch

    threads = torch.get_num_threads()
    try:
        exec(compile(code.replace("max_epochs=20", "max_epochs=2"), "README.md", "exec"), {})
    finally:
        torch.set_num_threads(threads)
    printed = capsys.readouterr().out.splitlines()
    # each long step is announced, and each result line says what it is
    assert printed[0].startswith("Grid search: 7 Stage 1 fits"), printed
    assert re.fullmatch(r"probe: best lambda_cls [\d.]+, test trial accuracy \d\.\d{3}", printed[1])
    results = [line for line in printed if "per trial" in line]
    assert [line.split(":")[0] for line in results] == [
        "TLP-EEGNet (Stage 1 + 2)",
        "EEGNet (plain)",
    ]
    for line in results:
        assert re.search(r"test accuracy \d\.\d{3} per trial, \d\.\d{3} per 1-s window$", line)


def test_readme_demo_table_is_the_committed_run():
    script = _demo_table_script()
    assert script.readme_block() == script.rendered(), (
        "README's demo table differs from benchmarks/results/demo.json: "
        "run python benchmarks/demo_table.py --write"
    )
    assert script.main(["--check"]) == 0


def test_checking_another_run_compares_it_and_changes_no_file(tmp_path):
    script = _demo_table_script()
    other = json.loads(DEMO_RESULTS.read_text())
    other["models"][next(iter(other["models"]))]["top1_window"] = 0.5
    path = tmp_path / "results.json"
    path.write_text(json.dumps(other))
    before = DEMO_RESULTS.read_bytes()
    assert script.main(["--results", str(path), "--check"]) == 1  # not the README's run
    assert DEMO_RESULTS.read_bytes() == before
    assert script.main(["--results", str(DEMO_RESULTS), "--check"]) == 0


def test_committed_demo_run_is_the_default_demo():
    from dataclasses import asdict

    from skeegvid.demo import DemoConfig

    results = json.loads(DEMO_RESULTS.read_text())
    # where it wrote and how much it printed (-q) do not change a number
    shown = {"out", "verbose"}
    config = {k: v for k, v in results["config"].items() if k not in shown}
    default = {k: v for k, v in asdict(DemoConfig()).items() if k not in shown}
    assert config == default, "demo.json was not measured at the demo's defaults"
    assert results["provenance"]["threads"] == 1
    assert {"skeegvid", "torch", "braindecode", "skorch"} <= set(results["provenance"]["versions"])


def _asked_for_slow(config) -> bool:
    expr = config.getoption("markexpr") or ""
    return "slow" in expr and "not slow" not in expr


@pytest.mark.slow
def test_demo_reproduces_the_committed_numbers(tmp_path, request):
    if not _asked_for_slow(request.config):
        pytest.skip("reruns the whole demo (about 3 min of CPU): run with -m slow")
    from skeegvid._provenance import machine_info
    from skeegvid.demo import DemoConfig, run_demo

    committed = json.loads(DEMO_RESULTS.read_text())
    theirs, ours = committed["provenance"]["machine"], machine_info()
    cpu = [(m.get("cpu"), m.get("cpu_capability")) for m in (theirs, ours)]
    if cpu[0] != cpu[1]:
        # 1 thread repeats bit for bit on one kind of CPU only (the README says how far not)
        pytest.skip(f"demo.json was measured on {cpu[0]}, this machine is {cpu[1]}")
    config = {**committed["config"], "out": str(tmp_path), "verbose": 0}
    results = run_demo(DemoConfig(**config))
    for name, metrics in committed["models"].items():
        for key in METRICS:
            assert results["models"][name][key] == pytest.approx(metrics[key], abs=1e-12), (
                name,
                key,
            )
    for key in ("window_selection_accuracy", "trial_selection_accuracy", "chance"):
        assert results["selection"][key] == pytest.approx(committed["selection"][key], abs=1e-12)
