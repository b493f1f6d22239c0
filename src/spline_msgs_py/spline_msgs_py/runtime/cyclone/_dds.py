"""DDS-level pieces the Cyclone adapter's modules share: QoS mapping, entity deletion, waits.

A leaf of the adapter: it imports no other module of :mod:`spline_msgs_py.runtime.cyclone`,
so the context, the entities and the executor can all use it.
"""

from __future__ import annotations

import ctypes
import sys

from cyclonedds.core import Entity, InstanceState, Policy, Qos, SampleState, ViewState
from cyclonedds.util import duration

from spline_msgs_py.qos import QosProfile

__all__ = ["ANY_SAMPLE", "MAX_WAIT_NS", "cyclone_qos", "delete_entity", "set_timer_slack_1ns"]

#: Read/take mask for every sample (any sample, view and instance state).
ANY_SAMPLE = SampleState.Any | ViewState.Any | InstanceState.Any
#: Upper bound [ns] of one blocking wait: signals are handled within this.
MAX_WAIT_NS = 100_000_000


def cyclone_qos(profile: QosProfile, user_data: bytes | None = None) -> Qos:
    """Cyclone QoS for a :class:`~spline_msgs_py.qos.QosProfile`, XCDR1 pinned.

    Parameters
    ----------
    profile : QosProfile
        An endpoint profile (:meth:`~spline_msgs_py.qos.QosProfile.check_endpoint`).
    user_data : bytes, optional
        USER_DATA of the endpoint (the runtime puts ``typehash=RIHS01_...;`` there).

    Raises
    ------
    ValueError
        If ``profile`` is not a concrete endpoint profile.
    """
    profile.check_endpoint()
    reliability = (Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
                   if profile.reliability == "reliable" else Policy.Reliability.BestEffort)
    durability = (Policy.Durability.TransientLocal if profile.durability == "transient_local"
                  else Policy.Durability.Volatile)
    history = (Policy.History.KeepLast(profile.depth) if profile.history == "keep_last"
               else Policy.History.KeepAll)
    policies = [reliability, durability, history, Policy.DataRepresentation(use_cdrv0_representation=True)]
    if user_data:
        policies.append(Policy.Userdata(data=bytes(user_data)))
    return Qos(*policies)


def delete_entity(entity: Entity | None) -> None:
    """Delete a cyclonedds entity now (instead of at garbage collection)."""
    if entity is None:
        return
    ref = getattr(entity, "_ref", None)
    if ref is not None and ref in Entity._entities:
        del Entity._entities[ref]
        entity._delete(ref)


_libc = None


def set_timer_slack_1ns() -> None:
    """Linux: make this thread's timed waits wake within ~20 us instead of ~100 us (best effort)."""
    global _libc
    if not sys.platform.startswith("linux"):
        return
    try:
        if _libc is None:
            _libc = ctypes.CDLL(None, use_errno=True)
        _libc.prctl(29, 1, 0, 0, 0)  # PR_SET_TIMERSLACK
    except (OSError, AttributeError):
        pass
