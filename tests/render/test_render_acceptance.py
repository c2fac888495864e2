"""The GPU renderer's image-error acceptance (issue: real-time GPU renderer): on the grazing
camera with the authors' camouflage inputs, at the default quality setting, the filtered
image's colour RMSE against the supersampled reference is at most 0.5 × naive and at most
0.3 × unfiltered. Measured at 1024² (1024-spp reference): 0.20 × naive, 0.18 × unfiltered;
here at 128² with a 256-spp reference, 0.19 and 0.16."""

from __future__ import annotations

import numpy as np
import pytest

from micropatterns.core.colormap import Colormap
from micropatterns.core.settings import REALTIME
from micropatterns.core.field import NoiseField
from micropatterns.core.metrics import rmse
from micropatterns.core.pattern import Pattern
from micropatterns.render.dispatch import gpu_renderer
from micropatterns.scene import make_view


@pytest.mark.authors
def test_grazing_camouflage_errors_at_the_default_setting(authors_dir, ctx):
    field = NoiseField.from_images([authors_dir / "noise_1024_2.png", authors_dir / "noise_1024_4.png"])
    pattern = Pattern(field, Colormap.from_image(authors_dir / "colormap" / "cm1.png"))
    r = gpu_renderer(pattern)
    view = make_view("grazing", 128, 128, side=field.side)
    valid = view.footprints()[3]
    assert 0.2 < valid.mean() < 0.9          # ground up to the horizon, sky above it
    truth = r.render(view, "reference", spp=256, seed=1)
    kw = REALTIME.keywords(("probes", "max_aniso"))

    def error(img):
        return rmse(img[valid], truth[valid])

    ours = error(r.render(view, "ours", mixture=REALTIME.mixture, **kw))
    naive = error(r.render(view, "naive", **kw))
    unfiltered = error(r.render(view, "unfiltered"))
    assert np.isfinite([ours, naive, unfiltered]).all()
    assert ours <= 0.5 * naive, (ours, naive)
    assert ours <= 0.3 * unfiltered, (ours, unfiltered)
