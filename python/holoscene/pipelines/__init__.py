"""Pipelines wire the stages (sensors -> stereo/registration -> grids/detections -> context) end to end;
the CLI commands call these."""
from .stereo_demo import run_stereo_demo

__all__ = ["run_stereo_demo"]
