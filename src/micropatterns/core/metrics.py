"""Image error measures of the experiments (METHOD §8).

Every RMSE is the root mean square, over pixels, of the Euclidean RGB distance.
"""

from __future__ import annotations

import numpy as np

from .colormap import linear_to_srgb

# sRGB primaries, D65 white (IEC 61966-2-1).
_RGB_TO_XYZ = np.array([
    [0.4124564, 0.3575761, 0.1804375],
    [0.2126729, 0.7151522, 0.0721750],
    [0.0193339, 0.1191920, 0.9503041],
])
_WHITE = _RGB_TO_XYZ.sum(axis=1)


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    """RMS over pixels of ``‖a − b‖₂`` along the last axis, ``(..., c)``."""
    d = np.asarray(a, np.float64) - np.asarray(b, np.float64)
    return float(np.sqrt(np.mean(np.sum(d * d, axis=-1))))


def rmse_srgb(a: np.ndarray, b: np.ndarray) -> float:
    """RMSE of the sRGB-encoded values in [0, 1] of two linear-RGB images."""
    return rmse(linear_to_srgb(a), linear_to_srgb(b))


def srgb8(linear: np.ndarray) -> np.ndarray:
    """Linear RGB -> the 8-bit sRGB code values a PNG of it stores (``round(255 · sRGB)``)."""
    return np.rint(linear_to_srgb(linear) * 255.0).astype(np.uint8)


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    """PSNR in dB of two 8-bit images (``inf`` when they are equal)."""
    d = np.asarray(a, np.float64) - np.asarray(b, np.float64)
    mse = float(np.mean(d * d))
    return float("inf") if mse == 0 else 10.0 * np.log10(255.0 ** 2 / mse)


def psnr_srgb8(a: np.ndarray, b: np.ndarray) -> float:
    """PSNR of two linear-RGB images as 8-bit sRGB (how GPU ≡ CPU is judged)."""
    return psnr(srgb8(a), srgb8(b))


def linear_to_lab(rgb: np.ndarray) -> np.ndarray:
    """Linear sRGB ``(..., 3)`` (clipped to [0, 1]) -> CIE L*a*b* (D65)."""
    xyz = np.clip(rgb, 0.0, 1.0) @ _RGB_TO_XYZ.T / _WHITE
    d = 6.0 / 29.0
    f = np.where(xyz > d ** 3, np.cbrt(xyz), xyz / (3 * d * d) + 4.0 / 29.0)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], -1)


def delta_e(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """CIE76 ΔE per pixel between two linear-RGB images."""
    d = linear_to_lab(a) - linear_to_lab(b)
    return np.sqrt(np.sum(d * d, axis=-1))


def mean_delta_e(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(delta_e(a, b)))


def moment_rmse(est: np.ndarray, exact: np.ndarray, scale) -> list[float]:
    """Per-channel RMSE of ``(..., k)`` estimates, divided by ``scale`` ``(k,)``."""
    d = (np.asarray(est) - np.asarray(exact)).reshape(-1, np.shape(est)[-1])
    return [float(x) for x in np.sqrt(np.mean(d * d, axis=0)) / np.asarray(scale)]
