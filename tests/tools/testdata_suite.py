#!/usr/bin/python3
"""Runs `model-info`, `sample` and `scan --input` on every file in the third-party test data
(../shared/testdata) and checks counts and bounds against values computed here, independently of
craneguard's readers: the URDF and COLLADA XML with ElementTree, binary STL, PLY and PCD
(including LZF-compressed PCD) with numpy and a small LZF decoder.

usage: testdata_suite.py CRANEGUARD_CLI TESTDATA_DIR
Exit 0: all passed; 77: the test data is absent (CTest reports a skip); 1: a check failed.
"""
import json
import math
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

import numpy as np

FAILURES = []


def check(cond, what):
    if not cond:
        FAILURES.append(what)
        print("FAIL:", what)


def run_json(cli, *args):
    out = subprocess.run([cli, *args, "--json"], capture_output=True, text=True)
    if out.returncode != 0:
        FAILURES.append(f"{' '.join(args)}: exit {out.returncode}: {out.stdout}{out.stderr}")
        print("FAIL:", FAILURES[-1])
        return None
    return json.loads(out.stdout)


# ------------------------------------------------------------------ independent readers

def lzf_decompress(data, out_len):
    """LZF (liblzf's format): literal runs (ctrl < 32) and back references."""
    out = bytearray(out_len)
    i = o = 0
    n = len(data)
    while i < n:
        ctrl = data[i]
        i += 1
        if ctrl < 32:
            length = ctrl + 1
            out[o:o + length] = data[i:i + length]
            i += length
            o += length
        else:
            length = ctrl >> 5
            ref = o - ((ctrl & 0x1F) << 8) - 1
            if length == 7:
                length += data[i]
                i += 1
            ref -= data[i]
            i += 1
            length += 2
            if ref + length <= o:
                out[o:o + length] = out[ref:ref + length]
                o += length
            else:  # overlapping copy: byte by byte
                for _ in range(length):
                    out[o] = out[ref]
                    o += 1
                    ref += 1
    if o != out_len:
        raise ValueError(f"LZF: {o} bytes decoded, {out_len} expected")
    return bytes(out)


def read_pcd_xyz(path):
    """(declared points, N×3 float64 of x y z incl. NaN rows)."""
    with open(path, "rb") as f:
        data = f.read()
    pos = 0
    header = {}
    while True:
        end = data.index(b"\n", pos)
        line = data[pos:end].decode("ascii").strip()
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, *rest = line.split()
        header[key.upper()] = rest
        if key.upper() == "DATA":
            break
    fields = header["FIELDS"]
    sizes = [int(s) for s in header["SIZE"]]
    types = header["TYPE"]
    counts = [int(c) for c in header.get("COUNT", ["1"] * len(fields))]
    points = int(header["POINTS"][0])
    kinds = {"F": "f", "I": "i", "U": "u"}
    dtype = np.dtype([(f, f"<{kinds[t]}{s}", (c,)) if c > 1 else (f, f"<{kinds[t]}{s}")
                      for f, s, t, c in zip(fields, sizes, types, counts)])
    encoding = header["DATA"][0].lower()
    if encoding == "ascii":
        rows = [r.split() for r in data[pos:].decode("ascii").splitlines() if r.strip()][:points]
        col = {f: sum(counts[:i]) for i, f in enumerate(fields)}
        xyz = np.array([[float(r[col["x"]]), float(r[col["y"]]), float(r[col["z"]])] for r in rows])
    elif encoding == "binary":
        rec = np.frombuffer(data, dtype=dtype, count=points, offset=pos)
        xyz = np.stack([rec["x"], rec["y"], rec["z"]], axis=1).astype(np.float64)
    else:  # binary_compressed: sizes, then LZF of the fields one after another
        compressed, uncompressed = np.frombuffer(data, dtype="<u4", count=2, offset=pos)
        raw = lzf_decompress(data[pos + 8:pos + 8 + int(compressed)], int(uncompressed))
        cols = {}
        off = 0
        for f, s, t, c in zip(fields, sizes, types, counts):
            nbytes = points * s * c
            cols[f] = np.frombuffer(raw, dtype=f"<{kinds[t]}{s}", count=points * c, offset=off)
            off += nbytes
        xyz = np.stack([cols["x"], cols["y"], cols["z"]], axis=1).astype(np.float64)
    return points, xyz


def read_binary_ply_vertices(path):
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    lines = data[:end].decode("ascii").splitlines()
    assert "format binary_little_endian 1.0" in lines, path
    types = {"float": "<f4", "float32": "<f4", "double": "<f8", "uchar": "u1", "int": "<i4", "uint8": "u1", "int32": "<i4"}
    props, count, in_vertex = [], 0, False
    for l in lines:
        w = l.split()
        if w[0] == "element":
            in_vertex = w[1] == "vertex"
            if in_vertex:
                count = int(w[2])
        elif w[0] == "property" and in_vertex:
            props.append((w[2], types[w[1]]))
    rec = np.frombuffer(data, dtype=np.dtype(props), count=count, offset=end)
    return np.stack([rec["x"], rec["y"], rec["z"]], axis=1).astype(np.float64)


def read_binary_stl(path):
    with open(path, "rb") as f:
        data = f.read()
    n = int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])
    assert len(data) == 84 + 50 * n, f"{path}: not a binary STL of {n} triangles"
    rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count=n, offset=84)
    return rec["v"].astype(np.float64)  # n × 3 corners × xyz


def rpy_matrix(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def collada_positions(path):
    """Every mesh position of the visual scene in the file's meaning: node transforms composed
    in order, <unit> applied, <up_axis> turned to Z up."""
    ns = {"c": "http://www.collada.org/2005/11/COLLADASchema"}
    root = ET.parse(path).getroot()
    unit_el = root.find("c:asset/c:unit", ns)
    unit = float(unit_el.get("meter")) if unit_el is not None else 1.0
    up_el = root.find("c:asset/c:up_axis", ns)
    up = up_el.text.strip() if up_el is not None else "Y_UP"
    to_z_up = {"Z_UP": np.eye(3), "Y_UP": np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]]),
               "X_UP": np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]])}[up]
    geometries = {}
    for g in root.iterfind(".//c:library_geometries/c:geometry", ns):
        mesh = g.find("c:mesh", ns)
        pos_src = mesh.find("c:vertices/c:input[@semantic='POSITION']", ns).get("source")[1:]
        arr = mesh.find(f"c:source[@id='{pos_src}']/c:float_array", ns)
        geometries[g.get("id")] = np.array(arr.text.split(), dtype=np.float64).reshape(-1, 3)

    def local(node):
        m = np.eye(4)
        for t in node:
            tag = t.tag.split("}")[1]
            v = np.array(t.text.split(), dtype=np.float64) if t.text else None
            step = np.eye(4)
            if tag == "matrix":
                step = v.reshape(4, 4)
            elif tag == "translate":
                step[:3, 3] = v
            elif tag == "scale":
                step[:3, :3] = np.diag(v)
            elif tag == "rotate":
                axis = v[:3] / np.linalg.norm(v[:3])
                a = math.radians(v[3])
                k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
                step[:3, :3] = np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * k @ k
            else:
                continue
            m = m @ step
        return m

    out = []

    def walk(node, parent):
        m = parent @ local(node)
        for ig in node.iterfind("c:instance_geometry", ns):
            p = geometries[ig.get("url")[1:]]
            out.append(p @ m[:3, :3].T + m[:3, 3])
        for child in node.iterfind("c:node", ns):
            walk(child, m)

    for scene in root.iterfind(".//c:library_visual_scenes/c:visual_scene", ns):
        for node in scene.iterfind("c:node", ns):
            walk(node, np.eye(4))
    p = np.concatenate(out)
    return unit * p @ to_z_up.T


# ------------------------------------------------------------------ the checks

def check_urdf(cli, urdf, tmp):
    name = os.path.relpath(urdf)
    tree = ET.parse(urdf).getroot()
    links = tree.findall("link")
    joints = tree.findall("joint")
    info = run_json(cli, "model-info", urdf)
    if info is None:
        return
    check(len(info["links"]) == len(links), f"{name}: {len(info['links'])} links, the XML has {len(links)}")
    check(len(info["joints"]) == len(joints), f"{name}: {len(info['joints'])} joints, the XML has {len(joints)}")
    movable = [j for j in joints if j.get("type") in ("revolute", "continuous", "prismatic")]
    check(info["num_actuated"] == len(movable), f"{name}: {info['num_actuated']} actuated joints, the XML has {len(movable)}")
    by_name = {j["name"]: j for j in info["joints"]}
    for j in movable:
        lim = j.find("limit")
        if lim is not None and j.get("type") != "continuous":
            got = by_name[j.get("name")]
            check(abs(got["lower"] - float(lim.get("lower"))) < 1e-12 and abs(got["upper"] - float(lim.get("upper"))) < 1e-12,
                  f"{name}: joint {j.get('name')} limits {got['lower']}..{got['upper']} vs the XML's")
    package_root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(urdf))))  # .../example-robot-data
    expected_bounds = {}
    info_links = {l["name"]: l for l in info["links"]}
    for link in links:
        col = link.find("collision")
        if col is None:
            continue
        mesh = col.find("geometry/mesh")
        if mesh is None:
            continue
        path = mesh.get("filename").replace("package://example-robot-data/", package_root + "/")
        tri = read_binary_stl(path)
        scale = np.array([float(s) for s in mesh.get("scale", "1 1 1").split()])
        origin = col.find("origin")
        xyz = np.array([float(s) for s in origin.get("xyz", "0 0 0").split()]) if origin is not None else np.zeros(3)
        rpy = [float(s) for s in origin.get("rpy", "0 0 0").split()] if origin is not None else [0, 0, 0]
        tri = (tri * scale) @ rpy_matrix(*rpy).T + xyz
        # assimp drops triangles with two identical corners (FindDegenerates); so does this count.
        degenerate = np.sum(np.all(tri[:, 0] == tri[:, 1], axis=1) | np.all(tri[:, 1] == tri[:, 2], axis=1) |
                            np.all(tri[:, 0] == tri[:, 2], axis=1))
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
        got = info_links[link.get("name")]
        check(got["triangles"] == len(tri) - degenerate,
              f"{name}: link {link.get('name')}: {got['triangles']} triangles, the STL has {len(tri)} ({degenerate} degenerate)")
        check(abs(got["area_m2"] - area) <= 1e-6 * max(area, 1e-9) + 1e-9,
              f"{name}: link {link.get('name')}: area {got['area_m2']} m², the STL's {area}")
        expected_bounds[link.get("name")] = (tri.reshape(-1, 3).min(axis=0), tri.reshape(-1, 3).max(axis=0))
    # sample: exactly N points per link, all on the mesh's bounds, reaching close to its extremes.
    out_dir = os.path.join(tmp, os.path.basename(urdf))
    sample = run_json(cli, "sample", urdf, "-n", "300", "-o", out_dir)
    if sample is None:
        return
    with_geometry = sorted(l.get("name") for l in links if l.find("collision/geometry") is not None)
    check(sorted(c["link"] for c in sample["clouds"]) == with_geometry,
          f"{name}: sampled links {sorted(c['link'] for c in sample['clouds'])} vs links with collision geometry {with_geometry}")
    for c in sample["clouds"]:
        pts = read_binary_ply_vertices(c["file"])
        check(len(pts) == 300 and c["points"] == 300, f"{name}: {c['link']}: {len(pts)} points written, 300 asked")
        if c["link"] not in expected_bounds:
            continue
        lo, hi = expected_bounds[c["link"]]
        ext = hi - lo
        check(np.all(pts.min(axis=0) >= lo - 1e-5) and np.all(pts.max(axis=0) <= hi + 1e-5),
              f"{name}: {c['link']}: samples outside the mesh bounds")
        check(np.all(pts.min(axis=0) - lo <= 0.1 * ext.max() + 1e-6) and np.all(hi - pts.max(axis=0) <= 0.1 * ext.max() + 1e-6),
              f"{name}: {c['link']}: samples do not reach the mesh's extremes")


def check_dae(cli, dae, collision_stl, tmp):
    name = os.path.relpath(dae)
    p = collada_positions(dae)
    lo, hi = p.min(axis=0), p.max(axis=0)
    out = os.path.join(tmp, os.path.basename(dae) + ".ply")
    j = run_json(cli, "sample", dae, "-n", "400", "-o", out)
    if j is None:
        return
    pts = read_binary_ply_vertices(out)
    check(len(pts) == 400, f"{name}: {len(pts)} samples, 400 asked")
    check(np.all(pts.min(axis=0) >= lo - 1e-5) and np.all(pts.max(axis=0) <= hi + 1e-5),
          f"{name}: samples {pts.min(axis=0)}..{pts.max(axis=0)} outside the transformed vertices' {lo}..{hi}")
    ext = (hi - lo).max()
    check(np.all(pts.min(axis=0) - lo <= 0.1 * ext) and np.all(hi - pts.max(axis=0) <= 0.1 * ext),
          f"{name}: samples do not reach the transformed mesh's extremes")
    # The visual mesh and the collision STL describe one part in one frame.
    stl = read_binary_stl(collision_stl).reshape(-1, 3)
    check(np.abs(stl.min(axis=0) - lo).max() < 0.01 and np.abs(stl.max(axis=0) - hi).max() < 0.01,
          f"{name}: transformed bounds {lo}..{hi} differ from the collision STL's {stl.min(axis=0)}..{stl.max(axis=0)}")


def check_scan(cli, path, declared, xyz):
    name = os.path.relpath(path)
    finite = np.all(np.isfinite(xyz), axis=1)
    good = xyz[finite]
    j = run_json(cli, "scan", "--input", path, "--spacing", "0")
    if j is None:
        return
    check(j["points_in_file"] == declared, f"{name}: points_in_file {j['points_in_file']}, the header says {declared}")
    check(j["raw_points"] == len(good), f"{name}: raw_points {j['raw_points']}, {len(good)} finite in the file")
    check(j["removed"]["non_finite"] == int((~finite).sum()), f"{name}: {j['removed']['non_finite']} non-finite, the file has {(~finite).sum()}")
    check(j["removed"]["outside_working_area"] == 0, f"{name}: points cropped without a working area")
    check(j["points"] == len(good), f"{name}: {j['points']} environment points, {len(good)} expected at spacing 0")
    check(np.abs(np.array(j["bounds_min"]) - good.min(axis=0)).max() < 1e-6 and
          np.abs(np.array(j["bounds_max"]) - good.max(axis=0)).max() < 1e-6,
          f"{name}: bounds {j['bounds_min']}..{j['bounds_max']} vs {good.min(axis=0)}..{good.max(axis=0)}")
    # With the default thinning: every removed point is counted as thinned.
    t = run_json(cli, "scan", "--input", path)
    if t is not None:
        check(t["removed"]["thinning"] == len(good) - t["points"], f"{name}: thinning count {t['removed']['thinning']} "
              f"vs {len(good)} − {t['points']}")


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    cli, data = sys.argv[1], sys.argv[2]
    if not os.path.isdir(data):
        print(f"third-party test data not found at {data}: skipped")
        return 77
    ur = os.path.join(data, "robots/ur5/example-robot-data/robots/ur_description")
    with tempfile.TemporaryDirectory(prefix="craneguard_testdata_") as tmp:
        checked = 0
        for root, _, files in sorted(os.walk(data)):
            for f in sorted(files):
                path = os.path.join(root, f)
                ext = os.path.splitext(f)[1].lower()
                if ext == ".urdf":
                    check_urdf(cli, path, tmp)
                elif ext == ".dae":
                    check_dae(cli, path, os.path.join(ur, "meshes/ur5/collision", os.path.splitext(f)[0] + ".stl"), tmp)
                elif ext == ".pcd":
                    check_scan(cli, path, *read_pcd_xyz(path))
                elif ext == ".ply":
                    v = read_binary_ply_vertices(path)
                    check_scan(cli, path, len(v), v)
                else:
                    continue
                checked += 1
                print(f"checked {os.path.relpath(path, data)}")
        check(checked >= 15, f"only {checked} files checked")
    print(f"{len(FAILURES)} failures")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
