"""micropatterns: colour-mapped noise vector fields, generated and filtered at any distance.

The pipeline, one module per stage (see ``docs/architecture.md``)::

    example  ->  noise  ->  moments  ->  estimate  ->  colorfilter  ->  pattern
    (io, example.py)  (noise.py)  (moments.py)  (estimate.py)  (colormap.py, colorfilter.py)

Quick start::

    import micropatterns as mp
    field = mp.NoiseField.from_images(["a.png", "b.png"], seed=0)
    cmap = mp.Colormap.from_image("cm.png")
    pat = mp.Pattern(field, cmap)
    rgb = pat.filtered(uv, duv_dx, duv_dy)       # (..., 3) linear RGB
    mean, cov = field.moments(uv, duv_dx, duv_dy)  # (..., k), (..., k, k)
"""

from .core.colorfilter import ColorTable
from .core.colormap import Colormap, builtin as builtin_colormap, linear_to_srgb, srgb_to_linear
from .core.example import GaussianTransform, gabor_pair, gaussianize, spectral_noise
from .core.field import NoiseField
from .core.moments import MomentPyramid
from .core.pattern import Pattern
from .errors import MicropatternsError
from .presets import PRESET_NAMES, load_preset

__version__ = "0.1.0"

__all__ = [
    "ColorTable", "Colormap", "GaussianTransform", "MicropatternsError", "MomentPyramid",
    "NoiseField", "PRESET_NAMES", "Pattern", "builtin_colormap", "gabor_pair", "gaussianize",
    "linear_to_srgb", "load_preset", "spectral_noise", "srgb_to_linear",
]
