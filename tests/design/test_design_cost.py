"""A design's price (micropatterns.design.cost): it grows with what makes a bake slower or
larger (the size, the map's resolution, the paint dabs) and names the field that costs most."""

from __future__ import annotations

import json

from micropatterns.design.cost import design_cost
from micropatterns.design.spec import FORMAT, parse_design

BASE = {"format": FORMAT, "size": 64, "noise": {"noise1": {"scale": 8}, "noise2": {"scale": 4}},
        "colormap": {"keys": [["#303030", "#a0a0a0"], ["#7a3b1c", "#e0c0a0"]]}}


def cost(size: int = 64, **colormap):
    """The price of BASE at ``size`` with the key map's fields ``colormap`` changed."""
    return design_cost(parse_design(json.dumps({**BASE, "size": size, "colormap": {**BASE["colormap"], **colormap}})))


def test_the_price_grows_with_the_map_resolution_the_dabs_and_the_size():
    by_res = [cost(resolution=r) for r in (16, 128, 256, 384, 448, 512)]
    assert all(a.seconds < b.seconds and a.bytes < b.bytes for a, b in zip(by_res, by_res[1:]))
    by_dabs = [cost(paint=[[0.5, 0.5, 0.1, "#ffffff"]] * n).seconds for n in (0, 64, 4096)]
    assert by_dabs[0] < by_dabs[1] < by_dabs[2]
    by_size = [cost(size) for size in (64, 512, 2048)]
    assert all(a.seconds < b.seconds and a.bytes < b.bytes for a, b in zip(by_size, by_size[1:]))


def test_the_price_names_what_costs_most():
    assert cost(resolution=512).largest == "colormap.resolution"
    assert cost(resolution=256, paint=[[0.5, 0.5, 0.1, "#ffffff"]] * 4096).largest == "colormap.paint"
    assert cost(2048, resolution=16).largest == "size"


def test_a_one_noise_design_prices_no_key_table():
    one = {**BASE, "noise": {"noise1": {"scale": 8}}, "colormap": {"stops": [[0, "#000000"], [1, "#ffffff"]]}}
    c = design_cost(parse_design(json.dumps(one)))
    assert c.largest == "size" and c.seconds < cost().seconds
