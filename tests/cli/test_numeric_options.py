"""The documented ranges of the numeric options: the parser's types, their --help and the
table of docs/cli.md say the same (one source: micropatterns.cli.numbers.Ranged)."""

from __future__ import annotations

import re
from collections import defaultdict
from pathlib import Path

from micropatterns.cli.app import build_parser
from micropatterns.cli.numbers import Ranged
from micropatterns.cli.options import FOOTPRINT, footprint_list

DOC = Path(__file__).resolve().parents[2] / "docs" / "cli.md"


def ranged_options() -> dict:
    """``option -> (range text, {commands})`` of every option whose type is a :class:`Ranged`."""
    found: dict = defaultdict(lambda: [None, set()])
    parser = build_parser()
    for command, sub in parser._subparsers._group_actions[0].choices.items():
        for action in sub._actions:
            kind = FOOTPRINT if action.type is footprint_list else action.type
            if isinstance(kind, Ranged):
                option = action.option_strings[-1]
                assert kind.text in action.help, (command, option, action.help)
                assert found[option][0] in (None, kind.text), option    # one range per option name
                found[option][0] = kind.text
                found[option][1].add(command)
    return found


def test_docs_table_lists_every_ranged_option():
    rows = {m.group(1): (m.group(2), m.group(3)) for m in
            re.finditer(r"^\| `(--[a-z-]+)` \| ([a-z, ]+) \| (from [^|(]+?)(?: \(.*\))? \|$", DOC.read_text(), re.M)}
    options = ranged_options()
    assert set(rows) == set(options)
    for option, (text, commands) in options.items():
        assert rows[option][1] == text, option
        assert set(rows[option][0].split(", ")) == commands, option
