"""Object sources: procedural shapes, Princeton Shape Benchmark folders with .cla classes, URDF
object folders, plain folders of meshes."""

import numpy as np
import pytest
import trimesh

import grasp6d
from grasp6d.objects.procedural import KINDS, MAX_SIZE, MIN_SIZE, make_mesh
from grasp6d.objects.sources import PSB_SCALE, discover, load_objects, read_cla, urdf_mesh


def test_procedural_objects_are_deterministic_watertight_and_graspable():
    for i in range(2 * len(KINDS)):
        kind, m = make_mesh(5, i)
        assert kind == KINDS[i % len(KINDS)]
        assert m.is_watertight, kind
        assert MIN_SIZE * 0.99 <= m.extents.max() <= MAX_SIZE * 1.8, (kind, m.extents)  # rotated extents
        np.testing.assert_allclose(m.center_mass, 0, atol=1e-9)
        _, again = make_mesh(5, i)
        np.testing.assert_array_equal(m.vertices, again.vertices)
    assert not np.array_equal(make_mesh(5, 0)[1].vertices, make_mesh(6, 0)[1].vertices)
    refs = discover("procedural:4:9")
    assert [r.name for r in refs] == [f"{KINDS[i]}-{i:05d}" for i in range(4)]
    assert refs[3].load().watertight


def test_princeton_shape_benchmark_folder(tmp_path):
    root = tmp_path / "psb"
    for mid in (0, 17, 123):
        d = root / "db" / str(mid // 100) / f"m{mid}"
        d.mkdir(parents=True)
        trimesh.creation.box((1.0, 0.5, 0.4)).export(d / f"m{mid}.off")
    cla = root / "classification" / "v1" / "base" / "train.cla"
    cla.parent.mkdir(parents=True)
    cla.write_text("PSB 1\n2 3\n\nchair furniture 2\n0\n123\n\nplane vehicle 1\n17\n")
    assert read_cla(cla) == {"0": "chair", "123": "chair", "17": "plane"}
    refs = discover(root)
    assert [r.name for r in refs] == ["m0", "m17", "m123"]
    assert [r.category for r in refs] == ["chair", "plane", "chair"]
    assert all(r.scale == PSB_SCALE for r in refs)
    obj = refs[1].load()
    np.testing.assert_allclose(obj.bounds[1] - obj.bounds[0], np.array([1.0, 0.5, 0.4]) * 0.3, atol=1e-6)


def test_urdf_object_folder(tmp_path):
    d = tmp_path / "random_urdfs" / "007"
    d.mkdir(parents=True)
    trimesh.creation.box((0.2, 0.1, 0.1)).export(d / "007.obj")
    (d / "007.urdf").write_text(
        '<robot name="o"><link name="l"><visual><geometry><mesh filename="007.obj" scale="0.5 0.5 0.5"/></geometry></visual></link></robot>'
    )
    refs = discover(tmp_path / "random_urdfs")
    assert [r.kind for r in refs] == ["urdf"]
    obj = refs[0].load()
    np.testing.assert_allclose(obj.bounds[1] - obj.bounds[0], [0.1, 0.05, 0.05], atol=1e-6)
    (d / "007.urdf").write_text('<robot name="o"><link name="l"/></robot>')
    with pytest.raises(ValueError, match="no <mesh>"):
        refs[0].load()


def test_urdf_mesh_paths_in_ros_packages(tmp_path):
    pkg = tmp_path / "my_objects"
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "urdf").mkdir()
    trimesh.creation.box((0.1, 0.06, 0.04)).export(pkg / "meshes" / "block.stl")
    urdf = pkg / "urdf" / "block.urdf"
    for filename in ("package://my_objects/meshes/block.stl", f"file://{pkg}/meshes/block.stl", "../meshes/block.stl"):
        urdf.write_text(
            f'<robot name="b"><link name="l"><collision><geometry><mesh filename="{filename}"/></geometry></collision></link></robot>'
        )
        assert urdf_mesh(urdf) == ((pkg / "meshes" / "block.stl").resolve(), 1.0), filename
    urdf.write_text(
        '<robot name="b"><link name="l"><visual><geometry><mesh filename="package://elsewhere/block.stl"/></geometry></visual></link></robot>'
    )
    with pytest.raises(ValueError, match="no folder above the URDF is called that"):
        urdf_mesh(urdf)


def test_mesh_folders_and_bad_sources(tmp_path):
    (tmp_path / "a").mkdir()
    trimesh.creation.box((0.05, 0.05, 0.05)).export(tmp_path / "a" / "cube.stl")
    trimesh.creation.icosphere(radius=0.03).export(tmp_path / "ball.ply")
    trimesh.creation.capsule(0.05, 0.02).export(tmp_path / "a" / "pill.glb")
    assert sorted(r.name for r in discover(tmp_path)) == ["a_cube", "a_pill", "ball"]
    assert [r.name for r in discover("fixtures")] == [p.stem for p in grasp6d.objects.fixture_object_paths()]
    with pytest.raises(FileNotFoundError):
        discover(tmp_path / "missing")
    with pytest.raises(ValueError, match="procedural"):
        discover("procedural:x")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no meshes"):
        discover(tmp_path / "empty")


def test_procedural_objects_take_the_scale():
    (plain,), (half,) = discover("procedural:1:3"), discover("procedural:1:3", scale=0.5)
    a, b = plain.load(), half.load()
    np.testing.assert_allclose(b.vertices, 0.5 * a.vertices, atol=1e-9)
    assert half.scale == 0.5 and plain.scale == 1.0


def test_a_broken_mesh_leaves_out_its_object_not_the_folder(tmp_path):
    trimesh.creation.box((0.05, 0.05, 0.05)).export(tmp_path / "cube.stl")
    trimesh.creation.box((50.0, 50.0, 50.0)).export(tmp_path / "in_millimetres.stl")
    (tmp_path / "truncated.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 9\n")
    objects, skipped = load_objects(discover(tmp_path))
    assert [o.name for o in objects] == ["cube"]
    assert sorted(skipped) == ["in_millimetres", "truncated"]
    assert "absurd size" in skipped["in_millimetres"]
    (tmp_path / "cube.stl").unlink()
    with pytest.raises(ValueError, match="none of the 2 objects loads"):
        load_objects(discover(tmp_path))
