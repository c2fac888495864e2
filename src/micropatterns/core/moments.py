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
from .texture import MipChain

FORMS = ("centred", "raw")


def channel_pairs(k: int) -> list[tuple[int, int]]:
    """Pairs (a, b), a < b, in the order the covariance channels are stored."""
    return list(combinations(range(k), 2))


def block_means(x: np.ndarray, levels: int) -> list[np.ndarray]:
    """Box-filtered pyramid of ``x`` (``(W, W, c)``): level l is the mean over 2^l blocks."""
    out = [x]
    for _ in range(levels - 1):
        out.append(half(out[-1]))
    return out


def half(x: np.ndarray) -> np.ndarray:
    """The next level of :func:`block_means`: the mean over 2×2 blocks of ``(W, W, c)``."""
    s = x.shape[0] // 2
    return x.reshape(s, 2, s, 2, -1).mean(axis=(1, 3))


def laplacian(x: np.ndarray) -> np.ndarray:
    """5-point periodic Laplacian over the first two axes of ``(S, S, c)``."""
    return (np.roll(x, 1, 0) + np.roll(x, -1, 0) + np.roll(x, 1, 1) + np.roll(x, -1, 1)) - 4.0 * x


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
        # Peak memory (a viewer upload bakes in the server's process; a 2048² pair's five
        # float64 channels are 160 MB a level): the channels are written into one array, the
        # levels of block_means made one at a time, and each kept as the float32 the chain
        # stores (the chain's own cast, so the values are those of the plain expressions).
        raw = np.empty((w, w, 2 * k + len(pairs)))
        c = raw[..., :k]
        c[...] = np.moveaxis(ex, 0, -1)
        c -= mean                                           # (W, W, k) centred
        np.multiply(c, c, out=raw[..., k:2 * k])
        for j, (a, b) in enumerate(pairs):
            np.multiply(c[..., a], c[..., b], out=raw[..., 2 * k + j])
        del c
        nlev = int(np.log2(w)) + 1
        levels = []
        m = raw
        del raw
        for lev in range(nlev):
            # The next level's raw moments first; then this level becomes its stored moments
            # in place (the same arithmetic as new arrays, and no second level-sized array).
            nxt = half(m) if lev + 1 < nlev else None
            if form == "centred":
                e = m[..., :k]
                m[..., k:2 * k] -= e * e
                np.maximum(m[..., k:2 * k], 0.0, out=m[..., k:2 * k])
                for j, (a, b) in enumerate(pairs):
                    m[..., 2 * k + j] -= e[..., a] * e[..., b]
                del e
            if sharpen and lev > 0:
                n = k if form == "centred" else m.shape[-1]
                m[..., :n] -= laplacian(m[..., :n]) / 12.0
            levels.append(m.astype(np.float32))
            m = nxt
        return cls(MipChain.from_levels(levels), mean, std, k, form, bool(sharpen))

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
