"""Objects: loading, centring at the centre of mass, validation of bad meshes."""

import numpy as np
import pytest
import trimesh

import grasp6d


def test_box_is_centred_at_its_centre_of_mass():
    m = trimesh.creation.box((0.1, 0.06, 0.04))
    m.apply_translation([0.3, -0.2, 0.1])
    o = grasp6d.Object.from_trimesh(m)
    np.testing.assert_allclose(o.input_center, [0.3, -0.2, 0.1], atol=1e-12)
    np.testing.assert_allclose(o.bounds, [[-0.05, -0.03, -0.02], [0.05, 0.03, 0.02]], atol=1e-7)
    assert o.watertight and abs(o.volume - 0.1 * 0.06 * 0.04) < 1e-12


def test_centre_of_mass_of_an_asymmetric_solid():
    m = trimesh.creation.cone(0.05, 0.12, sections=64)
    o = grasp6d.Object.from_trimesh(m)
    np.testing.assert_allclose(o.input_center, m.center_mass, atol=1e-9)
    assert abs(o.volume - m.volume) < 1e-12


@pytest.mark.parametrize("suffix", grasp6d.objects.MESH_SUFFIXES)
def test_load_formats_and_scale(tmp_path, suffix):
    m = trimesh.creation.icosphere(2, radius=0.2)
    p = tmp_path / f"sphere{suffix}"
    m.export(p)
    o = grasp6d.Object.load(p, scale=0.3)
    assert o.name == "sphere"
    assert abs(o.radius - 0.06) < 1e-6


def test_gltf_scene_is_flattened_with_its_node_transforms(tmp_path):
    # a 10 x 4 x 2 cm box placed by its node a quarter turn about z and 1 m away: the object has
    # the node's extents (4 x 10 x 2 cm) and its centre of mass where the node put it
    scene = trimesh.Scene()
    turn = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 0, 1])
    turn[:3, 3] = [1.0, 0.0, 0.5]
    scene.add_geometry(trimesh.creation.box((0.1, 0.04, 0.02)), transform=turn)
    scene.export(tmp_path / "boxes.glb")
    o = grasp6d.Object.load(tmp_path / "boxes.glb")
    np.testing.assert_allclose(o.bounds[1] - o.bounds[0], [0.04, 0.1, 0.02], atol=1e-6)
    np.testing.assert_allclose(o.input_center, [1.0, 0.0, 0.5], atol=1e-6)
    assert o.watertight and abs(o.volume - 0.1 * 0.04 * 0.02) < 1e-9


def test_off_polygons_are_triangulated(tmp_path):
    # a unit cube of quads, scaled to 10 cm
    v = [[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)]
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    text = (
        "OFF\n8 6 0\n"
        + "".join(f"{a} {b} {c}\n" for a, b, c in v)
        + "".join("4 " + " ".join(map(str, q)) + "\n" for q in quads)
    )
    p = tmp_path / "cube.off"
    p.write_text(text)
    o = grasp6d.Object.load(p, scale=0.1)
    assert len(o.faces) == 12 and o.watertight
    assert abs(o.volume - 1e-3) < 1e-12


def test_bad_meshes_raise_clear_errors(tmp_path):
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    with pytest.raises(ValueError, match="empty"):
        grasp6d.Object.from_arrays(np.zeros((0, 3)), np.zeros((0, 3), int))
    v = box.vertices.copy()
    v[2, 1] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        grasp6d.Object.from_arrays(v, box.faces)
    with pytest.raises(ValueError, match="degenerate"):
        grasp6d.Object.from_arrays(box.vertices, [[0, 0, 1], [2, 2, 2]])
    for scale in ("a", None, np.array([1.0, 2.0, 3.0]), True, 0.0):
        with pytest.raises(ValueError, match="scale must be a positive number"):
            grasp6d.Object.from_arrays(box.vertices, box.faces, scale=scale)
    with pytest.raises(ValueError, match="absurd size"):
        grasp6d.Object.from_arrays(box.vertices * 1000, box.faces)
    with pytest.raises(ValueError, match="outside"):
        grasp6d.Object.from_arrays(box.vertices, [[0, 1, 42]])
    with pytest.raises(ValueError, match="shape"):
        grasp6d.Object.from_arrays(box.vertices[:, :2], box.faces)
    empty = tmp_path / "empty.obj"
    empty.write_text("")
    with pytest.raises(ValueError, match="empty"):
        grasp6d.Object.load(empty)
    with pytest.raises(FileNotFoundError):
        grasp6d.Object.load(tmp_path / "nope.obj")
    with pytest.raises(ValueError, match="unsupported"):
        grasp6d.Object.load(__file__)


def test_open_mesh_warns():
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    with pytest.warns(UserWarning, match="not watertight"):
        o = grasp6d.Object.from_arrays(box.vertices, box.faces[:-2])
    assert not o.watertight and o.volume == 0.0
