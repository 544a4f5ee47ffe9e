"""The results files survive kills and second writers; every row says what produced it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

import skeegvid
from skeegvid.cli import build_parser, main
from skeegvid.evaluation.results import (
    FolderLockedError,
    _append,
    _read_results,
    folder_lock,
    read_results,
)
from skeegvid.evaluation.runner import run_benchmark

from .test_runner import _tiny_dataset

ROOT = Path(skeegvid.__file__).resolve().parents[1]

#: Run in a child: append one new run to an older-layout file, stalling inside the rewrite
#: (old code: half the file written in place; new code: before os.replace) until killed.
_STALLED_REWRITE = textwrap.dedent(
    """
    import os, sys, time
    from pathlib import Path
    import pandas as pd
    from skeegvid.evaluation import results

    csv, marker = Path(sys.argv[1]), Path(sys.argv[2])
    to_csv, replace = pd.DataFrame.to_csv, os.replace

    def stall():
        marker.touch()
        time.sleep(120)

    def slow_to_csv(self, path_or_buf=None, *args, **kwargs):
        text = to_csv(self, None, *args, **kwargs)
        if path_or_buf is None or kwargs.get("mode") == "a":
            return text if path_or_buf is None else to_csv(self, path_or_buf, *args, **kwargs)
        with open(path_or_buf, "w") as fh:  # truncates, as to_csv does, then half the rows
            fh.write(text[: len(text) // 2])
        stall()

    def slow_replace(src, dst):
        stall()
        replace(src, dst)

    pd.DataFrame.to_csv = slow_to_csv
    os.replace = slow_replace
    row = results.read_results(csv).iloc[[0]].assign(seed=99)
    results._append(csv, row)
    """
)


def test_a_kill_during_the_schema_rewrite_keeps_the_old_rows(results_csv, tmp_path):
    before = read_results(results_csv)
    assert pd.read_csv(results_csv, nrows=0).columns.tolist() != list(before.columns)  # older
    marker = tmp_path / "in-rewrite"
    child = subprocess.Popen(
        [sys.executable, "-c", _STALLED_REWRITE, str(results_csv), str(marker)], cwd=ROOT
    )
    try:
        deadline = time.monotonic() + 120
        while not marker.exists():
            assert child.poll() is None, "the child ended before the rewrite"
            assert time.monotonic() < deadline
            time.sleep(0.1)
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.wait()
    after = read_results(results_csv)
    pd.testing.assert_frame_equal(after, before)


def test_a_repeated_header_is_skipped_with_a_warning(results_csv):
    text = results_csv.read_text()
    header, body = text.split("\n", 1)
    results_csv.write_text(f"{header}\n{header}\n{body}{header}\n")
    with pytest.warns(UserWarning, match="repeats its header 2 time"):
        frame = read_results(results_csv)
    results_csv.write_text(text)
    pd.testing.assert_frame_equal(frame, read_results(results_csv))
    assert _read_results is read_results  # the old private name still imports


def test_a_second_invocation_on_a_locked_folder_stops_with_a_message(tmp_path, capsys):
    with folder_lock(tmp_path):
        with pytest.raises(FolderLockedError, match="in use by another skeegvid benchmark"):
            run_benchmark(_tiny_dataset(), "pooled", models="tsrl", seeds="0", out=tmp_path)
        code = main(["benchmark", "--dataset", "sim", "--models", "tsrl", "--out", str(tmp_path)])
        assert code == 2
    err = capsys.readouterr().err
    assert "in use by another skeegvid benchmark (pid" in err and "Traceback" not in err
    assert not (tmp_path / "results.csv").exists()
    # released at the end of the block: the folder is free again
    frame = run_benchmark(_tiny_dataset(), "pooled", models="tsrl", seeds="0", out=tmp_path)
    assert len(frame) == 3


def test_appends_are_single_writes_of_whole_rows(results_csv, monkeypatch):
    frame = read_results(results_csv)
    _append(results_csv, frame.iloc[[0]].assign(seed=98))  # rewrites the older layout
    writes = []
    real = os.write
    monkeypatch.setattr(os, "write", lambda fd, data: writes.append(data) or real(fd, data))
    assert _append(results_csv, frame.iloc[[0, 1]].assign(seed=99)) == 2
    assert len(writes) == 1 and writes[0].count(b"\n") == 2  # both rows, no header, at once
    assert len(read_results(results_csv)) == len(frame) + 3


def test_rows_and_invocations_record_versions_and_threads(tmp_path):
    frame = run_benchmark(
        _tiny_dataset(), "pooled", models="tsrl", seeds="0", out=tmp_path, threads=1
    )
    assert (frame["threads"] == 1).all()
    assert frame["versions"].str.contains("skeegvid=").all()
    assert frame["versions"].str.contains("scikit-learn=").all() and frame["host"].ne("").all()
    record = json.loads((tmp_path / "invocations.jsonl").read_text().splitlines()[-1])
    assert record["versions"]["torch"] and record["threads"] >= 1 and record["fit_threads"] == 1


def test_benchmark_without_data_prints_its_message_alone(tmp_path, capsys):
    argv = ["benchmark", "--data", str(tmp_path / "nowhere"), "--models", "tsrl"]
    argv += ["--out", str(tmp_path / "out")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "No data folder found" in err and "Traceback" not in err
    with pytest.raises(FileNotFoundError):
        main([*argv, "--raise-errors"])


def test_benchmark_threads_default_to_one():
    args = build_parser().parse_args(["benchmark"])
    assert (args.threads, args.n_jobs, args.scheduler) == (1, 1, None)
