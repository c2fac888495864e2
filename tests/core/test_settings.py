"""EstimatorSettings: validated once, frozen, overridden by with_."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from micropatterns.core.settings import EstimatorSettings
from micropatterns.errors import MicropatternsError


def test_defaults_and_frozen():
    s = EstimatorSettings()
    assert (s.probes, s.max_aniso, s.mixture, s.colour_filter, s.subtexel) == (0, 16, True, "diagonal", False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.probes = 2  # type: ignore[misc]


def test_values_are_normalised():
    s = EstimatorSettings(probes=np.int64(2), max_aniso=4.0, mixture=0, colour_filter="correlated", subtexel=1)
    assert (s.probes, s.max_aniso, s.mixture, s.subtexel) == (2, 4, False, True)
    assert s.uniforms() == {"mp_probes": 2, "mp_max_aniso": 4, "mp_split": 1}


@pytest.mark.parametrize("kw, words", [({"probes": -1}, "probes must be 0"), ({"max_aniso": 0}, "max_aniso 1 to 64"),
                                       ({"probes": "many"}, "must be an integer"),
                                       ({"probes": "2"}, "must be an integer"), ({"probes": 1.5}, "must be an integer"),
                                       ({"max_aniso": True}, "must be an integer"),
                                       ({"colour_filter": "blur"}, "blur"), ({"mixture": "yes"}, "mixture"),
                                       ({"subtexel": 2}, "subtexel")])
def test_bad_settings_are_one_line_errors(kw, words):
    with pytest.raises(MicropatternsError, match=words) as e:
        EstimatorSettings(**kw)
    assert "\n" not in str(e.value)


def test_with_keeps_what_is_not_overridden():
    s = EstimatorSettings(probes=3, max_aniso=8, colour_filter="correlated")
    assert s.with_(probes=None, max_aniso=None) is s
    t = s.with_(probes=1, mixture=False)
    assert (t.probes, t.max_aniso, t.mixture, t.colour_filter) == (1, 8, False, "correlated")
    with pytest.raises(MicropatternsError):
        s.with_(max_aniso=100)


def test_pattern_reads_its_settings():
    from micropatterns import load_preset

    p = load_preset("camo", 32, estimator=EstimatorSettings(probes=2, max_aniso=4))
    assert p.estimator == EstimatorSettings(probes=2, max_aniso=4)
    assert (p.probes, p.max_aniso, p.colour_filter, p.subtexel) == (2, 4, "diagonal", False)
