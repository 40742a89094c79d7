"""Closed-loop generation one step at a time, with the readout folded away.

Generation feeds each output frame back as the next input, so a step is
normally three matrix products: the readout, the next input projection and
the recurrent product. The readout and the input projection are both affine,
so their composition is one affine map of the top layer's state::

    x_{t+1} = M h_t + m            (M = diag(output_scale) W_out,
                                    m = output_offset + output_scale * b_out)
    W_ih x_{t+1} + b_ih = (W_ih M) h_t + (W_ih m + b_ih)

and the loop only runs the recurrence on the state. For a single layer the
folded map and the recurrent matrix act on the same vector and are stacked
into one matrix, and where gate pre-activations are plain sums (the GRU's
update and reset gates, the tanh cell) their blocks are added into one. The
frames themselves are computed afterwards from the stored states of a chunk
in one matrix product. Noise added to a frame before it is fed back enters
the next step through ``W_ih``, projected for a whole chunk at once; with
``residual`` the fed input accumulates, so the projected input is carried
from step to step and the frames are a cumulative sum.

For one layer without residual (the paper's models) a step is then one
matrix product (two for the reset-before GRU, whose reset gate acts before
its recurrent product) and three or four elementwise calls, all writing into buffers
made once per chunk, so nothing is allocated inside the loop; several layers
or residual take the general loop, one product more per step. Nothing is
compiled: the first call is as fast as the others.
"""

import numpy as np
import torch


def _affine(weight, bias, rows):
    """``weight`` and ``bias`` of a layer, bias zero when the layer has none."""
    if bias is None:
        bias = weight.new_zeros(rows)
    return weight.detach(), bias.detach()


class _Layer:
    """The weights of one recurrent layer in a common form.

    ``weight_ih`` (G, input), ``bias_ih`` (G,), and the cell's recurrent
    weights; G is 3H for both GRUs and H for the tanh cell.
    """

    def __init__(self, cell, hidden_size, weight_ih, bias_ih, recurrent):
        self.cell = cell
        self.hidden_size = hidden_size
        self.weight_ih = weight_ih
        self.bias_ih = bias_ih
        self.recurrent = recurrent


def _layers_of(network):
    """The recurrent layers of a :class:`SequenceNetwork`, cell by cell."""
    rnn = network.rnn
    H = network.hidden_size
    layers = []
    if network.cell == "gru" and not network.reset_after:
        for layer in rnn.layers:
            layers.append(_Layer(
                "paper", H, layer.weight_ih.detach(), layer.bias_ih.detach(),
                {"zr": layer.weight_hh_zr.detach(), "h": layer.weight_hh_h.detach()},
            ))
        return layers
    cell = network.cell
    rows = 3 * H if cell == "gru" else H
    for i in range(network.num_layers):
        w_ih, b_ih = _affine(getattr(rnn, f"weight_ih_l{i}"),
                             getattr(rnn, f"bias_ih_l{i}", None), rows)
        w_hh, b_hh = _affine(getattr(rnn, f"weight_hh_l{i}"),
                             getattr(rnn, f"bias_hh_l{i}", None), rows)
        layers.append(_Layer(cell, H, w_ih, b_ih, {"w": w_hh, "b": b_hh}))
    return layers


class Stepper:
    """Generate frames from a :class:`SequenceNetwork`'s state, step by step.

    Parameters
    ----------
    network : SequenceNetwork
        Read once; the stepper keeps folded copies of its weights, in the
        network's dtype and on its device.
    """

    def __init__(self, network):
        self.residual = network.residual
        self.layers = _layers_of(network)
        weight, bias = network.mean_readout()
        scale = network.output_scale.detach()
        offset = network.output_offset.detach()
        # Frames are M h + m (plus the previous frame with residual).
        self.readout_weight = scale[:, None] * weight.detach()
        bias = bias.detach() if bias is not None else 0.0
        self.readout_bias = offset + scale * bias
        first = self.layers[0]
        # The next step's input projection, as a map of the top state.
        self.fold_weight = first.weight_ih @ self.readout_weight
        self.fold_bias = first.weight_ih @ self.readout_bias
        if not self.residual:
            self.fold_bias = self.fold_bias + first.bias_ih
        self.fused = len(self.layers) == 1 and not self.residual
        if self.fused:
            self._fuse_single_layer()

    # -------------------------------------------------------------- weights

    def _fuse_single_layer(self):
        """Stack the folded input map and the recurrent matrix into one."""
        layer = self.layers[0]
        H = layer.hidden_size
        A, c = self.fold_weight, self.fold_bias
        rec = layer.recurrent
        if layer.cell == "gru":
            # Columns: r and z summed | input part of n | recurrent part of n.
            weight = torch.cat([A[: 2 * H] + rec["w"][: 2 * H], A[2 * H :], rec["w"][2 * H :]])
            bias = torch.cat([c[: 2 * H] + rec["b"][: 2 * H], c[2 * H :], rec["b"][2 * H :]])
        elif layer.cell == "paper":
            # Columns: z and r summed | input part of the candidate.
            weight = torch.cat([A[: 2 * H] + rec["zr"], A[2 * H :]])
            bias = c
        else:
            weight = A + rec["w"]
            bias = c + rec["b"]
        # Both layouts: h @ W.t() for a batch, W @ h for a single sequence.
        self.fused_weight = weight.contiguous()
        self.fused_weight_t = weight.t().contiguous()
        self.fused_bias = bias
        # Noise enters only the columns that come from the input.
        self.fused_noise_columns = {"gru": 3 * H, "paper": 3 * H, "tanh": H}[layer.cell]

    # ----------------------------------------------------------------- run

    def run(self, h0, first_frame, n_steps, *, noise=None, chunk_length=1000, out=None):
        """Generate ``n_steps`` frames after a seed.

        Parameters
        ----------
        h0 : tensor of shape (num_layers, batch, hidden)
            The state after the seed.
        first_frame : tensor of shape (batch, d)
            The network's output at the seed's last step: the first frame,
            before noise.
        n_steps : int
        noise : callable or None
            ``noise(k)`` returns the noise of the next ``k`` frames, a tensor
            of shape (k, batch, d), added to each frame before it is fed back.
        chunk_length : int
            Steps whose states are held at once; bounds the memory.
        out : ndarray of shape (batch, n_steps, d), optional
            Written chunk by chunk (float64); made if None.

        Returns
        -------
        ndarray of shape (batch, n_steps, d), float64
        """
        batch, d = first_frame.shape
        if out is None:
            out = np.empty((batch, n_steps, d), dtype=np.float64)
        state = [h.clone() for h in h0.unbind(0)]
        last_noise = noise(1)[0] if noise is not None else None
        frame = first_frame if last_noise is None else first_frame + last_noise
        out[:, 0] = frame.cpu().numpy()
        # With residual the fed input accumulates, so W_ih x is carried along.
        carried = frame @ self.layers[0].weight_ih.t() if self.residual else None
        done = 1
        while done < n_steps:
            k = min(chunk_length, n_steps - done)
            produced_noise = fed_noise = None
            if noise is not None:
                produced_noise = noise(k)
                # Step j consumes the frame before the one it produces.
                fed_noise = torch.cat([last_noise[None], produced_noise[:-1]])
                last_noise = produced_noise[-1]
            tops = self._recur(state, k, fed_noise, produced_noise, carried)
            frames = self._frames(tops, produced_noise, frame)
            frame = frames[-1]
            out[:, done : done + k] = frames.transpose(0, 1).cpu().numpy()
            done += k
        return out

    def _frames(self, states, noise, previous):
        """Frames from the top states of a chunk (k, batch, H) in one product."""
        frames = torch.matmul(states, self.readout_weight.t()).add_(self.readout_bias)
        if noise is not None:
            frames += noise
        if self.residual:
            frames = torch.cumsum(frames, dim=0).add_(previous)
        return frames

    def _recur(self, state, k, fed_noise, produced_noise, carried):
        """Advance ``state`` (a list of per-layer states) ``k`` steps in place.

        Step j consumes a frame, made from the top state before it (or, with
        residual, carried in ``carried``, updated in place), and returns the
        top state after each step, (k, batch, H).
        """
        top = state[-1]
        tops = top.new_empty((k,) + tuple(top.shape))
        if self.fused:
            self._recur_fused(state[0], tops, fed_noise)
        else:
            self._recur_general(state, tops, fed_noise, produced_noise, carried)
        state[-1] = tops[-1].clone()
        return tops

    def _recur_fused(self, h, tops, eps):
        layer = self.layers[0]
        H = layer.hidden_size
        k, batch = tops.shape[0], tops.shape[1]
        width = self.fused_weight_t.shape[1]
        if eps is None:
            inputs = [self.fused_bias.expand(batch, width)] * k
        else:
            # Each frame's noise reaches the next step through W_ih.
            shifted = self.fused_bias.expand(k, batch, width).clone()
            cols = self.fused_noise_columns
            shifted[..., :cols] += torch.matmul(eps, layer.weight_ih.t())
            inputs = shifted.unbind(0)
        outputs = tops.unbind(0)
        vector = batch == 1
        if vector:
            # One sequence: matrix-vector products, a little cheaper per call.
            h, outputs = h[0], tops[:, 0].unbind(0)
            inputs = [bias[0] for bias in inputs]
        fused = _product(self.fused_weight, self.fused_weight_t, vector)
        if layer.cell == "paper":
            weight_h = layer.recurrent["h"]
            recurrent_h = _product(weight_h, weight_h.t(), vector)
        pre = h.new_empty(h.shape[:-1] + (width,))
        if layer.cell == "tanh":
            for bias, h_new in zip(inputs, outputs):
                fused(bias, h, h_new).tanh_()
                h = h_new
            return
        if layer.cell == "gru":
            # pre: [r, z] pre-activations | input part of n | recurrent part of n
            gates, r = pre[..., : 2 * H], pre[..., :H]
            z, n_in, n_rec = pre[..., H : 2 * H], pre[..., 2 * H : 3 * H], pre[..., 3 * H :]
            n = torch.empty_like(h)
            for bias, h_new in zip(inputs, outputs):
                fused(bias, h, pre)
                gates.sigmoid_()
                torch.addcmul(n_in, r, n_rec, out=n).tanh_()
                torch.lerp(n, h, z, out=h_new)  # (1 - z) n + z h
                h = h_new
            return
        # The paper's GRU: pre is [z, r] pre-activations | input part of h~.
        gates, z, r = pre[..., : 2 * H], pre[..., :H], pre[..., H : 2 * H]
        cand_in = pre[..., 2 * H :]
        rh = torch.empty_like(h)
        cand = torch.empty_like(h)
        for bias, h_new in zip(inputs, outputs):
            fused(bias, h, pre)
            gates.sigmoid_()
            torch.mul(r, h, out=rh)
            recurrent_h(cand_in, rh, cand).tanh_()
            torch.lerp(h, cand, z, out=h_new)  # (1 - z) h + z h~
            h = h_new

    def _recur_general(self, state, tops, fed_noise, produced_noise, carried):
        """Several layers or residual: the folded input map is a product of its own."""
        first = self.layers[0]
        fold_t = self.fold_weight.t()
        w_ih_t = first.weight_ih.t()
        if self.residual:
            noise = produced_noise
        else:
            noise = fed_noise
        noise_in = torch.matmul(noise, w_ih_t).unbind(0) if noise is not None else None
        for j, top in enumerate(tops.unbind(0)):
            if self.residual:
                projected = carried + first.bias_ih
            else:
                # The fed frame's projection, from the top state that made it.
                projected = torch.addmm(self.fold_bias, state[-1], fold_t)
                if noise_in is not None:
                    projected += noise_in[j]
            for i, layer in enumerate(self.layers):
                if i > 0:
                    projected = torch.addmm(layer.bias_ih, state[i - 1], layer.weight_ih.t())
                state[i] = _cell_step(layer, projected, state[i])
            top.copy_(state[-1])
            if self.residual:
                # The next fed frame adds the readout of the new state (and its noise).
                carried.addmm_(state[-1], fold_t).add_(self.fold_bias)
                if noise_in is not None:
                    carried += noise_in[j]


def _product(weight, weight_t, vector):
    """``product(bias, h, out)``: ``out = bias + h @ weight.t()``.

    ``weight_t`` is ``weight.t()``, each in the layout its product reads
    fastest. ``vector``: ``h`` has shape (H,), a matrix-vector product;
    otherwise ``h`` is (batch, H).
    """
    if vector:
        return lambda bias, h, out: torch.addmv(bias, weight, h, out=out)
    return lambda bias, h, out: torch.addmm(bias, h, weight_t, out=out)


def _cell_step(layer, projected, h):
    """One step of ``layer`` from its input projection (biases included)."""
    H = layer.hidden_size
    rec = layer.recurrent
    if layer.cell == "tanh":
        return torch.tanh(torch.addmm(rec["b"], h, rec["w"].t()).add_(projected))
    if layer.cell == "gru":
        recurrent = torch.addmm(rec["b"], h, rec["w"].t())
        rz = torch.sigmoid(projected[:, : 2 * H] + recurrent[:, : 2 * H])
        n = torch.tanh(torch.addcmul(projected[:, 2 * H :], rz[:, :H], recurrent[:, 2 * H :]))
        return torch.lerp(n, h, rz[:, H:])
    zr = torch.sigmoid(torch.addmm(projected[:, : 2 * H], h, rec["zr"].t()))
    cand = torch.tanh(torch.addmm(projected[:, 2 * H :], zr[:, H:] * h, rec["h"].t()))
    return torch.lerp(h, cand, zr[:, :H])
