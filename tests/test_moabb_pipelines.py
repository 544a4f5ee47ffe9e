"""The shipped moabb.benchmark pipelines: every one runs, offline, at a tiny epoch budget."""

from __future__ import annotations

import pytest

from skeegvid.moabb_benchmark import (
    DEFAULT_MAX_EPOCHS,
    MAX_EPOCHS_ENV,
    contexts_file,
    max_epochs,
    pipelines_folder,
)


def _shipped():
    from moabb.pipelines.utils import parse_pipelines_from_directory

    return parse_pipelines_from_directory(str(pipelines_folder()))


def test_the_folder_holds_the_promised_pipelines():
    configs = {c["name"]: c for c in _shipped()}
    assert {"TLP-EEGNet", "EEGNet", "EEG-VID", "TS+LR", "TLP-EEGNet-grid"} <= set(configs)
    for config in configs.values():
        assert {"LeftRightImagery", "MotorImagery"} <= set(config["paradigms"])
    grid = configs["TLP-EEGNet-grid"]["param_grid"]
    assert list(grid) == ["classifier__pretrain__lambda_cls"]
    from sklearn.base import clone

    clone(configs["TLP-EEGNet-grid"]["pipeline"]).set_params(**{k: v[0] for k, v in grid.items()})
    assert contexts_file().is_file()
    # MOABB files results by the pipeline's repr: equal reprs would share one result.
    from moabb.analysis.results import get_digest

    digests = {get_digest(c["pipeline"]) for c in configs.values()}
    assert len(digests) == len(configs)


def test_the_epoch_budget_is_read_from_one_variable(monkeypatch):
    monkeypatch.delenv(MAX_EPOCHS_ENV, raising=False)
    assert max_epochs() == DEFAULT_MAX_EPOCHS
    configs = {c["name"]: c["pipeline"] for c in _shipped()}
    assert configs["EEGNet"].get_params()["classifier__max_epochs"] == DEFAULT_MAX_EPOCHS
    monkeypatch.setenv(MAX_EPOCHS_ENV, "3")
    configs = {c["name"]: c["pipeline"] for c in _shipped()}
    for name in ("TLP-EEGNet", "EEGNet", "EEG-VID", "TLP-EEGNet-grid"):
        params = configs[name].get_params()
        assert params["classifier__max_epochs"] == 3
        if name != "EEGNet":
            assert params["classifier__pretrain__max_epochs"] == 3
    monkeypatch.setenv(MAX_EPOCHS_ENV, "zero")
    with pytest.raises(ValueError, match="positive integer"):
        max_epochs()


def test_moabb_benchmark_runs_every_shipped_pipeline(tmp_path, monkeypatch):
    import moabb
    from moabb.datasets.fake import FakeDataset

    monkeypatch.setenv(MAX_EPOCHS_ENV, "1")
    monkeypatch.setenv("MOABB_RESULTS", str(tmp_path / "moabb_results"))
    fake = FakeDataset(
        event_list=("left_hand", "right_hand"),
        n_sessions=2,
        n_runs=1,
        n_subjects=1,
        n_events=16,
        duration=56,
        channels=("C3", "Cz", "C4"),
        sfreq=250,
        seed=0,
    )
    results = moabb.benchmark(
        pipelines=str(pipelines_folder()),
        evaluations=["CrossSession"],
        paradigms=["LeftRightImagery", "MotorImagery"],
        include_datasets=[fake],
        results=str(tmp_path / "results"),
        output=str(tmp_path / "output"),
        overwrite=True,
        n_jobs=1,
        plot=False,
    )
    names = {c["name"] for c in _shipped()}
    assert set(results["pipeline"]) == names
    # MOABB locks .yml files with a file beside them: none may land in the package.
    assert not list(pipelines_folder().glob("*.lock"))
    rows = results.groupby(["paradigm", "pipeline"]).size()
    expected = {(p, n): 2 for p in ("LeftRightImagery", "MotorImagery") for n in names}
    assert rows.to_dict() == expected  # two held-out sessions each
    assert results["score"].between(0, 1).all()


def test_cli_prints_and_copies_the_folder(tmp_path, capsys):
    from skeegvid.cli import main

    assert main(["moabb-pipelines"]) == 0
    assert capsys.readouterr().out.strip() == str(pipelines_folder())
    target = tmp_path / "mine"
    assert main(["moabb-pipelines", "--copy", str(target)]) == 0
    shipped = [p for p in pipelines_folder().iterdir() if p.suffix in (".py", ".yml", ".yaml")]
    assert sorted(p.name for p in target.iterdir()) == sorted(p.name for p in shipped)
    capsys.readouterr()
    assert main(["moabb-pipelines", "--copy", str(target)]) == 1  # no silent overwrite
    assert "--force" in capsys.readouterr().out
    assert main(["moabb-pipelines", "--copy", str(target), "--force"]) == 0
