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


def test_the_table_names_every_field_once():
    """SETTINGS has one row per field of EstimatorSettings (a new field without its row, or
    a row for a field that is gone, fails here), and no name outside Python twice."""
    from micropatterns.core.settings import SETTINGS

    assert [s.name for s in SETTINGS if s.name] and sorted(s.name for s in SETTINGS) == sorted(
        f.name for f in dataclasses.fields(EstimatorSettings))
    for column in ("uniform", "define", "override", "manifest"):
        names = [getattr(s, column) for s in SETTINGS if getattr(s, column)]
        assert len(names) == len(set(names)), column


def test_uniforms_defines_overrides_and_manifest_come_from_the_table():
    from micropatterns.core.settings import SETTINGS

    s = EstimatorSettings(probes=3, max_aniso=8, split=2, gradient=True)
    assert s.uniforms() == {"mp_probes": 3, "mp_max_aniso": 8, "mp_split": 2}
    assert s.defines() == {"MP_GRADIENT": 1}
    assert s.overrides() == {"MP_PROBES": 3, "MP_MAX_ANISO": 8, "MP_SPLIT": 2, "MP_GRADIENT": 1}
    assert s.manifest() == {"probes": 3, "max_aniso": 8, "split": 2, "gradient": True}
    # Every column's names are the table's, in its order.
    assert list(s.uniforms()) == [r.uniform for r in SETTINGS if r.uniform]
    assert list(s.overrides()) == [r.override for r in SETTINGS if r.override]
    # A manifest read back gives the same settings (the colour filter is the table's own key).
    assert EstimatorSettings.from_manifest(s.manifest(), "correlated") == s.with_(colour_filter="correlated")


def test_realtime_is_an_instance_and_realtime_keeps_the_colour_filter():
    from micropatterns.core.settings import REALTIME, REALTIME_FIELDS

    assert isinstance(REALTIME, EstimatorSettings)
    s = EstimatorSettings(probes=0, max_aniso=16, colour_filter="correlated", subtexel=True).realtime()
    assert s.keywords(REALTIME_FIELDS) == REALTIME.keywords(REALTIME_FIELDS)
    assert (s.colour_filter, s.subtexel) == ("correlated", True)


def test_inner_functions_take_the_object_not_loose_keywords():
    """Outside the public entry points no signature names probes or max_aniso: the settings
    travel down as one validated object (issue 26)."""
    import ast
    from pathlib import Path

    import micropatterns

    public = {("pattern.py", "naive"), ("pattern.py", "filtered"), ("dispatch.py", "render_cpu"),
              ("renderer.py", "render"), ("renderer.py", "settings"), ("field.py", "moments"),
              # The shading's own entry points, as render / render_cpu / GPURenderer.render.
              ("cpu.py", "render_shading_cpu"), ("shading.py", "render"),
              # The checks themselves.
              ("settings.py", "check_probes")}
    root = Path(micropatterns.__file__).parent
    found = []
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                names = {a.arg for a in node.args.args + node.args.kwonlyargs}
                if names & {"probes", "max_aniso"} and (path.name, node.name) not in public:
                    found.append(f"{path.relative_to(root)}:{node.lineno} {node.name}")
    assert not found, found
