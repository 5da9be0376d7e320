"""Learning f, the second Laplacian eigenfunction, from transitions (Algorithm 1, line 2).

`train_eigenfunction` fits a network on a `Transitions` dataset by minibatch descent on one of
the objectives in `covering.laplacian`. Each step draws pairs (s_t, s_t+j) from the dataset
(j = 1, or j geometric, which has the same eigenvectors: a function of P is a power series in
P) and repulsive states u, v independently from the dataset's states. The returned
`Eigenfunction` evaluates f on a batch of observations and saves as safetensors plus JSON.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

import covering
from covering import laplacian
from covering.config import EigenConfig, from_dict, to_dict
from covering.io import CheckpointError, atomic_write_json, read_checkpoint, save_tensors
from covering.nets import cnn, mlp, numpy_forward, reset_parameters
from covering.types import Transitions

FORMAT = "covering.eigenfunction/1"


class DatasetError(ValueError):
    """A dataset that cannot be learned from; the message says what is wrong."""


def check_transitions(data: Transitions) -> None:
    """Refuse empty, NaN or ill-shaped datasets with a one-line message."""
    n = data.action.shape[0]
    if n == 0:
        raise DatasetError("the dataset holds no transitions: sample some before learning f")
    if data.obs.shape != data.next_obs.shape or data.obs.shape[0] != n:
        raise DatasetError(f"obs {data.obs.shape} and next_obs {data.next_obs.shape} must have "
                           f"the same shape with {n} rows")
    if data.continues.shape != (n,):
        raise DatasetError(f"continues must have shape ({n},), got {data.continues.shape}")
    for name in ("obs", "next_obs"):
        values = getattr(data, name)
        if np.issubdtype(values.dtype, np.floating) and not np.isfinite(values).all():
            raise DatasetError(f"the dataset's {name} holds NaN or infinite values: clean it "
                               "before learning f")


# --- network --------------------------------------------------------------------------------

class EigenNet(nn.Module):
    """Observations -> d_learned function values; normalises inputs itself."""

    def __init__(self, obs_shape: tuple[int, ...], hidden: tuple[int, ...], out_dim: int,
                 obs_mean: np.ndarray, obs_std: np.ndarray):
        super().__init__()
        self.obs_shape = tuple(obs_shape)
        self.is_image = len(obs_shape) == 3
        if len(obs_shape) not in (1, 3):
            raise DatasetError(f"observations must be vectors (D,) or images (H, W, C), got "
                               f"shape {obs_shape}")
        self.body = (cnn(self.obs_shape, hidden, out_dim) if self.is_image
                     else mlp(obs_shape[0], hidden, out_dim))
        self.register_buffer("obs_mean", torch.as_tensor(obs_mean, dtype=torch.float32))
        self.register_buffer("obs_std", torch.as_tensor(obs_std, dtype=torch.float32))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = (obs.float() - self.obs_mean) / self.obs_std
        if self.is_image:
            x = x.permute(0, 3, 1, 2)
        return self.body(x)

    def reset_parameters(self, generator: torch.Generator) -> None:
        """PyTorch's default init, drawn from an explicit generator."""
        reset_parameters(self, generator)


def _normalisation(obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if obs.ndim == 4:  # images: one scale for every pixel
        scale = 255.0 if obs.dtype == np.uint8 else max(float(np.abs(obs).max()), 1e-6)
        return np.full(obs.shape[1:], scale / 2), np.full(obs.shape[1:], scale / 2)
    mean = obs.mean(axis=0)
    std = obs.std(axis=0)
    return mean, np.where(std > 1e-6, std, 1.0)


# --- the learned function --------------------------------------------------------------------

SMALL_BATCH = 64
"""Up to this many vector observations, f is evaluated in numpy (`Eigenfunction._numpy_net`)."""

@dataclass
class Eigenfunction:
    """The learned functions and how to read f, the second eigenfunction, from them."""

    net: EigenNet
    config: EigenConfig
    fixed_constant: bool
    """True when f_1 = 1 is fixed and the net learns f_2..f_d only (gdo)."""
    ritz: np.ndarray | None = None
    """(d_learned, d_learned) rotation sorting the learned functions by Rayleigh quotient."""
    sign: float = 1.0
    """Orientation chosen for f (the sign of an eigenfunction is arbitrary)."""
    eigenvalues: np.ndarray | None = None
    """Estimates of lambda_1..lambda_d of I - P where the objective gives them (allo)."""
    columns: tuple[int, ...] | None = None
    """The observation columns f reads, as `train_eigenfunction(columns=)` chose them (None:
    the whole observation). f is then a function of those alone, read from full observations."""

    @property
    def obs_shape(self) -> tuple[int, ...]:
        return self.net.obs_shape

    def learned(self, obs: np.ndarray, batch_size: int = 8192) -> np.ndarray:
        """All learned functions on a batch of observations, (N, d_learned)."""
        obs = np.asarray(obs)
        if self.columns is not None:
            if obs.ndim != 2 or obs.shape[1] <= max(self.columns):
                raise DatasetError(f"observations have shape {obs.shape[1:]}, but f reads "
                                   f"columns {list(self.columns)} of flat observations")
            obs = _take_columns(obs, self.columns)
        if obs.shape[1:] != self.obs_shape:
            raise DatasetError(f"observations have shape {obs.shape[1:]}, but f was trained on "
                               f"{self.obs_shape}")
        if obs.shape[0] <= SMALL_BATCH and not self.net.is_image:
            values = self._numpy_net(obs).astype(np.float64)
            return values @ self.ritz if self.ritz is not None else values
        outs = []
        with torch.no_grad():
            for start in range(0, obs.shape[0], batch_size):
                chunk = torch.as_tensor(obs[start:start + batch_size])
                outs.append(self.net(chunk).numpy().astype(np.float64))
        values = np.concatenate(outs) if outs else np.zeros((0, self.net_out_dim))
        return values @ self.ritz if self.ritz is not None else values

    @functools.cached_property
    def _numpy_net(self):
        """The vector net as a numpy function, for the few observations an agent asks about
        per step (a torch call costs far more than the arithmetic; `nets.numpy_forward`)."""
        body = numpy_forward(list(self.net.body))
        mean, std = self.net.obs_mean.numpy(), self.net.obs_std.numpy()
        return lambda obs: body((np.asarray(obs, dtype=np.float32) - mean) / std)

    def __getstate__(self) -> dict:
        """Copies (deepcopy, pickling) leave the cached numpy net behind: it is a closure over
        views of this net's tensors, and a copy builds its own."""
        state = dict(self.__dict__)
        state.pop("_numpy_net", None)
        return state

    @property
    def net_out_dim(self) -> int:
        return self.config.d - 1 if self.fixed_constant else self.config.d

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """f(obs), (N,): the second eigenfunction, oriented by `sign`."""
        column = 0 if self.fixed_constant else 1
        return self.sign * self.learned(obs)[:, column]

    def flipped(self) -> Eigenfunction:
        """The same eigenfunction with the opposite sign."""
        return dataclasses.replace(self, sign=-self.sign)

    def save(self, directory: str | Path) -> None:
        """Write `eigenfunction.safetensors` and `eigenfunction.json` to `directory`."""
        directory = Path(directory)
        tensors = dict(self.net.state_dict())
        if self.ritz is not None:
            tensors["ritz"] = torch.as_tensor(self.ritz)
        save_tensors(directory / "eigenfunction.safetensors", tensors)
        atomic_write_json(directory / "eigenfunction.json", {
            "format": FORMAT, "version": covering.__version__, "config": to_dict(self.config),
            "obs_shape": list(self.obs_shape), "fixed_constant": self.fixed_constant,
            "sign": self.sign,
            "eigenvalues": None if self.eigenvalues is None else self.eigenvalues.tolist(),
            "columns": None if self.columns is None else list(self.columns),
        })

    @classmethod
    def load(cls, directory: str | Path) -> Eigenfunction:
        directory = Path(directory)
        meta, tensors = read_checkpoint(directory, "eigenfunction", FORMAT, "an eigenfunction",
                                        "save it with Eigenfunction.save")
        try:
            config = from_dict(EigenConfig, meta["config"])
            obs_shape = tuple(meta["obs_shape"])
            fixed = bool(meta["fixed_constant"])
            out_dim = config.d - 1 if fixed else config.d
            mean, std = tensors["obs_mean"].numpy(), tensors["obs_std"].numpy()
            net = EigenNet(obs_shape, config.hidden, out_dim, mean, std)
            ritz = tensors.pop("ritz").numpy() if "ritz" in tensors else None
            net.load_state_dict(tensors, strict=True)
            sign = float(meta["sign"])
            if sign not in (1.0, -1.0):
                raise ValueError(f"sign must be 1 or -1, got {sign}")
            eig = meta.get("eigenvalues")
            eigenvalues = None if eig is None else np.asarray(eig, dtype=np.float64)
            columns = meta.get("columns")
            columns = None if columns is None else _checked_columns(columns, obs_shape)
        except (KeyError, TypeError, ValueError, RuntimeError) as err:
            raise CheckpointError(f"{directory} holds an inconsistent eigenfunction ({err}): "
                                  "the files are corrupted or from another version") from None
        return cls(net, config, fixed, ritz, sign, eigenvalues, columns)


def _take_columns(obs: np.ndarray, columns: tuple[int, ...]) -> np.ndarray:
    """obs[:, columns] in C order (numpy's column pick is strided, and float32 sums over a
    strided array round differently: f would depend on the layout)."""
    return np.ascontiguousarray(obs[:, list(columns)])


def _checked_columns(columns, obs_shape: tuple[int, ...] | None = None) -> tuple[int, ...]:
    """`columns` as a tuple of distinct non-negative ints (as many as `obs_shape` holds)."""
    columns = tuple(columns)
    if (not columns or len(set(columns)) != len(columns)
            or not all(isinstance(c, int) and not isinstance(c, bool) and c >= 0
                       for c in columns)):
        raise ValueError(f"columns must be distinct non-negative integers, got {list(columns)}")
    if obs_shape is not None and obs_shape != (len(columns),):
        raise ValueError(f"columns {list(columns)} do not match the net's input {obs_shape}")
    return columns


# --- training --------------------------------------------------------------------------------

def pair_indices(continues: np.ndarray, batch_size: int, discount: float,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Rows i and j >= i of pairs (obs[i], next_obs[j]) with j - i + 1 ~ Geometric(1 - discount),
    cut at the end of i's trajectory segment. discount = 0 gives j = i (plain transitions)."""
    n = continues.shape[0]
    # segment_end[i]: the last row of the segment that holds row i.
    ends = np.flatnonzero(~continues)
    ends = np.append(ends, n - 1) if ends.size == 0 or ends[-1] != n - 1 else ends
    segment_end = ends[np.searchsorted(ends, np.arange(n))]
    first = rng.integers(n, size=batch_size)
    if discount == 0:
        return first, first
    offset = rng.geometric(1.0 - discount, size=batch_size) - 1
    return first, np.minimum(first + offset, segment_end[first])


def _geometric_to_one_step(values: np.ndarray, discount: float) -> np.ndarray:
    """Map eigenvalues of I - M, M = sum_j (1-g) g^(j-1) P^j, back to eigenvalues of I - P."""
    if discount == 0:
        return values
    m = 1.0 - values  # eigenvalue of M = (1 - g) mu / (1 - g mu)
    mu = m / ((1.0 - discount) + discount * m)
    return 1.0 - mu


def rayleigh_ritz(values: np.ndarray, next_values: np.ndarray) -> np.ndarray:
    """Rotation of learned functions that sorts them by Rayleigh quotient on the dataset.

    Solves S c = lambda C c with S = 1/2 E[df df^T] and C the covariance of f: the best
    approximations of the eigenvectors within the learned span (GDO for d > 2 learns any
    rotation of them).
    """
    centred = values - values.mean(axis=0)
    smooth = 0.5 * (values - next_values).T @ (values - next_values) / len(values)
    cov = centred.T @ centred / len(values) + 1e-9 * np.eye(values.shape[1])
    from scipy.linalg import eigh

    _, vectors = eigh(smooth, cov)
    return vectors


def train_eigenfunction(data: Transitions, config: EigenConfig = EigenConfig(), *,
                        seed: int = 0, progress: bool = False,
                        columns: tuple[int, ...] | None = None) -> tuple[Eigenfunction, dict]:
    """Fit f on `data`. Returns the eigenfunction and a dict of training statistics.

    `columns` learns f on those columns of flat observations alone (Pinball's positions are
    (0, 1)); the returned f still takes whole observations."""
    check_transitions(data)
    whole = data
    if columns is not None:
        try:
            columns = _checked_columns(columns)
        except ValueError as err:
            raise DatasetError(str(err)) from None
        if data.obs.ndim != 2 or data.obs.shape[1] <= max(columns):
            raise DatasetError(f"columns {list(columns)} do not fit observations of shape "
                               f"{data.obs.shape[1:]}: pick columns of flat observations")
        data = data._replace(obs=_take_columns(data.obs, columns),
                             next_obs=_take_columns(data.next_obs, columns))
    rng = np.random.default_rng(seed)
    generator = torch.Generator().manual_seed(int(rng.integers(2**62)))
    fixed = config.objective == "gdo"
    out_dim = config.d - 1 if fixed else config.d
    mean, std = _normalisation(data.obs)
    net = EigenNet(data.obs.shape[1:], config.hidden, out_dim, mean, std)
    net.reset_parameters(generator)
    optimiser = torch.optim.Adam(net.parameters(), lr=config.lr)

    obs = torch.as_tensor(data.obs)
    next_obs = torch.as_tensor(data.next_obs)
    duals = torch.zeros(config.d, config.d)
    barrier = torch.tensor(config.barrier_init)
    scale = None  # running Rayleigh quotient of f (eta_scale="rayleigh")
    batch = config.batch_size
    started = time.perf_counter()
    losses = []
    bar = tqdm(range(config.train_steps), desc=f"learn f ({config.objective})",
               disable=not progress, unit="step", leave=False)
    for step in bar:
        i, j = pair_indices(data.continues, batch, config.pair_discount, rng)
        u, v = rng.integers(len(obs), size=batch), rng.integers(len(obs), size=batch)
        out = net(torch.cat([obs[i], next_obs[j], obs[u], obs[v]]))
        f_s, f_next, f_u, f_v = out.split(batch)
        if config.eta_scale == "rayleigh":
            now = laplacian.rayleigh_scale(f_s, f_next, f_u)
            scale = now if scale is None else 0.95 * scale + 0.05 * now
        eta = config.eta * (scale if scale is not None else 1.0)
        if config.objective == "gdo" and config.d == 2:
            loss = laplacian.gdo_fiedler_loss(f_s[:, 0], f_next[:, 0], f_u[:, 0], f_v[:, 0], eta)
        elif config.objective == "gdo":
            ones = torch.ones(batch, 1)
            loss = laplacian.gdo_loss(*(torch.cat([ones, f], dim=1)
                                        for f in (f_s, f_next, f_u, f_v)), eta)
        elif config.objective == "ggdo":
            loss = laplacian.ggdo_loss(f_s, f_next, f_u, f_v, eta)
        else:
            terms = laplacian.allo_loss(f_s, f_next, f_u, f_v, duals,
                                        barrier * (scale if scale is not None else 1.0))
            loss = terms.loss
            duals, barrier = laplacian.allo_dual_step(duals, barrier, terms, config.dual_lr,
                                                      config.barrier_lr)
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        losses.append(float(loss.detach()))
        if progress and step % 50 == 0:
            bar.set_postfix(loss=f"{losses[-1]:.4f}")
        if time.perf_counter() - started > config.max_seconds:
            break
    seconds = time.perf_counter() - started

    eigenvalues = None
    if config.objective == "allo":
        eigenvalues = _geometric_to_one_step(laplacian.allo_eigenvalues(duals).numpy(),
                                             config.pair_discount)
    eig = Eigenfunction(net, config, fixed, eigenvalues=eigenvalues, columns=columns)
    if config.objective == "gdo" and config.d > 2:
        eig.ritz = rayleigh_ritz(eig.learned(whole.obs), eig.learned(whole.next_obs))
    stats = {"seconds": seconds, "steps": len(losses), "final_loss": losses[-1], "losses": losses,
             "eigenvalues": None if eigenvalues is None else eigenvalues.tolist()}
    return eig, stats
