"""The commands build one EstimatorSettings from their options and leave ``args`` as parsed
(issue 26: render and bake used to overwrite args.probes / args.aniso)."""

from __future__ import annotations

import copy
import json

import pytest

from micropatterns.cli import app as cli
from micropatterns.cli.settings import estimator_settings
from micropatterns.core.settings import REALTIME


@pytest.mark.parametrize("argv", [
    ["bake", "--preset", "green", "--preset-size", "16", "--aniso", "8", "--quiet", "-o", "{out}/b"],
    ["render", "--preset", "green", "--preset-size", "16", "--size", "8x8", "--backend", "cpu", "--quiet",
     "-o", "{out}/r.png"],
])
def test_commands_leave_args_as_parsed(tmp_path, capsys, argv):
    args = cli.build_parser().parse_args([a.format(out=tmp_path) for a in argv])
    before = copy.copy(vars(args))
    args.run(args)
    assert vars(args) == before


def test_bake_records_the_options_over_the_realtime_setting(tmp_path, capsys):
    assert cli.main(["bake", "--preset", "green", "--preset-size", "16", "--aniso", "8", "--probes", "2",
                     "--quiet", "-o", str(tmp_path / "b")]) == 0
    est = json.loads((tmp_path / "b" / "manifest.json").read_text())["estimator"]
    assert {k: est[k] for k in REALTIME.manifest()} == REALTIME.with_(probes=2, max_aniso=8).manifest()


def test_collapse_turns_the_mixture_and_its_floor_off():
    args = cli.build_parser().parse_args(["render", "--preset", "green", "--collapse", "--aniso", "2"])
    s = estimator_settings(args, REALTIME)
    assert (s.mixture, s.gradient, s.max_aniso, s.probes, s.split) == (False, False, 2, REALTIME.probes, REALTIME.split)
