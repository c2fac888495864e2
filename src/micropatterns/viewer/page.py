"""What the viewer's page gets: shader sources, defines, uniforms and config."""

from __future__ import annotations

import functools
import hashlib
import json
from http import HTTPStatus
from pathlib import Path

import numpy as np

from ..core.colorfilter import SigmaAxis
from ..core.conventions import SKY, USER_MODES, RenderMode
from ..core.correlated import FILTERS
from ..core.noise import seed_mix
from ..core.settings import REALTIME, SETTINGS
from ..core.temporal import ACCUMULATION_WINDOW
from ..design import spec
from ..gl.glsl import SHADER_DIR, manifest_defines, shader_source
from ..gl.renderer import REFERENCE_PASS
from ..gl.shading import shading_defines
from ..gl.uniforms import pattern_uniforms as gpu_pattern_uniforms, table_uniforms
from ..presets import PRESETS
from ..scene import CAMERAS, PerspectiveView
from ..shading.lean import MODES, MODES as SHADING_MODES, Lighting
from .cache import MAX_UPLOAD, UPLOAD_FIELDS, Cache, ViewerError

#: The plane.frag modes the page compiles (unfiltered, naive, ours, reference, temporal).
PAGE_MODES = USER_MODES
#: The modes the colour filter changes (ours, temporal), as in :meth:`gpu.GPURenderer.render`.
CORRELATED_MODES = (RenderMode.FILTERED, RenderMode.TEMPORAL)


def plane_defines(manifest: dict, mode: int, correlated: bool = False) -> dict:
    """The defines of ``plane.frag`` for a bake and a mode, as :class:`gl.renderer.GPURenderer`
    builds them for a float moment pyramid (mixture on); ``correlated``: the full-covariance
    colour filter (two noises only), which reads the covariance pyramid."""
    return _plane_defines(manifest_defines(manifest), mode, correlated)


def _plane_defines(pattern: dict, mode: int, correlated: bool = False) -> dict:
    return {
        **pattern,
        "MP_MODE": int(mode),
        "MP_MIXTURE": 1,
        "MP_COVARIANCE": int(bool(correlated)),
        "MP_CORRELATED": int(bool(correlated)),
        "MP_SCREEN_DERIVATIVES": 0,
        # The real-time estimator's compile-time switches (its gradient floor) in the filtered mode.
        **(REALTIME.defines() if int(mode) == RenderMode.FILTERED else {"MP_GRADIENT": 0}),
    }


def pattern_uniforms(manifest: dict) -> dict:
    """The pattern uniforms of the shader library for a bake (what :class:`gl.pattern.GPUPattern`
    sets for float textures), from its manifest; arrays as lists, ready for JSON.

    They come from :func:`micropatterns.gl.uniforms.pattern_uniforms` and
    :func:`micropatterns.gl.uniforms.table_uniforms`, the functions GPUPattern uses, fed with the
    manifest's field, tiling and σ ladders.
    """

    table = manifest["colour_table"]
    tiling = manifest["tiling"]
    u = gpu_pattern_uniforms(manifest["noise"]["mean"], manifest["example_side"], tiling["tile_scale"],
                             tiling["seed"])
    u.update(table_uniforms([SigmaAxis.from_dict(ax) for ax in table["axes"]], tuple(table["atlas_size"])))
    return {name: (np.asarray(v).ravel().tolist() if isinstance(v, np.ndarray) else v) for name, v in u.items()}


def page_shaders(manifest: dict) -> dict:
    """Every GLSL ES 3.00 source the page compiles for a bake: the vertex stage, plane.frag
    per mode, ours in two passes (``colour_pass``: colour_pass.frag's MP_PASS 0 and 1, what a
    colour edit redraws), the present pass and the footprint probe; for two noises also ``correlated``
    (plane.frag's ``ours`` with the correlated colour filter, :data:`CORRELATED_MODES`) and
    ``shading`` (shading.frag per mode of :data:`micropatterns.shading.lean.MODES`, the two
    noises as slopes). The page compiles each program when it is first drawn."""
    return shader_set(manifest)[0]


def shader_set(manifest: dict) -> tuple[dict, str]:
    """:func:`page_shaders` and a digest of them: a page that holds them sends it
    (``X-Page-Shaders``) and its next pattern's JSON leaves them out when they are the same
    (450 kB for two noises). They depend on the bake only through its pattern defines and
    channels, so they are assembled once per kind of bake and version of the library (56 ms,
    a tenth of a warm noise edit's re-bake; an edited shader file is a new version)."""
    pattern = manifest_defines(manifest)
    stamp = tuple((p.name, p.stat().st_mtime_ns) for p in sorted(SHADER_DIR.iterdir()))
    return _shader_set(tuple(sorted(pattern.items())), int(manifest["channels"]) == 2, stamp)


@functools.lru_cache(maxsize=16)
def _shader_set(pattern: tuple, two: bool, stamp: tuple) -> tuple[dict, str]:
    shaders = _assemble(dict(pattern), two)
    return shaders, hashlib.sha256(json.dumps(shaders, sort_keys=True).encode()).hexdigest()[:32]


def _assemble(pattern: dict, two: bool) -> dict:
    base = _plane_defines(pattern, 2)
    return {
        "vertex": shader_source("quad.vert", "es300", base),
        "plane": {str(int(m)): shader_source("plane.frag", "es300", _plane_defines(pattern, m)) for m in PAGE_MODES},
        "correlated": {str(int(m)): shader_source("plane.frag", "es300", _plane_defines(pattern, m, correlated=True))
                       for m in (CORRELATED_MODES if two else ())},
        "shading": {m: shader_source("shading.frag", "es300", shading_defines(pattern, m))
                    for m in (MODES if two else ())},
        # ours in two passes (colour_pass.frag), for the colour edits: the probes' moments, then
        # their colours; the diagonal colour filter only (the correlated one needs each probe's Σ12);
        # and the edit of one key's or stop's colour, from the frame and its response kept (MP_PASS 2).
        "colour_pass": {str(p): shader_source("colour_pass.frag", "es300", {**base, "MP_PASS": p}) for p in (0, 1, 2)},
        "present": shader_source("view_present.frag", "es300"),
        "footprint": shader_source("view_footprint.frag", "es300"),
    }


def design_limits() -> dict:
    """The design validator's names, bounds and defaults, for the page's controls (one source:
    :func:`micropatterns.design.spec.schema`)."""
    return spec.schema()


def config(initial: dict | None = None, lighting=None) -> dict:
    """What the page needs before any pattern: presets, cameras, modes, colour filters,
    shading modes and the ``mp_shading_*`` uniforms of ``lighting`` (a
    :class:`micropatterns.shading.lean.Lighting`; default ``Lighting()``), sky, defaults."""

    return {
        "presets": [{"name": p.name, "description": p.description, "thumbnail": f"/api/thumbnail/{p.name}"}
                    for p in PRESETS.values()],
        "design_limits": design_limits(),
        "cameras": {name: {"eye": [float(x) for x in c.eye], "pitch": float(c.pitch), "yaw": float(c.yaw),
                           "fov_y": float(c.fov_y)} for name, c in CAMERAS.items()},
        # The page's modes by name -> MP_MODE (not every user mode: see PAGE_MODES).
        "modes": {RenderMode(m).name.lower(): int(m) for m in PAGE_MODES},
        "colour_filters": list(FILTERS),
        # Shading (two noises as slopes): its modes and the fixed light of shading.lean.Lighting.
        "shading_modes": list(SHADING_MODES),
        "lighting": {name: (list(v) if isinstance(v, tuple) else v)
                     for name, v in (lighting or Lighting()).uniforms().items()},
        "sky": [float(x) for x in SKY],
        "far": float(PerspectiveView.far),
        # The estimator's settings the page sets, each with its uniform (one table: SETTINGS).
        "estimator_uniforms": {s.name: s.uniform for s in SETTINGS if s.uniform},
        "defaults": {**REALTIME.keywords(s.name for s in SETTINGS if s.uniform),
                     "camera": "oblique", "mode": "filtered", "scale": 1.0, "spp": 64,
                     "colour_filter": "diagonal", "shading": "colour", "shading_left": "lean",
                     "shading_right": "mean"},
        # The real-time estimator's probes, named so in the probes menu (--probes may start elsewhere).
        "realtime": {"probes": REALTIME.probes},
        "ref_seed_mix": seed_mix(0),
        "reference_pass": int(REFERENCE_PASS),
        "temporal_window": int(ACCUMULATION_WINDOW),
        "max_upload": MAX_UPLOAD,
        "upload_fields": list(UPLOAD_FIELDS),
        "initial": initial,
    }


def texel_names(manifest: dict, *, table: bool = True) -> list[str]:
    """The bake files the page uploads, in the order of their bundle (``GET /cache/ID/texels``):
    the moment pyramid level by level, the covariance pyramid's (two noises: the correlated
    colour filter and lean read it), the colour table (not where ``table`` is false: the page
    holds it)."""
    files = manifest["files"]
    levels = range(int(manifest["levels"]))
    names = [f"moments_l{lv}" for lv in levels]
    if int(manifest["channels"]) == 2 and "covariance_l0" in files:
        names += [f"covariance_l{lv}" for lv in levels]
    return [*names, "colour_table"] if table else names


def texel_paths(cache: Cache, pid: str, manifest: dict | None = None, *, table: bool = True) -> list[Path]:
    """The paths of :func:`texel_names`'s files of a cached pattern, in that order; without
    the colour table where ``table`` is false (the page holds it: a noise edit's table is
    often the last one's, a quarter of a 512² pattern's bytes)."""
    manifest = manifest or cache.manifest(pid)
    root = cache.bake_dir(pid)
    return [root / manifest["files"][name]["bin"] for name in texel_names(manifest, table=table)]


def texel_parts(cache: Cache, pid: str, *, table: bool = True) -> list:
    """What ``GET /cache/ID/texels`` sends: the bytes of :func:`texel_paths`'s files while the
    pattern is a live bake (:mod:`micropatterns.viewer.live`: the page has them, so its entry
    may be written now), else their paths."""
    parts = cache.live.texels(pid, lambda m: texel_names(m, table=table))
    return parts if parts is not None else texel_paths(cache, pid, table=table)


def texel_sizes(cache: Cache, pid: str) -> tuple[dict, list[int]]:
    """The manifest of a cached pattern and the sizes of its :func:`texel_names` files: from
    memory while its entry is written (a live bake, :mod:`micropatterns.viewer.live`), else
    from its files."""
    live = cache.live.get(pid)
    if live is not None:
        manifest = live.prepared.manifest
        return manifest, [len(live.prepared.encoded[name]) for name in texel_names(manifest)]
    manifest = cache.manifest(pid)
    paths = texel_paths(cache, pid, manifest)
    try:
        return manifest, [p.stat().st_size for p in paths]
    except OSError:
        raise ViewerError("not found: the pattern is not in the cache any more; load it again",
                          HTTPStatus.NOT_FOUND) from None


def page_pattern(cache: Cache, entry: dict, shaders_held: str | None = None) -> dict:
    """The JSON the page loads for a cached pattern: where its bake and pictures are, its
    manifest, the sizes of its texel files (fetched as one bundle: 23 requests took 0.9-2 s
    on a loaded 2-core machine), the pattern uniforms and the assembled shaders with their
    digest (``shaders`` null where it is ``shaders_held``, the digest of those the page holds)."""
    pid = entry["id"]
    manifest, sizes = texel_sizes(cache, pid)
    est = manifest.get("estimator", {})
    shaders, digest = shader_set(manifest)
    # The table's entry holds the SHA-256 of its texels: its digest names them (hashing the
    # 1.1 MB again was a few ms an answer, and a read of the file for an entry on disk).
    table = hashlib.sha256(json.dumps(manifest["files"]["colour_table"], sort_keys=True).encode()).hexdigest()[:32]
    return {
        "id": pid,
        "label": entry["label"],
        "channels": int(manifest["channels"]),
        "side": int(manifest["example_side"]),
        "base": f"/cache/{pid}/bake/",
        "manifest": f"/cache/{pid}/bake/manifest.json",
        "bake_manifest": manifest,
        # ``url?table=0``: all but the colour table, for a page that holds the table of digest ``table``.
        "texels": {"url": f"/cache/{pid}/texels", "names": texel_names(manifest), "bytes": sizes, "table": table},
        "inputs": [{"role": p["role"], "label": p["label"], "url": f"/cache/{pid}/inputs/{p['file']}"}
                   for p in entry["inputs"]],
        "uniforms": pattern_uniforms(manifest),
        "shaders": None if digest == shaders_held else shaders,
        "shaders_id": digest,
        "estimator": {"probes": int(est.get("probes", 0)), "max_aniso": int(est.get("max_aniso", 16))},
        **design_fields(entry),
    }


def design_fields(entry: dict) -> dict:
    """What the design panel reads of a pattern: its design (None for presets, uploads and
    bakes), the command line that bakes it, and where its bake zip is."""
    source = entry.get("source", {})
    own = "bake" not in source      # a user's bake directory is not zipped
    return {"design": source.get("design"), "command": source.get("command"),
            "download": f"/cache/{entry['id']}/download/bake.zip" if own else None}
