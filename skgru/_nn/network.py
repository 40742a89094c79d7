"""The torch module behind every skgru regressor: a recurrent stack and a readout."""

import math

import torch
from torch import nn

from .cpu_recurrence import run_recurrent
from .paper_gru import PaperGRU

CELLS = ("gru", "tanh")
#: The smallest standard deviation of a Gaussian output, in standardised units:
#: a floor keeps the log-likelihood and its gradient finite.
MIN_STD = 1e-3
# softplus(_STD_BIAS) = 1: a Gaussian output starts at the targets' own scale.
_STD_BIAS = math.log(math.expm1(1.0))
# The share of its random start that a residual mixture's component means keep.
_MIXTURE_MEAN_START = 0.1


class SequenceNetwork(nn.Module):
    """Recurrent layers followed by a linear readout at every step.

    Parameters
    ----------
    cell : {"gru", "tanh"}
        The recurrent cell.
    input_size, hidden_size, output_size : int
    num_layers : int, default=1
    reset_after : bool, default=True
        GRU only: True is torch's fused ``nn.GRU``; False the reset-before
        formulation of Cho et al. (2014), :class:`PaperGRU`.
    residual : bool, default=False
        Add the input to the output, so the network predicts the change
        from the current step (needs ``output_size == input_size``).
    gaussian : bool, default=False
        Also output a standard deviation for every output: the readout has
        ``2 * output_size`` units, the means' and the standard deviations'.
    n_components : int, default=1
        Gaussian only: the number of components of a mixture of diagonal
        Gaussians (a mixture density network). Above 1 the readout has
        ``n_components * (2 * output_size + 1)`` units: each component's
        means, then each component's deviations, then the components'
        weight logits.
    input_differences : bool or "only", default=False
        Feed the recurrent layers each step's change from the previous step
        beside the step itself (``[x_t, x_t - x_{t-1}]``, the change 0 at a
        sequence's first step), or, with "only", the change alone. The
        recurrent state then also carries the last input: it is the pair
        ``(h, x_last)``, which every caller passes back unchanged.
    mean_reversion : float in [0, 1), default=0.0
        Residual only: the share of the input's departure from
        ``input_offset`` (a buffer: the training inputs' mean) that the
        output gives up, so that the output is ``x_t - mean_reversion *
        (x_t - input_offset)`` plus the change. Fed back, a frame that the
        readout does not hold drifts back toward the mean instead of
        accumulating every change.
    calibrated_std : bool, default=False
        Single Gaussian only: every standard deviation is multiplied by
        ``std_scale`` (a buffer, one value per output, 1 until a fit
        calibrates it on steps it did not train on).

    The output is ``output_offset + output_scale * readout(h_t)`` (plus
    ``residual_base(x_t)`` when residual); the two buffers hold the targets' mean and
    scale.
    A Gaussian output's standard deviation is
    ``output_scale * (softplus(s_t) + MIN_STD)``, ``s_t`` its readout units
    (times ``std_scale`` with ``calibrated_std``).
    A mixture's means, deviations and log-weights are given by
    :meth:`mixture`; its output (:meth:`from_standardised`) is the mixture's
    mean.
    """

    def __init__(
        self,
        cell,
        input_size,
        hidden_size,
        output_size,
        num_layers=1,
        reset_after=True,
        residual=False,
        gaussian=False,
        input_differences=False,
        n_components=1,
        mean_reversion=0.0,
        calibrated_std=False,
    ):
        super().__init__()
        # Plain Python values: torch's layers refuse numpy integers, and
        # ``config`` must hold what a model file can store.
        input_size, hidden_size, output_size = int(input_size), int(hidden_size), int(output_size)
        num_layers, n_components = int(num_layers), int(n_components)
        reset_after, residual, gaussian = bool(reset_after), bool(residual), bool(gaussian)
        if n_components < 1 or (n_components > 1 and not gaussian):
            raise ValueError("n_components above 1 needs gaussian=True")
        self.n_components = n_components
        # With changes only, the recurrent layers never see a frame itself.
        self.changes_only = isinstance(input_differences, str) and input_differences == "only"
        self.input_differences = bool(input_differences)
        rnn_input = 2 * input_size if self._frames_and_changes else input_size
        if cell not in CELLS:
            raise ValueError(f"cell must be one of {CELLS}, got {cell!r}")
        if residual and output_size != input_size:
            raise ValueError("residual needs output_size == input_size")
        mean_reversion = float(mean_reversion)
        if not 0.0 <= mean_reversion < 1.0:
            raise ValueError(f"mean_reversion must be in [0, 1), got {mean_reversion!r}")
        if mean_reversion and not residual:
            raise ValueError("mean_reversion needs residual=True")
        self.mean_reversion = mean_reversion
        calibrated_std = bool(calibrated_std)
        if calibrated_std and (not gaussian or n_components > 1):
            raise ValueError("calibrated_std needs a single Gaussian output")
        self.calibrated_std = calibrated_std
        self.cell = cell
        self.reset_after = reset_after
        self.residual = residual
        self.gaussian = gaussian
        self.output_size = output_size
        if cell == "tanh":
            self.rnn = nn.RNN(
                rnn_input, hidden_size, num_layers, nonlinearity="tanh", batch_first=True
            )
        elif reset_after:
            self.rnn = nn.GRU(rnn_input, hidden_size, num_layers, batch_first=True)
        else:
            self.rnn = PaperGRU(rnn_input, hidden_size, num_layers)
        self.readout = nn.Linear(hidden_size, self._readout_size())
        # Outputs are learnt standardised and mapped back to the targets' units
        # here, so one learning rate suits targets of any scale and generation
        # can feed outputs straight back as inputs.
        self.register_buffer("output_offset", torch.zeros(output_size))
        self.register_buffer("output_scale", torch.ones(output_size))
        if mean_reversion:
            # Only then: the weights of networks without it keep their names.
            self.register_buffer("input_offset", torch.zeros(input_size))
        if calibrated_std:
            self.register_buffer("std_scale", torch.ones(output_size))

    def __setstate__(self, state):
        super().__setstate__(state)
        # Networks pickled before Gaussian outputs existed.
        if "gaussian" not in self.__dict__:
            self.gaussian = False
            self.output_size = self.readout.out_features
        if "input_differences" not in self.__dict__:
            self.input_differences = False
        if "n_components" not in self.__dict__:
            self.n_components = 1
        if "changes_only" not in self.__dict__:
            self.changes_only = False
        if "mean_reversion" not in self.__dict__:
            self.mean_reversion = 0.0
        if "calibrated_std" not in self.__dict__:
            self.calibrated_std = False

    @property
    def _frames_and_changes(self):
        return self.input_differences and not self.changes_only

    def _readout_size(self):
        d = self.output_size
        if not self.gaussian:
            return d
        if self.n_components == 1:
            return 2 * d
        return self.n_components * (2 * d + 1)

    @property
    def is_mixture(self):
        """Whether the output is a mixture of several Gaussians."""
        return self.n_components > 1

    @property
    def num_layers(self):
        return self.rnn.num_layers

    @property
    def hidden_size(self):
        return self.rnn.hidden_size

    @property
    def config(self):
        """The constructor's arguments, read back from the built layers.

        ``SequenceNetwork(**network.config)`` builds a network of the same
        shape (with fresh weights), so that files can store the arguments
        and the weights as plain data; an argument added to ``__init__``
        is added here too.
        """
        # Cast again: networks pickled before their arguments were cast may
        # hold numpy scalars.
        return {
            "cell": str(self.cell),
            "input_size": int(self.rnn.input_size) // (2 if self._frames_and_changes else 1),
            "hidden_size": int(self.hidden_size),
            "output_size": int(self.output_size),
            "num_layers": int(self.num_layers),
            "reset_after": bool(self.reset_after),
            "residual": bool(self.residual),
            "gaussian": bool(self.gaussian),
            "input_differences": "only" if self.changes_only else bool(self.input_differences),
            "n_components": int(self.n_components),
            "mean_reversion": float(self.mean_reversion),
            "calibrated_std": bool(self.calibrated_std),
        }

    def forward(self, x, h0=None):
        """Map ``x`` (batch, time, input) to outputs (batch, time, output) and ``h_n``."""
        standardised, h_n = self.standardised(x, h0)
        return self.from_standardised(standardised, x), h_n

    def standardised(self, x, h0=None):
        """The readout's own output, before it is mapped to the targets' units.

        Training compares it with standardised targets: the loss is then the
        same for targets of any scale, and costs no mapping back and forth.
        A single Gaussian's last ``output_size`` columns are its deviations'
        units (see :meth:`standardised_std`); a mixture's layout is that of
        :meth:`mixture`.
        """
        if not self.input_differences:
            states, h_n = self._recur(x, h0)
            return self.readout(states), h_n
        # The state carries the last input, so that a sequence run in chunks
        # (or step by step, in generation) sees the same changes as in one go.
        h_rnn, previous = (None, x[:, :1]) if h0 is None else h0
        # The change between finite values near the float limit of opposite
        # signs overflows; kept finite, it saturates the gates like the values.
        big = torch.finfo(x.dtype).max
        changes = torch.nan_to_num(
            x - torch.cat([previous, x[:, :-1]], dim=1), posinf=big, neginf=-big
        )
        fed = changes if self.changes_only else torch.cat([x, changes], dim=-1)
        states, h_n = self._recur(fed, h_rnn)
        return self.readout(states), (h_n, x[:, -1:])

    def _recur(self, x, h0):
        # torch's layers train on the CPU through a hand-written backward; the
        # reset-before GRU, skgru's own layer built that way, is called as is.
        return run_recurrent(self.rnn, x, h0)

    def from_standardised(self, standardised, x):
        """Outputs (means) in the targets' units from :meth:`standardised` ones at inputs ``x``."""
        if self.is_mixture:
            standardised = mixture_mean(*self.mixture(standardised)[:2])
        elif self.gaussian:
            standardised = standardised[..., : self.output_size]
        return self.to_target_units(standardised, x)

    def to_target_units(self, standardised_means, x):
        """Means in standardised units (any leading axes) mapped to the targets' units at ``x``."""
        out = torch.addcmul(self.output_offset, standardised_means, self.output_scale)
        return out + self.residual_base(x) if self.residual else out

    def residual_base(self, x):
        """What a residual network adds its change to at inputs ``x``: ``x`` less its reversion."""
        if not self.mean_reversion:
            return x
        return x - self.mean_reversion * (x - self.input_offset)

    def standardised_std(self, standardised):
        """A Gaussian output's standard deviation, in standardised units.

        For a mixture, the standard deviation of the whole mixture.
        """
        if self.is_mixture:
            log_weights, means, stds = self.mixture(standardised)
            mean = mixture_mean(log_weights, means)
            second = mixture_mean(log_weights, stds**2 + means**2)
            # Each component's deviation is floored already; the clamp only
            # keeps rounding from taking the variance below that floor.
            return torch.sqrt(torch.clamp(second - mean**2, min=MIN_STD**2))
        return self._single_std(standardised[..., self.output_size :])

    def _single_std(self, raw):
        """A single Gaussian's deviations from their readout units ``raw``."""
        std = torch.nn.functional.softplus(raw) + MIN_STD
        return std * self.std_scale if self.calibrated_std else std

    def mixture(self, standardised):
        """A Gaussian output's components, in standardised units.

        Returns ``(log_weights, means, stds)`` of shapes ``(..., K)``,
        ``(..., K, output_size)`` and ``(..., K, output_size)``, ``K`` the
        number of components (1 for a single Gaussian, whose log-weight is 0).
        A residual network's means are of the change from the input.
        """
        d, k = self.output_size, self.n_components
        if not self.is_mixture:
            mean = standardised[..., :d].unsqueeze(-2)
            std = self._single_std(standardised[..., d:]).unsqueeze(-2)
            return torch.zeros_like(standardised[..., :1]), mean, std
        lead = standardised.shape[:-1]
        means = standardised[..., : k * d].reshape(*lead, k, d)
        raw = standardised[..., k * d : 2 * k * d].reshape(*lead, k, d)
        log_weights = torch.log_softmax(standardised[..., 2 * k * d :], dim=-1)
        return log_weights, means, torch.nn.functional.softplus(raw) + MIN_STD

    def forward_distribution(self, x, h0=None):
        """Means and standard deviations (batch, time, output) in target units, and ``h_n``."""
        standardised, h_n = self.standardised(x, h0)
        std = self.standardised_std(standardised) * self.output_scale
        return self.from_standardised(standardised, x), std, h_n

    def mean_readout(self):
        """Weight and bias of the readout units that give the means (not for a mixture)."""
        rows = slice(0, self.output_size)
        bias = None if self.readout.bias is None else self.readout.bias[rows]
        return self.readout.weight[rows], bias

    def reset_parameters(self, generator):
        """Initialise every weight from ``generator`` alone.

        Uniform on [-1/sqrt(fan), 1/sqrt(fan)] as torch does (fan = hidden size
        for the recurrent layers, the input width for the readout), drawn from a
        local generator so that the global random state is never touched. The
        readout of the means starts at zero for a residual network (for a
        mixture of several components, at a tenth of its random start).
        """
        bound = 1.0 / math.sqrt(self.hidden_size)
        with torch.no_grad():
            for p in self.rnn.parameters():
                _fill_uniform(p, bound, generator)
            fan_in = self.readout.in_features
            for p in self.readout.parameters():
                _fill_uniform(p, 1.0 / math.sqrt(fan_in), generator)
            d, k = self.output_size, self.n_components
            if self.residual:
                # A residual network starts by predicting no change from the
                # input (the targets' mean change, through the output offset):
                # training starts from that baseline instead of random noise.
                # A mixture's components keep a small part of their random
                # start: equal components would get equal gradients and never
                # part.
                mean_rows = slice(0, k * d)
                if self.is_mixture:
                    self.readout.weight[mean_rows] *= _MIXTURE_MEAN_START
                    self.readout.bias[mean_rows] *= _MIXTURE_MEAN_START
                else:
                    self.readout.weight[mean_rows] = 0.0
                    self.readout.bias[mean_rows] = 0.0
            if self.gaussian:
                self.readout.bias[k * d : 2 * k * d] += _STD_BIAS
        return self


def mixture_mean(log_weights, values):
    """The mixture's mean of per-component ``values`` (..., K, d), with weights (..., K)."""
    return (log_weights.exp().unsqueeze(-1) * values).sum(dim=-2)


def mixture_draw(module, parts, x, generator, eps=None):
    """One draw from a mixture network's distribution at each row, in the targets' units.

    ``parts`` are the network's :meth:`~SequenceNetwork.mixture` at inputs
    ``x``. The component is chosen by its weight, then the frame drawn from
    its Gaussian; both from ``generator`` (on the CPU, whatever the device).
    ``eps``, standard normal of the frame's shape, is the chosen
    component's deviation instead of a draw from ``generator``.
    """
    log_weights, means, stds = parts
    device, dtype = means.device, means.dtype
    u = torch.rand(
        log_weights.shape[:-1] + (1,), generator=generator, dtype=dtype, device="cpu"
    ).to(device)
    cumulative = torch.cumsum(log_weights.exp(), dim=-1)
    choice = (cumulative < u).sum(dim=-1).clamp(max=module.n_components - 1)
    index = choice[..., None, None].expand(*choice.shape, 1, means.shape[-1])
    mean = torch.gather(means, -2, index).squeeze(-2)
    std = torch.gather(stds, -2, index).squeeze(-2)
    if eps is None:
        eps = torch.randn(mean.shape, generator=generator, dtype=dtype, device="cpu").to(device)
    return module.to_target_units(mean + std * eps, x)


def build_network(generator, *args, **kwargs):
    """A :class:`SequenceNetwork` initialised from ``generator`` alone.

    torch's layers draw their default initialisation from the global generator
    while they are built; building under a forked state and re-initialising from
    ``generator`` leaves the global state exactly as it was. The network is
    built on the CPU, whose generator is the one forked, whatever torch's
    default device; the fit moves it to its own.
    """
    with torch.random.fork_rng(devices=[]), torch.device("cpu"):
        network = SequenceNetwork(*args, **kwargs)
    return network.reset_parameters(generator)


def _fill_uniform(param, bound, generator):
    values = torch.rand(param.shape, generator=generator, dtype=torch.float64, device="cpu")
    param.copy_((values * 2.0 - 1.0) * bound)
