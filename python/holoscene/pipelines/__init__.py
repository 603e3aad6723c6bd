"""Pipelines: wire the stages (sensors -> registration/stereo -> grids/detections -> context) end to end."""
