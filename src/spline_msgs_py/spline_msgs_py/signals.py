"""Signal layouts: the names and units of the state, output, input and reference vectors.

:class:`Signals` names the elements of one vector; :func:`layouts_for` turns a plant's signals and
a reference order into the :class:`~spline_msgs_py.convert.SignalLayout` of each topic.
"""
from __future__ import annotations

import dataclasses

from .convert import SignalLayout

__all__ = ["Signals", "SignalSet", "Layouts", "layouts_for"]


@dataclasses.dataclass(frozen=True)
class Signals:
    """Names and units of a vector signal.

    Parameters
    ----------
    names : tuple of str
        One identifier per element (``[A-Za-z_][A-Za-z0-9_]*``).
    units : tuple of str
        One unit string per element (``"rad"``, ``"N"``, ``"1"`` for dimensionless).
    """

    names: tuple[str, ...]
    units: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "units", tuple(self.units))
        if len(self.names) != len(self.units):
            raise ValueError(
                f"names and units: lengths differ ({len(self.names)} names, {len(self.units)} units)"
            )
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"names: duplicates in {self.names}")
        for n in self.names:
            if not n or not (n[0].isalpha() or n[0] == "_") or not all(c.isalnum() or c == "_" for c in n):
                raise ValueError(f"names: {n!r} is not an identifier")
        for u in self.units:
            if any(c in u for c in ",[]"):
                raise ValueError(f"units: {u!r} may not contain ',', '[' or ']'")

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of the element called ``name`` (``KeyError`` naming it if absent)."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no signal named {name!r}; have {self.names}") from None


class SignalSet:
    """Mixin for anything that names its states, inputs and outputs (a plant model, a plant
    description): their counts from the :class:`Signals`."""

    states: Signals
    inputs: Signals
    outputs: Signals

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @property
    def n_outputs(self) -> int:
        return len(self.outputs)


@dataclasses.dataclass(frozen=True)
class Layouts:
    """The layouts of ``/plant/state``, ``/reference`` and ``/controller/command``."""

    state: SignalLayout
    reference: SignalLayout
    command: SignalLayout
    n_states: int
    n_outputs: int
    order: int


def layouts_for(plant: SignalSet, order: int = 0) -> Layouts:
    """Element names and units of the three signal topics of ``plant`` (a model or a
    :class:`~spline_msgs_py.description.PlantDescription`) and a reference of ``order``
    derivatives: ``x.<state>`` then ``y.<output>``; ``r.<output>``, ``r.<output>_d1``...;
    ``u.<input>``. The plant reads no reference and takes the default ``order = 0``."""
    st = [(f"x.{n}", u) for n, u in zip(plant.states.names, plant.states.units)]
    st += [(f"y.{n}", u) for n, u in zip(plant.outputs.names, plant.outputs.units)]
    ref = []
    for n, u in zip(plant.outputs.names, plant.outputs.units):
        for m in range(order + 1):
            unit = u if m == 0 else (f"{u}/s" if m == 1 else f"{u}/s^{m}")
            ref.append((f"r.{n}" if m == 0 else f"r.{n}_d{m}", unit))
    cmd = [(f"u.{n}", u) for n, u in zip(plant.inputs.names, plant.inputs.units)]
    return Layouts(SignalLayout.from_pairs(st), SignalLayout.from_pairs(ref), SignalLayout.from_pairs(cmd),
                   plant.n_states, plant.n_outputs, order)
