"""Bad input raises craneguard.LoadError / ArgumentError with the CLI's message; help() documents
every function."""

import inspect
import re

import numpy as np
import pytest

import craneguard as cg
from conftest import SOURCE, cli_error

MESH = SOURCE / "models/hiab_xs033/meshes/grabber.stl"


def _same_as_cli(call, *cli_args, error=cg.LoadError):
    with pytest.raises(error) as info:
        call()
    assert str(info.value) == cli_error(*cli_args)
    return info.value


def test_missing_and_malformed_robot(tmp_path):
    e = _same_as_cli(lambda: cg.load_robot(str(tmp_path / "none.urdf")), "model-info", tmp_path / "none.urdf")
    assert e.where.startswith(str(tmp_path / "none.urdf"))
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='r'>\n  <link name='a'/>\n  <joint name='j' type='revolute'>\n</robot>\n")
    _same_as_cli(lambda: cg.load_robot(str(bad)), "model-info", bad)


def test_bad_clouds_and_maps(tmp_path):
    pcd = tmp_path / "bad.pcd"
    pcd.write_text("# .PCD v0.7\nVERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n")
    _same_as_cli(lambda: cg.read_cloud(str(pcd)), "query", pcd, MESH)
    ply = tmp_path / "short.ply"
    ply.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0")
    _same_as_cli(lambda: cg.read_cloud(str(ply)), "query", ply, MESH)
    bt = tmp_path / "garbage.bt"
    bt.write_bytes(b"not an octomap\n" * 10)
    _same_as_cli(lambda: cg.load_octomap(str(bt)), "query", bt, MESH)
    _same_as_cli(lambda: cg.load_object_file(str(tmp_path / "x.unknown")), "query", tmp_path / "x.unknown", MESH)


def test_every_loader_refuses_what_is_not_a_regular_file(tmp_path):
    # The module's loaders go through the same input gate as the command: a FIFO would never end,
    # /dev/zero would be read without end, a symlink to a folder is no file.
    import os
    (tmp_path / "folder").mkdir()
    loaders = [(cg.load_actuator_params, ".yaml"), (cg.load_apf_params, ".yaml"), (cg.load_backend_config, ".yaml"),
               (cg.load_collision_rules, ".yaml"), (cg.load_scenario, ".yaml"), (cg.load_scene, ".yaml"),
               (cg.load_environment, ".ply"), (cg.load_object_file, ".pcd"), (cg.read_cloud, ".ply"), (cg.read_cloud_report, ".xyz"),
               (cg.load_mesh, ".stl"), (cg.load_octomap, ".bt"), (cg.load_robot, ".urdf")]
    for load, ext in loaders:
        fifo, zero, folder = (tmp_path / f"{kind}_{load.__name__}{ext}" for kind in ("fifo", "zero", "folder"))
        os.mkfifo(fifo)
        os.symlink("/dev/zero", zero)
        os.symlink(tmp_path / "folder", folder)
        for path, reason in [(fifo, "not a regular file"), (zero, "not a regular file"), (folder, "is a folder")]:
            with pytest.raises(cg.LoadError) as info:
                load(str(path))
            assert str(info.value).startswith(f"{path}: {reason}"), (load.__name__, str(info.value))


def test_bad_backend_configurations(tmp_path):
    _same_as_cli(lambda: cg.create_backend("nope"), "query", "--backend", "nope", MESH, MESH)
    cfg = tmp_path / "c.yaml"
    cfg.write_text("distance:\n  backend: eobb\n  delta_xx: 0.3\n")
    _same_as_cli(lambda: cg.create_backend(cg.load_backend_config(str(cfg))), "query", "--config", cfg, MESH, MESH)
    cfg.write_text("distance:\n  backend: eobb\n  margin: -1\n")
    _same_as_cli(lambda: cg.load_backend_config(str(cfg)), "query", "--config", cfg, MESH, MESH)
    with pytest.raises(cg.LoadError, match="dict.delta_xx"):
        cg.create_backend({"backend": "eobb", "delta_xx": 1})
    with pytest.raises(cg.LoadError, match="malformed YAML"):
        cg.create_backend("{backend: [")
    with pytest.raises(cg.ArgumentError, match="config: expected"):
        cg.create_backend(42)


def test_bad_scenario_and_scene(tmp_path):
    text = (SOURCE / "scenarios/paper.yaml").read_text().replace("k_v: 0.6", "k_vv: 0.6")
    text = text.replace("../models", str(SOURCE / "models"))
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    _same_as_cli(lambda: cg.load_scenario(str(bad)), "simulate", bad)
    _same_as_cli(lambda: cg.simulate(str(bad)), "simulate", bad)
    scene = tmp_path / "scene.yaml"
    scene.write_text("scene:\n  name: s\n  objects:\n    - {name: o, type: pyramid}\n")
    _same_as_cli(lambda: cg.load_scene(str(scene)), "scan", scene, "-o", tmp_path / "out.ply")


def test_error_types():
    assert issubclass(cg.LoadError, RuntimeError) and issubclass(cg.ArgumentError, ValueError)
    with pytest.raises(cg.ArgumentError, match="cloud: expected an \\(N, 3\\) array"):
        cg.write_ply("/tmp/never.ply", np.zeros((4, 4)))


def _documented(obj):
    doc = inspect.getdoc(obj) or ""
    # pybind11 starts a docstring with the signature(s); a documented function has more than that.
    name = getattr(obj, "__name__", "")
    signature = re.compile(rf"^(\d+\. )?{re.escape(name)}\(.*\)( -> .*)?$")
    lines = [l for l in doc.splitlines() if l.strip() and not signature.match(l) and l != "Overloaded function."]
    return bool(lines)


def test_every_function_and_method_has_a_docstring():
    assert cg.__doc__ and "craneguard" in cg.__doc__
    missing = []
    for name, obj in vars(cg).items():
        if name.startswith("_"):
            continue
        if inspect.isbuiltin(obj) or callable(obj) and not isinstance(obj, type):
            if not _documented(obj):
                missing.append(name)
        elif isinstance(obj, type) and not issubclass(obj, BaseException):
            if not (obj.__doc__ or "").strip():
                missing.append(name)
            if hasattr(obj, "__members__"):  # enums: their generated methods are pybind11's
                continue
            for attr, member in vars(obj).items():
                if attr.startswith("_") and attr != "__init__":
                    continue
                if callable(member) and not _documented(member):
                    missing.append(f"{name}.{attr}")
    assert missing == []


def test_help_renders():
    import pydoc

    text = pydoc.render_doc(cg, renderer=pydoc.plaintext)
    for name in ("simulate(", "create_backend(", "class CollisionWorld", "class PointCloud", "LoadError"):
        assert name in text


def test_a_mesh_sampled_beyond_the_reach_is_an_argument_error():
    # Coordinates near float's largest overflowed the covering radius's distances.
    far = cg.TriangleMesh(np.array([[0, 0, 0], [3e38, 0, 0], [0, 1, 0]], float), np.array([[0, 1, 2]], np.int32))
    with pytest.raises(cg.ArgumentError, match="vertex 1 lies 3e\\+38 m from the origin, beyond the 1e\\+07 m"):
        cg.sample_surface(far, 100)


def test_argument_errors_say_what_is_wrong_in_the_callers_terms(tmp_path):
    # The conditions' code text ("precondition failed: options.num_points >= 1 && ...") reached users.
    mesh = cg.load_mesh(str(MESH))
    for call, words in [(lambda: cg.sample_surface(mesh, 0, 1, 8, 0.01), "num_points"),
                        (lambda: cg.sample_surface(mesh, 10, 1, 0, 0.01), "candidates_per_point"),
                        (lambda: cg.sample_surface(mesh, 10, 1, 8, float("nan")), "covering_tolerance_m"),
                        (lambda: cg.load_object_file(str(MESH), mesh_samples=0), "mesh_samples"),
                        (lambda: cg.octomap_from_points(np.zeros((3, 3), np.float32), 0.0), "resolution"),
                        (lambda: cg.octomap_from_points(np.zeros((3, 3), np.float32), 1e-9), "resolution must be in [0.001, 10]"),
                        (lambda: cg.box_mesh([-1.0, 1.0, 1.0]), "size: every side"),
                        (lambda: cg.box_mesh([float("nan"), 1.0, 1.0]), "size: every side"),
                        (lambda: cg.box_mesh([0.0, 1.0, 1.0]), "size: every side")]:
        with pytest.raises(cg.ArgumentError) as info:
            call()
        assert words in str(info.value) and "precondition" not in str(info.value), str(info.value)


def test_octomap_from_points_refuses_what_the_tree_would_drop(tmp_path):
    # A point beyond the tree's key space (±3276.8 m at 0.1 m) was left out in silence.
    with pytest.raises(cg.ArgumentError, match="lies beyond the 3276.8 m an OctoMap of resolution 0.1 m reaches"):
        cg.octomap_from_points(np.array([[0, 0, 0], [5000, 0, 0]], np.float32), 0.1)
    # A georeferenced cloud's points are relative to its local origin: the tree would not be in W.
    far = tmp_path / "utm.xyz"
    far.write_text("500000 6700000 10\n500001 6700000 10\n500000 6700001 10\n")
    with pytest.raises(cg.ArgumentError, match="relative to a local origin"):
        cg.octomap_from_points(cg.read_cloud(str(far)), 0.1)
    assert cg.octomap_from_points(np.array([[0, 0, 0], [3000, 0, 0]], np.float32), 0.1).num_leaf_nodes() == 2
