"""The estimator settings of a command line: one object made from its options, once."""

from __future__ import annotations

from ..core.settings import EstimatorSettings


def estimator_settings(args, base: EstimatorSettings = EstimatorSettings()) -> EstimatorSettings:
    """The one :class:`EstimatorSettings` of a command's options, made once: ``base`` with
    ``--probes``, ``--aniso``, ``--colour-filter``, ``--subtexel-covariance`` and
    ``--collapse`` where the command has them and they are given (``args`` is not changed)."""
    collapse = getattr(args, "collapse", False)
    return base.with_(probes=getattr(args, "probes", None), max_aniso=getattr(args, "aniso", None),
                      colour_filter=getattr(args, "colour_filter", None),
                      subtexel=True if getattr(args, "subtexel_covariance", False) else None,
                      # One Gaussian per footprint: no probes to floor either.
                      mixture=False if collapse else None, gradient=False if collapse else None)
