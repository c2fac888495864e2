"""Headless Debian Chromium for the browser tests (viewer, bake example page).

One place for the launch flags (see DEVELOPERS.md): WebGL2 runs on Mesa llvmpipe through
ANGLE's GL-over-EGL backend. Never ``playwright install``: it downloads a browser, and
downloads fail here; the tests drive the system ``/usr/bin/chromium``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"

FLAGS = [
    "--no-sandbox",
    "--headless=new",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    # WebGL2 on llvmpipe
    "--use-angle=gl-egl",
    "--use-gl=angle",
    "--ignore-gpu-blocklist",
]

ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"


def missing() -> str | None:
    """Why the browser tests cannot run here (names the package to install), or None."""
    try:
        import playwright  # noqa: F401
    except ImportError:
        return "the Python package 'playwright' is missing: run `make test` (pip install -e '.[test]')"
    if not Path(CHROMIUM).exists() and shutil.which("chromium") is None:
        return "Debian package 'chromium' is missing: apt-get install chromium (or run `make test`)"
    return None


def launch(playwright):
    """A Chromium ``Browser`` with the project's flags."""
    return playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
