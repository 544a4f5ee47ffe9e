"""Pipelines whose window-level methods pass through the transformers.

scikit-learn's :class:`~sklearn.pipeline.Pipeline` routes ``predict``,
``predict_proba`` and ``score`` through its transformers, but not the
per-window methods of skeegvid's decoders, so users had to write
``pipe[-1].score_windows(pipe[:-1].transform(X), y)``. :class:`WindowPipeline`
routes them too::

    pipe = skeegvid.make_pipeline(make_preprocessing(250), EEGVIDClassifier(sfreq=250))
    pipe.fit(X_train, y_train)
    pipe.score(X_test, y_test)          # trial accuracy
    pipe.score_windows(X_test, y_test)  # 1-s window accuracy
"""

from __future__ import annotations

from sklearn.pipeline import Pipeline
from sklearn.pipeline import make_pipeline as _sklearn_make_pipeline
from sklearn.utils.metaestimators import available_if

__all__ = ["WindowPipeline", "as_window_pipeline", "make_pipeline"]

#: Methods of the final step routed through the transformers.
WINDOW_METHODS = (
    "decision_function_windows",
    "predict_proba_windows",
    "predict_windows",
    "predict_with_windows",
    "score_windows",
    "top_k_score",
    "transform_windows",
    "window_trial_index",
)


def _final_has(name: str):
    def check(pipe) -> bool:
        return hasattr(pipe._final_estimator, name)

    return check


def _routed(name: str):
    def method(self, X, *args, **kwargs):
        Xt = X
        for _, transformer in self.steps[:-1]:
            if transformer is not None and transformer != "passthrough":
                Xt = transformer.transform(Xt)
        return getattr(self._final_estimator, name)(Xt, *args, **kwargs)

    method.__name__ = name
    method.__doc__ = (
        f"Apply the transformers to ``X``, then the final step's ``{name}``.\n\n"
        "Only available when the final step has it."
    )
    return available_if(_final_has(name))(method)


class WindowPipeline(Pipeline):
    """A :class:`~sklearn.pipeline.Pipeline` that also routes the per-window methods.

    ``decision_function_windows``, ``predict_proba_windows``, ``predict_windows``,
    ``predict_with_windows``, ``score_windows``, ``top_k_score``,
    ``transform_windows`` and ``window_trial_index`` apply every transformer,
    then the final step's method of the same name; each exists only when the
    final step has it. Everything else is scikit-learn's Pipeline.

    Parameters
    ----------
    steps : list of (str, estimator) tuples
        As in :class:`~sklearn.pipeline.Pipeline`; :func:`skeegvid.make_pipeline`
        names them for you.
    transform_input : list of str, optional
        As in :class:`~sklearn.pipeline.Pipeline`.
    memory : str or object with the joblib.Memory interface, optional
        As in :class:`~sklearn.pipeline.Pipeline`.
    verbose : bool, default=False
        As in :class:`~sklearn.pipeline.Pipeline`.
    """


for _name in WINDOW_METHODS:
    setattr(WindowPipeline, _name, _routed(_name))
del _name


def make_pipeline(*steps, memory=None, transform_input=None, verbose: bool = False):
    """Build a :class:`WindowPipeline` from estimators, naming them automatically.

    The same call as :func:`sklearn.pipeline.make_pipeline`.

    Parameters
    ----------
    *steps : estimators
        Transformers, then the final estimator.
    memory, transform_input, verbose
        As in :func:`sklearn.pipeline.make_pipeline`.

    Returns
    -------
    WindowPipeline
    """
    named = _sklearn_make_pipeline(*steps).steps  # scikit-learn's automatic names
    return WindowPipeline(named, memory=memory, transform_input=transform_input, verbose=verbose)


def as_window_pipeline(estimator):
    """``estimator`` with its per-window methods routed: a plain Pipeline becomes a WindowPipeline.

    The new pipeline holds the same step objects (nothing is copied or
    refitted); a final step that is itself a plain Pipeline is converted too.
    Any other estimator, a :class:`WindowPipeline` included, is returned as is.

    Parameters
    ----------
    estimator : estimator
        Fitted or not.

    Returns
    -------
    estimator
    """
    if type(estimator) is not Pipeline:
        return estimator
    *head, (name, last) = estimator.steps
    return WindowPipeline(
        [*head, (name, as_window_pipeline(last))],
        memory=estimator.memory,
        transform_input=getattr(estimator, "transform_input", None),
        verbose=estimator.verbose,
    )
