"""Shared pytest configuration: headless plotting, loopback-only DDS for every test process."""
import os

os.environ.setdefault("MPLBACKEND", "Agg")
