"""The built-in meshes, the OBJ reader, the CPU rasteriser and `render --mesh` through the CLI:
good files read as the mesh they describe, bad ones are one line and exit 2."""

from __future__ import annotations

import numpy as np
import pytest

from micropatterns.cli import app as cli
from micropatterns.errors import MicropatternsError
from micropatterns.mesh import MeshView, builtin_mesh, place_camera, read_obj
from micropatterns.mesh import geometry, obj as obj_module

BASE = ["render", "--preset", "camo", "--preset-size", "32", "--size", "32x32", "-q"]
QUAD = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"


def test_sphere_seam_and_poles_join():
    s = builtin_mesh("sphere")
    assert np.allclose(np.linalg.norm(s.positions, axis=1), 1.0)
    # The seam's doubled vertices: same point, u = 0 and u = 2 (a whole number of periods).
    seam0 = np.isclose(s.uvs[:, 0], 0.0) & (np.abs(s.positions[:, 2]) < 0.99)
    seam2 = np.isclose(s.uvs[:, 0], 2.0) & (np.abs(s.positions[:, 2]) < 0.99)
    assert seam0.sum() == seam2.sum() > 10
    assert np.allclose(s.positions[seam0], s.positions[seam2])
    # No triangle spans the seam (its u range stays within one segment), none has no area.
    u = s.uvs[s.indices, 0]
    assert (u.max(axis=1) - u.min(axis=1)).max() < 2 * 2 / 64 + 1e-9
    c = s.corners()
    assert (np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1) > 1e-8).all()
    # Outward (counter-clockwise) triangles: the face normals point away from the centre.
    assert (np.sum(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]) * c.mean(axis=1), axis=1) > 0).all()


def test_rock_is_deterministic_for_a_seed():
    a, b, c = builtin_mesh("rock", 3), builtin_mesh("rock", 3), builtin_mesh("rock", 4)
    assert np.array_equal(a.positions, b.positions) and not np.allclose(a.positions, c.positions)
    r = np.linalg.norm(a.positions, axis=1)
    assert 0.8 < r.min() < 0.97 and 1.03 < r.max() < 1.2 and a.uvs is None
    assert (np.sum(a.normals * a.positions, axis=1) > 0).all()


def test_obj_polygons_negative_indices_and_y_up(tmp_path):
    p = tmp_path / "quad.obj"
    # One quad (fanned into two triangles) with relative indices, and a normal along +y (up).
    p.write_text("# a quad\no q\n" + QUAD + "vn 0 1 0\ns off\nf -4/-4/1 -3/-3/1 -2/-2/1 -1/-1/1\n")
    m = read_obj(p)
    assert m.indices.shape == (2, 3) and len(m.positions) == 4
    # OBJ (x, y, z) is the library's (x, -z, y): the file's y = 1 normal is +z.
    assert np.allclose(m.normals, [0.0, 0.0, 1.0])
    assert set(map(tuple, np.round(m.positions, 6))) == {(0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1)}
    assert m.uvs is not None and m.uvs.max() == 1.0


def test_obj_without_normals_gets_face_normals(tmp_path):
    p = tmp_path / "t.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 0 -1\nf 1 2 3\n")   # y-up: the triangle faces +y, up
    m = read_obj(p)
    assert np.allclose(m.normals, [0, 0, 1]) and m.uvs is None


@pytest.mark.parametrize("text, words", [
    ("v 0 0 0\nv 1 0 0\n", "no faces"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "outside"),
    ("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "not finite"),
    ("v 0 0 0\nv 1 0 0\nv inf 1 0\nf 1 2 3\n", "not finite"),
    ("v 0 0 0\nv 1 0\nf 1 2 3\n", "needs 3 numbers"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "at least 3 corners"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/a 2 3\n", "not a texture index"),
])
def test_bad_obj_is_one_line(tmp_path, text, words):
    p = tmp_path / "bad.obj"
    p.write_text(text)
    with pytest.raises(MicropatternsError, match=words) as e:
        read_obj(p)
    assert "\n" not in str(e.value)


def test_binary_directory_and_too_many_faces(tmp_path, monkeypatch):
    p = tmp_path / "b.obj"
    p.write_bytes(b"\x00\x01glTF binary")
    with pytest.raises(MicropatternsError, match="binary"):
        read_obj(p)
    with pytest.raises(MicropatternsError, match="regular file"):
        read_obj(tmp_path)
    q = tmp_path / "many.obj"
    q.write_text(QUAD + "f 1 2 3 4\nf 1 2 3\n")
    monkeypatch.setattr(obj_module, "MAX_FACES", 2)
    with pytest.raises(MicropatternsError, match="more than 2 triangles"):
        read_obj(q)
    monkeypatch.setattr(geometry, "MAX_FACES", 2)
    with pytest.raises(MicropatternsError, match="more than the 2"):
        geometry.checked_mesh("m", np.zeros((3, 3)), None, None, np.zeros((3, 3), int))


def test_render_mesh_cli_bad_inputs_are_one_line_exit_2(tmp_path, capsys):
    noverts = tmp_path / "nouv.obj"
    noverts.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    nan = tmp_path / "nan.obj"
    nan.write_text("v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n")
    cases = [
        (["--mesh", str(noverts), "--mapping", "uv"], "no texture coordinates"),
        (["--mesh", str(nan)], "not finite"),
        (["--mesh", str(tmp_path / "missing.obj")], "does not exist"),
        (["--mesh", "cube"], "use plane, sphere, rock"),
        (["--mesh", "rock", "--mapping", "uv"], "no texture coordinates"),
        (["--mesh", "sphere", "--camera", "top"], "--camera picks a view of the plane"),
        (["--mesh", "sphere", "--eye", "0,-3,1", "--coverage", "0.5"], "drop --eye"),
        (["--mesh", "sphere", "--coverage", "2"], "coverage 2 is out of range"),
        (["--mapping", "triplanar"], "a mesh's option"),
        (["--mesh", "sphere", "--shading", "specular"], "drop --shading specular"),
    ]
    for extra, words in cases:
        out = tmp_path / "x.png"
        assert cli.main(BASE + extra + ["-o", str(out)]) == 2, extra
        err = capsys.readouterr().err.strip()
        assert words in err and len(err.splitlines()) == 1 and "Traceback" not in err, (extra, err)
        assert not out.exists()


@pytest.mark.parametrize("backend", ["gpu", "cpu"])
def test_render_mesh_cli_writes_the_png(tmp_path, capsys, backend):
    p = tmp_path / "quad.obj"
    p.write_text(QUAD + "f 1 2 3 4\n")
    for extra in (["--mesh", "sphere", "--mapping", "uv"], ["--mesh", "rock", "--coverage", "0.25"],
                  ["--mesh", str(p), "--mapping", "world", "--filter", "reference", "--spp", "4"]):
        out = tmp_path / "m.png"
        assert cli.main(BASE + extra + ["--backend", backend, "-o", str(out)]) == 0
        assert out.exists()
        out.unlink()
    assert "wrote" in capsys.readouterr().out


def test_the_rasteriser_covers_the_sphere_as_the_ray_does():
    m = builtin_mesh("sphere", 0)
    v = MeshView(m, place_camera(m, 0.5), 64, 48, 1.0, "uv")
    d, _, _ = v.plane_view.rays()
    eye = np.asarray(v.camera.eye)
    # The rays that meet the unit sphere (the mesh is inscribed in it: the rim may differ).
    b = np.sum(d * eye, -1)
    disc = b * b - np.sum(d * d, -1) * (eye @ eye - 1.0)
    lk = v.lookups()
    inner = disc > 0.05 * np.abs(b).max() ** 2
    assert lk.valid[inner].all() and not lk.valid[disc < 0].any()
    assert lk.weight.shape == (1, 48, 64) and (lk.weight[0][lk.valid] == 1).all()
