"""Minibatch training of a :class:`~skgru._nn.network.SequenceNetwork`.

The loss is computed in standardised units: the network's output is
``offset + scale * z`` (plus the input with ``residual``), so the error
``(output - target) / scale`` is ``z`` less the standardised target, and one
learning rate suits targets of any scale. It is the mean squared error (or
its Huber form, linear beyond ``huber_epsilon``), or for a Gaussian output
the mean negative log-likelihood, which in these units differs from the one
in the targets' units by a constant only.
"""

import math

import numpy as np
import torch

from . import devices
from .deviations import Deviations
from .network import mixture_draw

_HALF_LOG_TWO_PI = 0.5 * math.log(2.0 * math.pi)


class DivergenceError(ValueError):
    """The training loss became NaN or infinite."""


def make_optimizer(module, *, learning_rate, solver="adam", momentum=0.9, alpha=0.0, state=None):
    """Adam or SGD (with ``momentum``) over ``module``'s parameters.

    ``alpha`` is the L2 penalty (weight decay). ``state``, an optimiser state
    dict of the same solver, restores the moments of an earlier fit while the
    hyper-parameters given here take effect.
    """
    if solver == "sgd":
        optimizer = torch.optim.SGD(
            module.parameters(), lr=learning_rate, momentum=momentum, weight_decay=alpha
        )
    else:
        optimizer = torch.optim.Adam(module.parameters(), lr=learning_rate, weight_decay=alpha)
    if state is not None:
        optimizer.load_state_dict(state)
        for group in optimizer.param_groups:
            group["lr"] = learning_rate
            group["weight_decay"] = alpha
            if solver == "sgd":
                group["momentum"] = momentum
    return optimizer


class Trainer:
    """Gradient steps over padded, masked minibatches of training samples.

    Parameters
    ----------
    module : SequenceNetwork
        Its output buffers (the targets' offset and scale) are read once, here.
    inputs, targets : ndarray of shape (n, length, d_in) and (n, length, d_out)
    mask : ndarray of shape (n, length)
        1 where a target is real, 0 on padding and on steps without a target.
    optimizer : torch.optim.Optimizer
        Over ``module``'s parameters (see :func:`make_optimizer`).
    generator : torch.Generator
        Source of the input noise and of the rollouts' starting steps.
    max_grad_norm : float or None, default=None
        Clip of the gradient's global norm; None does not clip.
    input_noise : float, default=0.0
        Standard deviation of Gaussian noise added to the inputs while training.
    rollout_steps : int, default=0
        Next-step training only (targets are the inputs one step ahead): each
        training batch also generates this many steps from the model's own
        outputs, from a random step of the window, and adds their error to
        the loss (for a Gaussian network, the error of its means: its
        deviations learn from the teacher-forced steps). 0 trains with
        teacher forcing alone.
    rollout_weight : float, default=1.0
        Weight of each generated step's error in the loss, relative to a
        teacher-forced step's.
    rollout_noise_scale : float, default=0.0
        Gaussian networks only: each frame a rollout feeds back is drawn
        around its mean from the network's distribution, the draw's offset
        from the mean times this scale (as ``sample``'s ``noise_scale``); 0
        feeds back the means. The offset is drawn without gradient: the
        means learn to recover from draws of the network's own spread.
    rollout_noise_correlation : float, default=0.0
        The correlation of each draw's standard normal deviation with the
        one before it along a rollout (see
        :class:`~skgru._nn.deviations.Deviations`); 0 draws each on its own.
    burn_in : int, default=0
        The first steps of every training sample that the network runs
        through without their targets counting in the loss (at most half of
        a sample's steps with a target), so that it learns to predict from
        a state that has seen some of the sample, as it does after a seed.
    huber_epsilon : float or None, default=None
        A network without a Gaussian output: its loss per value is the
        squared error up to this many standard deviations of the targets
        and linear beyond (twice torch's Huber loss, so it is the squared
        error below the threshold and its slope is continuous), so that a
        few outlying values cannot dominate the loss. None: the squared
        error throughout.
    ema_momentum : float, default=0.0
        Momentum of an exponential moving average of the weights, updated
        after every optimiser step; 0 keeps no average. Between epochs the
        module holds the average (what validation, the kept snapshots and
        the fitted model see), and each epoch trains on from the raw weights.
        The average starts at the weights after the first update (as
        ``torch.optim.swa_utils.AveragedModel`` does).
    """

    def __init__(
        self,
        module,
        inputs,
        targets,
        mask,
        *,
        optimizer,
        generator,
        max_grad_norm=None,
        input_noise=0.0,
        rollout_steps=0,
        rollout_weight=1.0,
        rollout_noise_scale=0.0,
        rollout_noise_correlation=0.0,
        burn_in=0,
        huber_epsilon=None,
        ema_momentum=0.0,
    ):
        self.module = module
        self.huber_epsilon = None if huber_epsilon is None else float(huber_epsilon)
        self.optimizer = optimizer
        self.generator = generator
        self.max_grad_norm = max_grad_norm
        self.input_noise = float(input_noise)
        self.rollout_steps = int(rollout_steps)
        self.rollout_weight = float(rollout_weight)
        self.rollout_noise_scale = float(rollout_noise_scale)
        if self.rollout_noise_scale and not module.gaussian:
            raise ValueError("rollout_noise_scale above 0 needs a Gaussian network")
        # Each rollout's draws carry over along it: a fresh Deviations per rollout.
        self._rollout_correlation = None
        if self.rollout_noise_scale and rollout_noise_correlation:
            rho = float(rollout_noise_correlation)
            dtype = next(module.parameters()).dtype
            self._rollout_correlation = torch.full(
                (module.output_size,), rho, dtype=dtype, device="cpu"
            )
        self.ema_momentum = float(ema_momentum)
        # The moving average, and the raw weights while the module holds it.
        self._average = None
        self._raw = None
        param = next(module.parameters())
        as_tensor = lambda a: torch.tensor(a, dtype=param.dtype, device=param.device)  # noqa: E731
        # torch.tensor copies, so read-only or memory-mapped input is fine.
        self.real_steps = RealSteps(module, inputs, targets, mask)
        self.inputs = _without_steps_after(self.real_steps.inputs, self.real_steps.ends)
        self.mask = as_tensor(mask)
        with torch.no_grad():
            self.standardised_targets = (
                (as_tensor(targets) - module.output_offset)
                / module.output_scale
                * self.mask.unsqueeze(-1)
            )
        # Batches are cut after their last real target.
        self.ends = self.real_steps.ends
        # Samples with a target at every step (the usual case) batch without a mask.
        self.complete = self.real_steps.real.all(axis=1)
        self.burn_in = int(burn_in)
        self.training_mask = self._burnt_in(self.mask) if self.burn_in else None

    def _burnt_in(self, mask):
        """``mask`` without each sample's first ``burn_in`` steps (at most half its targets)."""
        first = torch.as_tensor(np.minimum(self.burn_in, self.ends // 2), device=mask.device)
        before = torch.arange(mask.shape[1], device=mask.device) < first.unsqueeze(1)
        return mask.masked_fill(before, 0.0)

    def _batch(self, index, training=False):
        """Inputs, standardised targets and mask (None when every step counts).

        ``training``: the mask also leaves out the burn-in steps.
        """
        idx = torch.as_tensor(index, device=self.inputs.device)
        burn_in = training and self.training_mask is not None
        if bool(self.complete[index].all()):
            mask = self.training_mask[idx] if burn_in else None
            return self.inputs[idx], self.standardised_targets[idx], mask
        length = int(self.ends[index].max())
        mask = self.training_mask if burn_in else self.mask
        return (
            self.inputs[idx, :length],
            self.standardised_targets[idx, :length],
            mask[idx, :length],
        )

    def _noisy(self, x):
        if not self.input_noise:
            return x
        eps = torch.randn(x.shape, generator=self.generator, dtype=x.dtype, device="cpu")
        return x + self.input_noise * eps.to(x.device)

    def _relative_to(self, standardised_target, x):
        """The standardised target of a residual network, whose output adds ``residual_base(x)``."""
        if not self.module.residual:
            return standardised_target
        return standardised_target - self.module.residual_base(x) / self.module.output_scale

    def batch_loss(self, index, noise=False):
        """The loss of samples ``index``, in standardised units, over their real steps.

        The mean squared error (its Huber form with ``huber_epsilon``), or
        for a Gaussian network the mean negative log-likelihood.

        ``noise`` marks a training batch: input noise and rollouts apply.
        Returns the loss tensor and the number of target values it averages.
        """
        x, target, mask = self._batch(index, training=noise)
        if noise:
            x = self._noisy(x)
        if noise and self.rollout_steps and self.rollout_weight and x.shape[1] > 1:
            output, target, mask = self._with_rollout(x, target, mask)
        else:
            output = self.module.standardised(x)[0]
            target = self._relative_to(target, x)
        if self.module.gaussian:
            return _masked_mean(_gaussian_nll(self.module, output, target), mask)
        if self.huber_epsilon is None:
            if mask is None:
                return torch.nn.functional.mse_loss(output, target), float(target.numel())
            return _masked_mean((output - target) ** 2, mask)
        # Twice torch's Huber loss: the squared error up to epsilon.
        reduction = "mean" if mask is None else "none"
        values = 2.0 * torch.nn.functional.huber_loss(
            output, target, reduction=reduction, delta=self.huber_epsilon
        )
        if mask is None:
            return values, float(target.numel())
        return _masked_mean(values, mask)

    def _with_rollout(self, x, target, mask):
        """Teacher-forced outputs, then a rollout from a random step, with their targets.

        The rollout starts at step ``p``: its first input is the prediction of
        ``x[p]`` made from the real frames before it, and each output is fed
        back, so the model learns to correct its own errors rather than only
        the real frames' (exposure bias).
        """
        network = self.module
        length = x.shape[1]
        k = min(self.rollout_steps, length - 1)
        p = int(torch.randint(1, length - k + 1, (1,), generator=self.generator, device="cpu"))
        head, h = network.standardised(x[:, :p])
        tail, _ = network.standardised(x[:, p:], h)
        outputs = [head, tail]
        targets = [self._relative_to(target, x)]
        deviations = self._rollout_deviations()
        frame = self._fed_back(self._means_only(head[:, -1:]), x[:, p - 1 : p], deviations)
        for step in range(p, p + k):
            output, h = network.standardised(frame, h)
            output = self._means_only(output)
            outputs.append(output)
            targets.append(self._relative_to(target[:, step : step + 1], frame))
            frame = self._fed_back(output, frame, deviations)
        if mask is None and self.rollout_weight != 1.0:
            mask = torch.ones(x.shape[:2], dtype=x.dtype, device=x.device)
        if mask is not None:
            # The mask doubles as each step's weight in the masked mean.
            mask = torch.cat([mask, self.rollout_weight * mask[:, p : p + k]], dim=1)
        return torch.cat(outputs, dim=1), torch.cat(targets, dim=1), mask

    def _rollout_deviations(self):
        """The stream of a rollout's correlated deviations, or None to draw each on its own."""
        if self._rollout_correlation is None:
            return None
        return Deviations(self._rollout_correlation, self.generator)

    def _fed_back(self, output, x, deviations=None):
        """The frame that a rollout feeds back after ``output``, predicted at input ``x``.

        The mean, or with ``rollout_noise_scale`` a draw around it: the
        network then learns to go on from frames like those that ``sample``
        feeds back, its own draws, and not only from its means. The draw's
        offset carries no gradient, so the deviations still learn from the
        teacher-forced steps alone. ``deviations`` (of
        :meth:`_rollout_deviations`) correlates the draws along the rollout.
        """
        network = self.module
        mean = network.from_standardised(output, x)
        if not self.rollout_noise_scale:
            return mean
        with torch.no_grad():
            eps = None
            if deviations is not None:
                eps = deviations.draw(mean.shape, mean.dtype, mean.device)
            if network.is_mixture:
                draw = mixture_draw(network, network.mixture(output), x, self.generator, eps=eps)
                offset = draw - mean
            else:
                std = network.standardised_std(output) * network.output_scale
                if eps is None:
                    eps = torch.randn(
                        mean.shape, generator=self.generator, dtype=mean.dtype, device="cpu"
                    )
                offset = std * eps.to(mean.device)
        return mean + self.rollout_noise_scale * offset

    def _means_only(self, output):
        """A generated step's output, through which only the means learn.

        A Gaussian network's deviations (and a mixture's weights, which also
        shape the mean that is fed back) learn from the teacher-forced steps
        alone: they stay the spread of the next frame given real frames,
        which is what sampling draws each frame from. Learnt on generated
        steps too, they would also cover the rollout's drift, and sampling
        with them would add that drift at every step.
        """
        if not self.module.gaussian:
            return output
        # A mixture's means come first too, then its deviations and weights,
        # which also learn from the teacher-forced steps alone.
        n = self.module.output_size * self.module.n_components
        return torch.cat([output[..., :n], output[..., n:].detach()], dim=-1)

    def set_learning_rate(self, learning_rate):
        for group in self.optimizer.param_groups:
            group["lr"] = learning_rate

    def train_epoch(self, order, batch_size):
        """One pass over the samples in ``order``; returns the mean loss."""
        module = self.module
        module.train()
        self._load_raw_weights()
        total, count = 0.0, 0.0
        for start in range(0, len(order), batch_size):
            loss, weight = self.batch_loss(order[start : start + batch_size], noise=True)
            value = loss.item()
            if not math.isfinite(value):
                raise DivergenceError("loss is not finite")
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if self.max_grad_norm is not None:
                torch.nn.utils.clip_grad_norm_(module.parameters(), self.max_grad_norm)
            self.optimizer.step()
            self._update_average()
            total += value * weight
            count += weight
        # A finite loss can still be followed by a step to non-finite weights;
        # one check over all of them costs three operations, not two a tensor.
        weights = torch.cat([p.detach().reshape(-1) for p in module.parameters()])
        if not bool(torch.isfinite(weights).all()):
            raise DivergenceError("weights are not finite")
        self._load_average()
        return total / count

    def _update_average(self):
        if not self.ema_momentum:
            return
        params = [p.detach() for p in self.module.parameters()]
        if self._average is None:
            self._average = [p.clone() for p in params]
            return
        with torch.no_grad():
            for average, p in zip(self._average, params):
                average.lerp_(p, 1.0 - self.ema_momentum)

    def _load_average(self):
        """Put the average in the module, keeping the raw weights to train on."""
        if self._average is None:
            return
        self._raw = devices.snapshot(self.module)
        with torch.no_grad():
            for p, average in zip(self.module.parameters(), self._average):
                p.copy_(average)

    def hold_average(self):
        """Put the average in the module if it holds the raw weights (an epoch cut short)."""
        if self._raw is None:
            self._load_average()

    def _load_raw_weights(self):
        if self._raw is None:
            return
        # In place, so the optimiser's references to the parameters hold.
        self.module.load_state_dict(self._raw)
        self._raw = None

    def predict_real_steps(self, index, batch_size):
        """:meth:`RealSteps.predict` on the training samples ``index``."""
        return self.real_steps.predict(index, batch_size)


class RealSteps:
    """A network's predictions at the real target steps of fixed samples.

    For the validation score and the training residuals: a forward pass in
    the training dtype, without noise, in batches cut after their last target.
    """

    def __init__(self, module, inputs, targets, mask):
        param = next(module.parameters())
        self.module = module
        self.inputs = torch.tensor(inputs, dtype=param.dtype, device=param.device)
        self.targets = np.asarray(targets)
        self.real = np.asarray(mask) > 0
        # One past the last real target of each sample.
        self.ends = self.real.shape[1] - np.argmax(self.real[:, ::-1], axis=1)

    def __len__(self):
        return self.real.shape[0]

    def predict(self, index, batch_size):
        """Outputs and targets at the real steps of samples ``index``.

        Returns two float64 arrays of shape (n_real_steps, d_out), in the order
        of ``index`` and of the steps: the outputs of the current weights and
        the targets as given.
        """
        predictions = []
        with torch.no_grad():
            for rows, length, x in self._batches(index, batch_size):
                out = self.module(x)[0].cpu().numpy()
                predictions.append(out[self.real[rows, :length]])
        real = self.real[index]
        return np.concatenate(predictions).astype(np.float64), self.targets[index][real]

    def standardised_errors(self, index, batch_size):
        """Each real target less its predicted mean, for samples ``index``, batch by batch.

        In units of the predicted standard deviation for a Gaussian network
        (a mixture's whole standard deviation), else as they are. Yields
        float64 arrays of shape (batch, steps, d_out), NaN at every step that
        is not a real target, so that consecutive steps stay in place.
        """
        for rows, length, x in self._batches(index, batch_size):
            with torch.no_grad():
                if self.module.gaussian:
                    mean, std, _ = self.module.forward_distribution(x)
                    mean, std = mean.cpu().numpy(), std.cpu().numpy()
                else:
                    mean, std = self.module(x)[0].cpu().numpy(), 1.0
            error = (self.targets[rows, :length] - mean) / std
            yield np.where(self.real[rows, :length, None], error, np.nan)

    def _batches(self, index, batch_size):
        """``(rows, length, inputs)`` of samples ``index`` in batches, cut after their last target.

        Puts the network in eval mode; the caller runs it without gradients.
        """
        self.module.eval()
        for start in range(0, len(index), batch_size):
            rows = index[start : start + batch_size]
            length = int(self.ends[rows].max())
            yield (
                rows,
                length,
                self.inputs[torch.as_tensor(rows, device=self.inputs.device), :length],
            )

    def predict_change(self, index, batch_size):
        """:meth:`predict` relative to the input, for a residual network.

        A residual network learns the change from its input: its outputs and
        the targets less the input at each real step, in the targets' units
        (as :meth:`predict` for other networks). Returns two float64 arrays of
        shape (n_real_steps, d_out).
        """
        predictions, targets = self.predict(index, batch_size)
        if not self.module.residual:
            return predictions, targets
        real = self.real[index]
        inputs = self.inputs[torch.as_tensor(index, device=self.inputs.device)]
        # The change from the input itself, whatever pull the network adds:
        # the score of a fit does not depend on its mean reversion.
        base = inputs.cpu().numpy().astype(np.float64)[real]
        return predictions - base, targets - base


def _gaussian_nll(network, output, target):
    """Negative log-density of each standardised target under the network's Gaussian.

    A mixture's density is of a step's whole target vector: its negative log
    is shared out equally among the step's values, so that the loss stays a
    mean per target value as for one Gaussian.
    """
    if network.is_mixture:
        log_weights, means, stds = network.mixture(output)
        z = (target.unsqueeze(-2) - means) / stds
        per_component = (-0.5 * z**2 - torch.log(stds) - _HALF_LOG_TWO_PI).sum(dim=-1)
        per_step = -torch.logsumexp(log_weights + per_component, dim=-1, keepdim=True)
        return (per_step / target.shape[-1]).expand_as(target)
    mean = output[..., : network.output_size]
    std = network.standardised_std(output)
    return 0.5 * ((target - mean) / std) ** 2 + torch.log(std) + _HALF_LOG_TWO_PI


def _without_steps_after(inputs, ends):
    """``inputs`` with 0 at and after each sample's ``end`` (one past its last target).

    Those steps (a sequence's held-out tail, or padding) are never trained
    on, but a batch runs to the end of its longest sample, and a value there
    that overflows in the network would turn the whole loss into NaN (a
    masked NaN is still NaN). The steps before are unchanged: the layers
    only look back.
    """
    beyond = torch.arange(inputs.shape[1], device=inputs.device) >= torch.as_tensor(
        ends, device=inputs.device
    ).unsqueeze(1)
    if not bool(beyond.any()):
        return inputs
    return inputs.masked_fill(beyond.unsqueeze(-1), 0.0)


def _masked_mean(values, mask):
    """The mean of per-value ``values`` over the steps where ``mask`` is set.

    ``mask`` None means every step. Returns the mean and the number of values.
    """
    if mask is None:
        return values.mean(), float(values.numel())
    weight = float(mask.sum()) * values.shape[-1]
    return (values * mask.unsqueeze(-1)).sum() / weight, weight
