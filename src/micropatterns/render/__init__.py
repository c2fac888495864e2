"""Rendering a pattern or its shading on the CPU or the GPU."""

from ..core.conventions import BACKENDS, MODE_NAMES, MODES, SKY, SKY_SRGB
from ..core.settings import REALTIME, EstimatorSettings
from .dispatch import gpu_renderer, render, render_cpu

__all__ = ["BACKENDS", "REALTIME", "EstimatorSettings", "MODES", "MODE_NAMES", "SKY", "SKY_SRGB", "gpu_renderer", "render", "render_cpu"]
