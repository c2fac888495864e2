"""Every test run leaves its timings: pytest reports the 25 slowest tests and writes a JUnit
XML into test-artifacts/ at the repository root (pyproject's addopts), a folder git ignores."""

from __future__ import annotations

from pathlib import Path

from conftest import REPO_ROOT


def test_runs_report_durations_and_a_junit_xml(request):
    assert request.config.option.durations == 25
    xml = Path(request.config.option.xmlpath)
    assert xml == REPO_ROOT / "test-artifacts" / "junit.xml"
    assert "/test-artifacts/" in (REPO_ROOT / ".gitignore").read_text().split(), "test-artifacts/ is not git-ignored"
