"""The networks the deep learners share: an MLP, the paper's Atari torso, and PyTorch's default
initialisation drawn from an explicit generator (so one seed gives one network)."""

from __future__ import annotations

import math

import torch
from torch import nn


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


def reset_parameters(net: nn.Module, generator: torch.Generator) -> None:
    """PyTorch's default init of linear and conv layers, drawn from `generator`."""
    for module in net.modules():
        if isinstance(module, nn.Linear | nn.Conv2d):
            nn.init.kaiming_uniform_(module.weight, a=math.sqrt(5), generator=generator)
            fan_in = module.weight[0].numel()
            bound = 1 / math.sqrt(fan_in)
            nn.init.uniform_(module.bias, -bound, bound, generator=generator)
