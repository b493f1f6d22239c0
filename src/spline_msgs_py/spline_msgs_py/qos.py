"""The package's one QoS profile class, :class:`QosProfile`, in rmw's vocabulary.

The topic table (:mod:`spline_msgs_py.topics`), the runtime's publishers and subscriptions and
the bag tools (rosbag2's ``offered_qos_profiles``, :mod:`spline_msgs_py.bag.qos`) all use it.
Enum fields hold rmw's lower-case policy names (``"keep_last"``, ``"reliable"``, ...);
durations are ``(sec, nsec)``, where ``(0, 0)`` means the rmw default (unset).

A profile may hold every value rmw can report -- ``system_default``, ``best_available``,
``unknown``, depth 0 -- because recorded and discovered profiles do.  A publisher or
subscription needs a concrete one: :meth:`QosProfile.check_endpoint`.  Pure data: imports
neither a DDS library nor ``rclpy``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

__all__ = [
    "QosProfile", "HISTORY", "RELIABILITY", "DURABILITY", "LIVELINESS", "POLICIES", "DURATIONS",
    "ENDPOINT_FIELDS", "ENDPOINT_CHOICES",
]

# rmw enum values (rmw/types.h); rosbags.interfaces uses the same numbers.
#: rmw history policies: name -> enum number.
HISTORY = {"system_default": 0, "keep_last": 1, "keep_all": 2, "unknown": 3}
#: rmw reliability policies: name -> enum number.
RELIABILITY = {"system_default": 0, "reliable": 1, "best_effort": 2, "unknown": 3, "best_available": 4}
#: rmw durability policies: name -> enum number.
DURABILITY = {"system_default": 0, "transient_local": 1, "volatile": 2, "unknown": 3, "best_available": 4}
#: rmw liveliness policies: name -> enum number.
LIVELINESS = {
    "system_default": 0, "automatic": 1, "manual_by_node": 2, "manual_by_topic": 3, "unknown": 4,
    "best_available": 5,
}
#: Enum fields of :class:`QosProfile` and their tables.
POLICIES = {"history": HISTORY, "reliability": RELIABILITY, "durability": DURABILITY, "liveliness": LIVELINESS}
#: Duration fields of :class:`QosProfile`.
DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")

#: The fields a runtime publisher or subscription applies; the others must keep their defaults.
ENDPOINT_FIELDS = ("reliability", "durability", "history", "depth")
#: The values a runtime publisher or subscription can be created with.
ENDPOINT_CHOICES = {
    "reliability": ("reliable", "best_effort"),
    "durability": ("volatile", "transient_local"),
    "history": ("keep_last", "keep_all"),
}


@dataclass(frozen=True)
class QosProfile:
    """A backend-neutral QoS profile (the runtime maps it to rclpy or Cyclone QoS; bags store it).

    Parameters
    ----------
    reliability : str
        ``"reliable"``, ``"best_effort"`` (or ``"system_default"``, ``"best_available"``,
        ``"unknown"``).
    durability : str
        ``"volatile"``, ``"transient_local"`` (or ``"system_default"``, ``"best_available"``,
        ``"unknown"``).
    history : str
        ``"keep_last"``, ``"keep_all"`` (or ``"system_default"``, ``"unknown"``).
    depth : int
        History depth (>= 0; an endpoint needs >= 1, ignored for ``keep_all``).
    deadline, lifespan, liveliness_lease_duration : tuple of int
        ``(sec, nsec)``; ``(0, 0)`` is the rmw default.
    liveliness : str
        One of :data:`LIVELINESS`.
    avoid_ros_namespace_conventions : bool

    Raises
    ------
    ValueError
        If a field has a value outside rmw's vocabulary (the message names the field).
    """

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 10
    deadline: tuple[int, int] = (0, 0)
    lifespan: tuple[int, int] = (0, 0)
    liveliness: str = "system_default"
    liveliness_lease_duration: tuple[int, int] = (0, 0)
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, table in POLICIES.items():
            value = getattr(self, name)
            if value not in table:
                raise ValueError(f"qos {name}: {value!r} not in {tuple(table)}")
        if not isinstance(self.depth, int) or isinstance(self.depth, bool) or self.depth < 0:
            raise ValueError(f"qos depth: must be a non-negative int, got {self.depth!r}")
        for name in DURATIONS:
            value = getattr(self, name)
            if not (isinstance(value, tuple) and len(value) == 2
                    and all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value)):
                raise ValueError(f"qos {name}: must be a (sec, nsec) pair of non-negative ints, got {value!r}")
        if not isinstance(self.avoid_ros_namespace_conventions, bool):
            raise ValueError(f"qos avoid_ros_namespace_conventions: must be a bool, "
                             f"got {self.avoid_ros_namespace_conventions!r}")

    def check_endpoint(self) -> QosProfile:
        """This profile, if a runtime publisher or subscription can be created with it.

        The runtime applies reliability, durability, history and depth; the other fields must
        keep their defaults.

        Raises
        ------
        ValueError
            If reliability, durability or history is not one of :data:`ENDPOINT_CHOICES`,
            ``depth < 1``, or another field is set (the message names the field).
        """
        for name, choices in ENDPOINT_CHOICES.items():
            value = getattr(self, name)
            if value not in choices:
                raise ValueError(f"qos {name}: {value!r} not in {choices} (a publisher or subscription "
                                 f"needs a concrete policy)")
        if self.depth < 1:
            raise ValueError(f"qos depth: a publisher or subscription needs depth >= 1, got {self.depth}")
        extras = self._set_extras()
        if extras:
            name, default = extras[0]
            raise ValueError(f"qos {name}: the runtime applies only {', '.join(ENDPOINT_FIELDS)}; "
                             f"leave {name} at {default!r}")
        return self

    def _set_extras(self) -> list[tuple[str, object]]:
        """(name, default) of every field outside :data:`ENDPOINT_FIELDS` that is not at its default."""
        return [(f.name, f.default) for f in fields(self)
                if f.name not in ENDPOINT_FIELDS and getattr(self, f.name) != f.default]

    def __str__(self) -> str:
        """``reliable, volatile, keep_last 10`` (plus every other field that is set)."""
        history = self.history if self.history == "keep_all" else f"{self.history} {self.depth}"
        extra = [f"{name}={getattr(self, name)!r}" for name, _ in self._set_extras()]
        return ", ".join([self.reliability, self.durability, history, *extra])
