"""The pictures of docs/engine.md's mapping sections are what the commands written under them
make: each command is read from the page, run into a temporary file, and compared with the
committed PNG (`bash scripts/docs_images.sh` writes them)."""

from __future__ import annotations

import shlex
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from micropatterns.cli import app as cli
from micropatterns.core.metrics import psnr

REPO = Path(__file__).resolve().parents[2]


def _command(picture: str) -> list[str]:
    text = (REPO / "docs" / "engine.md").read_text(encoding="utf-8")
    lines = [ln for ln in text.splitlines() if ln.startswith("micropatterns render") and ln.endswith(picture)]
    assert len(lines) == 1, picture
    return shlex.split(lines[0])[1:]


@pytest.mark.parametrize("mapping", ["uv", "world", "triplanar"])
def test_the_mapping_picture_is_its_command(tmp_path, mapping):
    picture = f"docs/images/mapping_{mapping}.png"
    argv = _command(picture)
    assert argv[argv.index("--mapping") + 1] == mapping and "--mesh" in argv
    out = tmp_path / "p.png"
    argv[argv.index("-o") + 1] = str(out)
    assert cli.main(argv + ["-q"]) == 0
    got, want = (np.asarray(Image.open(p).convert("RGB")) for p in (out, REPO / picture))
    # The same GPU path (llvmpipe) writes the committed picture: equal but for driver rounding.
    assert got.shape == want.shape and psnr(got, want) >= 50.0
