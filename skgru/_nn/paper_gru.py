"""The GRU as Cho et al. (2014) and the paper write it (``reset_after=False``).

The reset gate is applied to the previous state *before* the recurrent matrix::

    z_t = sigmoid(W_z x_t + U_z h_{t-1} + b_z)
    r_t = sigmoid(W_r x_t + U_r h_{t-1} + b_r)
    h~_t = tanh(W_h x_t + U_h (r_t * h_{t-1}) + b_h)
    h_t = (1 - z_t) * h_{t-1} + z_t * h~_t

torch's fused ``nn.GRU`` (cuDNN's variant, ``reset_after=True``) applies it
after the matrix product instead, ``r_t * (U_h h_{t-1} + b_hh)``, and its update
gate weighs the *previous* state; the two are different models, not a
re-parametrisation of each other.
"""

import torch
from torch import nn


class PaperGRULayer(nn.Module):
    """One layer of the reset-before GRU, batch first.

    The input projections of all time steps are one matrix product before the
    recurrence; only the two small recurrent products stay inside the loop.

    Parameters
    ----------
    input_size : int
    hidden_size : int
    """

    def __init__(self, input_size, hidden_size):
        super().__init__()
        self.input_size = input_size
        self.hidden_size = hidden_size
        # Rows: update gate z, reset gate r, candidate h~.
        self.weight_ih = nn.Parameter(torch.empty(3 * hidden_size, input_size))
        self.bias_ih = nn.Parameter(torch.empty(3 * hidden_size))
        self.weight_hh_zr = nn.Parameter(torch.empty(2 * hidden_size, hidden_size))
        self.weight_hh_h = nn.Parameter(torch.empty(hidden_size, hidden_size))

    def forward(self, x, h):
        """Run ``x`` (batch, time, input_size) from state ``h`` (batch, hidden).

        Returns the states at every step (batch, time, hidden) and the last one.
        """
        H = self.hidden_size
        projected = torch.nn.functional.linear(x, self.weight_ih, self.bias_ih)
        proj_zr = projected[..., : 2 * H]
        proj_h = projected[..., 2 * H :]
        w_zr = self.weight_hh_zr.t()
        w_h = self.weight_hh_h.t()
        outputs = []
        for t in range(x.shape[1]):
            zr = torch.sigmoid(torch.addmm(proj_zr[:, t], h, w_zr))
            z, r = zr[:, :H], zr[:, H:]
            candidate = torch.tanh(torch.addmm(proj_h[:, t], r * h, w_h))
            h = torch.lerp(h, candidate, z)  # (1 - z) * h + z * h~
            outputs.append(h)
        return torch.stack(outputs, dim=1), h


class PaperGRU(nn.Module):
    """A stack of :class:`PaperGRULayer`, with ``nn.GRU``'s calling convention.

    ``forward(x, h0)`` takes ``x`` of shape (batch, time, input_size) and
    ``h0`` of shape (num_layers, batch, hidden_size) or None, and returns the
    last layer's states (batch, time, hidden_size) and ``h_n``.
    """

    def __init__(self, input_size, hidden_size, num_layers=1):
        super().__init__()
        self.input_size = input_size
        self.hidden_size = hidden_size
        self.num_layers = num_layers
        self.layers = nn.ModuleList(
            PaperGRULayer(input_size if i == 0 else hidden_size, hidden_size)
            for i in range(num_layers)
        )

    def forward(self, x, h0=None):
        if h0 is None:
            h0 = x.new_zeros(self.num_layers, x.shape[0], self.hidden_size)
        last = []
        for i, layer in enumerate(self.layers):
            x, h = layer(x, h0[i])
            last.append(h)
        return x, torch.stack(last, dim=0)
