"""The estimators inside scikit-learn's tools: Pipeline, GridSearchCV, cross_val_score
and clone, with 3D and ragged sequences and y=None (persistence: test_persistence.py)."""

import numpy as np
import pytest
from conftest import small_mocap_pipeline
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, KFold, cross_val_score

from skgru import GRUSequenceRegressor, TanhSequenceRegressor
from skgru.datasets import make_memory_task

pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


def test_pipeline_next_step_on_3d_and_ragged_mocap(walk_windows):
    windows, ragged = walk_windows
    for X in (windows, ragged):
        pipe = small_mocap_pipeline().fit(X)
        assert pipe["norm"].n_features_out_ == 49
        assert pipe["gru"].n_features_in_ == 49
        pred = pipe.predict(X)
        if isinstance(X, list):
            assert [p.shape for p in pred] == [(len(s), 49) for s in X]
        else:
            assert pred.shape == (12, 40, 49)
        score = pipe.score(X)
        assert isinstance(score, float) and np.isfinite(score)
        # Generation in feature space, mapped back to all 108 channels.
        frames = pipe["gru"].sample(pipe["norm"].transform(X), n_steps=5)
        channels = pipe["norm"].inverse_transform(frames)
        assert channels.shape == (len(X), 5, 108)
        np.testing.assert_allclose(
            channels[..., 9:12], np.broadcast_to(windows[0, 0, 9:12], (len(X), 5, 3))
        )  # L hip offset stays constant


@pytest.mark.slow
def test_grid_search_with_y_none_uses_next_step_r2(walk_windows):
    windows, _ = walk_windows
    search = GridSearchCV(
        small_mocap_pipeline(max_iter=4),
        {"gru__hidden_size": [4, 8], "gru__learning_rate_init": [0.001, 0.02]},
        cv=KFold(3),
    ).fit(windows)
    scores = search.cv_results_["mean_test_score"]
    assert np.all(np.isfinite(scores)) and len(np.unique(scores)) == 4
    assert search.best_params_ == search.cv_results_["params"][int(np.argmax(scores))]
    assert search.best_estimator_.predict(windows[:2]).shape == (2, 40, 49)


@pytest.mark.slow
def test_grid_search_with_3d_y():
    X, y = make_memory_task(n_sequences=30, n_timesteps=12, random_state=0)
    search = GridSearchCV(
        GRUSequenceRegressor(max_iter=10, random_state=0),
        {"hidden_size": [3, 6], "learning_rate_init": [0.003, 0.03]},
        cv=3,
    ).fit(X, y)
    assert np.all(np.isfinite(search.cv_results_["mean_test_score"]))
    assert search.best_estimator_.predict(X).shape == (30, 12, 1)
    # The best candidate is best by the same R^2 that score() reports.
    best = search.best_estimator_
    assert best.score(X, y) == pytest.approx(
        GRUSequenceRegressor(**{**best.get_params()}).fit(X, y).score(X, y)
    )


@pytest.mark.slow
def test_cross_val_score_on_sequences():
    X, y = make_memory_task(n_sequences=24, n_timesteps=10, random_state=0)
    for y_arg in (y, None):
        scores = cross_val_score(
            TanhSequenceRegressor(hidden_size=4, max_iter=5, random_state=0), X, y_arg, cv=3
        )
        assert scores.shape == (3,) and np.all(np.isfinite(scores))


def test_clone_gives_an_unfitted_copy_with_the_same_parameters(walk_windows):
    windows, _ = walk_windows
    pipe = small_mocap_pipeline(reset_after=False).fit(windows)
    copy = clone(pipe)
    assert copy.get_params()["gru__reset_after"] is False
    assert not hasattr(copy["gru"], "module_")
    np.testing.assert_array_equal(copy.fit(windows).predict(windows), pipe.predict(windows))
