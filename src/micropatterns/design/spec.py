"""The design document: a whole pattern as one small JSON object (noise parameters, colour
keys, seed), read as strictly as a palette.

A design is validated into frozen settings (:class:`Design`) whose :meth:`Design.to_dict`
is the canonical document: every default filled in, numbers as floats, keys sorted when
dumped (:meth:`Design.canonical`), so equal designs have equal bytes and one digest. The
format is documented in ``docs/guide.md`` ("Designing a pattern"); :mod:`.build` turns a
design into examples, a colour map and a pattern.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass

from ..core.colormap import PROFILES, check_key_positions, parse_colour
from ..core.noise import SEED_MAX
from ..errors import MicropatternsError
from ..io.files import path_label, read_bounded
from ..io.jsondoc import strict_json

#: The ``format`` every design names, and the version this package reads.
FORMAT = "micropatterns-design"
VERSION = 1
#: Bytes of a design document at most (a few hundred paint dabs fit many times over).
MAX_DESIGN_BYTES = 256 * 1024
#: Nesting of a design at most: design > colormap > paint > dab > colour triple.
MAX_DEPTH = 6
#: Example sides a design may ask for (the viewer's upload bound is 2048² too).
SIZES = (64, 128, 256, 512, 1024, 2048)
MAX_STOPS = 64
MAX_KEYS_SIDE = 16
MAX_DABS = 4096
SPECTRA = ("band", "power")
GENERATORS = ("spectral", "gabor")
#: |correlation| at most: ±1 would make the two noises one (a singular covariance).
MAX_CORRELATION = 0.99
#: Default map resolution of a 2D key grid per side (the colour table's cost grows with its square).
KEYS_RESOLUTION = 128


def _fail(where: str, problem: str) -> None:
    raise MicropatternsError(f"design {where}: {problem}")


def _number(obj: dict, key: str, where: str, lo: float, hi: float, default=None) -> float:
    """A real number in ``[lo, hi]`` (not a bool, not a string), or the default when absent."""
    if key not in obj:
        if default is None:
            _fail(where, f"needs \"{key}\" (a number from {lo:g} to {hi:g})")
        return float(default)
    v = obj[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        _fail(f"{where}.{key}", f"{v!r} is not a number: give a number from {lo:g} to {hi:g}")
    try:
        f = float(v)
    except OverflowError:
        f = math.inf
    if not (math.isfinite(f) and lo <= f <= hi):
        _fail(f"{where}.{key}", f"{v!r} is out of range: give a number from {lo:g} to {hi:g}")
    return f


def _whole(v):
    """An integer field's value: a float of integral value (``64.0``, ``6.4e1``: JSON has one
    number type, and writers differ) as that int; anything else as it is, for the caller's
    check to refuse. Without this a size of 64.0 passed ``in SIZES`` and failed deep in numpy."""
    if isinstance(v, float) and math.isfinite(v) and v.is_integer():
        return int(v)
    return v


def _object(v, where: str, allowed: tuple[str, ...]) -> dict:
    if not isinstance(v, dict):
        _fail(where, f"must be a JSON object with keys {', '.join(allowed)}")
    extra = sorted(set(v) - set(allowed))
    if extra:
        _fail(where, f"unknown key \"{extra[0]}\": use {', '.join(allowed)}")
    return v


def _colour(c, where: str) -> str:
    """A colour key, checked by the palette parser, written back as ``#rrggbb`` (triples are
    rounded to 8 bits: the design stays what the page's colour picker shows)."""
    try:
        parse_colour(c)
    except MicropatternsError as e:
        _fail(where, str(e))
    if isinstance(c, str):
        return c.lower()
    return "#" + "".join(f"{round(float(x) * 255):02x}" for x in c)


# ------------------------------------------------------------------------------ noises

@dataclass(frozen=True)
class Param:
    """One number of a noise: its bounds and default, the one place the validator, the
    dataclasses' defaults and the viewer's design panel (:func:`schema`) read them from.
    ``hi`` None: half the design's size (a feature at most half the example wide)."""

    name: str
    lo: float
    hi: float | None
    default: float

    def parse(self, obj: dict, where: str, size: int) -> float:
        return _number(obj, self.name, where, self.lo, size / 2 if self.hi is None else self.hi, self.default)


#: A spectral noise's numbers (:class:`SpectralNoise`), in its field order.
SPECTRAL_PARAMS = (Param("scale", 2.0, None, 32.0), Param("bandwidth", 0.05, 2.0, 0.4),
                   Param("anisotropy", 0.0, 64.0, 0.0), Param("orientation", -180.0, 180.0, 0.0),
                   Param("beta", 0.0, 4.0, 2.0))
#: A Gabor noise's numbers (:class:`GaborNoise`), in its field order.
GABOR_PARAMS = (Param("scale", 2.0, None, 32.0), Param("orientation", -180.0, 180.0, 0.0),
                Param("spread", 0.02, 1.0, 0.15))
_SPECTRAL = {p.name: p for p in SPECTRAL_PARAMS}
_GABOR = {p.name: p for p in GABOR_PARAMS}


@dataclass(frozen=True)
class SpectralNoise:
    """One random-phase noise (:func:`micropatterns.core.example.spectral_gaussian`).

    ``scale``: feature size in texels (the band's wavelength); ``bandwidth``: the band's
    relative width; ``anisotropy``: 0 isotropic, more = features longer along
    ``orientation`` (degrees, 0 = along +x); ``spectrum`` ``power``: 1/f^``beta`` instead.
    """

    spectrum: str = SPECTRA[0]
    scale: float = _SPECTRAL["scale"].default
    bandwidth: float = _SPECTRAL["bandwidth"].default
    anisotropy: float = _SPECTRAL["anisotropy"].default
    orientation: float = _SPECTRAL["orientation"].default
    beta: float = _SPECTRAL["beta"].default

    KEYS = ("spectrum",) + tuple(_SPECTRAL)

    @classmethod
    def parse(cls, v, where: str, size: int) -> "SpectralNoise":
        o = _object(v, where, cls.KEYS)
        spectrum = o.get("spectrum", SPECTRA[0])
        if spectrum not in SPECTRA:
            _fail(f"{where}.spectrum", f"{spectrum!r} is unknown: use {' or '.join(SPECTRA)}")
        return cls(spectrum, *(p.parse(o, where, size) for p in SPECTRAL_PARAMS))


@dataclass(frozen=True)
class GaborNoise:
    """A complex Gabor noise (:func:`micropatterns.core.example.gabor_pair`): its real and
    imaginary parts are the two noises (phasor patterns). ``scale``: wavelength in texels;
    ``orientation``: direction the wave fronts run along (degrees); ``spread``: the lobe's
    relative width (orientation and frequency spread)."""

    scale: float = _GABOR["scale"].default
    orientation: float = _GABOR["orientation"].default
    spread: float = _GABOR["spread"].default

    KEYS = tuple(_GABOR)

    @classmethod
    def parse(cls, v, where: str, size: int) -> "GaborNoise":
        o = _object(v, where, cls.KEYS)
        return cls(*(p.parse(o, where, size) for p in GABOR_PARAMS))


# ------------------------------------------------------------------------------ colour maps

@dataclass(frozen=True)
class Stops:
    """A 1D map: gradient stops ``((position, "#rrggbb"), ...)``, as a JSON palette."""
    stops: tuple
    smooth: bool = True

    def to_dict(self) -> dict:
        return {"stops": [[p, c] for p, c in self.stops], "smooth": self.smooth}


@dataclass(frozen=True)
class Keys:
    """A 2D map: a grid of colour keys, rows from noise 2 low to high, columns from noise 1
    low to high, interpolated bilinearly in linear light over ``resolution``² texels, then
    painted with ``paint`` dabs ``(x, y, radius, "#rrggbb")`` (map units, in order)."""
    keys: tuple
    resolution: int = KEYS_RESOLUTION
    paint: tuple = ()

    def to_dict(self) -> dict:
        return {"keys": [list(r) for r in self.keys], "resolution": self.resolution,
                "paint": [list(d) for d in self.paint]}


@dataclass(frozen=True)
class Phasor:
    """A 2D phasor map: ``profile`` ∘ atan2 (:func:`micropatterns.core.colormap.phasor_map`)."""
    profile: str = "sine"

    def to_dict(self) -> dict:
        return {"phasor": self.profile}


def _items(v, where: str, length: int, form: str, least: int, most: int) -> list:
    """``(name, item)`` of a JSON list of ``least`` to ``most`` lists of ``length`` values
    each (``form`` shows one)."""
    if not isinstance(v, list) or not least <= len(v) <= most:
        _fail(where, f"give a list of {least} to {most} items {form}")
    for i, item in enumerate(v):
        if not isinstance(item, list) or len(item) != length:
            _fail(f"{where}[{i}]", f"{item!r} is not {form}")
    return [(f"{where}[{i}]", item) for i, item in enumerate(v)]


def _stops(o: dict, where: str) -> Stops:
    _object(o, where, ("stops", "smooth"))
    out = [(_number({"position": s[0]}, "position", w, 0.0, 1.0), _colour(s[1], w))
           for w, s in _items(o["stops"], f"{where}.stops", 2, '[position, "#rrggbb"]', 1, MAX_STOPS)]
    if any(b[0] < a[0] for a, b in zip(out, out[1:])):
        _fail(f"{where}.stops", "positions must increase: sort the stops")
    try:    # the palettes' own rule: positions apart by 0 (a step) or at least one finest texel
        check_key_positions([p for p, _ in out])
    except MicropatternsError as e:
        _fail(f"{where}.stops", str(e))
    smooth = o.get("smooth", True)
    if not isinstance(smooth, bool):
        _fail(f"{where}.smooth", f"{smooth!r}: give true or false")
    return Stops(tuple(out), smooth)


def _keys(o: dict, where: str) -> Keys:
    _object(o, where, ("keys", "resolution", "paint"))
    rows = o["keys"]
    if (not isinstance(rows, list) or not 2 <= len(rows) <= MAX_KEYS_SIDE
            or not all(isinstance(r, list) for r in rows) or len({len(r) for r in rows}) != 1
            or not 2 <= len(rows[0]) <= MAX_KEYS_SIDE):
        _fail(f"{where}.keys", f"give a grid of 2 to {MAX_KEYS_SIDE} rows of the same 2 to {MAX_KEYS_SIDE} colours")
    keys = tuple(tuple(_colour(c, f"{where}.keys[{j}][{i}]") for i, c in enumerate(r)) for j, r in enumerate(rows))
    res = _whole(o.get("resolution", KEYS_RESOLUTION))
    if isinstance(res, bool) or not isinstance(res, int) or not 16 <= res <= 512:
        _fail(f"{where}.resolution", f"{res!r}: give an integer from 16 to 512")
    dabs = []
    for w, d in _items(o.get("paint", []), f"{where}.paint", 4, '[x, y, radius, "#rrggbb"]', 0, MAX_DABS):
        x, y, r = (_number({n: v}, n, w, lo, 1.0) for n, v, lo in (("x", d[0], 0.0), ("y", d[1], 0.0),
                                                                      ("radius", d[2], 0.001)))
        dabs.append((x, y, r, _colour(d[3], w)))
    return Keys(keys, res, tuple(dabs))


# ------------------------------------------------------------------------------ the design

@dataclass(frozen=True)
class Design:
    """A validated design (see the module docstring; :func:`parse_design` makes one)."""

    size: int
    seed: int
    generator: str
    noises: tuple            # one or two SpectralNoise, or one GaborNoise (two noises)
    correlation: float
    colormap: object         # Stops, Keys or Phasor

    @property
    def channels(self) -> int:
        return 2 if self.generator == "gabor" else len(self.noises)

    def to_dict(self) -> dict:
        """The canonical document (every default written out)."""
        if self.generator == "gabor":
            noise = {"generator": "gabor", "gabor": _fields(self.noises[0])}
        else:
            noise = {"generator": "spectral", "correlation": self.correlation,
                     **{f"noise{i + 1}": _fields(n) for i, n in enumerate(self.noises)}}
        return {"format": FORMAT, "version": VERSION, "size": self.size, "seed": self.seed, "noise": noise,
                "colormap": self.colormap.to_dict()}

    def canonical(self) -> str:
        """The canonical JSON text: equal designs, equal bytes."""
        return json.dumps(self.to_dict(), sort_keys=True, indent=1, allow_nan=False) + "\n"

    def digest(self) -> str:
        return hashlib.sha256(self.canonical().encode()).hexdigest()[:16]


def _fields(obj) -> dict:
    return {k: getattr(obj, k) for k in obj.KEYS}


def parse_design(text, source: str = "design") -> Design:
    """Validate a design document (``str`` or ``bytes``, UTF-8 JSON).

    Raises
    ------
    MicropatternsError
        One line naming ``source``, the field and the fix: a document over
        :data:`MAX_DESIGN_BYTES` or nested deeper than :data:`MAX_DEPTH`, a duplicate key,
        an unknown key, a value of the wrong type or out of range.
    """
    raw = text if isinstance(text, bytes) else str(text).encode("utf-8")
    if len(raw) > MAX_DESIGN_BYTES:
        raise MicropatternsError(f"{source} is {len(raw):,} bytes: a design is at most {MAX_DESIGN_BYTES:,}")
    doc = strict_json(raw, source, "design", "export one from the viewer or see docs/guide.md", MAX_DEPTH)
    try:
        return _design(doc)
    except MicropatternsError as e:
        raise MicropatternsError(f"{source}: {str(e).removeprefix('design ')}") from None


def _design(doc) -> Design:
    o = _object(doc, "document", ("format", "version", "size", "seed", "noise", "colormap"))
    if o.get("format") != FORMAT:
        _fail("format", f"{o.get('format')!r}: a design names \"format\": \"{FORMAT}\"")
    version = _whole(o.get("version", VERSION))
    if version != VERSION or isinstance(version, bool) or not isinstance(version, int):
        _fail("version", f"{o.get('version')!r}: this micropatterns reads version {VERSION}")
    size = _whole(o.get("size", 512))
    if isinstance(size, bool) or not isinstance(size, int) or size not in SIZES:
        _fail("size", f"{size!r}: give one of {', '.join(map(str, SIZES))} (the examples' side in texels)")
    seed = _whole(o.get("seed", 0))
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_MAX:
        _fail("seed", f"{seed!r}: give an integer from 0 to {SEED_MAX}")
    if "noise" not in o or "colormap" not in o:
        _fail("document", "needs \"noise\" and \"colormap\"")
    n = _object(o["noise"], "noise", ("generator", "correlation", "noise1", "noise2", "gabor"))
    generator = n.get("generator", "spectral")
    if generator not in GENERATORS:
        _fail("noise.generator", f"{generator!r} is unknown: use {' or '.join(GENERATORS)}")
    if generator == "gabor":
        wrong = [k for k in ("noise1", "noise2", "correlation") if k in n]
        if wrong:
            _fail(f"noise.{wrong[0]}", "a Gabor noise makes both noises (Re, Im): give \"gabor\": {...} only")
        noises, rho = (GaborNoise.parse(n.get("gabor", {}), "noise.gabor", size),), 0.0
    else:
        if "gabor" in n:
            _fail("noise.gabor", "needs \"generator\": \"gabor\"")
        if "noise1" not in n:
            _fail("noise", "needs \"noise1\" (and \"noise2\" for a 2D colour map)")
        noises = tuple(SpectralNoise.parse(n[k], f"noise.{k}", size) for k in ("noise1", "noise2") if k in n)
        rho = _number(n, "correlation", "noise", -MAX_CORRELATION, MAX_CORRELATION, 0.0)
        if len(noises) == 1 and rho != 0.0:
            _fail("noise.correlation", "needs two noises: add \"noise2\" or drop the correlation")
    channels = 2 if generator == "gabor" else len(noises)
    cm = o["colormap"]
    if not isinstance(cm, dict):
        _fail("colormap", "must be an object with \"stops\" (1D), \"keys\" (2D) or \"phasor\" (2D)")
    kinds = [k for k in ("stops", "keys", "phasor") if k in cm]
    if len(kinds) != 1:
        _fail("colormap", "give exactly one of \"stops\" (1D), \"keys\" (2D) or \"phasor\" (2D)")
    if kinds[0] == "stops":
        cmap = _stops(cm, "colormap")
    elif kinds[0] == "keys":
        cmap = _keys(cm, "colormap")
    else:
        _object(cm, "colormap", ("phasor",))
        if cm["phasor"] not in PROFILES:
            _fail("colormap.phasor", f"{cm['phasor']!r} is unknown: use {', '.join(PROFILES)}")
        cmap = Phasor(cm["phasor"])
    want = 1 if isinstance(cmap, Stops) else 2
    if want != channels:
        _fail("colormap", f"a {'1D' if want == 1 else '2D'} map takes {want} noise{'s' * (want > 1)}, the design "
                          f"makes {channels}: {'use stops' if channels == 1 else 'use keys or phasor'}")
    return Design(size, seed, generator, noises, rho, cmap)


def schema() -> dict:
    """The design format's names, bounds and defaults as JSON, for the viewer's design panel
    (``/api/config``'s ``design_limits``): what it offers is what :func:`parse_design` takes.
    A noise number's ``max`` None is half the design's size."""
    def params(ps):
        return {p.name: {"min": p.lo, "max": p.hi, "default": p.default} for p in ps}
    return {"format": FORMAT, "version": VERSION, "sizes": list(SIZES), "max_correlation": MAX_CORRELATION,
            "max_stops": MAX_STOPS, "max_keys_side": MAX_KEYS_SIDE, "max_dabs": MAX_DABS,
            "max_bytes": MAX_DESIGN_BYTES, "profiles": list(PROFILES), "spectra": list(SPECTRA),
            "generators": list(GENERATORS), "keys_resolution": KEYS_RESOLUTION,
            "spectral": params(SPECTRAL_PARAMS), "gabor": params(GABOR_PARAMS)}


def load_design(path) -> Design:
    """:func:`parse_design` of a file: a regular file of at most :data:`MAX_DESIGN_BYTES`
    (:func:`micropatterns.io.files.read_bounded`; a FIFO is refused, not waited on)."""
    return parse_design(read_bounded(path, "a design JSON", MAX_DESIGN_BYTES), path_label(path))
