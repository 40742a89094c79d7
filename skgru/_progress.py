"""A progress bar over training epochs (tqdm), silent unless asked for."""

import sys

from tqdm.auto import tqdm


class EpochProgress:
    """Iterate over ``total`` epochs, showing the loss when ``verbose``.

    The bar counts an epoch once it is reported, so that a fit that stops
    early ends the bar at the epochs it trained. Without a standard error
    to write to (``sys.stderr`` is None under some GUI launchers) it stays
    silent.
    """

    def __init__(self, total, verbose, description):
        self._total = total
        self._bar = tqdm(
            total=total,
            desc=description,
            unit="epoch",
            disable=not verbose or sys.stderr is None,
            leave=True,
        )

    def __iter__(self):
        try:
            yield from range(self._total)
        finally:
            self._bar.close()

    def report(self, loss, validation_score=None):
        if self._bar.disable:
            return
        postfix = {"loss": f"{loss:.4g}"}
        if validation_score is not None:
            postfix["val_R2"] = f"{validation_score:.4g}"
        self._bar.set_postfix(postfix, refresh=False)
        self._bar.update(1)
