"""The documentation: the site builds with MkDocs --strict (warnings fail it, as `make docs`
does), the API reference comes from the docstrings, the commands the pages show parse, and
every CLI command's --help has examples. Fails (never skips) without mkdocs."""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from micropatterns.cli import app as cli

REPO = Path(__file__).resolve().parents[1]
PAGES = ("index.md", "guide.md", "cli.md", "viewer.md", "engine.md", "how-it-works.md", "realtime.md", "api.md",
         "phasor.md", "shading.md")


def _mkdocs() -> list[str]:
    try:
        import mkdocs  # noqa: F401
        import mkdocstrings_handlers.python  # noqa: F401
    except ImportError as e:
        pytest.fail(f"{e.name} is missing: pip install -e '.[docs]' (mkdocs, mkdocstrings-python)")
    return [sys.executable, "-m", "mkdocs", "build", "--strict"]


def _build(config: Path, site: Path):
    return subprocess.run(_mkdocs() + ["-f", str(config), "--site-dir", str(site)], capture_output=True,
                          text=True, timeout=300, cwd=config.parent)


def test_docs_build_without_warnings(tmp_path):
    r = _build(REPO / "mkdocs.yml", tmp_path / "site")
    log = r.stdout + r.stderr
    assert r.returncode == 0 and "WARNING" not in log, log
    site = tmp_path / "site"
    for page in PAGES:
        assert (site / page.replace(".md", ".html")).is_file(), page
    api = (site / "api.html").read_text(encoding="utf-8")
    # Generated from the docstrings: signatures and parameter sections of the code.
    for name in ("micropatterns.export.include.include_source", "micropatterns.render.dispatch.render", "write_bake",
                 "load_baked_pattern", "Pattern"):
        assert name in api, name
    assert "MicropatternsError" in api and "Parameters" in api


def test_docs_build_fails_on_a_warning(tmp_path):
    docs = tmp_path / "docs"
    shutil.copytree(REPO / "docs", docs)
    (docs / "guide.md").write_text((docs / "guide.md").read_text() + "\n[broken](no-such-page.md)\n")
    text = (REPO / "mkdocs.yml").read_text()
    text = text.replace("paths: [src]", f"paths: [{(REPO / 'src').as_posix()}]")
    config = tmp_path / "mkdocs.yml"
    config.write_text(text)
    r = _build(config, tmp_path / "site")
    assert r.returncode != 0 and "no-such-page.md" in r.stdout + r.stderr


def _nav_pages(nav) -> set[str]:
    """The page files of an mkdocs ``nav`` (nested sections included)."""
    if isinstance(nav, str):
        return {nav}
    if isinstance(nav, dict):
        return set().union(*map(_nav_pages, nav.values()))
    return set().union(*map(_nav_pages, nav)) if nav else set()


def test_every_docs_page_is_in_the_nav():
    # mkdocs only reports a page left out of the nav at "info" level, so --strict passes.
    import yaml

    config = yaml.safe_load((REPO / "mkdocs.yml").read_text(encoding="utf-8"))
    nav = _nav_pages(config["nav"])
    pages = {p.relative_to(REPO / "docs").as_posix() for p in (REPO / "docs").rglob("*.md")}
    assert pages - nav == set(), f"docs pages missing from the mkdocs.yml nav: {sorted(pages - nav)}"
    assert nav - pages == set(), f"nav entries without a page: {sorted(nav - pages)}"


def _commands(path: Path):
    """The `micropatterns ...` lines of a page's shell blocks (`.venv/bin/` or not), as argument lists."""
    text = path.read_text(encoding="utf-8")
    for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            line = line.strip().removeprefix(".venv/bin/")
            if line.startswith("micropatterns "):
                yield shlex.split(line.split(" #")[0])[1:]


@pytest.mark.parametrize("page", ["docs/guide.md", "docs/cli.md", "docs/viewer.md", "docs/engine.md", "README.md"])
def test_commands_in_the_docs_parse(page):
    parser = cli.build_parser()
    found = list(_commands(REPO / page))
    assert len(found) >= 3, page
    for argv in (a for a in found if "--help" not in a):   # --help prints and exits
        args = parser.parse_args(argv)   # a stale option raises UsageError
        assert callable(args.run), argv


def test_every_command_has_help_with_examples():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    assert {"evaluate", "demo", "bench", "bake", "render"} <= set(sub.choices)
    for name, p in sub.choices.items():
        text = p.format_help()
        assert "Examples:" in text, name
        assert re.search(rf"^\s+micropatterns {name}\b", text, flags=re.M), name
    assert "Examples:" in parser.format_help()


def test_readme_names_the_docs_command():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert "make docs" in readme and "docs/guide.md" in readme


def test_readme_is_short_and_its_links_resolve():
    """A newcomer's page: at most 150 lines, one picture, every link to a file that exists (and
    a docs page to one in the site's nav)."""
    import yaml

    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 150, len(readme.splitlines())
    nav = _nav_pages(yaml.safe_load((REPO / "mkdocs.yml").read_text(encoding="utf-8"))["nav"])
    links = re.findall(r"\]\(([^)#\s]+)[^)]*\)", readme)
    assert len(links) >= 5
    for target in links:
        assert (REPO / target).is_file(), target
        if target.startswith("docs/") and target.endswith(".md"):
            assert target.removeprefix("docs/") in nav, target


def test_readme_picture_degrades_to_its_description():
    """No public host serves the images, so a package index page (PyPI renders the README as the
    long description) cannot show them: a relative path breaks there and a data: URI is stripped.
    The one picture is a file of the repository, and its alt text, shown in its place, says in a
    sentence what it shows."""
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    pictures = re.findall(r"!\[([^\]]*)\]\(([^)\s]+)\)", readme)
    assert len(pictures) == 1, pictures
    alt, src = pictures[0]
    assert "data:" not in readme and "<img" not in readme
    assert (REPO / src).is_file() and src.startswith("docs/images/"), src
    assert len(alt.split()) >= 20, alt


def test_bench_help_names_every_backend():
    from micropatterns.bench.cpu import BACKENDS

    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    summary = next(a.help for a in sub._choices_actions if a.dest == "bench")
    text = sub.choices["bench"].format_help()
    for backend in BACKENDS:
        assert f"--backend {backend}" in text, backend
    # The one-line summary of `micropatterns --help` covers the three, not the CPU path alone.
    assert all(w in summary.lower() for w in ("cpu", "gpu", "browser")), summary


def test_the_paper_is_called_the_paper():
    """"seed" is the random seed only: the paper (and its supplement) is never "the seed"
    in the README, the docs, the help texts, the viewer, the pages or the code's prose."""
    wrong = re.compile(r"\b(?:the seed's|seed §|seed eq\.|seed Figs?\b|the seed (?:paper|shows|method))", re.I)
    texts = [REPO / "README.md", REPO / "DEVELOPERS.md", *sorted((REPO / "docs").glob("*.md")),
             *(p for p in sorted((REPO / "src").rglob("*")) if p.suffix in {".py", ".js", ".html", ".glsl", ".frag", ".vert"})]
    bad = [f"{p.relative_to(REPO)}:{n}: {line.strip()}" for p in texts
           for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if wrong.search(line)]
    assert not bad, "\n".join(bad[:20])
