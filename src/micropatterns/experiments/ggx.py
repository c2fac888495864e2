"""The error of the GGX mapping of filtered slopes (docs/shading.md, "GGX for engines").

On the CPU shading path: the radiance of a GGX surface whose normals are a pattern's slope
pair (:mod:`micropatterns.core.slopes`), its engine roughness r0 everywhere. The reference
supersamples the UNFILTERED normals over each pixel's footprint; the filtered modes shade one
GGX lobe per pixel from the footprint's collapsed slope moments (what an engine material
gets from ``mp_filtered_normal`` and the roughness functions):

* ``mean`` — the normal of the mean slope, roughness r0 (a plain normal map's MIP);
* ``isotropic`` — the same normal, the covariance folded into one α (MeshStandardMaterial);
* ``anisotropic`` — the same normal, αt, αb and θ (MeshPhysicalMaterial's anisotropy).
"""

from __future__ import annotations

import numpy as np

from ..core.reference import footprint_samples
from ..errors import MicropatternsError
from ..scene import make_view
from ..shading.cpu import view_directions
from ..shading.ggx import ggx_anisotropic, ggx_isotropic, isotropic_lobe, pack, shade_ggx
from ..shading.lean import SHADING_DEFAULT, Lighting
from .shading import far_half

#: The filtered modes of :func:`ggx_error`.
GGX_MODES = ("mean", "isotropic", "anisotropic")


def ggx_images(pattern, view, lighting: Lighting = Lighting(), base_roughness: float = 0.3, *,
               estimator=SHADING_DEFAULT, spp: int = 256, seed: int = 0) -> dict:
    """Radiance ``(n,)`` of the view's plane pixels per mode of :data:`GGX_MODES` and
    ``reference``, for ``pattern``'s slope pair (``estimator``: the probes of the moments)."""
    if getattr(pattern, "slopes", None) is None:
        raise MicropatternsError("the GGX study reads a slope pair: give a shiny preset, --slopes or --height")
    field = pattern.slopes.field
    uv, dx, dy, valid = view.footprints()
    u, a, b = uv[valid], dx[valid], dy[valid]
    vdir = view_directions(view, u, lighting)
    base = isotropic_lobe(np.full(u.shape[0], base_roughness ** 2))
    ref = np.empty(u.shape[0])
    for i, j, v in footprint_samples(field, u, a, b, spp, seed=seed):
        ref[i:j] = shade_ggx(v, base[i:j, None], vdir[i:j, None, :], lighting).mean(axis=1)
    mean, cov = field.moments(u, a, b, estimator=estimator)
    c = pack(cov)
    lobes = {"mean": base, "isotropic": isotropic_lobe(ggx_isotropic(c, base_roughness)),
             "anisotropic": ggx_anisotropic(c, base_roughness)}
    out = {m: shade_ggx(mean, lobe, vdir, lighting) for m, lobe in lobes.items()}
    out["reference"] = ref
    return out


def ggx_error(pattern, *, size: int = 128, camera: str = "grazing", lighting: Lighting = Lighting(),
              base_roughness: float = 0.3, spp: int = 256, seed: int = 0, estimator=SHADING_DEFAULT) -> dict:
    """Per mode: the radiance RMSE against the reference over the plane pixels, and the ratio
    of the far half's mean radiance to the reference's."""
    view = make_view(camera, size, size)
    rad = ggx_images(pattern, view, lighting, base_roughness, estimator=estimator, spp=spp, seed=seed)
    valid = view.footprints()[3]
    far = far_half(view)[valid]
    ref = rad["reference"]
    return {"pixels": int(valid.sum()), "spp": int(spp), "base_roughness": float(base_roughness),
            "rmse": {m: float(np.sqrt(np.mean((rad[m] - ref) ** 2))) for m in GGX_MODES},
            "far_energy": {m: float(rad[m][far].mean() / ref[far].mean()) for m in GGX_MODES}}
