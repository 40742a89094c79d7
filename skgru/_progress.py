"""A progress bar over training epochs (tqdm), silent unless asked for."""

from tqdm.auto import tqdm


class EpochProgress:
    """Iterate over ``total`` epochs, showing the loss when ``verbose``."""

    def __init__(self, total, verbose, description):
        self._bar = tqdm(
            range(total), desc=description, unit="epoch", disable=not verbose, leave=True
        )

    def __iter__(self):
        try:
            yield from self._bar
        finally:
            self._bar.close()

    def report(self, loss, validation_score=None):
        if self._bar.disable:
            return
        postfix = {"loss": f"{loss:.4g}"}
        if validation_score is not None:
            postfix["val_R2"] = f"{validation_score:.4g}"
        self._bar.set_postfix(postfix, refresh=False)
