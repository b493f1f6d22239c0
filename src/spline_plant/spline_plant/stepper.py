"""Sample-by-sample plant stepping for the plant node (pure; no ROS).

Sample ``k`` is at ``t_k = k * dt`` (an integer ``k``, so every node computes the same float).
The plant publishes ``x_k``; the controller answers with a command tagged ``t_k``. Advancing from
``k`` to ``k + 1`` integrates over ``[t_k, t_{k+1}]`` with one command held (zero-order hold):

- the command tagged ``t_k`` if it has arrived ("on time");
- otherwise the latest earlier command, if holding it to ``t_{k+1}`` keeps it within
  ``command_timeout`` of its own sample time: a **deadline miss** (counted). So no command is
  applied for longer than ``command_timeout`` (20 periods by default: the command tagged ``t_j``
  is held until ``t_{j+20}``, and the step from ``t_{j+20}`` is safe);
- otherwise the **safe command** (default zeros: no actuation), counted as a safe step, until a
  controller answers again.

In realtime mode the node advances on a fixed-rate timer, so a command has one period to arrive.
In lockstep mode it advances as soon as the command for ``t_k`` arrives, which reproduces the
in-process closed loop (:func:`spline_stack.closed_loop.simulate`) exactly.

With :class:`~.noise.Perturbations`, the published sample is the measured state
``x_k + n_k`` (:meth:`PlantStepper.measured`), and the held command is integrated as
``u + d_k``; the true state :attr:`PlantStepper.x` evolves without the measurement noise. The
noise at sample ``k`` depends only on its seed and ``k``, so lockstep runs still equal the
in-process loop.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .engine import ControlAffinePlant
from .noise import Perturbations

FloatArray = NDArray[np.float64]

__all__ = ["StepperConfig", "PlantStepper", "safe_command_values", "ON_TIME", "LATE", "SAFE"]

ON_TIME, LATE, SAFE = "on_time", "late", "safe"


def safe_command_values(values: Sequence[float], input_names: Sequence[str]) -> tuple[float, ...]:
    """The safe command from the ``safe_command`` parameter.

    Parameters
    ----------
    values : sequence of float
        One value per input, in the order of ``input_names``; or a single value, applied to
        every input (the default ``[0.0]``: no actuation).
    input_names : sequence of str
        Names of the plant's inputs (``plant.inputs.names``).

    Returns
    -------
    tuple of float
        Shape ``(len(input_names),)``.

    Raises
    ------
    ValueError
        For any other number of values, or a non-finite value; the message names
        ``safe_command``, the expected length and the inputs.
    """
    n = len(input_names)
    names = ", ".join(input_names) or "none"
    vals = [float(v) for v in values]
    if len(vals) == 1:
        vals *= n
    elif len(vals) != n:
        raise ValueError(f"safe_command: expected {n} value{'s' if n != 1 else ''}, one per input ({names}), or a single value "
                         f"for all; got {len(vals)}: {[float(v) for v in values]}")
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f"safe_command: must be finite, got {[float(v) for v in values]} (inputs: {names})")
    return tuple(vals)


@dataclasses.dataclass(frozen=True)
class StepperConfig:
    """Timing of the plant node.

    dt : control period [s]; substeps : RK4 steps per period; duration : run length [s];
    command_timeout : longest time [s of sample time] a command is applied, from its own sample
    time to the end of the last interval it is held over; the safe command after it;
    safe_command : shape (n_inputs,), applied when no recent command exists.
    """

    dt: float
    substeps: int
    duration: float
    command_timeout: float
    safe_command: tuple[float, ...]

    def __post_init__(self) -> None:
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt: must be finite and > 0, got {self.dt}")
        if self.substeps < 1:
            raise ValueError(f"substeps: must be >= 1, got {self.substeps}")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration: must be finite and > 0, got {self.duration}")
        if not (math.isfinite(self.command_timeout) and self.command_timeout >= 0):
            raise ValueError(f"command_timeout: must be finite and >= 0, got {self.command_timeout}")
        if not all(math.isfinite(v) for v in self.safe_command):
            raise ValueError("safe_command: must be finite")

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.dt))


class PlantStepper:
    """Holds ``x_k``, the latest command and the counters of one plant run."""

    def __init__(self, plant: ControlAffinePlant, x0: ArrayLike, config: StepperConfig,
                 perturbations: Perturbations | None = None) -> None:
        self.plant = plant
        self.perturbations = perturbations if perturbations is not None and perturbations.active else None
        self.cfg = config
        self.x = np.asarray(x0, dtype=float).copy()
        if self.x.shape != (plant.n_states,):
            raise ValueError(f"x0: expected shape ({plant.n_states},), got {self.x.shape}")
        if len(config.safe_command) != plant.n_inputs:
            raise ValueError(f"safe_command: expected {plant.n_inputs} values, got {len(config.safe_command)}")
        self.safe = np.array(config.safe_command, dtype=float)
        self.k = 0
        self._cmd_t = -math.inf
        self._cmd_u = self.safe.copy()
        self.counters = {"steps": 0, "commands_accepted": 0, "commands_stale": 0, "commands_future": 0,
                         "deadline_misses": 0, "safe_steps": 0}
        self.last_status = ON_TIME

    @property
    def t(self) -> float:
        """Current sample time ``k * dt`` [s]."""
        return self.k * self.cfg.dt

    @property
    def done(self) -> bool:
        return self.k >= self.cfg.n_steps

    def output(self) -> FloatArray:
        """True output ``h(x_k)``."""
        return self.plant.output(self.x)

    def measured(self) -> tuple[FloatArray, FloatArray]:
        """What the controller sees at ``t_k``: ``(x_k + n_k, h(x_k + n_k))``; without
        measurement noise the true ``(x_k, h(x_k))``."""
        if self.perturbations is None or self.perturbations.state is None:
            return self.x, self.plant.output(self.x)
        xm = self.perturbations.measure(self.k, self.x)
        return xm, self.plant.output(xm)

    def command(self, t_cmd: float, u: FloatArray) -> bool:
        """Offer a command tagged ``t_cmd``. Accepted if it is not older than the latest one and
        not from the future (``t_cmd <= t_k``)."""
        if t_cmd > self.t:
            self.counters["commands_future"] += 1
            return False
        if t_cmd < self._cmd_t:
            self.counters["commands_stale"] += 1
            return False
        self._cmd_t, self._cmd_u = t_cmd, np.asarray(u, dtype=float)
        self.counters["commands_accepted"] += 1
        return True

    def has_current_command(self) -> bool:
        """Has the command for ``t_k`` arrived?"""
        return self._cmd_t == self.t

    def select(self) -> tuple[FloatArray, str]:
        """The command to hold over ``[t_k, t_{k+1}]`` and its status (on_time/late/safe)."""
        t = self.t
        if self._cmd_t == t:
            return self._cmd_u, ON_TIME
        # held over [t_k, t_{k+1}] only if that ends at most command_timeout after the command's
        # sample (k*dt products: a relative slack of 1e-9 periods absorbs their rounding)
        if (self.k + 1) * self.cfg.dt - self._cmd_t <= self.cfg.command_timeout + 1e-9 * self.cfg.dt:
            return self._cmd_u, LATE
        return self.safe, SAFE

    def advance(self) -> str:
        """Integrate to ``t_{k+1}``; returns the status of the command that was held."""
        u, status = self.select()
        if status == LATE:
            self.counters["deadline_misses"] += 1
        elif status == SAFE:
            self.counters["safe_steps"] += 1
            self.counters["deadline_misses"] += 1
        h = self.cfg.dt / self.cfg.substeps
        ua = u if self.perturbations is None else self.perturbations.disturb(self.k, u)
        self.x = self.plant.step(self.t, self.x, ua, h, self.cfg.substeps)
        self.k += 1
        self.counters["steps"] += 1
        self.last_status = status
        self.applied = u
        return status
