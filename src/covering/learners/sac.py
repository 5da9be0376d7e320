"""Soft actor-critic (Haarnoja et al. 2018), DIAYN's skill learner: discrete actions (Pinball's
five thrusts; Christodoulou 2019) and continuous ones (the point robot; a tanh Gaussian).

For a batch (s, a, r, d, s'), with d the discount to s' (0 when s' is terminal):

    V(s')   = E_{a' ~ pi(s')} [min_j Q_target_j(s', a') - alpha log pi(a' | s')]
    y       = r + d V(s')
    Qs:     minimise (Q_j(s, a) - y)^2, j = 1, 2
    policy: minimise E_{a ~ pi(s)} [alpha log pi(a | s) - min_j Q_j(s, a)]
    alpha:  minimise -log(alpha) (log pi(a | s) + H_target)   (discrete, when learned)
    targets <- (1 - tau) targets + tau online

Discrete actions take the expectations exactly, over the categorical policy; continuous ones
draw one reparameterised action. Every random draw comes from the generators handed in, so
one seed gives one run.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from covering.config.diayn import SACConfig
from covering.nets import ScaledInput, TargetNetwork, adam, mlp, reset_parameters

LOG_STD_RANGE = (-5.0, 2.0)


def soft_value(probs: torch.Tensor, log_probs: torch.Tensor, q: torch.Tensor,
               alpha: torch.Tensor | float) -> torch.Tensor:
    """V(s) = sum_a pi(a | s) (Q(s, a) - alpha log pi(a | s)) over a categorical policy."""
    return (probs * (q - alpha * log_probs)).sum(-1)


def categorical_draw(probs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One action per row of unnormalised probabilities (N, A), drawn with `rng`."""
    cumulative = np.asarray(probs).cumsum(1)
    draws = rng.random((len(cumulative), 1)) * cumulative[:, -1:]
    return np.minimum((draws > cumulative).sum(1), cumulative.shape[1] - 1)


def tanh_gaussian_log_prob(pre_tanh: torch.Tensor, mean: torch.Tensor,
                           log_std: torch.Tensor) -> torch.Tensor:
    """log pi(a | s) of a = tanh(u), u ~ N(mean, exp(log_std)^2), summed over action
    dimensions, with the change of variables log(1 - tanh(u)^2) (Haarnoja et al. 2018, Eq. 21)
    written stably as 2 (log 2 - u - softplus(-2u))."""
    normal = -0.5 * ((pre_tanh - mean) / log_std.exp()) ** 2 - log_std - 0.5 * math.log(2 * math.pi)
    squash = 2 * (math.log(2) - pre_tanh - nn.functional.softplus(-2 * pre_tanh))
    return (normal - squash).sum(-1)


class TwinQ(nn.Module):
    """Two Q networks over the scaled input (and, for continuous actions, the action)."""

    def __init__(self, low, high, action_dim: int, out_dim: int, hidden: tuple[int, ...]):
        super().__init__()
        self.scale = ScaledInput(low, high)
        self.q1 = mlp(self.scale.dim + action_dim, hidden, out_dim)
        self.q2 = mlp(self.scale.dim + action_dim, hidden, out_dim)

    def forward(self, obs: torch.Tensor, action: torch.Tensor | None = None):
        x = self.scale(obs) if action is None else torch.cat([self.scale(obs), action], 1)
        return self.q1(x), self.q2(x)


class SAC:
    """What both action kinds share: twin Qs and their targets, the optimisers, alpha, the
    update of the Qs and of the targets; the subclasses give the policy."""

    def __init__(self, low: np.ndarray, high: np.ndarray, action_dim: int, q_outputs: int,
                 policy_outputs: int, config: SACConfig, generator: torch.Generator):
        self.config = config
        self.policy = nn.Sequential(ScaledInput(low, high),
                                    mlp(len(low), config.hidden, policy_outputs))
        self.q = TwinQ(low, high, action_dim, q_outputs, config.hidden)
        for net in (self.policy, self.q):
            reset_parameters(net, generator)
        self._target = TargetNetwork(self.q)
        self.policy_optimiser = adam(self.policy.parameters(), config.lr)
        self.q_optimiser = adam(self.q.parameters(), config.lr)
        self.log_alpha = torch.tensor(math.log(config.alpha), requires_grad=True)
        self.alpha_optimiser = adam([self.log_alpha], config.lr)
        self.updates = 0

    @property
    def input_dim(self) -> int:
        return self.policy[0].dim

    def checked(self, obs: np.ndarray) -> torch.Tensor:
        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim != 2 or obs.shape[1] != self.input_dim:
            raise ValueError(f"expected inputs of shape (N, {self.input_dim}), got {obs.shape}")
        return torch.as_tensor(obs)

    def step_q(self, predicted: tuple[torch.Tensor, torch.Tensor], target: torch.Tensor) -> float:
        loss = sum(nn.functional.mse_loss(q, target) for q in predicted)
        self.q_optimiser.zero_grad(set_to_none=True)
        loss.backward()
        self.q_optimiser.step()
        return float(loss.detach())

    def step_policy(self, loss: torch.Tensor) -> float:
        self.policy_optimiser.zero_grad(set_to_none=True)
        loss.backward()
        self.policy_optimiser.step()
        return float(loss.detach())

    def step_alpha(self, entropy: torch.Tensor, target_entropy: float) -> None:
        loss = self.log_alpha * (entropy.detach() - target_entropy).mean()
        self.alpha_optimiser.zero_grad(set_to_none=True)
        loss.backward()
        self.alpha_optimiser.step()

    def finish_update(self) -> None:
        self._target.track(self.config.tau)
        self.updates += 1

    def nets(self) -> dict[str, nn.Module]:
        return {"policy": self.policy, "q": self.q, "q_target": self._target.net}


class DiscreteSAC(SAC):
    """SAC over `n_actions` discrete actions: a categorical policy and Q(s, .) heads."""

    def __init__(self, low: np.ndarray, high: np.ndarray, n_actions: int,
                 config: SACConfig = SACConfig(), *, generator: torch.Generator):
        super().__init__(low, high, 0, n_actions, n_actions, config, generator)
        self.n_actions = n_actions
        self.learn_alpha = config.target_entropy > 0
        self.target_entropy = config.target_entropy * math.log(n_actions)

    def probabilities(self, obs: np.ndarray) -> np.ndarray:
        """pi(. | s) for a batch of inputs, (N, n_actions)."""
        with torch.no_grad():
            return torch.softmax(self.policy(self.checked(obs)), -1).numpy().astype(np.float64)

    def sample(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One action per input, drawn from pi(. | s) with `rng`."""
        return categorical_draw(self.probabilities(obs), rng)

    def update(self, obs, action, reward, discount, next_obs,
               generator: torch.Generator | None = None) -> dict[str, float]:
        """One update on a minibatch of tensors (module docstring); the expectations are
        exact, so `generator` is unused."""
        alpha = self.log_alpha.exp().detach()
        with torch.no_grad():
            logits = self.policy(next_obs)
            q1, q2 = self._target.net(next_obs)
            target = reward + discount * soft_value(torch.softmax(logits, -1),
                                                    torch.log_softmax(logits, -1),
                                                    torch.minimum(q1, q2), alpha)
        q1, q2 = self.q(obs)
        chosen = action.long()[:, None]
        q_loss = self.step_q((q1.gather(1, chosen)[:, 0], q2.gather(1, chosen)[:, 0]), target)
        q_min = torch.minimum(q1, q2).detach()
        logits = self.policy(obs)
        probs, log_probs = torch.softmax(logits, -1), torch.log_softmax(logits, -1)
        policy_loss = self.step_policy(-soft_value(probs, log_probs, q_min, alpha).mean())
        entropy = -(probs * log_probs).sum(-1)
        if self.learn_alpha:
            self.step_alpha(entropy, self.target_entropy)
        self.finish_update()
        return {"q_loss": q_loss, "policy_loss": policy_loss,
                "entropy": float(entropy.mean().detach()), "alpha": float(alpha)}


class GaussianSAC(SAC):
    """SAC over a box of continuous actions: a tanh Gaussian policy, scaled to the box, and
    Q(s, a) networks; alpha fixed (the reference DIAYN's entropy scale)."""

    def __init__(self, low: np.ndarray, high: np.ndarray, action_low: np.ndarray,
                 action_high: np.ndarray, config: SACConfig = SACConfig(), *,
                 generator: torch.Generator):
        action_low, action_high = (np.asarray(b, np.float32) for b in (action_low, action_high))
        if np.any(action_high <= action_low):
            raise ValueError(f"action_high must exceed action_low, got {action_low} and "
                             f"{action_high}")
        dim = len(action_low)
        super().__init__(low, high, dim, 1, 2 * dim, config, generator)
        self.action_centre = torch.as_tensor((action_low + action_high) / 2)
        self.action_half = torch.as_tensor((action_high - action_low) / 2)

    def distribution(self, inputs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mean, log_std = self.policy(inputs).chunk(2, -1)
        return mean, log_std.clamp(*LOG_STD_RANGE)

    def draw(self, inputs: torch.Tensor, noise: torch.Tensor):
        """A reparameterised action in [-1, 1]^dim from standard normal `noise`, and its log
        probability."""
        mean, log_std = self.distribution(inputs)
        pre_tanh = mean + log_std.exp() * noise
        return torch.tanh(pre_tanh), tanh_gaussian_log_prob(pre_tanh, mean, log_std)

    def to_box(self, unit: torch.Tensor) -> torch.Tensor:
        return self.action_centre + self.action_half * unit

    def sample(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One action per input, drawn from the policy with `rng`."""
        inputs = self.checked(obs)
        noise = torch.as_tensor(rng.standard_normal((len(inputs), len(self.action_half))),
                                dtype=torch.float32)
        with torch.no_grad():
            return self.to_box(self.draw(inputs, noise)[0]).numpy().astype(np.float64)

    def update(self, obs, action, reward, discount, next_obs,
               generator: torch.Generator) -> dict[str, float]:
        """One update on a minibatch of tensors (module docstring); the reparameterised
        draws come from `generator`."""
        alpha = self.config.alpha
        unit_action = (action - self.action_centre) / self.action_half
        with torch.no_grad():
            next_unit, next_log_prob = self.draw(
                next_obs, torch.randn((len(next_obs), len(self.action_half)), generator=generator))
            q1, q2 = self._target.net(next_obs, next_unit)
            target = reward + discount * (torch.minimum(q1, q2)[:, 0] - alpha * next_log_prob)
        q1, q2 = self.q(obs, unit_action)
        q_loss = self.step_q((q1[:, 0], q2[:, 0]), target)
        unit, log_prob = self.draw(obs, torch.randn((len(obs), len(self.action_half)),
                                                    generator=generator))
        self.q.requires_grad_(False)
        q_min = torch.minimum(*self.q(obs, unit))[:, 0]
        self.q.requires_grad_(True)
        policy_loss = self.step_policy((alpha * log_prob - q_min).mean())
        self.finish_update()
        return {"q_loss": q_loss, "policy_loss": policy_loss,
                "entropy": float(-log_prob.mean().detach()), "alpha": alpha}
