#!/usr/bin/python3
"""The run viewer in a real browser: headless Chromium driven through chromedriver (W3C WebDriver,
plain HTTP, so only Python's standard library is needed).

Simulates a scenario with -o, opens the run's viewer.html, waits for the scene, and checks that
the canvas is not blank, that the link meshes and frames match the run folder, that dragging the
time slider with the pointer moves the crane, that Play advances time, and that a decimated page
(`craneguard view --max-frames`) keeps the run's cycle count. Writes screenshots.

usage: viewer_test.py --cli CRANEGUARD --source SRC_DIR --work WORK_DIR [--screenshot OUT.png]
       [--scenario SCENARIO.yaml]
"""
import argparse
import base64
import csv
import json
import os
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
import zlib

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
# Headless and offline: no GPU (WebGL through SwiftShader), no network services, a fresh profile.
CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--enable-unsafe-swiftshader", "--window-size=1280,800", "--hide-scrollbars",
]
W3C_ELEMENT = "element-6066-11e4-a6ab-4a6e3f5a0aab"


def fail(msg):
    print("FAIL: " + msg, file=sys.stderr)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)
    print("ok: " + msg)


def decode_png(png):
    """(width, height, rows of RGB tuples) of an 8-bit RGB/RGBA PNG."""
    if png[:8] != b"\x89PNG\r\n\x1a\n":
        fail("screenshot is not a PNG")
    pos, idat, width, height, ctype = 8, b"", 0, 0, 0
    while pos < len(png):
        length, kind = struct.unpack(">I4s", png[pos:pos + 8])
        body = png[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, ctype = struct.unpack(">IIBB", body[:10])
            if depth != 8 or ctype not in (2, 6):
                fail("unexpected PNG format depth %d colour type %d" % (depth, ctype))
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    bpp = 3 if ctype == 2 else 4
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append([tuple(line[x * bpp:x * bpp + 3]) for x in range(width)])
        prev = line
    return width, height, rows


class WebDriver:
    def __init__(self, port):
        self.base = "http://127.0.0.1:%d" % port
        self.session = None

    def call(self, method, path, body=None, timeout=120):
        url = self.base + (("/session/" + self.session) if self.session else "") + path
        data = json.dumps(body).encode() if body is not None else None
        req = urllib.request.Request(url, data=data, method=method, headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=timeout) as r:
                return json.loads(r.read())["value"]
        except urllib.error.HTTPError as e:
            fail("WebDriver %s %s: %s" % (method, path, e.read().decode(errors="replace")[:2000]))

    def start(self, user_data_dir, extra_flags=()):
        caps = {"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {"binary": CHROMIUM, "args": CHROMIUM_FLAGS + list(extra_flags) + ["--user-data-dir=" + user_data_dir]},
        }}}
        self.session = self.call("POST", "/session", caps)["sessionId"]

    def js(self, script, *args):
        return self.call("POST", "/execute/sync", {"script": script, "args": list(args)})

    def element(self, css):
        found = self.call("POST", "/element", {"using": "css selector", "value": css})
        return found.get(W3C_ELEMENT) or next(iter(found.values()))

    def wait_for(self, script, what, timeout=90):
        end = time.time() + timeout
        while time.time() < end:
            if self.js(script):
                return
            time.sleep(0.25)
        fail("timed out waiting for " + what)

    def quit(self):
        if self.session:
            try:
                self.call("DELETE", "", timeout=30)
            except SystemExit:
                pass
            self.session = None


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_cli(cli, *args):
    r = subprocess.run([cli] + list(args), capture_output=True, text=True, timeout=600)
    return r.returncode, r.stdout, r.stderr


def expected_frames(cycles, max_frames):
    """viewer_page.h's FrameCycles: every ceil((cycles-1)/(max_frames-1))-th cycle, plus the last."""
    if cycles == 0:
        return 0
    stride = 1 if cycles <= max_frames else -(-(cycles - 1) // (max_frames - 1))
    picked = list(range(0, cycles, stride))
    return len(picked) + (0 if picked[-1] == cycles - 1 else 1)


def nonblank_fraction(png, background):
    w, h, rows = decode_png(png)
    differ = sum(1 for row in rows[::4] for p in row[::4] if max(abs(p[k] - background[k]) for k in range(3)) > 12)
    colours = {p for row in rows[::4] for p in row[::4]}
    return differ / max(1, len(rows[::4]) * len(rows[0][::4])), len(colours), (w, h)


def hex_rgb(text):
    return tuple(int(text[1 + 2 * k:3 + 2 * k], 16) for k in range(3))


def pixel(rows, x, y):
    return rows[int(round(y))][int(round(x))]


def near(a, b, tol):
    return max(abs(a[k] - b[k]) for k in range(3)) <= tol


def stl_bounds(path):
    """(min, max) corners of a binary STL's vertices."""
    with open(path, "rb") as f:
        body = f.read()
    n = struct.unpack("<I", body[80:84])[0]
    lo, hi = [float("inf")] * 3, [float("-inf")] * 3
    for t in range(n):
        v = struct.unpack("<12f", body[84 + 50 * t:84 + 50 * t + 48])
        for k in range(3, 12):
            lo[k % 3] = min(lo[k % 3], v[k])
            hi[k % 3] = max(hi[k % 3], v[k])
    return lo, hi


def rotate(q_xyzw, v):
    x, y, z, w = q_xyzw
    # v + 2 w (q × v) + 2 q × (q × v)
    cx, cy, cz = y * v[2] - z * v[1], z * v[0] - x * v[2], x * v[1] - y * v[0]
    cx2, cy2, cz2 = y * cz - z * cy, z * cx - x * cz, x * cy - y * cx
    return [v[0] + 2 * (w * cx + cx2), v[1] + 2 * (w * cy + cy2), v[2] + 2 * (w * cz + cz2)]


def check_judge_text(wd, info, required):
    """The judge's clearance beyond its exact range (a lower bound there) is said to be so, not
    printed as a number that looks measured."""
    exact = wd.js("return window.craneguardViewer.judgeExact;")
    check(abs(exact - info["judge_exact_within_m"]) < 1e-9 and exact > 0, "the judge is exact within %.3f m (run.json)" % exact)
    far = wd.js("""const v = window.craneguardViewer;
        for (let i = 0; i < v.frames; ++i) if (v.judge(i) >= arguments[0] - 1e-6) return i; return -1;""", exact)
    if far < 0 and not required:
        print("note: no frame with the judge's clearance beyond %.3f m" % exact)
        return
    check(far >= 0, "the run has frames with the judge's clearance beyond %.3f m" % exact)
    wd.js("window.craneguardViewer.setFrame(arguments[0]);", far)
    text = wd.js("return document.getElementById('info').textContent;")
    want = "judge clearance beyond the margin (> %s m)" % ("%.3f" % exact).rstrip("0").rstrip(".")
    check(want in text and "0.300 m" not in text.splitlines()[2], "frame %d: '%s' (%s)" % (far, want, text.splitlines()[2]))


def check_legend(wd, work):
    """Every layer's switch carries its colours, drawn where a person sees them: a solid swatch's
    pixels are the colour the layer is drawn in; disabled layers are greyed."""
    legend = wd.js("return window.craneguardViewer.legend();")
    ids = [e["id"] for e in legend]
    check(all(("show-" + k) in ids for k in ("cloud", "segments", "path", "scanners", "moving", "map-occupied", "separation")),
          "the legend covers the cloud, closest points, path, lidars, moving bodies, live map and separation (%s)" % ids)
    png = base64.b64decode(wd.call("GET", "/screenshot"))
    _, _, rows = decode_png(png)
    solid = 0
    for e in legend:
        rect = wd.call("GET", "/element/%s/rect" % wd.element("#swatch-" + e["id"]))
        if not e["enabled"]:
            check(rect["width"] == 0, "%s: a layer this run does not have is not listed" % e["id"])
            continue
        check(rect["width"] >= 16 and rect["height"] >= 8, "swatch of %s is %dx%d px" % (e["id"], rect["width"], rect["height"]))
        if e["colour"].startswith("#"):
            got = pixel(rows, rect["x"] + rect["width"] / 2, rect["y"] + rect["height"] / 2)
            check(near(got, hex_rgb(e["colour"]), 6), "%s's swatch shows %s (drawn %s)" % (e["id"], e["colour"], got))
            solid += 1
    check(solid >= 2, "%d solid swatches checked against their layers' colours" % solid)
    note = wd.js("return document.getElementById('layers').innerText;")
    check("coloured by height" in note and "red at contact, green at the margin" in note,
          "the legend explains the cloud's and the segments' colour scales")
    return png


def check_no_webgl(args, page):
    """A browser without WebGL gets a message saying so, not a blank page."""
    port = free_port()
    log = open(os.path.join(args.work, "chromedriver_nowebgl.log"), "w")
    proc = subprocess.Popen([CHROMEDRIVER, "--port=%d" % port], stdout=log, stderr=subprocess.STDOUT)
    wd = WebDriver(port)
    profile = tempfile.mkdtemp(prefix="cg-viewer-profile-", dir=args.work)
    try:
        end = time.time() + 30
        while True:
            try:
                urllib.request.urlopen("http://127.0.0.1:%d/status" % port, timeout=2)
                break
            except (urllib.error.URLError, ConnectionError):
                if time.time() > end:
                    fail("chromedriver did not start")
                time.sleep(0.2)
        wd.start(profile, ["--disable-3d-apis", "--disable-webgl"])
        wd.call("POST", "/url", {"url": "file://" + os.path.abspath(page)})
        wd.wait_for("return !!(window.craneguardViewer && window.craneguardViewer.ready);", "the page without WebGL")
        v = wd.js("return window.craneguardViewer;")
        check(v["webgl"] is False and not wd.js("return window.__cgErrors || [];"), "without WebGL: no script error, webgl false")
        text = wd.js("return document.body.innerText;")
        check("This page needs WebGL" in text and "trajectory.csv" in text, "without WebGL the page says so and where the numbers are")
        check(not wd.js("return !!document.querySelector('#view canvas');"), "without WebGL no empty canvas is left")
        png = base64.b64decode(wd.call("GET", "/screenshot"))
        shot = os.path.join(args.work, "no_webgl.png")
        with open(shot, "wb") as f:
            f.write(png)
        frac, colours, _ = nonblank_fraction(png, (0x1d, 0x21, 0x27))
        check(frac > 0.01 and colours > 10, "the message is drawn: %.1f%% of the pixels, %d colours (%s)" % (100 * frac, colours, shot))
    finally:
        wd.quit()
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        shutil.rmtree(profile, ignore_errors=True)


def check_separation(run_dir, info, wd):
    """A run that kept a people separation: S around every watched link (its box inflated by S,
    moving with it), toggled like the other layers, and the protective stops on the timeline."""
    ps = info.get("people_separation")
    check(ps is not None and ps["separation_m"] > 0 and ps["links"], "run.json states the separation and its links")
    S = ps["separation_m"]
    check(abs(wd.js("return window.craneguardViewer.separation;") - S) < 1e-9, "the page's S = run.json's %.2f m" % S)
    frame = wd.js("return Math.floor(window.craneguardViewer.frames / 3);")
    wd.js("window.craneguardViewer.setFrame(arguments[0]);", frame)
    envelopes = wd.js("return window.craneguardViewer.envelopes();")
    mesh_of = {l["name"]: l["mesh"] for l in info["links"]}
    watched = [n for n in ps["links"] if mesh_of.get(n)]
    check(sorted(e["link"] for e in envelopes) == sorted(watched), "an envelope on each watched link with a mesh (%s)" % watched)
    names = [l["name"] for l in info["links"] if l["mesh"]]
    poses = wd.js("return window.craneguardViewer.linkPoses();")
    for e in envelopes:
        lo, hi = stl_bounds(os.path.join(run_dir, mesh_of[e["link"]]))
        want = [hi[k] - lo[k] + 2 * S for k in range(3)]
        check(all(abs(a - b) < 1e-4 for a, b in zip(e["size"], want)) and e["visible"],
              "%s: its box inflated by S, %s m, shown" % (e["link"], [round(x, 3) for x in want]))
        pose = poses[names.index(e["link"])]
        c = rotate(pose[3:7], [(lo[k] + hi[k]) / 2 for k in range(3)])
        centre = [pose[k] + c[k] for k in range(3)]
        check(all(abs(a - b) < 1e-4 for a, b in zip(e["centre"], centre)), "%s's envelope moves with the link" % e["link"])
    wd.call("POST", "/element/%s/click" % wd.element("#show-separation"), {})
    check(not any(e["visible"] for e in wd.js("return window.craneguardViewer.envelopes();")), "its switch hides the envelopes")
    wd.call("POST", "/element/%s/click" % wd.element("#show-separation"), {})
    check(all(e["visible"] for e in wd.js("return window.craneguardViewer.envelopes();")), "and shows them again")

    stops = wd.js("return window.craneguardViewer.stops();")
    want = ps["protective_stops"]
    check(len(stops) == len(want) and
          all(abs(a["t"] - b["t_s"]) < 1e-9 and abs(a["duration"] - b["duration_s"]) < 1e-9 for a, b in zip(stops, want)),
          "the timeline marks run.json's %d protective stops" % len(want))
    chart = wd.element("#chart")
    _, _, rows = decode_png(base64.b64decode(wd.call("GET", "/element/%s/screenshot" % chart)))
    height = len(rows)
    for st in stops:
        x = min((st["x0"] + max(st["x1"], st["x0"] + 2)) / 2, len(rows[0]) - 1)
        band = [pixel(rows, x, y) for y in range(int(0.35 * height), int(0.75 * height), 3)]
        pink = sum(1 for p in band if p[0] > p[1] + 25 and p[0] > p[2] + 5)
        check(pink > 0.6 * len(band), "the stop at %.2f s is a band on the chart (%d of %d pixels)" % (st["t"], pink, len(band)))
    if not want:
        print("note: this run made no protective stop; the stops' band and panel line are not exercised")
        return
    # During a stop the envelopes brighten and the panel says why the crane stands.
    first = want[0]
    i = wd.js("""const v = window.craneguardViewer; for (let i = 0; i < v.frames; ++i) if (v.time(i) >= arguments[0]) return i; return -1;""",
              first["t_s"] + min(first["duration_s"], 1.0) / 2)
    wd.js("window.craneguardViewer.setFrame(arguments[0]);", i)
    text = wd.js("return document.getElementById('info').textContent;")
    check("PROTECTIVE STOP" in text and ("%.2f m" % S) in text, "in a stop the panel says so (%s)" % text.splitlines()[3:5])
    in_stop = wd.js("return window.craneguardViewer.envelopeOpacity();")
    outside = wd.js("""const v = window.craneguardViewer, s = v.stops();
        for (let i = 0; i < v.frames; ++i) if (!s.some((st) => st.t <= v.time(i) && v.time(i) < st.t + st.duration)) return i; return -1;""")
    if outside >= 0:
        wd.js("window.craneguardViewer.setFrame(arguments[0]);", outside)
        check(wd.js("return window.craneguardViewer.envelopeOpacity();") < in_stop, "outside a stop the envelopes are fainter")
        wd.js("window.craneguardViewer.setFrame(arguments[0]);", i)
    else:
        print("note: the stops cover the whole run")


def check_live_map(args, wd):
    """The live map's page: at a frame, the cells shown of each kind are exactly the rows of
    live_map.csv alive at that frame's time; the lidars are drawn on their links."""
    run_dir = os.path.join(args.work, "live_run")
    rc, out, err = run_cli(args.cli, "simulate", os.path.join(args.source, args.live_scenario), "-o", run_dir, "--no-plots")
    check(rc == 0, "simulate -o with lidars wrote the run folder (%s)" % err.strip()[-300:])
    with open(os.path.join(run_dir, "run.json")) as f:
        info = json.load(f)
    check(info["files"]["live_map"] == "live_map.csv" and len(info["scanners"]) >= 1,
          "run.json names the live map and %d lidars" % len(info["scanners"]))
    rows = []
    with open(os.path.join(run_dir, "live_map.csv")) as f:
        for r in csv.DictReader(f):
            rows.append((r["kind"], float(r["from_s"]), float(r["to_s"]) if r["to_s"] else float("inf")))
    kinds = {"free": "free", "declared_free": "declared", "occupied": "occupied", "unobserved": "frontier"}
    check(set(k for k, _, _ in rows) <= set(kinds), "live_map.csv has only the four kinds")
    wd.call("POST", "/url", {"url": "file://" + os.path.abspath(os.path.join(run_dir, "viewer.html"))})
    wd.wait_for("return !!(window.craneguardViewer && window.craneguardViewer.ready);", "the live map page's first render")
    errors = wd.js("return window.__cgErrors || [];")
    check(not errors, "no script errors on the live map page (%s)" % errors)
    v = wd.js("const v = window.craneguardViewer; return {cells: v.mapCells, frames: v.frames, scanners: v.scanners()};")
    check(v["cells"] == len(rows), "the page holds every row of live_map.csv (%d of %d)" % (v["cells"], len(rows)))
    check(v["scanners"] == len(info["scanners"]), "%d lidars drawn, run.json has %d" % (v["scanners"], len(info["scanners"])))
    shown_at = {}
    # 0.425 s into the run's walk (frame 425 of 10 ms cycles), its middle and its end.
    for frame in sorted(set(f for f in (0, 425, v["frames"] // 2, v["frames"] - 1) if f < v["frames"])):
        got = wd.js("const v = window.craneguardViewer; v.setFrame(arguments[0]); return [v.time(arguments[0]), v.mapShown()];", frame)
        t, shown = got
        want = {name: 0 for name in kinds.values()}
        for k, a, b in rows:
            # The page holds float32 times: compare as the page does.
            a32, b32, t32 = struct.unpack("3f", struct.pack("3f", a, b if b != float("inf") else 3e38, t))
            if a32 <= t32 < b32:
                want[kinds[k]] += 1
        check(shown == want, "frame %d (t = %.2f s): cells shown %s = rows alive then %s" % (frame, t, shown, want))
        shown_at[frame] = shown
        # Each moving body drawn where its path has it at the frame's time, shown while present.
        drawn = wd.js("return window.craneguardViewer.moving();")
        check(len(drawn) == len(info.get("moving", [])), "%d moving bodies drawn, run.json has %d" % (len(drawn), len(info.get("moving", []))))
        for b, d in zip(info.get("moving", []), drawn):
            path = b["path"]
            p = path[0]["p"]
            if t >= path[-1]["t"]:
                p = path[-1]["p"]
            elif t > path[0]["t"]:
                a = 0
                while a + 2 < len(path) and path[a + 1]["t"] <= t:
                    a += 1
                s = (t - path[a]["t"]) / (path[a + 1]["t"] - path[a]["t"])
                p = [(1 - s) * path[a]["p"][k] + s * path[a + 1]["p"][k] for k in range(3)]
            want_centre = [p[0], p[1], p[2] + b["size"][2] / 2]
            present = (b["appear_s"] is None or t >= b["appear_s"]) and (b["disappear_s"] is None or t < b["disappear_s"])
            check(d["visible"] == present and all(abs(x - y) < 1e-3 for x, y in zip(d["centre"], want_centre)),
                  "frame %d: '%s' drawn at %s (%s), its path has it at %s (%s)" % (frame, d["name"], d["centre"], d["visible"], want_centre, present))
    check_legend(wd, args.work)
    check_judge_text(wd, info, required=True)
    check_separation(run_dir, info, wd)
    time.sleep(0.5)
    shot = os.path.join(args.work, "separation.png")
    with open(shot, "wb") as f:
        f.write(base64.b64decode(wd.call("GET", "/screenshot")))
    print("screenshot: " + shot)
    first, last = shown_at[0], shown_at[v["frames"] - 1]
    check(last["free"] > first["free"], "observed free space grows over the run (%d → %d shown)" % (first["free"], last["free"]))
    wd.js("document.getElementById('show-map-free').click(); window.craneguardViewer.setFrame(arguments[0]);", v["frames"] // 2)
    time.sleep(0.5)
    shot = os.path.join(args.work, "live_map.png")
    with open(shot, "wb") as f:
        f.write(base64.b64decode(wd.call("GET", "/screenshot")))
    print("screenshot: " + shot)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--scenario", default="scenarios/paper.yaml")
    ap.add_argument("--screenshot", default=None, help="where to write the page's screenshot (default WORK/viewer.png)")
    ap.add_argument("--live-scenario", default=None,
                    help="also a scenario with lidars on the crane: its page shows the live map over time and the lidars")
    args = ap.parse_args()
    for exe in (CHROMIUM, CHROMEDRIVER):
        if not os.access(exe, os.X_OK):
            fail(exe + " is missing: install chromium and chromium-driver (scripts/install-deps)")

    shutil.rmtree(args.work, ignore_errors=True)
    os.makedirs(args.work)
    run_dir = os.path.join(args.work, "run")
    rc, out, err = run_cli(args.cli, "simulate", os.path.join(args.source, args.scenario), "-o", run_dir, "--no-plots")
    check(rc == 0, "simulate -o wrote the run folder (%s)" % err.strip()[-300:])
    page = os.path.join(run_dir, "viewer.html")
    empty = os.path.join(args.work, "not_a_run")
    os.makedirs(empty)
    rc, out, err = run_cli(args.cli, "view", empty, "--no-open")
    check(rc == 1 and err.strip().splitlines()[-1].startswith("craneguard: error: %s/run.json: cannot read the file" % empty),
          "view on a folder that is not a run: one error line naming run.json (%s)" % err.strip())
    check(os.path.getsize(page) > 800000, "viewer.html exists with three.js inside (%d bytes)" % os.path.getsize(page))
    with open(os.path.join(run_dir, "run.json")) as f:
        info = json.load(f)
    with open(os.path.join(run_dir, "trajectory.csv")) as f:
        cycles = sum(1 for _ in csv.reader(f)) - 1
    meshes = sum(1 for link in info["links"] if link["mesh"])
    check(cycles > 100 and meshes >= 5, "the run has %d cycles and %d link meshes" % (cycles, meshes))
    with open(page, encoding="utf-8") as f:
        html = f.read()
    check("<script src" not in html and "<link " not in html, "the page loads no other file")

    port = free_port()
    log = open(os.path.join(args.work, "chromedriver.log"), "w")
    driver_proc = subprocess.Popen([CHROMEDRIVER, "--port=%d" % port], stdout=log, stderr=subprocess.STDOUT)
    wd = WebDriver(port)
    profile = tempfile.mkdtemp(prefix="cg-viewer-profile-", dir=args.work)
    try:
        end = time.time() + 30
        while True:
            try:
                urllib.request.urlopen("http://127.0.0.1:%d/status" % port, timeout=2)
                break
            except (urllib.error.URLError, ConnectionError):
                if time.time() > end:
                    fail("chromedriver did not start")
                time.sleep(0.2)
        wd.start(profile)
        wd.call("POST", "/url", {"url": "file://" + os.path.abspath(page)})
        wd.wait_for("return !!(window.craneguardViewer && window.craneguardViewer.ready);", "the scene's first render")
        errors = wd.js("return window.__cgErrors || [];")
        check(not errors, "no script errors (%s)" % errors)
        v = wd.js("const v = window.craneguardViewer; return {frames: v.frames, cycles: v.cycles, links: v.linkMeshCount, pairs: v.pairs};")
        check(v["links"] == meshes, "link meshes in the scene (%d) = link meshes in run.json (%d)" % (v["links"], meshes))
        check(v["cycles"] == cycles, "the page's cycle count (%d) = trajectory.csv's rows (%d)" % (v["cycles"], cycles))
        check(v["frames"] == expected_frames(cycles, 2000), "frame count %d = %d for %d cycles at most 2000 frames" %
              (v["frames"], expected_frames(cycles, 2000), cycles))
        check(v["pairs"] == len(info["pairs"]), "pairs %d = run.json's %d" % (v["pairs"], len(info["pairs"])))
        d_safe = wd.js("return window.craneguardViewer.dSafe;")
        check(abs(d_safe - info["d_safe_m"]) < 1e-9 and d_safe > 0, "the chart's d_safe line at %.3f m = run.json's" % d_safe)

        canvas = wd.element("#view canvas")
        png0 = base64.b64decode(wd.call("GET", "/element/%s/screenshot" % canvas))
        frac, colours, size = nonblank_fraction(png0, (0x1d, 0x21, 0x27))
        check(frac > 0.03 and colours > 50, "the canvas is not blank: %.1f%% of %dx%d pixels drawn, %d colours" %
              (100 * frac, size[0], size[1], colours))

        # Drag the slider with the pointer from its left end to 60% of its width.
        poses0 = wd.js("return window.craneguardViewer.linkPoses();")
        slider = wd.element("#slider")
        rect = wd.call("GET", "/element/%s/rect" % slider)
        y = int(rect["y"] + rect["height"] / 2)
        x0, x1 = int(rect["x"] + 3), int(rect["x"] + 0.6 * rect["width"])
        wd.call("POST", "/actions", {"actions": [{"type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"}, "actions": [
            {"type": "pointerMove", "x": x0, "y": y, "origin": "viewport"},
            {"type": "pointerDown", "button": 0},
            {"type": "pointerMove", "x": (x0 + x1) // 2, "y": y, "origin": "viewport", "duration": 100},
            {"type": "pointerMove", "x": x1, "y": y, "origin": "viewport", "duration": 100},
            {"type": "pointerUp", "button": 0}]}]})
        frame = wd.js("return window.craneguardViewer.frame();")
        check(0.4 * v["frames"] < frame < 0.8 * v["frames"], "dragging the slider to 60%% moved to frame %d of %d" % (frame, v["frames"]))
        poses1 = wd.js("return window.craneguardViewer.linkPoses();")
        moved = max(max(abs(a - b) for a, b in zip(p0[:3], p1[:3])) for p0, p1 in zip(poses0, poses1))
        turned = max(max(abs(a - b) for a, b in zip(p0[3:], p1[3:])) for p0, p1 in zip(poses0, poses1))
        check(moved > 0.05 and turned > 0.01, "the crane's links moved (%.2f m) and turned (quaternion change %.2f)" % (moved, turned))
        wd.wait_for("return window.craneguardViewer.renders() > 1;", "a render of the new pose")
        time.sleep(0.3)
        png1 = base64.b64decode(wd.call("GET", "/element/%s/screenshot" % canvas))
        check(png1 != png0, "the picture changed with the slider")

        # Play runs the clock; Pause stops it.
        wd.call("POST", "/element/%s/click" % wd.element("#play"), {})
        time.sleep(1.5)
        wd.call("POST", "/element/%s/click" % wd.element("#play"), {})
        later = wd.js("return window.craneguardViewer.frame();")
        check(later > frame, "Play advanced from frame %d to %d" % (frame, later))
        time.sleep(0.5)
        check(wd.js("return window.craneguardViewer.frame();") == later, "Pause stopped at frame %d" % later)

        # The picture for the README: the moment of smallest clearance, every layer on.
        wd.js("""const v = window.craneguardViewer; v.setFrame(v.closestFrame());""")
        time.sleep(0.5)
        shot = args.screenshot or os.path.join(args.work, "viewer.png")
        with open(shot, "wb") as f:
            f.write(base64.b64decode(wd.call("GET", "/screenshot")))
        print("screenshot: " + shot)
        check(wd.js("return window.craneguardViewer.segmentsShown();") > 0, "closest-point segments drawn at the closest moment")
        check_legend(wd, args.work)

        check_judge_text(wd, info, required=False)
        closest = wd.js("const v = window.craneguardViewer; v.setFrame(v.closestFrame()); return v.closestFrame();")
        text = wd.js("return document.getElementById('info').textContent;")
        judge = wd.js("return window.craneguardViewer.judge(arguments[0]);", closest)
        exact = info["judge_exact_within_m"]
        check(("judge clearance %.3f m" % judge) in text and judge < exact, "at the closest moment the clearance is a number: %.3f m" % judge)

        # The closest-point segments are tubes a person sees: zoomed to the nearest one, its pixels
        # on the canvas have its colour.
        segs = wd.js("return window.craneguardViewer.segments();")
        colours = wd.js("return window.craneguardViewer.segmentColours();")
        lengths = [sum((a - b) ** 2 for a, b in zip(s["a"], s["b"])) ** 0.5 for s in segs]
        k = max(range(len(segs)), key=lambda j: lengths[j])
        mid = [(segs[k]["a"][c] + segs[k]["b"][c]) / 2 for c in range(3)]
        check(all(s["tube"] == (l > 1e-4) for s, l in zip(segs, lengths)) and lengths[k] > 0.01,
              "each segment longer than 0.1 mm is a tube (the longest %.3f m)" % lengths[k])
        renders = wd.js("return window.craneguardViewer.renders();")
        wd.js("window.craneguardViewer.focus(arguments[0], arguments[1]);", mid, max(0.6, 3 * lengths[k]))
        wd.wait_for("return window.craneguardViewer.renders() > %d;" % renders, "a render of the zoomed view")
        time.sleep(0.3)
        png = base64.b64decode(wd.call("GET", "/element/%s/screenshot" % canvas))
        _, _, rows = decode_png(png)
        x, y, _ = wd.js("return window.craneguardViewer.project(arguments[0]);", mid)
        want = hex_rgb(colours[k])
        hits = sum(1 for dx in range(-4, 5) for dy in range(-4, 5)
                   if 0 <= y + dy < len(rows) and 0 <= x + dx < len(rows[0]) and near(pixel(rows, x + dx, y + dy), want, 40))
        check(hits >= 8, "the segment's middle is drawn in its colour %s (%d of 81 pixels around it)" % (colours[k], hits))
        with open(os.path.join(args.work, "segment_zoom.png"), "wb") as f:
            f.write(png)
        wd.js("const v = window.craneguardViewer; v.setFrame(v.closestFrame());")
        wd.call("POST", "/refresh", {})
        wd.wait_for("return !!(window.craneguardViewer && window.craneguardViewer.ready);", "the page again")
        wd.js("const v = window.craneguardViewer; v.setFrame(v.closestFrame());")
        time.sleep(0.5)
        with open(shot, "wb") as f:
            f.write(base64.b64decode(wd.call("GET", "/screenshot")))

        # A decimated page of the same run: fewer frames, the same cycles.
        rc, out, err = run_cli(args.cli, "view", run_dir, "--max-frames", "50", "--no-open")
        check(rc == 0, "view --max-frames 50 rewrote the page (%s)" % err.strip())
        wd.call("POST", "/refresh", {})
        wd.wait_for("return !!(window.craneguardViewer && window.craneguardViewer.ready);", "the decimated page")
        v2 = wd.js("const v = window.craneguardViewer; return {frames: v.frames, cycles: v.cycles};")
        check(v2["frames"] == expected_frames(cycles, 50) and v2["frames"] <= 50 and v2["cycles"] == cycles,
              "decimated page: %d frames (at most 50) of the same %d cycles" % (v2["frames"], v2["cycles"]))
        if args.live_scenario:
            check_live_map(args, wd)
        check_no_webgl(args, page)
    finally:
        wd.quit()
        driver_proc.terminate()
        try:
            driver_proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            driver_proc.kill()
        shutil.rmtree(profile, ignore_errors=True)
    print("viewer browser test passed")


if __name__ == "__main__":
    main()
