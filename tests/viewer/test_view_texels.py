"""What a noise edit's answers carry (micropatterns.viewer.page, server): the page's texel
files in one answer, ``GET /cache/ID/texels`` (the bake's files one after the other, in the
order and at the sizes the pattern's JSON gives; ``?table=0`` without the colour table), the
shaders left out of the JSON when the page holds the same ones (``X-Page-Shaders``), the
colour table's digest the page keeps its table by, and the bake's parts in ``Server-Timing``."""

from __future__ import annotations

import copy
import json

from test_view_design import DESIGN, post_design, served  # noqa: F401 - the module's server fixture


def _info(client, design, **headers) -> tuple[dict, dict]:
    status, h, body = post_design(client, design, **headers)
    assert status == 200, body
    return json.loads(body), h


def _noise_edit(design: dict, scale: float) -> dict:
    d = copy.deepcopy(design)
    d["noise"]["noise2"]["scale"] = scale
    return d


def test_texels_are_the_bake_files_in_one_answer(served):  # noqa: F811
    _, client, _ = served
    info, _ = _info(client, DESIGN)
    t = info["texels"]
    manifest = info["bake_manifest"]
    assert manifest == json.loads(client.request("GET", info["manifest"])[2])
    assert t["names"][0] == "moments_l0" and t["names"][-1] == "colour_table" and "covariance_l0" in t["names"]
    assert len(t["names"]) == 2 * manifest["levels"] + 1
    files = [client.request("GET", info["base"] + manifest["files"][n]["bin"])[2] for n in t["names"]]
    assert [len(f) for f in files] == t["bytes"]
    status, headers, data = client.request("GET", t["url"])
    assert status == 200 and headers["Content-Type"] == "application/octet-stream"
    assert data == b"".join(files)
    status, _, data = client.request("GET", t["url"] + "?table=0")
    assert status == 200 and data == b"".join(files[:-1])
    for bad in ("/cache/nope/texels", "/cache/design-0/texels", "/cache/../texels"):
        assert client.request("GET", bad)[0] in (400, 404), bad


def test_a_noise_edit_leaves_out_what_the_page_holds(served):  # noqa: F811
    _, client, _ = served
    first, headers = _info(client, _noise_edit(DESIGN, 5))
    assert set(first["shaders"]) >= {"vertex", "plane", "present", "footprint"} and first["shaders_id"]
    timing = dict(part.split(";dur=") for part in headers["Server-Timing"].split(", "))
    assert set(timing) == {"bake", "cpu", "pattern"} and all(float(v) >= 0 for v in timing.values())
    # The page holds these shaders: the next pattern of the kind comes without them.
    edit, _ = _info(client, _noise_edit(DESIGN, 6), **{"X-Page-Shaders": first["shaders_id"]})
    assert edit["id"] != first["id"] and edit["shaders"] is None and edit["shaders_id"] == first["shaders_id"]
    # The same map over another noise: the same table; another map: another.
    assert edit["texels"]["table"] == first["texels"]["table"]
    other = copy.deepcopy(DESIGN)
    other["colormap"]["keys"][0][0] = "#102030"
    recoloured, _ = _info(client, other, **{"X-Page-Shaders": "0" * 32})
    assert recoloured["texels"]["table"] != first["texels"]["table"]
    assert recoloured["shaders"] == first["shaders"]      # a digest it does not hold: the sources
    # One noise: other shaders, another digest.
    one = {**copy.deepcopy(DESIGN), "colormap": {"stops": [[0, "#000000"], [1, "#ffffff"]]}}
    del one["noise"]["noise2"]
    one["noise"]["correlation"] = 0
    single, _ = _info(client, one, **{"X-Page-Shaders": first["shaders_id"]})
    assert single["shaders_id"] != first["shaders_id"] and single["shaders"]["correlated"] == {}
