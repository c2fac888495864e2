"""What the GPU benches share: interleaved frame timing and the short name of a setting."""

from __future__ import annotations

import statistics

from ..gl.cost import filtered_cost

#: Short names of the renderer keywords in labels; any other key is written as it is.
_SHORT = {"mixture": "mix", "colour_filter": ""}


def interleaved(timers, rounds: int, warmup_rounds: int) -> list[float]:
    """Median ms of each frame timer (a function drawing one frame, returning its ms), one
    frame of each in turn per round: on a shared machine a slow spell then slows them all
    alike instead of whichever setting it falls on."""
    for _ in range(warmup_rounds):
        for t in timers:
            t()
    times = [[] for _ in timers]
    for _ in range(rounds):
        for i, t in enumerate(timers):
            times[i].append(t())
    return [float(statistics.median(ts)) for ts in times]


def setting_label(mode: str, kw: dict, default: dict) -> str:
    """``unfiltered``, ``naive``, ``authors aniso 4``, or ours as its probes and aniso cap
    (``p2 a16``, ``auto a16``) followed by the other keys that differ from ``default``
    (``mix=off``, ``correlated``, ``gradient``, ``split=2``; a key the default lacks is shown
    whatever its value), ``default`` first for the default itself."""
    if mode == "authors":
        return f"authors aniso {kw.get('aniso_level', 1.0):g}"
    if mode == "temporal":
        return f"temporal, {kw.get('frames', 1)} frames"
    if mode != "ours":
        return mode
    parts = []
    if "probes" in kw:
        parts.append("auto" if kw["probes"] == 0 else f"p{kw['probes']}")
    if "max_aniso" in kw:
        parts.append(f"a{kw['max_aniso']}")
    for k, v in kw.items():
        if k in ("probes", "max_aniso") or (k in default and default[k] == v):
            continue
        if isinstance(v, bool):
            parts.append((_SHORT.get(k) or k) + ("" if v else "=off"))
        else:
            parts.append(_SHORT.get(k, f"{k}=") + (f"{v:g}" if isinstance(v, float) else str(v)))
    text = " ".join(parts)
    return (f"default ({text})" if text else "default") if kw == default else text


def fetches(pattern, mode: str, kw: dict, dx, dy) -> dict:
    """``fetches_per_pixel`` (and probes) of ours from :func:`micropatterns.gl.cost.filtered_cost`
    over the footprints ``dx, dy``; None for the modes it does not count."""
    if mode != "ours":
        return {"fetches_per_pixel": None}
    try:
        s = pattern.estimator.with_(**kw)
    except TypeError:      # a renderer keyword that is not an estimator setting
        return {"fetches_per_pixel": None}
    return filtered_cost(dx, dy, pattern.field.side, pattern.field.k, s)


def frame_row(camera: str, mode: str, kw: dict, default: dict, ms: float, err: float) -> dict:
    """One JSON row of ours: the setting as given and the legacy columns of the table."""
    return {"camera": camera, "filter": mode, "setting": dict(kw), "probes": kw.get("probes"),
            "aniso": kw.get("max_aniso", 16), "mixture": kw.get("mixture", True),
            "colour_filter": kw.get("colour_filter") or "diagonal",
            "default": bool(mode == "ours" and kw == default), "ms": float(ms), "rmse": float(err)}
