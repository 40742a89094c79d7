"""
=======================================
The memory task: a GRU and a tanh RNN
=======================================

The first experiment of Pezeshki (2015): each sequence has two random inputs,
and the target at step ``t`` is the first input 3 steps back plus the second
input 5 steps back,

.. math:: y_t = x_{t-3}[0] + x_{t-5}[1].

To output the right sum, a network must hold each input in its state for
several steps. The paper trains a GRU and a tanh RNN with 7 hidden units on
100 sequences of 20 steps and shows that the GRU learns the task where the
tanh RNN does not. Here both cells learn from the same data, and are scored
on the training sequences (what the paper shows) and on new sequences drawn
with another seed.
"""

# %%
# Sizes
# -----
# The documentation's test build sets ``SKGRU_DOCS_QUICK=1`` to run every
# example at a reduced size; the figures are then rougher.
import os

QUICK = os.environ.get("SKGRU_DOCS_QUICK") == "1"
MAX_ITER = 15 if QUICK else 300

# %%
# The data
# --------
# :func:`~skgru.datasets.make_memory_task` draws the paper's task: ``X`` is
# ``(100, 20, 2)``, uniform on [-1, 1], and ``y`` is ``(100, 20, 1)``, one
# target per step (0 where a lag reaches before the start).
from skgru.datasets import make_memory_task

X_train, y_train = make_memory_task(n_sequences=100, n_timesteps=20, lags=(3, 5), random_state=0)
X_test, y_test = make_memory_task(n_sequences=100, n_timesteps=20, lags=(3, 5), random_state=1)
print(X_train.shape, y_train.shape)

# %%
# Three models
# ------------
# Both GRU formulations (``reset_after=False`` is the paper's equations,
# ``reset_after=True`` torch's fused cell) and the tanh RNN, all with 7 hidden
# units, minibatches of 20 sequences and the same seed. A 3D ``y`` trains one
# output per step. Training stops when the loss has not improved for 10
# epochs (``n_iter_no_change``) or after ``max_iter`` epochs.
import warnings

from sklearn.exceptions import ConvergenceWarning

from skgru import GRUSequenceRegressor, TanhSequenceRegressor

shared = dict(hidden_size=7, batch_size=20, max_iter=MAX_ITER, random_state=0)
models = {
    "tanh RNN": TanhSequenceRegressor(**shared),
    "GRU (paper)": GRUSequenceRegressor(reset_after=False, **shared),
    "GRU (fused)": GRUSequenceRegressor(reset_after=True, **shared),
}
for model in models.values():
    with warnings.catch_warnings():
        # The quick build stops after a few epochs, on purpose.
        if QUICK:
            warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit(X_train, y_train)

print(f"{'model':<12} {'epochs':>6} {'train R^2':>10} {'held-out R^2':>13}")
for name, model in models.items():
    print(
        f"{name:<12} {model.n_iter_:>6} {model.score(X_train, y_train):>10.4f} "
        f"{model.score(X_test, y_test):>13.4f}"
    )

# %%
# Target against output
# ---------------------
# The layout of the paper's figure 4, on one held-out sequence: the two
# inputs, then the target (solid) and each network's output (dashed).
import matplotlib.pyplot as plt

sequence = 0
steps = range(X_test.shape[1])
fig, axes = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
axes[0].plot(steps, X_test[sequence, :, 0], marker="o", label="input 0 (read 3 steps later)")
axes[0].plot(steps, X_test[sequence, :, 1], marker="s", label="input 1 (read 5 steps later)")
axes[0].set_ylabel("input")
axes[0].set_ylim(-1.2, 2.0)
axes[0].legend(loc="upper center", ncol=2, fontsize="small")
for ax, (name, model) in zip(axes[1:], models.items()):
    output = model.predict(X_test[sequence : sequence + 1])[0, :, 0]
    ax.plot(steps, y_test[sequence, :, 0], color="black", label="target")
    ax.plot(steps, output, color="tab:red", linestyle="--", label="output")
    ax.set_ylabel(name)
    ax.legend(loc="upper right", fontsize="small")
axes[-1].set_xlabel("time step")
fig.suptitle("Memory task, a held-out sequence")
fig.tight_layout()

# %%
# Training curves
# ---------------
# ``loss_curve_`` holds the mean training loss of each epoch (the squared
# error on standardised targets).
fig, ax = plt.subplots(figsize=(7, 3))
for name, model in models.items():
    ax.semilogy(model.loss_curve_, label=name)
ax.set_xlabel("epoch")
ax.set_ylabel("training loss")
ax.legend()
fig.tight_layout()

# %%
# What this shows
# ---------------
# Trained with Adam, as skgru does by default, the tanh RNN learns this
# short-lag version of the task too, as exactly as the GRUs (the held-out
# R^2 of the three models agree to two decimals):
# the contrast the paper reports does not appear with this optimiser at
# lags of 3 and 5 steps. Whether it comes from the paper's plain stochastic
# gradient descent or shows at longer lags is what ``skgru reproduce``
# measures (both optimisers, lags up to 40 steps, several seeds); the data
# generator takes the lags as a parameter,
# ``make_memory_task(n_timesteps=60, lags=(20, 40))``, to try it yourself.
