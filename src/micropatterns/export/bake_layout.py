"""The manifest's ``layout`` block of a bake: how its textures' texels are stored, oriented
and sampled, in words for the readers of ``manifest.json`` (engines, the example pages)."""

from __future__ import annotations


def layout_block(main: list[str], cov: list[str] | None) -> dict:
    """The layout of a bake whose moment texture holds channels ``main`` and whose covariance
    texture ``cov`` (None: the bake holds none)."""
    layout = {
        "moments": {
            "texture": "moments.ktx2",
            "channels": main,
            "values": "centred: moments of E0 - noise.mean (add noise.mean back to the blended mean)",
        },
        "colour_table": {
            "texture": "colour_table.ktx2",
            "channels": ["R", "G", "B", "A"],
            "values": "linear RGB, alpha = 1 (srgb8: sRGB-encoded, upload as SRGB8_ALPHA8: the GPU "
                      "decodes to linear before filtering)",
        },
        "rows": "row-major, row 0 first; row 0 = v low (y low); texel (i, j) = column i, row j; "
                "channels interleaved",
        "texel_centre": "texel (i, j) of a level of side s is centred at uv = ((i + 0.5) / s, (j + 0.5) / s)",
        "orientation": "no flip: upload rows in file order, texture coordinate = uv (KTXorientation 'ru')",
        "levels": "level l is (side >> l) x (side >> l), down to 1x1; every level is stored: upload each, "
                  "never generate mipmaps",
        "moments_sampler": {"wrap": "REPEAT", "min_filter": "LINEAR_MIPMAP_LINEAR", "mag_filter": "LINEAR",
                            "filter": "trilinear"},
        "table_sampler": {"wrap": "CLAMP_TO_EDGE", "min_filter": "LINEAR", "mag_filter": "LINEAR",
                          "filter": "bilinear inside each copy", "mipmaps": "none"},
        "table_lookup": "per axis: u = (x - lo) / (hi - lo); copy k below sigma "
                        "(k = 0 if sigma < sigmas[1] else floor(log2(sigma / sigmas[1]) / log2(ratio)) + 1, "
                        "clamped to [0, n - 2]); blend copies k and k + 1 with "
                        "t = clamp((sigma^2 - sigmas[k]^2) / (sigmas[k+1]^2 - sigmas[k]^2), 0, 1); "
                        "inside copy c the atlas texel coordinate is offsets[c] + clamp(u * sizes[c], 0.5, "
                        "sizes[c] - 0.5), divided by atlas_size for the sampler; 2D: the 2 x 2 copies "
                        "(x copy, y copy) blended bilinearly in (tx, ty)",
    }
    if cov is not None:
        layout["covariance"] = {"texture": "covariance.ktx2", "channels": cov,
                                "values": "centred cross moment of the two noises"}
    return layout
