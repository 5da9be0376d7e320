"""A replay of transitions for the deep learners online: fixed-size tensors, the oldest
overwritten first, uniform minibatches from an explicit generator."""

from __future__ import annotations

import numpy as np
import torch


class Replay:
    """`capacity` rows of named fields, each a tensor of the given shape and dtype per row
    (e.g. {"obs": ((3,), torch.float32), "action": ((), torch.int64)})."""

    def __init__(self, capacity: int, fields: dict[str, tuple[tuple[int, ...], torch.dtype]]):
        if capacity < 1:
            raise ValueError(f"a replay needs capacity >= 1, got {capacity}")
        self.capacity, self.size, self._next = capacity, 0, 0
        self.stored = 0   # rows added in all, overwritten ones included
        self._tensors = {name: torch.zeros((capacity, *shape), dtype=dtype)
                         for name, (shape, dtype) in fields.items()}

    def add(self, **row) -> None:
        """Store one row (every field, as numbers or arrays)."""
        i = self._next
        for name, tensor in self._tensors.items():
            tensor[i] = torch.as_tensor(row[name])
        self._next = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        self.stored += 1

    def extend(self, **rows) -> None:
        """Store a batch of rows (every field, first axis the batch), as `add` would one at a
        time."""
        n = len(next(iter(rows.values())))
        if n > self.capacity:
            raise ValueError(f"a batch of {n} rows exceeds the replay's capacity "
                             f"{self.capacity}")
        where = (self._next + torch.arange(n)) % self.capacity
        for name, tensor in self._tensors.items():
            tensor[where] = torch.as_tensor(np.asarray(rows[name]), dtype=tensor.dtype)
        self._next = (self._next + n) % self.capacity
        self.size = min(self.size + n, self.capacity)
        self.stored += n

    def column(self, name: str) -> torch.Tensor:
        """Every row of one field (the first `size` are held, in no particular order)."""
        return self._tensors[name]

    def widen(self, name: str, column: torch.Tensor) -> None:
        """Append `column` (one value per row of capacity) to the last axis of a vector field."""
        tensor = self._tensors[name]
        if tensor.dim() != 2 or column.shape != (self.capacity,):
            raise ValueError(f"widen needs a vector field and {self.capacity} values, got "
                             f"{tuple(tensor.shape)} and {tuple(column.shape)}")
        self._tensors[name] = torch.cat([tensor, column.to(tensor.dtype)[:, None]], dim=1)

    def sample(self, batch_size: int, generator: torch.Generator) -> dict[str, torch.Tensor]:
        """A minibatch drawn uniformly with replacement from the rows held."""
        i = torch.randint(self.size, (batch_size,), generator=generator)
        return {name: tensor[i] for name, tensor in self._tensors.items()}
