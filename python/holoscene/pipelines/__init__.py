"""Pipelines wire the stages (sensors -> stereo/registration -> grids/detections -> context) end to end;
the CLI commands call these."""
from .indoor_tags import run_indoor_tags
from .stereo_demo import run_stereo_demo

__all__ = ["run_indoor_tags", "run_stereo_demo"]
