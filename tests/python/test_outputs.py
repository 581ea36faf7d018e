"""The module's writers, as the command's: a file is written whole or not at all (a temporary
renamed into place), never over a file this process read (by identity: any name, a hard link, a
symlink), never over a folder or a device; track_inputs(False) allows rewriting in place."""

import os
import subprocess
import sys

import numpy as np
import pytest

import craneguard as cg
from conftest import CRANE, PAPER, SOURCE

XYZ = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float32)
MESH = SOURCE / "models/hiab_xs033/meshes/grabber.stl"


def _writers():
    """Each writer of the module: (name, the extension it writes, a function of its destination)."""
    tree = cg.octomap_from_points(XYZ, 0.1)
    box = cg.box_mesh([1.0, 1.0, 1.0])
    return [
        ("write_ply", ".ply", lambda p: cg.write_ply(str(p), XYZ)),
        ("write_pcd", ".pcd", lambda p: cg.write_pcd(str(p), XYZ, ascii=True)),
        ("write_stl", ".stl", lambda p: cg.write_stl(str(p), box)),
        ("save_octomap", ".ot", lambda p: cg.save_octomap(tree, str(p))),
        ("OcTree.save", ".bt", lambda p: tree.save(str(p))),
    ]


READERS = {".ply": cg.read_cloud, ".pcd": cg.read_cloud, ".stl": cg.load_mesh, ".bt": cg.load_octomap, ".ot": cg.load_octomap}


def _refused(write, path):
    with pytest.raises(cg.LoadError) as info:
        write(path)
    return str(info.value)


@pytest.fixture(autouse=True)
def _tracking():
    cg.track_inputs(True)
    yield
    cg.track_inputs(True)


def test_tracking_is_on_from_import(tmp_path):
    script = ("import sys, numpy as np, craneguard as cg\n"
              "cg.write_ply(sys.argv[1], np.zeros((3, 3), np.float32))\n"
              "cg.read_cloud(sys.argv[1])\n"
              "try:\n    cg.write_ply(sys.argv[1], np.ones((3, 3), np.float32))\n"
              "except cg.LoadError as e:\n    print(e)\n")
    path = tmp_path / "c.ply"
    p = subprocess.run([sys.executable, "-c", script, str(path)], capture_output=True, text=True)
    assert p.stdout.startswith(f"{path}: is an input this program read ({path}): refusing to overwrite it"), (p.stdout, p.stderr)


def test_no_writer_replaces_a_file_this_process_read_by_any_name(tmp_path):
    inputs = tmp_path / "in"
    inputs.mkdir()
    for name, ext, write in _writers():
        src = inputs / f"{name}{ext}"
        write(src)  # a file the module wrote, then read back: now an input
        READERS[ext](str(src))
        before = src.read_bytes()
        link = inputs / f"{name}.hard{ext}"
        os.link(src, link)
        sym = inputs / f"{name}.sym{ext}"
        os.symlink(src, sym)
        dotted = inputs / "." / src.name
        for dest in (src, link, sym, dotted):
            message = _refused(write, dest)
            assert message.startswith(f"{dest}: is an input this program read ({src})"), (name, message)
        assert src.read_bytes() == before, name
    assert not [p for p in inputs.iterdir() if ".tmp-" in p.name]


def test_every_kind_of_input_is_protected_from_every_writer(tmp_path):
    # A URDF and the meshes it names, a cloud, an OctoMap, a configuration: each a copy the test may
    # lose, each read by the module's loaders. The scenario and scene are the source tree's: only
    # read, never written to.
    import shutil
    crane = tmp_path / "crane"
    shutil.copytree(CRANE.parent, crane)
    cg.load_robot(str(crane / "crane.urdf"))
    cloud = tmp_path / "scan.xyz"
    cloud.write_text("0 0 0\n1 0 0\n0 1 0\n")
    cg.read_cloud(str(cloud))
    octomap = tmp_path / "map.bt"
    cg.save_octomap(cg.octomap_from_points(XYZ, 0.1), str(octomap))
    cg.load_octomap(str(octomap))
    config = tmp_path / "backend.yaml"
    config.write_text("distance:\n  backend: eobb\n")
    cg.load_backend_config(str(config))
    cg.load_scenario(str(PAPER))
    read = set(cg.tracked_inputs())
    assert {str(crane / "crane.urdf"), str(crane / "meshes/grabber.stl"), str(cloud), str(octomap), str(config), str(PAPER)} <= read, read
    for dest in (crane / "crane.urdf", crane / "meshes/grabber.stl", cloud, octomap, config):
        before = dest.read_bytes()
        for name, ext, write in _writers():
            # Each writer at its own extension, by a symlink named so, to the input.
            alias = tmp_path / f"alias_{dest.stem}_{name}{ext}"
            alias.symlink_to(dest)
            assert "is an input this program read" in _refused(write, alias), (name, dest)
        assert dest.read_bytes() == before


def test_track_inputs_false_allows_rewriting_in_place_and_true_protects_again(tmp_path):
    path = tmp_path / "c.ply"
    cg.write_ply(str(path), XYZ)
    cg.read_cloud(str(path))
    assert str(path) in cg.tracked_inputs()
    cg.track_inputs(False)
    assert cg.tracked_inputs() == []
    cg.read_cloud(str(path))
    cg.write_ply(str(path), XYZ[:3])  # rewritten in place
    assert len(cg.read_cloud(str(path))) == 3
    cg.track_inputs(True)
    cg.write_ply(str(path), XYZ)  # read while tracking was off: not remembered
    cg.read_cloud(str(path))
    assert "is an input" in _refused(lambda p: cg.write_ply(str(p), XYZ), path)


def test_a_recycled_inode_is_not_taken_for_an_input(tmp_path):
    # A file read and deleted gives its inode back; a new file that gets it is not that input.
    path = tmp_path / "read.ply"
    cg.write_ply(str(path), XYZ)
    cg.read_cloud(str(path))
    inode = path.stat().st_ino
    path.unlink()
    for i in range(200):
        other = tmp_path / f"new{i}.ply"
        other.write_bytes(b"new")
        if other.stat().st_ino == inode:
            cg.write_ply(str(other), XYZ)
            assert len(cg.read_cloud(str(other))) == 4
            return
    pytest.skip("the file system gave no new file the freed inode")


def test_writers_refuse_folders_and_devices_and_leave_nothing_when_they_fail(tmp_path):
    for name, ext, write in _writers():
        folder = tmp_path / f"folder{ext}"
        folder.mkdir(exist_ok=True)
        assert "is a folder" in _refused(write, folder), name
        null = tmp_path / f"null{ext}"
        if not null.exists():
            null.symlink_to("/dev/null")
        assert "not a regular file" in _refused(write, null), name
        missing = tmp_path / f"none/x{ext}"
        assert str(missing) in _refused(write, missing), name
    # A write that fails part way (the file size limit: writes fail as on a full disk) leaves the
    # old file whole and no temporary beside it.
    old = tmp_path / "old.ply"
    old.write_bytes(b"old")
    script = ("import resource, signal, sys, numpy as np, craneguard as cg\n"
              "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
              "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, resource.RLIM_INFINITY))\n"
              "try:\n    cg.write_ply(sys.argv[1], np.zeros((10000, 3), np.float32))\n"
              "except cg.LoadError as e:\n    print(e)\n")
    p = subprocess.run([sys.executable, "-c", script, str(old)], capture_output=True, text=True)
    assert p.stdout.startswith(f"{old}: write failed"), (p.stdout, p.stderr)
    assert old.read_bytes() == b"old"
    assert [q.name for q in tmp_path.iterdir() if ".tmp-" in q.name] == []
