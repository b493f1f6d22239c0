"""Controllers with the ros2_control shape: ``reset()`` then ``update(t, dt, x, r) -> u``."""
from .base import ControllerBase
from .scalar import ScalarTrackingController

__all__ = ["ControllerBase", "ScalarTrackingController"]
