"""The reset-before GRU of Cho et al. (2014), as the paper writes it (``reset_after=False``).

The reset gate is applied to the previous state *before* the recurrent matrix,
and the update gate weighs the candidate, as Chung et al. (2014) and the
paper write it (Cho et al. weigh the previous state with it: the same model,
``z`` read as ``1 - z``)::

    z_t = sigmoid(W_z x_t + U_z h_{t-1} + b_z)
    r_t = sigmoid(W_r x_t + U_r h_{t-1} + b_r)
    h~_t = tanh(W_h x_t + U_h (r_t * h_{t-1}) + b_h)
    h_t = (1 - z_t) * h_{t-1} + z_t * h~_t

torch's fused ``nn.GRU`` (cuDNN's variant, ``reset_after=True``) applies it
after the matrix product instead, ``r_t * (U_h h_{t-1} + b_hh)``, and its update
gate weighs the *previous* state; the two are different models, not a
re-parametrisation of each other.

Speed. The input projections of all steps are one matrix product, left to
autograd. The recurrence itself is a :class:`torch.autograd.Function` with a
hand-written backward through time: recording a per-step loop in autograd
costs a graph node per operation and step, which for small layers outweighs
the arithmetic several times over. The forward writes every step into
preallocated buffers, the backward computes the elementwise gate derivatives
of all steps at once before its loop, and the recurrent weights' gradients
are one matrix product each after it. Nothing is compiled, so the first call
is as fast as the others.
"""

import torch
from torch import nn


class _ResetBeforeRecurrence(torch.autograd.Function):
    """The recurrence of one reset-before GRU layer, time major.

    ``forward(projected, h0, weight_hh_zr, weight_hh_h)`` takes the input
    projections of every step (time, batch, 3 * hidden), biases included, and
    returns the states (time, batch, hidden).
    """

    @staticmethod
    def forward(ctx, projected, h0, weight_hh_zr, weight_hh_h):
        n_steps, batch, width = projected.shape
        H = width // 3
        states = projected.new_empty((n_steps, batch, H))
        gates = projected.new_empty((n_steps, batch, 2 * H))  # z and r
        candidates = projected.new_empty((n_steps, batch, H))
        reset_states = projected.new_empty((n_steps, batch, H))  # r * h_{t-1}
        w_zr = weight_hh_zr.t()
        w_h = weight_hh_h.t()
        # unbind makes all the per-step views in one call instead of one each.
        steps = zip(
            projected[..., : 2 * H].unbind(0),
            projected[..., 2 * H :].unbind(0),
            states.unbind(0),
            gates.unbind(0),
            candidates.unbind(0),
            reset_states.unbind(0),
        )
        h = h0
        for proj_zr, proj_h, h_new, zr, candidate, rh in steps:
            torch.addmm(proj_zr, h, w_zr, out=zr)
            zr.sigmoid_()
            torch.mul(zr[:, H:], h, out=rh)
            torch.addmm(proj_h, rh, w_h, out=candidate)
            candidate.tanh_()
            torch.lerp(h, candidate, zr[:, :H], out=h_new)  # (1 - z) h + z h~
            h = h_new
        ctx.save_for_backward(
            h0, states, gates, candidates, reset_states, weight_hh_zr, weight_hh_h
        )
        return states

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_states):
        h0, states, gates, candidates, reset_states, weight_hh_zr, weight_hh_h = ctx.saved_tensors
        n_steps, batch, H = states.shape
        previous = torch.cat([h0.unsqueeze(0), states[:-1]], dim=0)  # h_{t-1}
        z, r = gates[..., :H], gates[..., H:]
        # d h_t / d(pre-activations), for all steps at once:
        #   candidate: z (1 - h~^2);   update gate: (h~ - h_{t-1}) z (1 - z)
        #   reset gate (through r * h_{t-1}): h_{t-1} r (1 - r)
        d_candidate = z * (1.0 - candidates * candidates)
        d_update = (candidates - previous) * z * (1.0 - z)
        d_reset = previous * r * (1.0 - r)
        keep = 1.0 - z
        grad_projected = grad_states.new_empty((n_steps, batch, 3 * H))
        grad_h = grad_states.new_zeros((batch, H))
        steps = zip(
            grad_states.unbind(0),
            grad_projected[..., :H].unbind(0),
            grad_projected[..., H : 2 * H].unbind(0),
            grad_projected[..., : 2 * H].unbind(0),
            grad_projected[..., 2 * H :].unbind(0),
            d_candidate.unbind(0),
            d_update.unbind(0),
            d_reset.unbind(0),
            keep.unbind(0),
            r.unbind(0),
        )
        for g_out, g_z, g_r, g_zr, g_c, dc, dz, dr, k, r_t in reversed(list(steps)):
            grad_h = grad_h + g_out
            torch.mul(grad_h, dc, out=g_c)
            torch.mul(grad_h, dz, out=g_z)
            grad_rh = torch.mm(g_c, weight_hh_h)
            torch.mul(grad_rh, dr, out=g_r)
            # h_{t-1} reaches h_t directly, through r * h_{t-1} and through the gates.
            grad_h = torch.addcmul(grad_h * k, grad_rh, r_t).addmm_(g_zr, weight_hh_zr)
        flat_zr = grad_projected[..., : 2 * H].reshape(-1, 2 * H)
        flat_c = grad_projected[..., 2 * H :].reshape(-1, H)
        grad_w_zr = flat_zr.t().mm(previous.reshape(-1, H))
        grad_w_h = flat_c.t().mm(reset_states.reshape(-1, H))
        return grad_projected, grad_h, grad_w_zr, grad_w_h


class PaperGRULayer(nn.Module):
    """One layer of the reset-before GRU, batch first.

    The input projections of all time steps are one matrix product before the
    recurrence; only the two small recurrent products stay inside the loop,
    whose backward is written by hand (see the module's notes).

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
        states = self.forward_time_major(x.transpose(0, 1), h)
        last = states[-1] if states.shape[0] else h
        return states.transpose(0, 1), last

    def forward_time_major(self, x, h):
        """As :meth:`forward` with time first: ``x`` is (time, batch, input_size)."""
        projected = torch.nn.functional.linear(x, self.weight_ih, self.bias_ih)
        if not projected.is_contiguous():
            projected = projected.contiguous()
        return _ResetBeforeRecurrence.apply(
            projected, h.contiguous(), self.weight_hh_zr, self.weight_hh_h
        )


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
        # Time major inside the stack: every step's slice is then contiguous.
        x = x.transpose(0, 1)
        last = []
        for i, layer in enumerate(self.layers):
            x = layer.forward_time_major(x, h0[i])
            last.append(x[-1] if x.shape[0] else h0[i])
        return x.transpose(0, 1), torch.stack(last, dim=0)
