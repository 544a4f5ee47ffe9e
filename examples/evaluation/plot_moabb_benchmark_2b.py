"""
moabb.benchmark with skeegvid's shipped pipelines on BCI IV-2b
==============================================================

MOABB users compare pipelines with :func:`moabb.benchmark`: it reads a folder
of pipeline files, runs every one through MOABB's evaluations and writes a
results table. skeegvid ships such a folder
(:func:`skeegvid.moabb_benchmark.pipelines_folder`, or ``skeegvid
moabb-pipelines`` on the command line): TLP-EEGNet, plain EEGNet (its matched
baseline), EEG-VID, TS+LR (the classical anchor) and TLP-EEGNet with a grid
search over Stage 1's ``lambda_cls``. Each holds its preprocessing; the
networks read their epoch budget from ``$SKEEGVID_MOABB_MAX_EPOCHS``.

**Data.** The local BCI IV-2b export (left vs right hand, C3/Cz/C4 at 250 Hz,
4-s trials), served to MOABB by :class:`skeegvid.datasets.BCIIV2bLocal` from
``$SKEEGVID_DATA/bciciv2b`` (default ``../shared/data/bciciv2b``). MOABB's
``benchmark`` only runs datasets from its registry, so the example registers
a small subclass (:func:`skeegvid.moabb_benchmark.register_dataset`).
Without the files it says where it looked and stops.

**Protocol.** MOABB's ``LeftRightImagery`` paradigm (8-32 Hz, ROC-AUC) and
``CrossSessionEvaluation``. At the default size: subject 1, sessions 01T and
02T (train on one, test on the other), 5 epochs per stage. A few minutes of
CPU: a smoke-size run of the protocol, not a result; the published MOABB
numbers (within-session, all nine subjects: TS+LR 80.1, EEGNet 69.5 ROC-AUC)
come from far larger runs.

Measured at the default size (104 s of CPU, 13 min wall on 2 busy cores),
ROC-AUC over the two folds: TS+LR 0.811, EEG-VID 0.798, TLP-EEGNet 0.533,
TLP-EEGNet-grid 0.513, EEGNet 0.504 (chance 0.5): at 5 epochs the EEGNet
pipelines are under-trained. The table is in
``benchmarks/results/moabb_benchmark_2b.md``.
"""

# %%
# Settings, and MOABB's folders
# -----------------------------
# ``SKEEGVID_EXAMPLE_SIZE``: ``tiny`` (1 epoch), ``default`` or ``full`` (all
# nine subjects and five sessions, 150 epochs with early stopping; meant for a
# GPU, ``SKEEGVID_DEVICE`` is not read by the shipped files: copy and edit them
# for that). ``SKEEGVID_EXAMPLE_OUT``: a folder to save the table in
# (``moabb_benchmark_2b.csv`` / ``.md``).
import os
import shutil
import sys
import tempfile
import time

import torch

SIZE = os.environ.get("SKEEGVID_EXAMPLE_SIZE", "default")
SIZES = {
    "tiny": dict(subjects=[1], sessions=["01T", "02T"], epochs=1),
    "default": dict(subjects=[1], sessions=["01T", "02T"], epochs=5),
    "full": dict(
        subjects=list(range(1, 10)), sessions=["01T", "02T", "03T", "04E", "05E"], epochs=150
    ),
}
size = SIZES[SIZE]
torch.set_num_threads(1)
print(f"size {SIZE!r}: {size}")
start = time.perf_counter()

# %%
# The data, if they are there
# ---------------------------
from skeegvid.config import data_dir

try:
    data = data_dir(subfolder="bciciv2b")
except FileNotFoundError as err:
    print(err)
    print("BCI IV-2b is not on this machine: nothing to run, stopping.")
    sys.exit(0)

folder = tempfile.mkdtemp(prefix="skeegvid-moabb-")
for var in ("MNE_DATA", "MOABB_RESULTS"):
    os.environ.setdefault(var, os.path.join(folder, var.lower()))
    os.makedirs(os.environ[var], exist_ok=True)
# The ONE setting that separates this run from a real one: read when MOABB
# parses the pipeline files.
os.environ["SKEEGVID_MOABB_MAX_EPOCHS"] = str(size["epochs"])

# %%
# The dataset, registered for moabb.benchmark
# -------------------------------------------
# ``benchmark`` builds each paradigm's datasets from MOABB's registry,
# calling each class without arguments; the subclass fixes the subjects and
# sessions of this run. (MOABB wants a class name that abbreviates the
# dataset's code, ``BCIIV2b-Local``: hence the subclass's name.)
from skeegvid import datasets
from skeegvid.moabb_benchmark import pipelines_folder, register_dataset


class BCIIV2bLocal(datasets.BCIIV2bLocal):
    """BCI IV-2b restricted to this run's subjects and sessions."""

    def __init__(self):
        super().__init__()
        self.subject_list = size["subjects"]
        self.n_sessions = len(size["sessions"])

    def _get_single_subject_data(self, subject):
        sessions = super()._get_single_subject_data(subject)
        return {k: v for k, v in sessions.items() if k in size["sessions"]}


register_dataset(BCIIV2bLocal)
print(f"BCI IV-2b from {data}: subjects {size['subjects']}, sessions {size['sessions']}")
print(f"pipelines: {pipelines_folder()}")

# %%
# The benchmark
# -------------
# One call: every pipeline file in the folder, the paradigms they name
# (restricted here to ``LeftRightImagery``), the datasets included.
import moabb

results = moabb.benchmark(
    pipelines=str(pipelines_folder()),
    evaluations=["CrossSession"],
    paradigms=["LeftRightImagery"],
    include_datasets=[BCIIV2bLocal().code],
    results=os.path.join(folder, "results"),
    output=os.path.join(folder, "benchmark"),
    overwrite=True,
    n_jobs=1,
    plot=False,
)

# %%
# The table
# ---------
# MOABB returns one row per subject, held-out session and pipeline; the score
# is ROC-AUC (two classes). Chance is 0.5.
table = (
    results.groupby("pipeline")
    .agg(
        score=("score", "mean"), sd=("score", "std"), folds=("score", "size"), fit_s=("time", "sum")
    )
    .sort_values("score", ascending=False)
)
lines = [
    "| pipeline | ROC-AUC (mean) | sd | folds | fit time (s) |",
    "|---|---|---|---|---|",
    *[
        f"| {name} | {row.score:.3f} | {row.sd:.3f} | {int(row.folds)} | {row.fit_s:.0f} |"
        for name, row in table.iterrows()
    ],
]
print(f"MOABB CrossSessionEvaluation, LeftRightImagery, size {SIZE!r}")
print("\n".join(lines))
out = os.environ.get("SKEEGVID_EXAMPLE_OUT")
if out:
    os.makedirs(out, exist_ok=True)
    results.drop(columns=["carbon_emission"], errors="ignore").to_csv(
        os.path.join(out, "moabb_benchmark_2b.csv"), index=False
    )
    with open(os.path.join(out, "moabb_benchmark_2b.md"), "w") as fh:
        fh.write(
            "# moabb.benchmark on BCI IV-2b with skeegvid's shipped pipelines\n\n"
            "Command: `SKEEGVID_EXAMPLE_OUT=benchmarks/results nice -n 10 python "
            "examples/evaluation/plot_moabb_benchmark_2b.py`  \n"
            f"Size {SIZE!r}: subjects {size['subjects']}, sessions {size['sessions']}, "
            f"{size['epochs']} epochs per stage (SKEEGVID_MOABB_MAX_EPOCHS); "
            "CrossSessionEvaluation, LeftRightImagery (8-32 Hz), ROC-AUC; 1 torch thread, "
            "2 shared CPU cores. A smoke-size run: one subject, two folds.\n\n"
            + "\n".join(lines)
            + "\n"
        )
    print(f"saved to {out}")
shutil.rmtree(folder, ignore_errors=True)
print(f"total time: {time.perf_counter() - start:.0f} s")
