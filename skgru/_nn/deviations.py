"""Standard normal deviations for generation, each correlated with the one before.

A generated frame is its predicted mean plus its predicted deviation times a
standard normal draw. Drawn independently, the draws ignore that a network's
real one-step errors, in units of its predicted deviation, carry over from
one step to the next. :class:`Deviations` draws them as a first-order
autoregression instead, ``e_t = rho * e_(t-1) + sqrt(1 - rho**2) * z_t``, per
output: every ``e_t`` is still standard normal, so each frame alone keeps the
network's distribution, while a run of frames strays further together.
"""

import torch


class Deviations:
    """A stream of standard normal deviations, one row per generated sequence.

    Parameters
    ----------
    correlation : tensor of shape (d,) or None
        Each output's correlation with the previous deviation, in [-1, 1].
        None (or all zeros) draws every deviation on its own, consuming
        ``generator`` exactly as independent draws would.
    generator : torch.Generator
        Draws the innovations ``z_t``, on the CPU whatever the device.
    """

    def __init__(self, correlation, generator):
        self.generator = generator
        self.correlation = None
        if correlation is not None and bool((correlation != 0).any()):
            self.correlation = correlation
            self.innovation_scale = torch.sqrt(torch.clamp(1.0 - correlation**2, min=0.0))
        self.last = None

    def propose(self, shape, dtype, device):
        """The next deviations of ``shape`` (batch, d), not yet taken as the last ones.

        Several proposals for one step (one per ensemble member) share the
        previous deviation; :meth:`commit` keeps the one that was used.
        """
        z = torch.randn(shape, generator=self.generator, dtype=dtype, device="cpu").to(device)
        if self.correlation is None or self.last is None:
            return z
        return self._carried(self.last, z)

    def commit(self, deviation):
        """Take ``deviation`` as the last deviation drawn."""
        if self.correlation is not None:
            self.last = deviation

    def draw(self, shape, dtype, device):
        """The next deviations of ``shape`` (batch, d), taken as the last ones."""
        deviation = self.propose(shape, dtype, device)
        self.commit(deviation)
        return deviation

    def draw_steps(self, k, batch, d, dtype, device):
        """The deviations of the next ``k`` steps at once, shape (k, batch, d).

        The same as ``k`` calls of :meth:`draw`: each step is drawn on its own
        (torch fills one large tensor in another order than several small
        ones), so a generation's frames do not depend on how many are drawn
        at once, nor on how long the whole generation is.
        """
        steps = [
            torch.randn((batch, d), generator=self.generator, dtype=dtype, device="cpu")
            for _ in range(k)
        ]
        empty = torch.empty((0, batch, d), dtype=dtype, device="cpu")
        z = (torch.stack(steps) if steps else empty).to(device)
        if self.correlation is None:
            return z
        previous = self.last
        for step in range(k):
            if previous is not None:
                z[step] = self._carried(previous, z[step])
            previous = z[step]
        self.last = previous
        return z

    def _carried(self, previous, z):
        rho = self.correlation.to(device=z.device, dtype=z.dtype)
        scale = self.innovation_scale.to(device=z.device, dtype=z.dtype)
        return rho * previous + scale * z
