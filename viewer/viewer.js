// craneguard run viewer: replays a run folder's data (embedded by src/tools/viewer_page.cc) with
// three.js. World frame W is z-up, meters. The page renders only when something changed, so a
// long run or a large cloud costs nothing while it sits still.
(function () {
  'use strict';
  const data = JSON.parse(document.getElementById('cg-data').textContent);

  function bytes(b64) {
    const bin = atob(b64 || '');
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; ++i) out[i] = bin.charCodeAt(i);
    return out.buffer;
  }
  const f32 = (b64) => new Float32Array(bytes(b64));
  const u32 = (b64) => new Uint32Array(bytes(b64));

  const frames = data.frames;
  const time = f32(data.time);
  const tcp = f32(data.tcp);
  const goalIndex = f32(data.goal_index);
  const judgeMin = f32(data.judge_min);
  const backendMin = f32(data.backend_min);
  const poses = f32(data.poses);
  const segOffsets = u32(data.segment_offsets);
  const segments = f32(data.segments);
  const goals = f32(data.goals);
  const pairs = data.pairs;

  // --- no WebGL: say so, instead of a blank page ---------------------------------------------
  function noWebgl(why) {
    document.getElementById('no-webgl').hidden = false;
    ['view', 'info', 'layers', 'bar'].forEach((id) => { document.getElementById(id).style.display = 'none'; });
    document.getElementById('no-webgl-run').textContent =
      'Run: ' + data.scenario + ' · ' + data.backend + ', ' + data.cycles + ' cycles.' + (why ? ' (' + why + ')' : '');
    window.craneguardViewer = { ready: true, webgl: false, message: document.getElementById('no-webgl').innerText };
  }
  let renderer = null;
  try {
    const probe = document.createElement('canvas');
    if (!window.WebGLRenderingContext || !(probe.getContext('webgl') || probe.getContext('experimental-webgl'))) {
      noWebgl('no WebGL context');
      return;
    }
    renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    noWebgl(String(e && e.message ? e.message : e));
    return;
  }

  // --- scene -------------------------------------------------------------------------------
  const view = document.getElementById('view');
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0x1d2127);
  view.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(45, 1, 0.05, 1000);
  camera.up.set(0, 0, 1);
  scene.add(new THREE.HemisphereLight(0xeef2ff, 0x404040, 0.75));
  const sun = new THREE.DirectionalLight(0xffffff, 0.7);
  sun.position.set(5, -8, 12);
  scene.add(sun);

  // The crane's links, meshes in their link frames, posed per frame.
  const palette = [0x7d8590, 0xd0462c, 0xe07a2c, 0xe0a82c, 0xc9c9c9, 0x4c8bd6, 0x6fbf73, 0xb07cd6, 0xd67ca8];
  const linkMeshes = data.links.map((link, i) => {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(f32(link.positions), 3));
    geometry.setIndex(new THREE.BufferAttribute(u32(link.indices), 1));
    geometry.computeVertexNormals();
    const material = new THREE.MeshStandardMaterial({
      color: palette[i % palette.length], roughness: 0.65, metalness: 0.1, side: THREE.DoubleSide,
      flatShading: true,
    });
    const mesh = new THREE.Mesh(geometry, material);
    mesh.name = link.name;
    scene.add(mesh);
    return mesh;
  });

  // Environment: the cloud the backends saw, coloured by height.
  const cloud = f32(data.cloud);
  const bounds = new THREE.Box3();
  function cloudPoints(xyz, size, colorOf) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(xyz, 3));
    const colors = new Float32Array(xyz.length);
    const c = new THREE.Color();
    for (let i = 0; i < xyz.length; i += 3) {
      colorOf(xyz[i + 2], c);
      colors[i] = c.r; colors[i + 1] = c.g; colors[i + 2] = c.b;
    }
    geometry.setAttribute('color', new THREE.BufferAttribute(colors, 3));
    return new THREE.Points(geometry, new THREE.PointsMaterial({ size: size, vertexColors: THREE.VertexColors }));
  }
  let zLo = Infinity, zHi = -Infinity;
  for (let i = 2; i < cloud.length; i += 3) { zLo = Math.min(zLo, cloud[i]); zHi = Math.max(zHi, cloud[i]); }
  const heightHue = (z) => 0.6 - 0.6 * (z - zLo) / Math.max(zHi - zLo, 1e-3);
  const envCloud = cloudPoints(cloud, 0.04, (z, c) => c.setHSL(heightHue(z), 0.7, 0.55));
  scene.add(envCloud);
  if (cloud.length) envCloud.geometry.computeBoundingBox(), bounds.union(envCloud.geometry.boundingBox);

  // OctoMap voxels (hidden until asked for): occupied, and the unknown frontier.
  function voxels(b64, color, opacity) {
    const centres = f32(b64);
    const n = centres.length / 3;
    const s = data.voxel_size || 0.1;
    const material = new THREE.MeshLambertMaterial({ color: color, transparent: opacity < 1, opacity: opacity, depthWrite: opacity >= 1 });
    const mesh = new THREE.InstancedMesh(new THREE.BoxBufferGeometry(s, s, s), material, Math.max(n, 1));
    const m = new THREE.Matrix4();
    for (let i = 0; i < n; ++i) mesh.setMatrixAt(i, m.makeTranslation(centres[3 * i], centres[3 * i + 1], centres[3 * i + 2]));
    mesh.count = n;
    mesh.instanceMatrix.needsUpdate = true;
    mesh.visible = false;
    scene.add(mesh);
    return mesh;
  }
  const occupied = voxels(data.occupied, 0xb5835a, 0.85);
  const unknown = voxels(data.unknown, 0x8a94a6, 0.25);

  // The live map over time (runs with lidars on the crane): each row a cell shown as one kind
  // from map_from until map_to. Per kind one point set, refilled with the rows alive at a frame.
  const mapCells = data.map_cells || 0;
  const mapXyz = f32(data.map_xyz), mapKind = f32(data.map_kind), mapFrom = f32(data.map_from), mapTo = f32(data.map_to);
  const mapKinds = [
    { name: 'observed free', color: 0x5fbf6a, size: 0.035, opacity: 0.35 },
    { name: 'declared free', color: 0x4c8bd6, size: 0.035, opacity: 0.5 },
    { name: 'occupied', color: 0xe05a3c, size: 0.05, opacity: 0.95 },
    { name: 'unobserved frontier', color: 0xd8c25a, size: 0.04, opacity: 0.6 },
  ];
  const mapLayers = mapKinds.map((k, kind) => {
    let n = 0;
    for (let i = 0; i < mapCells; ++i) if (mapKind[i] === kind) ++n;
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(3 * Math.max(n, 1)), 3));
    geometry.setDrawRange(0, 0);
    const points = new THREE.Points(geometry, new THREE.PointsMaterial({
      color: k.color, size: Math.max(k.size, data.map_resolution || 0), transparent: k.opacity < 1, opacity: k.opacity,
      depthWrite: k.opacity >= 1 }));
    points.frustumCulled = false;
    points.visible = false;
    scene.add(points);
    return points;
  });
  const mapShown = [0, 0, 0, 0];
  function showMapAt(t) {
    if (!mapCells) return;
    const arrays = mapLayers.map((p) => p.geometry.attributes.position.array);
    mapShown.fill(0);
    for (let i = 0; i < mapCells; ++i) {
      if (!(mapFrom[i] <= t && t < mapTo[i])) continue;
      const k = mapKind[i];
      arrays[k].set(mapXyz.subarray(3 * i, 3 * i + 3), 3 * mapShown[k]++);
    }
    mapLayers.forEach((p, k) => { p.geometry.setDrawRange(0, mapShown[k]); p.geometry.attributes.position.needsUpdate = true; });
  }

  // The crane's lidars, each on its link: a marker and its field of view (the lowest and highest
  // beam's cones, drawn out to 1.5 m or the lidar's range).
  const fovMaterial = new THREE.LineBasicMaterial({ color: 0x9be7ff, transparent: true, opacity: 0.7 });
  (data.scanners || []).forEach((sc) => {
    const g = new THREE.Group();
    g.name = 'scanner ' + sc.name;
    g.position.set(sc.xyz[0], sc.xyz[1], sc.xyz[2]);
    g.quaternion.set(sc.quat_wxyz[1], sc.quat_wxyz[2], sc.quat_wxyz[3], sc.quat_wxyz[0]);
    g.add(new THREE.Mesh(new THREE.SphereBufferGeometry(0.05, 12, 8), new THREE.MeshBasicMaterial({ color: 0x9be7ff })));
    const r = Math.min(1.5, sc.max_range_m);
    const pts = [];
    const segmentsAround = 48;
    sc.elevation_deg.forEach((deg) => {
      const e = deg * Math.PI / 180, rho = r * Math.cos(e), z = r * Math.sin(e);
      for (let a = 0; a < segmentsAround; ++a) {
        const a0 = 2 * Math.PI * a / segmentsAround, a1 = 2 * Math.PI * (a + 1) / segmentsAround;
        pts.push(rho * Math.cos(a0), rho * Math.sin(a0), z, rho * Math.cos(a1), rho * Math.sin(a1), z);
        if (a % 6 === 0) pts.push(0, 0, 0, rho * Math.cos(a0), rho * Math.sin(a0), z);
      }
    });
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(pts), 3));
    g.add(new THREE.LineSegments(geometry, fovMaterial));
    const carrier = linkMeshes[sc.mesh];
    if (carrier) carrier.add(g);
  });

  // The scene's people, vehicles and stacks: a box each, where its path has it at the frame's
  // time (straight between waypoints, standing at the ends), shown only while present.
  const movingColors = { person: 0xffb347, vehicle: 0xc792ea, stack: 0xa0a0a0 };
  const movingGroup = new THREE.Group();
  scene.add(movingGroup);
  const movers = (data.moving || []).map((b) => {
    const mesh = new THREE.Mesh(new THREE.BoxBufferGeometry(b.size[0], b.size[1], b.size[2]),
                                new THREE.MeshLambertMaterial({ color: movingColors[b.kind] || 0xffb347, transparent: true, opacity: 0.85 }));
    mesh.name = 'moving ' + b.name;
    mesh.rotation.z = b.yaw_rad;
    movingGroup.add(mesh);
    return { body: b, mesh: mesh };
  });
  function placeMovers(t) {
    movers.forEach(({ body, mesh }) => {
      const path = body.path;
      let p = path[0].p;
      if (t >= path[path.length - 1].t) p = path[path.length - 1].p;
      else if (t > path[0].t) {
        let a = 0;
        while (a + 2 < path.length && path[a + 1].t <= t) ++a;
        const s = (t - path[a].t) / (path[a + 1].t - path[a].t);
        p = [0, 1, 2].map((k) => (1 - s) * path[a].p[k] + s * path[a + 1].p[k]);
      }
      mesh.position.set(p[0], p[1], p[2] + body.size[2] / 2);
      mesh.visible = t >= body.appear_s && t < body.disappear_s;
    });
  }

  // Ground grid in the XY plane.
  const grid = new THREE.GridHelper(20, 20, 0x4a5260, 0x343a44);
  grid.rotation.x = Math.PI / 2;
  scene.add(grid);
  scene.add(new THREE.AxesHelper(0.5));

  // Goals, start and the TCP path (the traveled part bright).
  const pathGroup = new THREE.Group();
  scene.add(pathGroup);
  for (let g = 0; g < goals.length / 3; ++g) {
    const marker = new THREE.Mesh(new THREE.SphereBufferGeometry(0.07, 16, 12),
                                  new THREE.MeshBasicMaterial({ color: 0x3fd0e0, wireframe: true }));
    marker.position.set(goals[3 * g], goals[3 * g + 1], goals[3 * g + 2]);
    marker.name = 'goal' + g;
    pathGroup.add(marker);
  }
  const pathGeometry = new THREE.BufferGeometry();
  pathGeometry.setAttribute('position', new THREE.BufferAttribute(tcp, 3));
  pathGroup.add(new THREE.Line(pathGeometry, new THREE.LineBasicMaterial({ color: 0x5c6675 })));
  const traveled = new THREE.Line(pathGeometry.clone(), new THREE.LineBasicMaterial({ color: 0xffffff }));
  pathGroup.add(traveled);
  const tcpMarker = new THREE.Mesh(new THREE.SphereBufferGeometry(0.04, 12, 8), new THREE.MeshBasicMaterial({ color: 0xffffff }));
  pathGroup.add(tcpMarker);
  pathGeometry.computeBoundingBox();
  if (frames) bounds.union(pathGeometry.boundingBox);

  // Closest-point segments of the pairs within their margins, coloured by distance / margin: a
  // tube between the two closest points with a ball at each end (WebGL lines are one pixel wide).
  const maxSegments = Math.max(pairs.length, 1);
  const segGroup = new THREE.Group();
  scene.add(segGroup);
  const tubeGeometry = new THREE.CylinderBufferGeometry(0.012, 0.012, 1, 10, 1);  // along y, unit length
  const ballGeometry = new THREE.SphereBufferGeometry(0.03, 12, 8);
  const segObjects = [];
  for (let i = 0; i < maxSegments; ++i) {
    const material = new THREE.MeshBasicMaterial({ color: 0xffffff });
    const tube = new THREE.Mesh(tubeGeometry, material), a = new THREE.Mesh(ballGeometry, material), b = new THREE.Mesh(ballGeometry, material);
    [tube, a, b].forEach((o) => { o.visible = false; segGroup.add(o); });
    segObjects.push({ tube: tube, a: a, b: b, material: material });
  }
  const distanceColor = (d, margin, c) => c.setHSL(0.33 * Math.min(Math.max(d / margin, 0), 1), 0.9, 0.5);
  const yAxis = new THREE.Vector3(0, 1, 0), pa = new THREE.Vector3(), pb = new THREE.Vector3(), dir = new THREE.Vector3();
  let segmentsDrawn = 0;

  // Speed and separation: around each watched link, its box inflated by S (the distance the
  // crane keeps from where a person may be), drawn on the link; brighter during a protective stop.
  const separation = data.separation || null;
  const envelopeMaterial = new THREE.MeshBasicMaterial({ color: 0xf06292, transparent: true, opacity: 0.05, depthWrite: false, side: THREE.DoubleSide });
  const envelopeEdges = new THREE.LineBasicMaterial({ color: 0xf06292, transparent: true, opacity: 0.4 });
  const envelopes = [];
  if (separation) separation.meshes.forEach((index) => {
    const link = linkMeshes[index];
    if (!link) return;
    link.geometry.computeBoundingBox();
    const box = link.geometry.boundingBox, size = box.getSize(new THREE.Vector3()), centre = box.getCenter(new THREE.Vector3());
    const S = separation.m;
    const geometry = new THREE.BoxBufferGeometry(size.x + 2 * S, size.y + 2 * S, size.z + 2 * S);
    const g = new THREE.Group();
    g.name = 'separation ' + link.name;
    g.position.copy(centre);
    g.add(new THREE.Mesh(geometry, envelopeMaterial));
    g.add(new THREE.LineSegments(new THREE.EdgesGeometry(geometry), envelopeEdges));
    g.userData.size = [size.x + 2 * S, size.y + 2 * S, size.z + 2 * S];
    link.add(g);
    envelopes.push(g);
  });
  const stops = separation ? separation.stops : [];
  const stopAt = (t) => stops.findIndex((st) => st.t <= t && t < st.t + Math.max(st.duration, 1e-9));

  const controls = new THREE.OrbitControls(camera, renderer.domElement);
  // Camera: everything the run touches (cloud, TCP path, the links over the run) in view, seen
  // from the front left and a little above.
  function frameCamera() {
    scene.updateMatrixWorld();
    linkMeshes.forEach((mesh) => bounds.expandByObject(mesh));
    const p = new THREE.Vector3();
    for (let i = 0; i < frames; i += Math.max(1, Math.floor(frames / 100)))
      for (let l = 0; l < linkMeshes.length; ++l) {
        const o = (i * linkMeshes.length + l) * 7;
        bounds.expandByPoint(p.set(poses[o], poses[o + 1], poses[o + 2]));
      }
    if (bounds.isEmpty()) bounds.set(new THREE.Vector3(-2, -2, 0), new THREE.Vector3(2, 2, 2));
    const centre = bounds.getCenter(new THREE.Vector3());
    const radius = Math.max(bounds.getSize(new THREE.Vector3()).length() / 2, 1);
    camera.position.copy(centre).add(new THREE.Vector3(-0.35, -1.0, 0.55).normalize().multiplyScalar(radius * 1.8));
    controls.target.copy(centre);
    controls.update();
  }

  // --- state -------------------------------------------------------------------------------
  let current = 0;
  let playing = false;
  let playTime = 0;
  let speed = 1;
  let dirty = true;
  let renders = 0;
  const slider = document.getElementById('slider');
  const playButton = document.getElementById('play');
  const info = document.getElementById('info');
  slider.max = String(Math.max(frames - 1, 0));

  // The judge measures exactly up to judge_exact_m (the margin); beyond, its value is only a lower
  // bound, so the page says so instead of printing a number that looks measured.
  const judgeExact = data.judge_exact_m || 0;
  const meters = (v) => String(+v.toFixed(3));
  function judgeText(v) {
    if (isNaN(v)) return '  –  ';
    if (judgeExact > 0 && v >= judgeExact - 1e-6) return 'beyond the margin (> ' + meters(judgeExact) + ' m)';
    return v.toFixed(3) + ' m';
  }

  function setFrame(i) {
    current = Math.min(Math.max(Math.round(i), 0), Math.max(frames - 1, 0));
    if (!frames) return;
    const stride = 7 * linkMeshes.length;
    linkMeshes.forEach((mesh, l) => {
      const o = current * stride + 7 * l;
      mesh.position.set(poses[o], poses[o + 1], poses[o + 2]);
      mesh.quaternion.set(poses[o + 4], poses[o + 5], poses[o + 6], poses[o + 3]);
    });
    tcpMarker.position.set(tcp[3 * current], tcp[3 * current + 1], tcp[3 * current + 2]);
    showMapAt(time[current]);
    placeMovers(time[current]);
    traveled.geometry.setDrawRange(0, current + 1);
    let n = 0, nearest = -1;
    for (let r = segOffsets[current]; r < segOffsets[current + 1] && n < maxSegments; ++r, ++n) {
      const s = segments.subarray(8 * r, 8 * r + 8);
      const pair = pairs[s[0]];
      const o = segObjects[n];
      distanceColor(s[1], pair ? pair.margin : 1, o.material.color);
      pa.set(s[2], s[3], s[4]);
      pb.set(s[5], s[6], s[7]);
      o.a.position.copy(pa);
      o.b.position.copy(pb);
      const length = dir.subVectors(pb, pa).length();
      o.tube.visible = length > 1e-4;
      if (o.tube.visible) {
        o.tube.position.addVectors(pa, pb).multiplyScalar(0.5);
        o.tube.quaternion.setFromUnitVectors(yAxis, dir.divideScalar(length));
        o.tube.scale.set(1, length, 1);
      }
      o.a.visible = o.b.visible = true;
      if (nearest < 0 || s[1] < segments[8 * nearest + 1]) nearest = r;
    }
    for (let k = n; k < segObjects.length; ++k) segObjects[k].tube.visible = segObjects[k].a.visible = segObjects[k].b.visible = false;
    segmentsDrawn = n;
    const stop = stopAt(time[current]);
    envelopeMaterial.opacity = stop >= 0 ? 0.09 : 0.04;
    envelopeEdges.opacity = stop >= 0 ? 0.95 : 0.4;
    slider.value = String(current);
    document.getElementById('time').textContent = 't = ' + time[current].toFixed(2) + ' s';
    const fmt = (v) => (isNaN(v) ? '  –  ' : v.toFixed(3) + ' m');
    info.textContent =
      data.scenario + ' · ' + data.backend + '\n' +
      'frame ' + (current + 1) + '/' + frames + ' (of ' + data.cycles + ' cycles)   goal ' + goalIndex[current] + '\n' +
      'judge clearance ' + judgeText(judgeMin[current]) + '\n' +
      (separation ? 'separation S    ' + separation.m.toFixed(2) + ' m' +
                    (stop >= 0 ? ': PROTECTIVE STOP (' + (stops[stop].link || 'a link') + ' ' + stops[stop].distance.toFixed(2) + ' m from where a person may be)' : '') + '\n' : '') +
      'nearest pair    ' + (nearest >= 0 ? pairs[segments[8 * nearest]].name + ' ' + fmt(segments[8 * nearest + 1]) : 'none within margin') + '\n' +
      'pairs in margin ' + n + '/' + pairs.length +
      (mapCells ? '\nlive map        ' + mapShown[2] + ' occupied, ' + mapShown[3] + ' unobserved frontier, ' +
                  mapShown[0] + ' free, ' + mapShown[1] + ' declared (free: 1 in 27 shown)' : '');
    drawChart();
    dirty = true;
  }

  // --- clearance chart, synchronised with the slider -----------------------------------------
  const chart = document.getElementById('chart');
  const chartCtx = chart.getContext('2d');
  let chartBackground = null;
  const chartPad = { l: 48, r: 12, t: 8, b: 18 };
  const tEnd = frames ? time[frames - 1] : 1;
  const dSafe = data.d_safe || 0;
  let yMax = Math.max(0.05, 1.5 * dSafe);
  for (let i = 0; i < frames; ++i) {
    if (isFinite(judgeMin[i])) yMax = Math.max(yMax, Math.min(judgeMin[i], 2));
    if (!isNaN(backendMin[i])) yMax = Math.max(yMax, backendMin[i]);
  }
  const xOf = (t) => chartPad.l + (chart.width - chartPad.l - chartPad.r) * (tEnd > 0 ? t / tEnd : 0);
  const yOf = (d) => chart.height - chartPad.b - (chart.height - chartPad.t - chartPad.b) * Math.min(d / yMax, 1.05);
  function paintChartBackground() {
    chart.width = chart.clientWidth;
    chart.height = chart.clientHeight;
    const g = chartCtx;
    g.fillStyle = '#20252c';
    g.fillRect(0, 0, chart.width, chart.height);
    g.strokeStyle = '#3a414c';
    g.fillStyle = '#9aa4b2';
    g.font = '11px system-ui, sans-serif';
    for (let k = 0; k <= 4; ++k) {
      const d = (yMax * k) / 4;
      g.beginPath(); g.moveTo(chartPad.l, yOf(d)); g.lineTo(chart.width - chartPad.r, yOf(d)); g.stroke();
      g.fillText(d.toFixed(2) + ' m', 4, yOf(d) + 4);
    }
    const series = (values, color, dash) => {
      g.strokeStyle = color; g.setLineDash(dash); g.lineWidth = 1.5; g.beginPath();
      let pen = false;
      for (let i = 0; i < frames; ++i) {
        if (isNaN(values[i])) { pen = false; continue; }
        pen ? g.lineTo(xOf(time[i]), yOf(values[i])) : g.moveTo(xOf(time[i]), yOf(values[i]));
        pen = true;
      }
      g.stroke(); g.setLineDash([]); g.lineWidth = 1;
    };
    // Protective stops: a band over the time the crane stood for a person, a mark where each began.
    stops.forEach((st) => {
      const x0 = xOf(st.t), x1 = Math.max(xOf(Math.min(st.t + st.duration, tEnd)), x0 + 2);
      g.fillStyle = 'rgba(240, 98, 146, 0.28)';
      g.fillRect(x0, chartPad.t, x1 - x0, chart.height - chartPad.t - chartPad.b);
      g.fillStyle = '#f06292';
      g.fillRect(x0, chartPad.t, 2, chart.height - chartPad.t - chartPad.b);
    });
    series(backendMin, '#e0a82c', [4, 3]);
    series(judgeMin, '#6fd6ff', []);
    if (dSafe > 0) {
      // The filter's promise: the judge's clearance must stay above this line.
      g.strokeStyle = '#ff5d5d'; g.setLineDash([2, 3]); g.beginPath();
      g.moveTo(chartPad.l, yOf(dSafe)); g.lineTo(chart.width - chartPad.r, yOf(dSafe)); g.stroke(); g.setLineDash([]);
      g.fillStyle = '#ff5d5d';
      g.fillText('d_safe ' + dSafe.toFixed(3) + ' m' + (data.below_d_safe_s > 0 ? ': below for ' + data.below_d_safe_s.toFixed(2) + ' s' : ''),
                 chart.width - chartPad.r - 190, yOf(dSafe) - 3);
    }
    g.fillStyle = '#6fd6ff'; g.fillText('judge clearance (true meshes)', chartPad.l + 6, chartPad.t + 10);
    g.fillStyle = '#e0a82c'; g.fillText('backend minimum (pairs within margin)', chartPad.l + 200, chartPad.t + 10);
    if (stops.length) { g.fillStyle = '#f06292'; g.fillText('protective stops (' + stops.length + ')', chartPad.l + 430, chartPad.t + 10); }
    g.fillStyle = '#9aa4b2';
    for (let k = 0; k <= 5; ++k) g.fillText((tEnd * k / 5).toFixed(1) + ' s', xOf(tEnd * k / 5) - (k ? 30 : 0), chart.height - 4);
    chartBackground = g.getImageData(0, 0, chart.width, chart.height);
  }
  function drawChart() {
    if (!chartBackground) return;
    chartCtx.putImageData(chartBackground, 0, 0);
    if (!frames) return;
    const x = xOf(time[current]);
    chartCtx.strokeStyle = '#ffffff';
    chartCtx.beginPath(); chartCtx.moveTo(x, chartPad.t); chartCtx.lineTo(x, chart.height - chartPad.b); chartCtx.stroke();
  }
  function frameAtTime(t) {
    let lo = 0, hi = frames - 1;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (time[mid] <= t) lo = mid; else hi = mid - 1;
    }
    return lo;
  }
  function seekChart(event) {
    const r = chart.getBoundingClientRect();
    const t = ((event.clientX - r.left - chartPad.l) / (chart.width - chartPad.l - chartPad.r)) * tEnd;
    pause();
    setFrame(frameAtTime(t));
  }
  let chartDrag = false;
  chart.addEventListener('mousedown', (e) => { chartDrag = true; seekChart(e); });
  window.addEventListener('mousemove', (e) => { if (chartDrag) seekChart(e); });
  window.addEventListener('mouseup', () => { chartDrag = false; });

  // --- controls ------------------------------------------------------------------------------
  function play() {
    if (!frames) return;
    if (current >= frames - 1) setFrame(0);
    playing = true;
    playTime = time[current];
    playButton.textContent = 'Pause';
  }
  function pause() { playing = false; playButton.textContent = 'Play'; }
  playButton.addEventListener('click', () => (playing ? pause() : play()));
  document.getElementById('speed').addEventListener('change', (e) => { speed = parseFloat(e.target.value); });
  slider.addEventListener('input', () => { pause(); setFrame(parseInt(slider.value, 10)); });
  window.addEventListener('keydown', (e) => {
    if (e.key === ' ') { e.preventDefault(); playing ? pause() : play(); }
  });
  // A run with a live map shows the map; its final environment cloud is the same cells at the end.
  if (mapCells) document.getElementById('show-cloud').checked = false;
  const scannerObjects = [];
  linkMeshes.forEach((m) => m.children.forEach((c) => { if (c.name.startsWith('scanner ')) scannerObjects.push(c); }));
  const scannersLayer = { set visible(v) { scannerObjects.forEach((o) => { o.visible = v; }); } };
  const toggles = { 'show-cloud': envCloud, 'show-occupied': occupied, 'show-unknown': unknown, 'show-segments': segGroup, 'show-path': pathGroup,
                    'show-map-occupied': mapLayers[2], 'show-map-frontier': mapLayers[3], 'show-map-free': mapLayers[0],
                    'show-map-declared': mapLayers[1], 'show-scanners': scannersLayer, 'show-moving': movingGroup,
                    'show-separation': { set visible(v) { envelopes.forEach((e) => { e.visible = v; }); } } };
  for (const id in toggles) {
    const box = document.getElementById(id);
    toggles[id].visible = box.checked;
    box.addEventListener('change', () => { toggles[id].visible = box.checked; dirty = true; });
  }
  if (!data.voxel_size) ['show-occupied', 'show-unknown'].forEach((id) => { document.getElementById(id).disabled = true; });
  if (!mapCells) ['show-map-occupied', 'show-map-frontier', 'show-map-free', 'show-map-declared'].forEach((id) => { document.getElementById(id).disabled = true; });
  if (!scannerObjects.length) document.getElementById('show-scanners').disabled = true;
  if (!movers.length) document.getElementById('show-moving').disabled = true;
  if (!envelopes.length) document.getElementById('show-separation').disabled = true;
  controls.addEventListener('change', () => { dirty = true; });

  // --- legend: each layer's colours beside its switch ---------------------------------------
  const css = (hex) => '#' + new THREE.Color(hex).getHexString();
  const hueCss = (h) => 'hsl(' + Math.round(360 * h) + ', 70%, 55%)';
  const cloudStops = [0, 0.25, 0.5, 0.75, 1].map((f) => hueCss(0.6 - 0.6 * f)).join(', ');
  const marginStops = [0, 0.25, 0.5, 0.75, 1].map((f) => 'hsl(' + Math.round(360 * 0.33 * f) + ', 90%, 50%)').join(', ');
  const legend = {
    'show-cloud': { colour: 'linear-gradient(to right, ' + cloudStops + ')',
                    note: cloud.length ? 'coloured by height: ' + zLo.toFixed(2) + ' m (blue) to ' + zHi.toFixed(2) + ' m (red)' : 'no cloud' },
    'show-occupied': { colour: css(occupied.material.color) },
    'show-unknown': { colour: css(unknown.material.color) },
    'show-map-occupied': { colour: css(mapLayers[2].material.color) },
    'show-map-frontier': { colour: css(mapLayers[3].material.color) },
    'show-map-free': { colour: css(mapLayers[0].material.color) },
    'show-map-declared': { colour: css(mapLayers[1].material.color) },
    'show-scanners': { colour: css(fovMaterial.color) },
    'show-moving': { colour: 'linear-gradient(to right, ' + css(movingColors.person) + ' 33%, ' + css(movingColors.vehicle) + ' 33% 66%, ' + css(movingColors.stack) + ' 66%)',
                     note: 'person, vehicle, stack' },
    'show-separation': { colour: css(envelopeMaterial.color),
                         note: separation ? 'S = ' + separation.m.toFixed(2) + ' m around ' + envelopes.length + ' links; stops on the chart' : '' },
    'show-segments': { colour: 'linear-gradient(to right, ' + marginStops + ')', note: 'red at contact, green at the margin' },
    'show-path': { colour: 'linear-gradient(to right, #5c6675 50%, #3fd0e0 50%)', note: 'path (white: travelled), goals (cyan)' },
  };
  for (const id in legend) {
    const box = document.getElementById(id), label = box.parentNode;
    const sw = document.createElement('span');
    sw.className = 'swatch';
    sw.id = 'swatch-' + id;
    sw.style.background = legend[id].colour;
    label.insertBefore(sw, box.nextSibling);
    if (box.disabled) label.style.display = 'none';  // a layer this run does not have: neither switch nor legend
    if (legend[id].note && !box.disabled) {
      const note = document.createElement('span');
      note.className = 'legend-note';
      note.textContent = legend[id].note;
      label.appendChild(note);
    }
  }

  function resize() {
    const w = view.clientWidth, h = view.clientHeight;
    renderer.setSize(w, h);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    paintChartBackground();
    drawChart();
    dirty = true;
  }
  window.addEventListener('resize', resize);

  // What the browser test reads (tests/viewer/viewer_test.py): counts, and the poses the meshes
  // actually have, not the data they came from.
  const api = {
    ready: false,
    frames: frames,
    cycles: data.cycles,
    linkMeshCount: linkMeshes.length,
    pairs: pairs.length,
    renders: () => renders,
    frame: () => current,
    setFrame: setFrame,
    linkPoses: () => linkMeshes.map((m) => m.position.toArray().concat(m.quaternion.toArray())),
    webgl: true,
    segmentsShown: () => segmentsDrawn,
    // Each drawn closest-point segment: its two ends and the tube's radius (m), as the meshes have them.
    segments: () => segObjects.slice(0, segmentsDrawn).map((o) => ({ a: o.a.position.toArray(), b: o.b.position.toArray(),
                                                                     tube: o.tube.visible, radius: 0.012 })),
    judgeText: (i) => judgeText(judgeMin[i]),
    judgeExact: judgeExact,
    separation: separation ? separation.m : 0,
    // Each envelope drawn: its link, its box size (m), whether it is shown, and its centre in W now.
    // The scene's world matrices first: setFrame moves the links, and the envelopes' world
    // positions follow only when the matrices are updated (otherwise at the next render).
    envelopes: () => { scene.updateMatrixWorld(true);
                       return envelopes.map((e) => ({ link: e.parent.name, size: e.userData.size, visible: e.visible,
                                                      centre: e.getWorldPosition(new THREE.Vector3()).toArray() })); },
    envelopeOpacity: () => envelopeMaterial.opacity,
    // Each protective stop: its time span and the chart's pixel columns for it.
    stops: () => stops.map((st) => ({ t: st.t, duration: st.duration, x0: xOf(st.t), x1: xOf(Math.min(st.t + st.duration, tEnd)) })),
    judge: (i) => judgeMin[i],
    // Where a point of W appears on the canvas (CSS pixels from its top left corner).
    project: (p) => {
      const v = new THREE.Vector3(p[0], p[1], p[2]).project(camera);
      return [(v.x + 1) / 2 * view.clientWidth, (1 - v.y) / 2 * view.clientHeight, v.z];
    },
    // Moves the camera to look at p from `distance` m (front left, a little above), as a user would zoom in.
    focus: (p, distance) => {
      controls.target.set(p[0], p[1], p[2]);
      camera.position.copy(controls.target).add(new THREE.Vector3(-0.35, -1.0, 0.55).normalize().multiplyScalar(distance));
      controls.update();
      dirty = true;
    },
    segmentColours: () => segObjects.slice(0, segmentsDrawn).map((o) => '#' + o.material.color.getHexString()),
    legend: () => Object.keys(legend).map((id) => ({ id: id, colour: legend[id].colour, enabled: !document.getElementById(id).disabled })),
    mapCells: mapCells,
    time: (i) => time[i],
    mapShown: () => ({ free: mapShown[0], declared: mapShown[1], occupied: mapShown[2], frontier: mapShown[3] }),
    scanners: () => scannerObjects.length,
    // Each moving body as drawn now: its name, whether it is shown, and its box centre.
    moving: () => movers.map(({ body, mesh }) => ({ name: body.name, visible: mesh.visible, centre: mesh.position.toArray() })),
    dSafe: dSafe,
    closestFrame: () => {
      let best = 0;
      for (let i = 1; i < frames; ++i) if (judgeMin[i] < judgeMin[best] || isNaN(judgeMin[best])) best = i;
      return best;
    },
  };
  window.craneguardViewer = api;

  let last = performance.now();
  function loop(now) {
    const dt = Math.min((now - last) / 1000, 0.1);
    last = now;
    if (playing) {
      playTime += dt * speed;
      const i = frameAtTime(playTime);
      if (i !== current) setFrame(i);
      if (playTime >= tEnd) pause();
    }
    if (dirty) {
      renderer.render(scene, camera);
      dirty = false;
      ++renders;
      api.ready = true;
    }
    requestAnimationFrame(loop);
  }
  resize();
  setFrame(0);
  frameCamera();
  requestAnimationFrame(loop);
})();
