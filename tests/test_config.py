"""The data folder: where it is looked for, and what a missing one says."""

from __future__ import annotations

import pytest

from skeegvid import config
from skeegvid.config import DATA_ENV, data_dir


@pytest.fixture
def no_env(monkeypatch):
    monkeypatch.delenv(DATA_ENV, raising=False)


def test_path_argument_wins(tmp_path, monkeypatch):
    (tmp_path / "mine" / "bciciv2b").mkdir(parents=True)
    (tmp_path / "env" / "bciciv2b").mkdir(parents=True)
    monkeypatch.setenv(DATA_ENV, str(tmp_path / "env"))
    assert data_dir(tmp_path / "mine", subfolder="bciciv2b") == tmp_path / "mine" / "bciciv2b"
    assert data_dir(subfolder="bciciv2b") == tmp_path / "env" / "bciciv2b"
    assert data_dir(str(tmp_path / "mine")) == tmp_path / "mine"


def test_default_candidates_used_without_env(tmp_path, monkeypatch, no_env):
    (tmp_path / "data" / "bciciv2b").mkdir(parents=True)
    monkeypatch.setattr(config, "_default_candidates", lambda: [tmp_path / "data"])
    assert data_dir(subfolder="bciciv2b") == tmp_path / "data" / "bciciv2b"


def test_missing_folder_names_each_place_once(tmp_path, monkeypatch, no_env):
    same = tmp_path / "shared" / "data"
    # The checkout-relative and the cwd-relative default are often one place.
    monkeypatch.setattr(
        config, "_default_candidates", lambda: [same, tmp_path / "x" / ".." / "shared" / "data"]
    )
    with pytest.raises(FileNotFoundError) as info:
        data_dir(subfolder="bciciv2b")
    message = str(info.value)
    assert message.count(str(same / "bciciv2b")) == 1
    assert f"{DATA_ENV} is not set" in message


def test_missing_folder_says_what_and_how(tmp_path, monkeypatch):
    monkeypatch.setenv(DATA_ENV, str(tmp_path / "unset"))
    with pytest.raises(FileNotFoundError) as info:
        data_dir(subfolder="bciciv2b")
    message = str(info.value)
    first = message.splitlines()[0]
    assert first.startswith("No data folder found; looked at: ")
    assert str(tmp_path / "unset" / "bciciv2b") in first
    assert f"from {DATA_ENV}" in first
    # what was expected, where it comes from, how to point at it, no download
    assert "BCI Competition IV 2b" in message
    assert "PROVENANCE.md" in message
    assert "path argument" in message
    assert f"export {DATA_ENV}=" in message
    assert "downloads nothing" in message


def test_missing_path_argument(tmp_path, no_env):
    with pytest.raises(FileNotFoundError, match="looked at: .*nowhere .*path argument"):
        data_dir(tmp_path / "nowhere")
    with pytest.raises(FileNotFoundError, match="a folder 'other' inside the data folder"):
        data_dir(tmp_path, subfolder="other")


def test_a_file_is_not_a_folder(tmp_path, no_env):
    (tmp_path / "bciciv2b").write_text("not a folder")
    with pytest.raises(FileNotFoundError, match="No data folder found"):
        data_dir(tmp_path, subfolder="bciciv2b")
