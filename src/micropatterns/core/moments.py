"""Moment pyramids (METHOD §3): per level, the mean, variance and covariance of each block.

For a field of k channels (examples E, E', …, all W×W) level l holds, per texel P (a
block of 2^l × 2^l level-0 texels):

    E_l(P)  = mean of E0 over P                                      (50)
    V_l(P)  = mean of (E0 − E_l(P))² over P                          (53)
    C_l(P)  = mean of (E0 − E_l(P)) (E0' − E'_l(P)) over P           (57)

V and C are exact statistics of the level-0 texels inside the block, computed from block
sums of the centred data in float64, never the spread of level-(l−1) means.

Two storage forms are supported, because which one filters better is a measured choice
(see ``docs/architecture.md`` and the ``bench`` command):

* ``"centred"`` (default): channels ``[E_1..E_k, V_1..V_k, C_12, C_13, …]``; a filtered
  fetch interpolates V and C directly.
* ``"raw"``: ``[E_1..E_k, M_1..M_k, X_12, …]`` with ``M = mean(E0²)``, ``X = mean(E0·E0')``
  on centred data; the estimator forms ``V = M − E²`` after filtering, which adds the spread
  between the texels that the bilinear fetch mixes.

All values are of the centred examples (``E0 − ē``), which is what keeps float16 storage of
the raw form usable.

Deblurring (``sharpen=True``, the default): the estimators read level l with bilinear
fetches at random sub-texel offsets (the tile offsets), which average the blocks with a
tent of one texel on top of the block's box — a kernel of variance 1/4 texel² per axis
instead of the box's 1/12. The mean channels of levels ≥ 1 are therefore stored
pre-corrected, ``E_l − (1/12) ∇² E_l`` (5-point periodic Laplacian), which cancels the
excess 1/6 texel² to second order: a bilinear fetch then approximates the box average of
the shifted block. In the raw form the second moments get the same correction so that
``M − E²`` stays consistent. Level 0 is never changed: it is the noise itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from ..errors import MicropatternsError
from .batch import map_tasks, row_bands
from .texture import MipChain

FORMS = ("centred", "raw")
#: The smallest level side built in row bands on the pool's threads; smaller levels (a 1/256th
#: of level 0's work and less, at 512²) are built whole on the calling thread.
BAND_SIDE = 64


def channel_pairs(k: int) -> list[tuple[int, int]]:
    """Pairs (a, b), a < b, in the order the covariance channels are stored."""
    return list(combinations(range(k), 2))


def half(x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The next level of a box pyramid: the mean over 2×2 blocks of planes ``(c, W, W)``
    (into ``out``, ``(c, W/2, W/2)``, when given).

    Summed as ``((0 + a00) + a01) + a10 + a11``, then divided by 4: the order (and the zero it
    starts from) of numpy's ``x.reshape(s, 2, s, 2, c).mean(axis=(1, 3))`` over C-ordered
    interleaved ``(W, W, c)`` texels, which the pyramids were built with; so are their bits."""
    r = np.add(x[:, 0::2, 0::2], x[:, 0::2, 1::2], out=out)
    r += x[:, 1::2, 0::2]
    r += x[:, 1::2, 1::2]
    r += 0.0            # a block of -0.0 sums to +0.0 from numpy's zero start
    r /= 4.0
    return r


def laplacian(x: np.ndarray, rows: tuple[int, int] | None = None) -> np.ndarray:
    """5-point periodic Laplacian of planes ``(c, S, S)``: ``x[i−1] + x[i+1] + x[j−1] + x[j+1] − 4x``
    in that order (that of the ``np.roll`` sum it replaces), from a wrapped copy of the rows it
    reads; of the rows ``rows = (r0, r1)`` only, when given (the same values as the whole's)."""
    s = x.shape[1]
    r0, r1 = (0, s) if rows is None else rows
    band = x[:, np.arange(r0 - 1, r1 + 1) % s]
    p = np.pad(band, ((0, 0), (0, 0), (1, 1)), mode="wrap")
    out = p[:, :-2, 1:-1] + p[:, 2:, 1:-1]
    out += p[:, 1:-1, :-2]
    out += p[:, 1:-1, 2:]
    out -= 4.0 * x[:, r0:r1]
    return out


@dataclass(frozen=True)
class MomentPyramid:
    """Mean, (co)variance pyramids of a k-channel example stack.

    Attributes
    ----------
    chain : MipChain
        ``2k + k(k−1)/2`` channels in the layout of ``form`` (module docstring), float32.
    mean : (k,) float64
        ē, the examples' global means (the chain holds centred values).
    std : (k,) float64
        The examples' global standard deviations (used to normalise errors).
    k : int
    form : {"centred", "raw"}
    """

    chain: MipChain
    mean: np.ndarray
    std: np.ndarray
    k: int
    form: str
    sharpen: bool = True

    @property
    def side(self) -> int:
        return int(self.chain.side[0])

    @property
    def nbytes(self) -> int:
        return int(self.chain.data.nbytes)

    @classmethod
    def build(cls, examples: np.ndarray, form: str = "centred", sharpen: bool = True) -> "MomentPyramid":
        """Build the pyramids.

        Parameters
        ----------
        examples : (k, W, W) float
            The field's examples, in field units (Gaussianised or not).
        form : {"centred", "raw"}
        sharpen : bool
            Store deblurred mean (and raw second-moment) channels; see the module docstring.
        """
        if form not in FORMS:
            raise MicropatternsError(f"moment form {form!r} is unknown: use one of {', '.join(FORMS)}")
        ex = np.asarray(examples, dtype=np.float64)
        k, w, _ = ex.shape
        mean = ex.reshape(k, -1).mean(axis=1)
        std = ex.reshape(k, -1).std(axis=1)
        pairs = channel_pairs(k)
        nch = 2 * k + len(pairs)
        nlev = int(np.log2(w)) + 1
        # The channels are planes (channel-major, each level a contiguous (c, s, s) array):
        # every step is then a contiguous pass, where the interleaved texels made each channel a
        # strided one. The arithmetic is the same expressions, element by element (so the same
        # bits).
        sides = w >> np.arange(nlev)
        offset = np.concatenate([[0], np.cumsum(sides * sides)[:-1]]).astype(np.int64)
        data = np.empty((int((sides * sides).sum()), nch), np.float32)
        m = np.empty((nch, w, w))
        n = k if form == "centred" else nch       # the channels sharpened

        # Every step below is element by element within a level's rows, but for the Laplacian,
        # which reads one row either side: so each level is built in row bands on the pool's
        # threads (numpy lets go of the GIL in its loops), the same expressions on the same
        # elements (the same bits), with the sharpening after every band's Laplacian is read.
        def start(rows):          # level 0's raw moments: the centred examples, their products
            c = m[:k, rows[0]:rows[1]]
            np.subtract(ex[:, rows[0]:rows[1]], mean[:, None, None], out=c)
            np.multiply(c, c, out=m[k:2 * k, rows[0]:rows[1]])
            for j, (a, b) in enumerate(pairs):
                np.multiply(c[a], c[b], out=m[2 * k + j, rows[0]:rows[1]])

        def moments(rows):        # the next level's raw moments, then this level's stored ones
            r0, r1 = rows
            if nxt is not None:
                half(m[:, r0:r1], out=nxt[:, r0 // 2:r1 // 2])
            if form == "centred":
                e = m[:k, r0:r1]
                m[k:2 * k, r0:r1] -= e * e
                np.maximum(m[k:2 * k, r0:r1], 0.0, out=m[k:2 * k, r0:r1])
                for j, (a, b) in enumerate(pairs):
                    m[2 * k + j, r0:r1] -= e[a] * e[b]
            return laplacian(m[:n], rows) if sharpen and lev > 0 else None

        def store(rows, lap):     # the sharpened means, into the chain's float32 texels
            r0, r1 = rows
            if lap is not None:
                m[:n, r0:r1] -= lap / 12.0
            o = int(offset[lev]) + r0 * s
            data[o:o + (r1 - r0) * s] = m[:, r0:r1].reshape(nch, (r1 - r0) * s).T

        map_tasks(start, row_bands(w, BAND_SIDE))
        for lev in range(nlev):
            # Each level goes into the chain's float32 texels (the chain's own cast) as soon as
            # it is made, so at most two levels of float64 planes are alive (a viewer upload
            # bakes in the server's process: a 2048² pair's five planes are 160 MB a level).
            s = int(sides[lev])
            nxt = np.empty((nch, s // 2, s // 2)) if lev + 1 < nlev else None
            bands = row_bands(s, BAND_SIDE)
            laps = map_tasks(moments, bands)
            map_tasks(lambda band: store(*band), list(zip(bands, laps)))
            m = nxt
        chain = MipChain(data, offset, sides.astype(np.int64))
        return cls(chain, mean, std, k, form, bool(sharpen))

    def split(self, texels: np.ndarray):
        """Split fetched texels ``(..., 2k + p)`` into mean ``(..., k)``, variance ``(..., k)``
        and cross terms ``(..., p)``, converting the raw form to centred moments."""
        k = self.k
        e = texels[..., :k]
        second = texels[..., k : 2 * k]
        cross = texels[..., 2 * k :]
        if self.form == "raw":
            second = second - e * e
            pairs = channel_pairs(k)
            if pairs:
                a = [p[0] for p in pairs]
                b = [p[1] for p in pairs]
                cross = cross - e[..., a] * e[..., b]
        return e, second, cross
