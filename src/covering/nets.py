"""The networks the deep learners share: an MLP, the paper's Atari torso, an input scaling, and
PyTorch's default initialisation drawn from an explicit generator (so one seed gives one
network)."""

from __future__ import annotations

import copy
import math

import numpy as np
import torch
from torch import nn


def adam(parameters, lr: float) -> torch.optim.Adam:
    """Adam with its fused CPU kernel: one call per step over all tensors, against a Python
    loop over them (about 4x cheaper for the point tasks' 400 x 400 Q-network)."""
    return torch.optim.Adam(parameters, lr=lr, fused=True)


def mlp(in_dim: int, hidden: tuple[int, ...], out_dim: int, *,
        batch_norm: bool = False) -> nn.Sequential:
    """Linear layers of widths `hidden`, each followed by (batch norm and) ReLU, then a linear
    output."""
    layers, width = [], in_dim
    for h in hidden:
        layers.append(nn.Linear(width, h))
        if batch_norm:
            layers.append(nn.BatchNorm1d(h))
        layers.append(nn.ReLU())
        width = h
    layers.append(nn.Linear(width, out_dim))
    return nn.Sequential(*layers)


def cnn(shape: tuple[int, ...], hidden: tuple[int, ...], out_dim: int) -> nn.Sequential:
    """The paper's Atari torso (32 8x8/4, 64 4x4/2, fc) for large images; 3x3 convs for small.
    Takes (N, C, H, W); `shape` is one image's (H, W, C)."""
    height, width, channels = shape
    if min(height, width) >= 36:
        convs = [nn.Conv2d(channels, 32, 8, stride=4), nn.ReLU(),
                 nn.Conv2d(32, 64, 4, stride=2), nn.ReLU()]
    else:
        convs = [nn.Conv2d(channels, 16, 3, padding=1), nn.ReLU(),
                 nn.Conv2d(16, 32, 3, stride=2, padding=1), nn.ReLU()]
    torso = nn.Sequential(*convs, nn.Flatten())
    with torch.no_grad():
        flat = torso(torch.zeros(1, channels, height, width)).shape[1]
    return nn.Sequential(torso, mlp(flat, hidden, out_dim))


class ScaledInput(nn.Module):
    """Observations in [low, high] to about [-1, 1] (a buffer, so saved with the weights)."""

    def __init__(self, low: np.ndarray, high: np.ndarray):
        super().__init__()
        low, high = np.asarray(low, np.float32), np.asarray(high, np.float32)
        self.register_buffer("centre", torch.as_tensor((low + high) / 2))
        self.register_buffer("half_width", torch.as_tensor(np.maximum((high - low) / 2, 1e-6)))

    @property
    def dim(self) -> int:
        return int(self.centre.shape[0])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return (obs.float() - self.centre) / self.half_width


def numpy_forward(layers: list[nn.Module]):
    """The network `layers` (applied in order: `ScaledInput`, `nn.Linear`, `nn.BatchNorm1d` in
    evaluation mode, `nn.ReLU`) as a numpy function of one float32 observation, for acting:
    a torch call costs tens of microseconds per layer, numpy a few. It reads views of the
    layers' tensors, so in-place updates (optimiser steps, target tracking, loading a state
    dict) show at once; it equals the torch forward up to float32 rounding. The views belong
    to these layers: a deep copy or an unpickled copy of the network needs its own."""
    steps = []
    for layer in layers:
        if isinstance(layer, ScaledInput):
            centre, half = layer.centre.numpy(), layer.half_width.numpy()
            steps.append(lambda x, c=centre, h=half: (x - c) / h)
        elif isinstance(layer, nn.Linear):
            weight, bias = layer.weight.detach().numpy(), layer.bias.detach().numpy()
            steps.append(lambda x, w=weight, b=bias: x @ w.T + b)
        elif isinstance(layer, nn.BatchNorm1d):
            mean, var = layer.running_mean.numpy(), layer.running_var.numpy()
            weight, bias = layer.weight.detach().numpy(), layer.bias.detach().numpy()
            steps.append(lambda x, m=mean, v=var, w=weight, b=bias, e=layer.eps:
                         (x - m) / np.sqrt(v + e) * w + b)
        elif isinstance(layer, nn.ReLU):
            steps.append(lambda x: np.maximum(x, 0))
        else:
            raise TypeError(f"numpy_forward cannot run a {type(layer).__name__} layer")

    def forward(obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        for step in steps:
            x = step(x)
        return x

    return forward


class TargetNetwork:
    """A copy of a network that trails it: after every update, target <- (1 - tau) target +
    tau online over the floating tensors (weights, batch-norm statistics), and the integer
    ones (batch-norm counters) copied."""

    def __init__(self, online: nn.Module, net: nn.Module | None = None):
        """`net`: an existing copy to go on trailing `online` with (its shapes must match);
        by default a new copy of `online`."""
        self.net = (copy.deepcopy(online) if net is None else net).eval()
        self.net.requires_grad_(False)
        pairs = list(zip(self.net.state_dict().values(), online.state_dict().values(),
                         strict=True))
        floating = [(t, o) for t, o in pairs if t.dtype.is_floating_point]
        self._tracked, self._tracking = [t for t, _ in floating], [o for _, o in floating]
        self._counters = [(t, o) for t, o in pairs if not t.dtype.is_floating_point]

    @torch.no_grad()
    def track(self, tau: float) -> None:
        torch._foreach_lerp_(self._tracked, self._tracking, tau)
        for tracked, online in self._counters:
            tracked.copy_(online)


@torch.no_grad()
def grow_output(body: nn.Sequential, n_first: int) -> tuple[nn.Linear, nn.Linear]:
    """Give the last (linear) layer of `body` one more output, last, whose weights and bias are
    the mean of its first `n_first` outputs': the new output is their mean in every input, and
    no other output changes. Returns the old layer and its replacement."""
    old = body[-1]
    if not isinstance(old, nn.Linear) or not 1 <= n_first <= old.out_features:
        raise ValueError(f"grow_output needs a linear last layer and 1 <= n_first <= "
                         f"{getattr(old, 'out_features', 0)}")
    new = nn.Linear(old.in_features, old.out_features + 1)
    new.weight[:-1] = old.weight
    new.bias[:-1] = old.bias
    new.requires_grad_(old.weight.requires_grad)
    body[-1] = new
    reset_output(body, old.out_features, n_first)
    return old, new


@torch.no_grad()
def reset_output(body: nn.Sequential, row: int, n_first: int) -> None:
    """Set output `row` of the last (linear) layer of `body` to the mean of its first
    `n_first` outputs (as `grow_output` starts a new one); the other outputs are untouched."""
    last = body[-1]
    last.weight[row] = last.weight[:n_first].mean(0)
    last.bias[row] = last.bias[:n_first].mean(0)


def prefixed_tensors(nets: dict[str, nn.Module]) -> dict[str, torch.Tensor]:
    """The state dicts of `nets` as one flat dict (for one safetensors file), each key led by
    its net's name."""
    return {f"{name}.{key}": value for name, net in nets.items()
            for key, value in net.state_dict().items()}


def load_prefixed_tensors(nets: dict[str, nn.Module], tensors: dict[str, torch.Tensor]) -> None:
    """Load what `prefixed_tensors` wrote back into `nets` (strict: every key must match)."""
    for name, net in nets.items():
        net.load_state_dict({key.removeprefix(f"{name}."): value
                             for key, value in tensors.items() if key.startswith(f"{name}.")})


def reset_parameters(net: nn.Module, generator: torch.Generator) -> None:
    """PyTorch's default init of linear and conv layers, drawn from `generator`."""
    for module in net.modules():
        if isinstance(module, nn.Linear | nn.Conv2d):
            nn.init.kaiming_uniform_(module.weight, a=math.sqrt(5), generator=generator)
            fan_in = module.weight[0].numel()
            bound = 1 / math.sqrt(fan_in)
            nn.init.uniform_(module.bias, -bound, bound, generator=generator)
