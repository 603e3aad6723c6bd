"""Pipelines wiring holoscene's stages end to end; the CLI commands call these."""
from .stereo_demo import run_stereo_demo

__all__ = ["run_stereo_demo"]
