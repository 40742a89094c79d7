"""torch's ``nn.GRU`` and tanh ``nn.RNN`` run on the CPU with a hand-written backward.

On a GPU, torch's recurrent layers call cuDNN's fused kernels. On the CPU they
record every step of every gate in autograd, and for the layer sizes of
sequence models (tens to a few hundred units) the bookkeeping of those graph
nodes costs more than the arithmetic (the user guide's page on the GRU
formulations has the speeds). This module gives the weights of ``nn.GRU``
and of the tanh ``nn.RNN`` a hand-written backward, as
:mod:`~skgru._nn.paper_gru` has for the reset-before GRU.
The modules stay torch's: parameters, state dicts, saved files and the GPU
path are untouched, and the outputs are torch's up to rounding (the tests
compare values and gradients).

torch's GRU, with ``[r, z, n]`` the row blocks of both weight matrices::

    r_t = sigmoid(W_ir x_t + b_ir + W_hr h_{t-1} + b_hr)
    z_t = sigmoid(W_iz x_t + b_iz + W_hz h_{t-1} + b_hz)
    n_t = tanh(W_in x_t + b_in + r_t * (W_hn h_{t-1} + b_hn))
    h_t = (1 - z_t) * n_t + z_t * h_{t-1}

and its tanh RNN, ``h_t = tanh(W_ih x_t + b_ih + W_hh h_{t-1} + b_hh)``.

The input projections of all steps are one matrix product left to autograd;
the recurrence is a :class:`torch.autograd.Function` whose backward computes
the elementwise derivatives of all steps at once before its loop, and the
recurrent weight's gradient in one product after it.
"""

import torch


class _ResetAfterRecurrence(torch.autograd.Function):
    """The recurrence of one ``nn.GRU`` layer, time major.

    ``forward(projected, h0, weight_hh, bias_hh)`` takes the input projections
    of every step (time, batch, 3 * hidden), ``b_ih`` included, and returns the
    states (time, batch, hidden).
    """

    @staticmethod
    def forward(ctx, projected, h0, weight_hh, bias_hh):
        n_steps, batch, width = projected.shape
        H = width // 3
        states = projected.new_empty((n_steps, batch, H))
        # W_hh h_{t-1} + b_hh of every step; its r and z blocks are then turned
        # into the gates in place, and its n block is kept for the backward.
        recurrent = projected.new_empty((n_steps, batch, 3 * H))
        candidates = projected.new_empty((n_steps, batch, H))
        w_hh = weight_hh.t()
        h = h0
        for t in range(n_steps):
            rec = recurrent[t]
            torch.addmm(bias_hh, h, w_hh, out=rec)
            rz = rec[:, : 2 * H]
            rz.add_(projected[t, :, : 2 * H]).sigmoid_()
            candidate = candidates[t]
            torch.addcmul(projected[t, :, 2 * H :], rz[:, :H], rec[:, 2 * H :], out=candidate)
            candidate.tanh_()
            torch.lerp(candidate, h, rz[:, H:], out=states[t])  # (1 - z) n + z h
            h = states[t]
        ctx.save_for_backward(h0, states, recurrent, candidates, weight_hh)
        return states

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_states):
        h0, states, recurrent, candidates, weight_hh = ctx.saved_tensors
        n_steps, batch, H = states.shape
        previous = torch.cat([h0.unsqueeze(0), states[:-1]], dim=0)  # h_{t-1}
        r, z = recurrent[..., :H], recurrent[..., H : 2 * H]
        recurrent_n = recurrent[..., 2 * H :]  # W_hn h_{t-1} + b_hn
        # d h_t / d(pre-activations), all steps at once; the loop multiplies
        # them by the running gradient of the state.
        d_n = (1.0 - z) * (1.0 - candidates * candidates)  # through n's tanh
        d_z = (previous - candidates) * z * (1.0 - z)
        d_r = recurrent_n * r * (1.0 - r)
        z = z.contiguous()
        # The pre-activations' gradients on the recurrent side; the input side
        # shares their r and z blocks and has the n block unscaled by r.
        grad_recurrent = grad_states.new_empty((n_steps, batch, 3 * H))
        grad_input_n = grad_states.new_empty((n_steps, batch, H))
        grad_h = grad_states[-1] if n_steps else grad_states.new_zeros((batch, H))
        for t in range(n_steps - 1, -1, -1):
            g_rec, g_n = grad_recurrent[t], grad_input_n[t]
            torch.mul(grad_h, d_n[t], out=g_n)
            torch.mul(g_n, d_r[t], out=g_rec[:, :H])
            torch.mul(grad_h, d_z[t], out=g_rec[:, H : 2 * H])
            torch.mul(g_n, r[t], out=g_rec[:, 2 * H :])
            # The state's gradient one step back: through z, and through W_hh;
            # plus that step's own output gradient.
            carried = grad_h * z[t] if t == 0 else torch.addcmul(grad_states[t - 1], grad_h, z[t])
            grad_h = carried.addmm_(g_rec, weight_hh)
        grad_projected = torch.cat([grad_recurrent[..., : 2 * H], grad_input_n], dim=-1)
        flat = grad_recurrent.reshape(-1, 3 * H)
        grad_weight_hh = flat.t().mm(previous.reshape(-1, H))
        grad_bias_hh = flat.sum(dim=0)
        return grad_projected, grad_h, grad_weight_hh, grad_bias_hh


class _TanhRecurrence(torch.autograd.Function):
    """The recurrence of one tanh ``nn.RNN`` layer, time major.

    ``forward(projected, h0, weight_hh)`` takes the input projections of every
    step (time, batch, hidden), both biases included, and returns the states.
    """

    @staticmethod
    def forward(ctx, projected, h0, weight_hh):
        states = torch.empty_like(projected)
        w_hh = weight_hh.t()
        h = h0
        for t in range(projected.shape[0]):
            torch.addmm(projected[t], h, w_hh, out=states[t])
            h = states[t].tanh_()
        ctx.save_for_backward(h0, states, weight_hh)
        return states

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_states):
        h0, states, weight_hh = ctx.saved_tensors
        n_steps, batch, H = states.shape
        d_tanh = 1.0 - states * states
        grad_projected = torch.empty_like(grad_states)
        grad_h = grad_states[-1] if n_steps else grad_states.new_zeros((batch, H))
        for t in range(n_steps - 1, -1, -1):
            g = grad_projected[t]
            torch.mul(grad_h, d_tanh[t], out=g)
            grad_h = g.mm(weight_hh) if t == 0 else torch.addmm(grad_states[t - 1], g, weight_hh)
        previous = torch.cat([h0.unsqueeze(0), states[:-1]], dim=0)
        grad_weight_hh = grad_projected.reshape(-1, H).t().mm(previous.reshape(-1, H))
        return grad_projected, grad_h, grad_weight_hh


def uses_hand_written_backward(rnn, x):
    """Whether :func:`run_recurrent` takes the hand-written path for ``rnn`` on ``x``.

    Training on the CPU only: without gradients torch's own forward records
    nothing and keeps no gate buffers, so inference stays torch's (and its
    memory). On a GPU cuDNN is faster. An ``nn.GRU`` or a tanh ``nn.RNN``
    with biases, batch first, one direction, no dropout and no projection,
    as skgru builds them.
    """
    if not torch.is_grad_enabled():
        return False
    if type(rnn) is torch.nn.RNN:
        if rnn.nonlinearity != "tanh":
            return False
    elif type(rnn) is not torch.nn.GRU:
        return False
    return (
        x.device.type == "cpu"
        and rnn.bias
        and rnn.batch_first
        and not rnn.bidirectional
        and rnn.dropout == 0
        and rnn.proj_size == 0
    )


def run_recurrent(rnn, x, h0=None):
    """``rnn(x, h0)`` for a batch-first ``nn.GRU`` or tanh ``nn.RNN``, same outputs and gradients.

    Parameters
    ----------
    rnn : torch.nn.GRU or torch.nn.RNN
    x : Tensor of shape (batch, time, input_size)
    h0 : Tensor of shape (num_layers, batch, hidden_size) or None
        None starts from zeros, as torch does.

    Returns
    -------
    states : Tensor of shape (batch, time, hidden_size)
        The top layer's state at every step.
    h_n : Tensor of shape (num_layers, batch, hidden_size)
    """
    if not uses_hand_written_backward(rnn, x):
        return rnn(x, h0)
    gru = type(rnn) is torch.nn.GRU
    if h0 is None:
        h0 = x.new_zeros((rnn.num_layers, x.shape[0], rnn.hidden_size))
    layer_input = x.transpose(0, 1)
    last = []
    for i in range(rnn.num_layers):
        weight_ih, bias_ih, weight_hh, bias_hh = (
            getattr(rnn, f"{name}_l{i}")
            for name in ("weight_ih", "bias_ih", "weight_hh", "bias_hh")
        )
        if gru:
            projected = torch.nn.functional.linear(layer_input, weight_ih, bias_ih)
            states = _ResetAfterRecurrence.apply(
                projected.contiguous(), h0[i].contiguous(), weight_hh, bias_hh
            )
        else:
            # The tanh cell's two biases are one sum: both go into the projection.
            projected = torch.nn.functional.linear(layer_input, weight_ih, bias_ih + bias_hh)
            states = _TanhRecurrence.apply(projected.contiguous(), h0[i].contiguous(), weight_hh)
        last.append(states[-1] if states.shape[0] else h0[i])
        layer_input = states
    return layer_input.transpose(0, 1), torch.stack(last)
