"""Shared pytest configuration: headless plotting (``MPLBACKEND=Agg`` unless already set).

DDS isolation is not set here. Every test that starts DDS participants builds their
environment itself: an own ``ROS_DOMAIN_ID`` and loopback-only discovery, without an
inherited ``CYCLONEDDS_URI`` (``tests/helpers/procs.py``: ``isolated_env``;
``tests/helpers/colcon_ws.py``: ``ros_env``; the autouse fixtures of
``test_stack_integration.py`` and ``test_mixed_backends.py``; ``ros_env`` in
``test_live_gains.py``).
"""
import os

os.environ.setdefault("MPLBACKEND", "Agg")
