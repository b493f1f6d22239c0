"""Seeded measurement noise and input disturbances of a plant (pure numerics; no ROS).

Both are sequences indexed by the sample number ``k`` (``t_k = k dt``), and the value at ``k``
depends only on the configuration (kind, size, seed) and ``k``: never on how many samples were
drawn before, the run length, or which process draws it. So the in-process closed loop
(:func:`spline_stack.closed_loop.simulate`) and the plant node (:class:`~.stepper.PlantStepper`)
see the same values bit for bit.

- **Measurement noise** ``n_k`` is added to the state the controller sees:
  ``x_meas,k = x_k + n_k`` (the published ``/plant/state`` carries ``x_meas`` and
  ``y_meas = h(x_meas)``). The true state ``x_k`` evolves without it.
- **Input disturbance** ``d_k`` is added to the held command in the plant's integration:
  ``x_{k+1} = step(x_k, u_k + d_k)`` over ``[t_k, t_{k+1}]`` (zero-order hold, like ``u_k``).

Kinds (``size`` is one number or one per component):

- ``uniform``: i.i.d. uniform on ``[-bound, bound]``;
- ``gaussian``: i.i.d. normal with standard deviation ``std``;
- ``sine``: ``amplitude sin(omega t_k + phase)``;
- ``constant``: ``value`` (a bias).

The random kinds draw in blocks of :data:`BLOCK` samples; block ``b`` comes from
``numpy.random.default_rng(SeedSequence([seed, stream, b]))`` (``stream`` 0 for measurement
noise, 1 for the input disturbance, so the two are independent for equal seeds).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["BLOCK", "NOISE_KINDS", "SignalNoise", "Perturbations", "STATE_STREAM", "INPUT_STREAM"]

BLOCK = 1024
NOISE_KINDS = ("uniform", "gaussian", "sine", "constant")
STATE_STREAM, INPUT_STREAM = 0, 1


@dataclasses.dataclass(frozen=True)
class SignalNoise:
    """One seeded signal ``n_k``, shape ``(len(size),)``.

    Parameters
    ----------
    kind : {"uniform", "gaussian", "sine", "constant"}
    size : tuple of float
        Per component: ``bound`` (uniform), ``std`` (gaussian), ``amplitude`` (sine) or
        ``value`` (constant).
    seed : int
        Seed of the random kinds (``>= 0``).
    omega, phase : float
        Angular frequency [rad/s] and phase [rad] of ``sine``.
    stream : int
        Which sequence of the seed (:data:`STATE_STREAM`, :data:`INPUT_STREAM`).
    """

    kind: str
    size: tuple[float, ...]
    seed: int = 0
    omega: float = 0.0
    phase: float = 0.0
    stream: int = STATE_STREAM

    def __post_init__(self) -> None:
        if self.kind not in NOISE_KINDS:
            raise ValueError(f"kind: must be one of {list(NOISE_KINDS)}, got {self.kind!r}")
        if not all(math.isfinite(v) for v in self.size):
            raise ValueError(f"size: must be finite, got {self.size}")
        if self.kind != "constant" and any(v < 0 for v in self.size):
            raise ValueError(f"size: must be >= 0 for {self.kind}, got {self.size}")
        if isinstance(self.seed, bool) or int(self.seed) != self.seed or self.seed < 0:
            raise ValueError(f"seed: must be an integer >= 0, got {self.seed!r}")
        if not (math.isfinite(self.omega) and math.isfinite(self.phase)):
            raise ValueError("omega, phase: must be finite")
        object.__setattr__(self, "_cache", {})

    @property
    def n(self) -> int:
        return len(self.size)

    @property
    def bound(self) -> FloatArray:
        """``sup_k |n_k|`` per component (``inf`` for gaussian)."""
        s = np.abs(np.array(self.size, dtype=float))
        return np.where(s > 0, np.inf, 0.0) if self.kind == "gaussian" else s

    def block(self, b: int) -> FloatArray:
        """Samples ``b * BLOCK .. (b + 1) * BLOCK - 1`` of a random kind, shape (BLOCK, n)."""
        rng = np.random.default_rng(np.random.SeedSequence([int(self.seed), int(self.stream), int(b)]))
        size = np.array(self.size, dtype=float)
        if self.kind == "uniform":
            return rng.uniform(-1.0, 1.0, size=(BLOCK, self.n)) * size
        return rng.standard_normal(size=(BLOCK, self.n)) * size

    def sample(self, k: int, dt: float) -> FloatArray:
        """``n_k``, shape (n,) (a new array)."""
        if self.kind == "constant":
            return np.array(self.size, dtype=float)
        if self.kind == "sine":
            return np.array(self.size, dtype=float) * math.sin(self.omega * (k * dt) + self.phase)
        b, i = divmod(int(k), BLOCK)
        cache: dict[int, FloatArray] = self._cache  # type: ignore[attr-defined]
        blk = cache.get(b)
        if blk is None:
            cache.clear()  # one block at a time: runs go forward
            blk = cache[b] = self.block(b)
        return blk[i].copy()

    def samples(self, n: int, dt: float) -> FloatArray:
        """``n_0 .. n_{n-1}``, shape (n, len(size)) (the same values as :meth:`sample`)."""
        if self.kind in ("uniform", "gaussian"):
            nb = -(-n // BLOCK)
            return np.concatenate([self.block(b) for b in range(nb)])[:n] if n else np.zeros((0, self.n))
        return np.array([self.sample(k, dt) for k in range(n)]).reshape(n, self.n)


@dataclasses.dataclass(frozen=True)
class Perturbations:
    """The measurement noise (on the state) and the input disturbance of one plant.

    ``state``: :class:`SignalNoise` with one component per state, or None; ``input``: one
    component per input, or None. ``dt`` is the control period [s] (``t_k = k dt``).
    """

    state: SignalNoise | None
    input: SignalNoise | None
    dt: float

    @property
    def active(self) -> bool:
        return self.state is not None or self.input is not None

    def measure(self, k: int, x: FloatArray) -> FloatArray:
        """The measured state ``x_k + n_k`` (``x`` itself without measurement noise)."""
        return x if self.state is None else x + self.state.sample(k, self.dt)

    def disturb(self, k: int, u: FloatArray) -> FloatArray:
        """The applied input ``u_k + d_k`` (``u`` itself without a disturbance)."""
        return u if self.input is None else u + self.input.sample(k, self.dt)
