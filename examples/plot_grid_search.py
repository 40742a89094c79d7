"""
==============================================
Tuning a next-step model with GridSearchCV
==============================================

:class:`~sklearn.model_selection.GridSearchCV` searches the hidden size and
the learning rate of a GRU trained to predict the next step of sequences: a
3D ``X`` and no ``y``. Cross-validation holds out whole sequences, and every
candidate is scored by the estimator's own ``score``, the next-step
:math:`R^2` on the held-out sequences.

At the end, the trap to avoid: a string scorer such as
``"neg_mean_squared_error"`` with ``y=None`` fails on every candidate without
stopping the search.
"""

# %%
import os

QUICK = os.environ.get("SKGRU_DOCS_QUICK") == "1"
MAX_ITER = 3 if QUICK else 40
HIDDEN_SIZES = [4, 16] if QUICK else [4, 16, 32]
LEARNING_RATES = [0.003, 0.03]

# %%
# Sequences to predict
# --------------------
# A pendulum-like oscillation whose frequency changes with its amplitude, seen
# through two noisy features. The sequences are independent; the first axis
# indexes them, the last the features.
import numpy as np

rng = np.random.RandomState(0)
n_sequences, n_steps = (24, 40) if QUICK else (60, 80)
amplitude = rng.uniform(0.3, 1.5, size=(n_sequences, 1))
phase = rng.uniform(0, 2 * np.pi, size=(n_sequences, 1))
angle = phase + np.arange(n_steps) * (0.45 - 0.15 * amplitude)
X = np.stack([amplitude * np.sin(angle), amplitude**2 * np.cos(angle)], axis=-1)
X += 0.03 * rng.normal(size=X.shape)
print(X.shape)

# %%
# The search
# ----------
# ``fit(X)`` without ``y``: each candidate trains next-step prediction on the
# training folds and is scored by ``GRUSequenceRegressor.score(X_test)``.
# ``error_score="raise"`` makes any failure stop the search instead of
# becoming a NaN score. Each fit uses one torch thread (the estimators'
# ``n_threads=1``), so ``n_jobs=2`` runs two candidates on two cores without
# them competing. Every candidate gets the same budget of ``max_iter`` epochs;
# the warnings that training stopped there are silenced.
import warnings

from sklearn.exceptions import ConvergenceWarning
from sklearn.model_selection import GridSearchCV, KFold

from skgru import GRUSequenceRegressor

search = GridSearchCV(
    GRUSequenceRegressor(max_iter=MAX_ITER, random_state=0),
    param_grid={"hidden_size": HIDDEN_SIZES, "learning_rate_init": LEARNING_RATES},
    cv=KFold(n_splits=3, shuffle=True, random_state=0),
    error_score="raise",
    n_jobs=1 if QUICK else 2,
)
with warnings.catch_warnings():
    warnings.simplefilter("ignore", ConvergenceWarning)
    search.fit(X)

print(f"best parameters: {search.best_params_}")
print(f"best cross-validated next-step R^2: {search.best_score_:.4f}")

# %%
# The scores of the grid
# ----------------------
# ``cv_results_`` holds the mean held-out score of every candidate, in the
# order of ``params``.
import matplotlib.pyplot as plt

scores = search.cv_results_["mean_test_score"].reshape(len(HIDDEN_SIZES), len(LEARNING_RATES))
fig, ax = plt.subplots(figsize=(5.5, 4))
image = ax.imshow(scores, cmap="viridis", origin="lower", aspect="auto")
ax.set_xticks(range(len(LEARNING_RATES)), [str(lr) for lr in LEARNING_RATES])
ax.set_yticks(range(len(HIDDEN_SIZES)), [str(h) for h in HIDDEN_SIZES])
ax.set_xlabel("learning_rate_init")
ax.set_ylabel("hidden_size")
for i in range(len(HIDDEN_SIZES)):
    for j in range(len(LEARNING_RATES)):
        ax.text(
            j, i, f"{scores[i, j]:.3f}", ha="center", va="center", color="white", fontsize="small"
        )
fig.colorbar(image, ax=ax, label="mean next-step R^2")
ax.set_title("GridSearchCV, 3 folds of sequences")
fig.tight_layout()

# %%
# The best model generates
# ------------------------
# ``best_estimator_`` is refitted on all sequences; it continues a seed.
best = search.best_estimator_
seed = X[:1, :20]
generated = best.sample(seed, n_steps=n_steps - 20)[0]
fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(X[0, :, 0], color="0.6", label="data")
ax.plot(np.arange(20, n_steps), generated[:, 0], "--", color="tab:red", label="generated")
ax.axvline(20, color="0.3", linestyle=":", linewidth=1)
ax.set_xlabel("time step")
ax.set_ylabel("feature 0")
ax.legend(loc="lower left", fontsize="small")
fig.tight_layout()

# %%
# The trap: a string scorer with ``y=None``
# -----------------------------------------
# scikit-learn's string scorers compare ``y`` with the predictions. Without
# ``y`` they fail, and with the default ``error_score=np.nan`` the search
# does not raise: every candidate scores NaN, only warnings are emitted, and
# ``best_params_`` is simply the first candidate of the grid.
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    trapped = GridSearchCV(
        GRUSequenceRegressor(max_iter=1, random_state=0),
        param_grid={"hidden_size": [4, 16]},
        scoring="neg_mean_squared_error",  # wrong with y=None
        cv=2,
    ).fit(X)
print(f"scores: {trapped.cv_results_['mean_test_score']}")
print(f"'best' parameters: {trapped.best_params_} (the first candidate)")
messages = {str(w.message).splitlines()[0] for w in caught if issubclass(w.category, UserWarning)}
print("warnings:", *sorted(m for m in messages if "score" in m.lower()), sep="\n  ")

# %%
# Keep the default scoring for next-step models, or give a callable that
# computes the error itself:


def neg_next_step_mse(estimator, X, y=None):
    """Minus the mean squared error of next-step predictions (higher is better)."""
    predicted = estimator.predict(X)[:, :-1]  # step t predicts step t + 1
    return -float(np.mean((predicted - X[:, 1:]) ** 2))


with warnings.catch_warnings():
    warnings.simplefilter("ignore", ConvergenceWarning)
    by_mse = GridSearchCV(
        GRUSequenceRegressor(max_iter=MAX_ITER, random_state=0),
        param_grid={"hidden_size": HIDDEN_SIZES[:2]},
        scoring=neg_next_step_mse,
        cv=KFold(n_splits=3, shuffle=True, random_state=0),
        error_score="raise",
    ).fit(X)
print(f"next-step MSE of each candidate: {-by_mse.cv_results_['mean_test_score']}")
print(f"best parameters: {by_mse.best_params_}")
