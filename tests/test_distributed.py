"""Sweeps on a distributed engine through joblib give the same results as n_jobs=1."""

import warnings

import numpy as np
import pytest
from _data import planted_trials
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GridSearchCV, KFold
from sklearn.pipeline import Pipeline

from skeegvid import TLPPretrainer

distributed = pytest.importorskip("dask.distributed")

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0, max_epochs=1, random_state=0)


def _search(n_jobs):
    pipe = Pipeline(
        [
            ("tlppretrainer", TLPPretrainer("EEGNetv4", **FAST)),
            ("clf", LogisticRegression(max_iter=200)),
        ]
    )
    grid = {"tlppretrainer__lambda_cls": [0.0, 0.3]}
    return GridSearchCV(pipe, grid, cv=KFold(2), n_jobs=n_jobs)


def test_dask_local_cluster_grid_search_matches_n_jobs_1(tmp_path):
    import joblib

    X, y = planted_trials(n_trials=12, n_windows=2, seed=6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        local = _search(1).fit(X, y)
    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            local_directory=str(tmp_path),
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        with distributed.get_task_stream(client) as stream, joblib.parallel_backend("dask"):
            remote = _search(-1).fit(X, y)
        workers = {task["worker"] for task in stream.data}
    assert len(workers) == 2  # the fits really ran on both worker processes
    for key in ["mean_test_score", "split0_test_score", "split1_test_score"]:
        np.testing.assert_array_equal(remote.cv_results_[key], local.cv_results_[key])
    assert remote.best_params_ == local.best_params_
    np.testing.assert_array_equal(
        remote.best_estimator_.predict_proba(X), local.best_estimator_.predict_proba(X)
    )
