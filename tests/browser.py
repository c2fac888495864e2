"""Headless Debian Chromium for the browser tests (viewer, bake example page).

One place for the launch flags (see DEVELOPERS.md): WebGL2 runs on Mesa llvmpipe through
ANGLE's GL-over-EGL backend. Never ``playwright install``: it downloads a browser, and
downloads fail here; the tests drive the system ``/usr/bin/chromium``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

# The flags live in the package, so `micropatterns bench --backend browser` launches the
# same browser as the tests.
from micropatterns.bench.browser import CHROMIUM, FLAGS  # noqa: E402,F401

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


def canvas_pixels(page, selector: str = "#view"):
    """The canvas ``selector`` of ``page`` as displayed, ``(H, W, 3)`` uint8, rows top to bottom."""
    import base64
    import io

    import numpy as np
    from PIL import Image

    url = page.evaluate("(s) => document.querySelector(s).toDataURL('image/png')", selector)
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGB"))


def launch(playwright):
    """A Chromium ``Browser`` with the project's flags."""
    from micropatterns.bench.browser import launch as launch_chromium

    return launch_chromium(playwright)
