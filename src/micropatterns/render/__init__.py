"""Rendering a pattern or its shading on the CPU or the GPU."""

from ..core.conventions import BACKENDS, GPU_DEFAULT, MODE_NAMES, MODES, SKY, SKY_SRGB
from .dispatch import gpu_renderer, render, render_cpu

__all__ = ["BACKENDS", "GPU_DEFAULT", "MODES", "MODE_NAMES", "SKY", "SKY_SRGB", "gpu_renderer", "render", "render_cpu"]
