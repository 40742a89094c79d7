"""Peak memory of predict() and sample() on long sequences, one fresh process each.

Run as ``python -m benchmarks.speed._memory MODEL.pkl --method predict --n 10 --length
10000``, where MODEL.pkl is a fitted GRUSequenceRegressor (see
:func:`save_model`); prints one JSON object. A fresh process per measurement
keeps the peaks of earlier calls out, and loading a pickled model keeps
training, and its imports, out of that process. The resident set size is
read from ``/proc/self/statm`` just before the call and polled every
millisecond during it; the process's lifetime peak (``getrusage``) is used
too where it rose during the call.
"""

import argparse
import json
import os
import pickle
import resource
import sys
import threading
import warnings

import numpy as np


def _current_rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _lifetime_peak():
    # ru_maxrss is in kilobytes on Linux.
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


class _PeakPoller:
    """Poll the resident set size in a thread until stopped; keep the maximum."""

    def __init__(self, interval=0.001):
        self.interval = interval
        self.peak = _current_rss()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)

    def _poll(self):
        while not self._stop.wait(self.interval):
            self.peak = max(self.peak, _current_rss())

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, _current_rss())


def save_model(path, *, features=49, hidden_size=120, window_length=100):
    """Fit the measured model (one epoch: the weights do not change the memory)."""
    from skgru import GRUSequenceRegressor

    rng = np.random.default_rng(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = GRUSequenceRegressor(
            hidden_size=hidden_size,
            max_iter=1,
            window_length=window_length,
            random_state=0,
        ).fit(rng.standard_normal((2, 120, features)))
    with open(path, "wb") as f:
        pickle.dump(model, f)
    return model


def measure(model, method, n, length):
    """Peak memory of one ``predict`` or ``sample`` call of ``model``; a dict of bytes."""
    import torch

    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    hidden_size, window_length = model.hidden_size, model.window_length
    X = rng.standard_normal((n, length, model.n_features_in_))
    # One warm call on a short input, so lazy initialisation is not counted.
    model.predict(X[:1, :10])
    model.sample(X[:1, :10], 2)
    before = _current_rss()
    lifetime_before = _lifetime_peak()
    with _PeakPoller() as poller:
        if method == "predict":
            result = model.predict(X)
        else:
            result = model.sample(X, n_steps=length)
    peak = poller.peak
    lifetime_after = _lifetime_peak()
    if lifetime_after > lifetime_before:
        peak = max(peak, lifetime_after)
    extra = max(peak - before, 0)
    return {
        "method": method,
        "n_sequences": n,
        "length": length,
        "input_bytes": int(X.nbytes),
        "output_bytes": int(result.nbytes),
        "peak_above_start_bytes": int(extra),
        "working_bytes": int(max(extra - result.nbytes, 0)),
        # What holding the hidden states of whole sequences alone would take.
        "whole_sequence_states_bytes": int(n * length * hidden_size * 8),
        "window_length": window_length,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", help="a pickled, fitted GRUSequenceRegressor")
    parser.add_argument("--method", choices=("predict", "sample"), required=True)
    parser.add_argument("--n", type=int, required=True)
    parser.add_argument("--length", type=int, required=True)
    args = parser.parse_args(argv)
    with open(args.model, "rb") as f:
        model = pickle.load(f)
    result = measure(model, args.method, args.n, args.length)
    json.dump(result, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
