/* knitcad fabric viewer: draws the yarn tubes of a knitcad page from its data block.
 *
 * Classic script (no modules: the page runs from file://). Needs the three.js
 * bundle (window.KNITCAD_THREE) loaded before it and the JSON data block
 * (the script element of type application/json, id "knitcad-data"), whose layout is
 * documented in knitcad/io/viewer.py (page_data).
 *
 * Geometry: every tube is swept along the cubic Bezier segments of the data
 * (yarns.json's bezier_segments, shared end points stored once), sampled at
 * `rings` equal parameter steps per segment (the segment ends exactly), with
 * rotation-minimizing frames (double reflection) and a ring of `sides`
 * vertices. The ring's vertices sit at R * 2 / (1 + cos(pi / sides)): the
 * polygon closest to the circle of radius R in the largest radial error
 * (+-(1 - cos) / (1 + cos) R: 3.9 % at 8 sides, 7.2 % at 6).
 *
 * window.knitcad is the hook tests and scripts read: `ready`, `tubes`,
 * `bbox`, `triangles`, `view`, `state`, and functions to sample the drawn
 * centrelines, project points, drive the views and measure frame rates.
 */
(function () {
  "use strict";
  const T = window.KNITCAD_THREE;
  const hook = (window.knitcad = { ready: false, errors: [] });

  function fail(message) {
    hook.errors.push(String(message));
    const box = document.getElementById("status");
    if (box) box.textContent = "error: " + message;
    console.error("knitcad viewer: " + message);
  }

  // ------------------------------------------------------------ data

  function decodeFloats(text) {
    const bin = atob(text);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Float32Array(bytes.buffer);
  }

  /* One view of one state: its tubes with their control points in float64
   * (float32 offsets from the view's origin, plus the origin). */
  function loadView(view) {
    const flat = decodeFloats(view.points);
    const o = view.origin;
    let at = 0;
    const tubes = view.tubes.map(function (t, index) {
      const n = 3 * t.segments + 1;
      const p = new Float64Array(3 * n);
      for (let i = 0; i < n; i++) {
        p[3 * i] = flat[at + 3 * i] + o[0];
        p[3 * i + 1] = flat[at + 3 * i + 1] + o[1];
        p[3 * i + 2] = flat[at + 3 * i + 2] + o[2];
      }
      at += 3 * n;
      return Object.assign({ index: index, control: p }, t);
    });
    if (at !== flat.length) throw new Error("data block: " + flat.length / 3 + " points for " + at / 3 + " expected");
    return { tubes: tubes, clip: view.clip || null, key: view.key };
  }

  // ------------------------------------------------------------ Bezier

  /* Point and first derivative of segment k of a tube at local t. */
  function bezier(p, k, t, out, d) {
    const s = 1 - t;
    const b0 = s * s * s, b1 = 3 * t * s * s, b2 = 3 * t * t * s, b3 = t * t * t;
    const d0 = -3 * s * s, d1 = 3 * s * s - 6 * t * s, d2 = 6 * t * s - 3 * t * t, d3 = 3 * t * t;
    const i = 9 * k;
    for (let c = 0; c < 3; c++) {
      const q0 = p[i + c], q1 = p[i + 3 + c], q2 = p[i + 6 + c], q3 = p[i + 9 + c];
      out[c] = b0 * q0 + b1 * q1 + b2 * q2 + b3 * q3;
      d[c] = d0 * q0 + d1 * q1 + d2 * q2 + d3 * q3;
    }
  }

  /* Centreline of a tube at global parameters u (segment + local t): [x, y, z] each. */
  function samplePoints(tube, us) {
    const out = [], pt = [0, 0, 0], d = [0, 0, 0];
    for (const u of us) {
      const k = Math.min(Math.max(Math.floor(u), 0), tube.segments - 1);
      bezier(tube.control, k, u - k, pt, d);
      out.push([pt[0], pt[1], pt[2]]);
    }
    return out;
  }

  // ------------------------------------------------------------ tubes

  function normalize(v) {
    const n = Math.hypot(v[0], v[1], v[2]);
    return n > 0 ? [v[0] / n, v[1] / n, v[2] / n] : [1, 0, 0];
  }
  function dot(a, b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  }
  function cross(a, b) {
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  }

  /* Levels of detail, coarse to fine: rings per Bezier segment (a ring every
   * 1 / rings segments below 1) and, for a tube, vertices per ring. Every
   * level's ring parameters are a subset of the reference rings (REFERENCE
   * per segment). A ribbon is a tube drawn as a strip of two triangles a ring
   * interval, turned to face the camera and shaded as a cylinder (for thin
   * tubes, a third of the triangles of the thinnest prism, and round). */
  const LEVELS = [
    { ribbon: true, rings: 0.125 },
    { ribbon: true, rings: 0.25 },
    { ribbon: true, rings: 0.5 },
    { ribbon: true, rings: 1 },
    { rings: 1, sides: 6 },
    { rings: 2, sides: 8 },
    { rings: 4, sides: 12 },
    { rings: 8, sides: 16 },
  ];
  /* A level is fine enough while the tube's radius on screen is below this (device pixels). */
  const LEVEL_RADIUS_PX = [0.3, 0.6, 1.5, 3.0, 5.0, 10, 24, Infinity];
  /* Cut views show the tubes' sections: tubes only, no ribbons. */
  const FIRST_TUBE = LEVELS.findIndex((l) => !l.ribbon);
  /* Triangles drawn at most while the view moves. */
  const MOTION_BUDGET = 20000;
  const REFERENCE = 8;

  /* Rotation-minimizing frame carried from (c0, t0, r) to (c1, t1): double reflection
   * (Wang, Juttler, Zheng and Liu 2008), kept exactly normal to t1. */
  function carry(c0, t0, r, c1, t1) {
    const v1 = [c1[0] - c0[0], c1[1] - c0[1], c1[2] - c0[2]];
    const q1 = dot(v1, v1);
    let rl = r, tl = t0;
    if (q1 > 0) {
      const k1 = (2 / q1) * dot(v1, r), k2 = (2 / q1) * dot(v1, t0);
      rl = [r[0] - k1 * v1[0], r[1] - k1 * v1[1], r[2] - k1 * v1[2]];
      tl = [t0[0] - k2 * v1[0], t0[1] - k2 * v1[1], t0[2] - k2 * v1[2]];
    }
    const v2 = [t1[0] - tl[0], t1[1] - tl[1], t1[2] - tl[2]];
    const q2 = dot(v2, v2);
    let out = rl;
    if (q2 > 0) {
      const k3 = (2 / q2) * dot(v2, rl);
      out = [rl[0] - k3 * v2[0], rl[1] - k3 * v2[1], rl[2] - k3 * v2[2]];
    }
    const rt = dot(out, t1);
    return normalize([out[0] - rt * t1[0], out[1] - rt * t1[1], out[2] - rt * t1[2]]);
  }

  function pointAt(tube, u) {
    const pt = [0, 0, 0], d = [0, 0, 0];
    const k = Math.min(Math.max(Math.floor(u), 0), tube.segments - 1);
    bezier(tube.control, k, u - k, pt, d);
    return [pt, normalize(d)];
  }

  /* One pass over a tube at the reference rings: the frame at every segment
   * end (so chunks of any level join without a crack) and the tube's extent
   * (each ring a circle of radius R normal to the tangent, clipped to `clip`). */
  function reference(tube, clip, lo, hi, beyond) {
    const S = tube.segments;
    const frames = new Float64Array(3 * (S + 1));
    let [c, t] = pointAt(tube, 0);
    let r = normalize(Math.abs(t[2]) < 0.9 ? cross(t, [0, 0, 1]) : cross(t, [1, 0, 0]));
    frames.set(r, 0);
    const m = S * REFERENCE;
    for (let i = 0; i <= m; i++) {
      const u = i / REFERENCE;
      const [c1, t1] = i ? pointAt(tube, u) : [c, t];
      if (i) r = carry(c, t, r, c1, t1);
      c = c1;
      t = t1;
      if (i % REFERENCE === 0) frames.set(r, 3 * (i / REFERENCE));
      if (clip) {
        beyond[0] = beyond[0] || c[0] < clip.x[0];
        beyond[1] = beyond[1] || c[0] > clip.x[1];
        beyond[2] = beyond[2] || c[1] < clip.y[0];
        beyond[3] = beyond[3] || c[1] > clip.y[1];
        if (c[0] < clip.x[0] || c[0] > clip.x[1] || c[1] < clip.y[0] || c[1] > clip.y[1]) continue;
      }
      for (let a = 0; a < 3; a++) {
        const e = R * Math.sqrt(Math.max(0, 1 - t[a] * t[a]));
        lo[a] = Math.min(lo[a], c[a] - e);
        hi[a] = Math.max(hi[a], c[a] + e);
      }
    }
    tube.frames = frames;
  }

  /* Ring parameters of segments k0..k1 at `rings` per segment (both ends included). */
  function ringParams(k0, k1, rings) {
    const us = [];
    if (rings >= 1) {
      for (let i = 0; i <= (k1 - k0) * rings; i++) us.push(k0 + i / rings);
    } else {
      const step = Math.round(1 / rings);
      for (let k = k0; k < k1; k += step) us.push(k);
      us.push(k1);
    }
    return us;
  }

  /* Indexed mesh of segments k0..k1 of a tube: rings at the level's rate, frames
   * from the segment-end frames with the twist left at the end spread along
   * the chunk (so both ends match their neighbours exactly); caps at tube ends. */
  function chunkMesh(tube, k0, k1, level, radius) {
    const us = ringParams(k0, k1, level.rings);
    const m = us.length, n = level.sides;
    const reff = (2 * radius) / (1 + Math.cos(Math.PI / n));
    const capStart = k0 === 0, capEnd = k1 === tube.segments;
    const caps = (capStart ? 1 : 0) + (capEnd ? 1 : 0);
    const nv = m * n + caps * (n + 1);
    const pos = new Float32Array(3 * nv), nor = new Float32Array(3 * nv);
    const tris = 2 * n * (m - 1) + caps * n;
    const index = new Uint32Array(3 * tris);
    const cs = [], ts = [], rs = [];
    let r = Array.from(tube.frames.subarray(3 * k0, 3 * k0 + 3));
    for (let i = 0; i < m; i++) {
      const [c, t] = pointAt(tube, us[i]);
      if (i) r = carry(cs[i - 1], ts[i - 1], r, c, t);
      cs.push(c);
      ts.push(t);
      rs.push(r);
    }
    const target = Array.from(tube.frames.subarray(3 * k1, 3 * k1 + 3));
    const tEnd = ts[m - 1], rEnd = rs[m - 1];
    const twist = Math.atan2(dot(cross(rEnd, target), tEnd), dot(rEnd, target));
    for (let i = 0; i < m; i++) {
      const c = cs[i], t = ts[i];
      const th = (twist * (us[i] - k0)) / (k1 - k0);
      const r0 = rs[i], b0 = cross(t, r0);
      const r1 = [Math.cos(th) * r0[0] + Math.sin(th) * b0[0], Math.cos(th) * r0[1] + Math.sin(th) * b0[1], Math.cos(th) * r0[2] + Math.sin(th) * b0[2]];
      const b1 = cross(t, r1);
      for (let j = 0; j < n; j++) {
        const ph = (2 * Math.PI * j) / n, cp = Math.cos(ph), sp = Math.sin(ph);
        const nx = cp * r1[0] + sp * b1[0], ny = cp * r1[1] + sp * b1[1], nz = cp * r1[2] + sp * b1[2];
        const v = 3 * (i * n + j);
        pos[v] = c[0] + reff * nx;
        pos[v + 1] = c[1] + reff * ny;
        pos[v + 2] = c[2] + reff * nz;
        nor[v] = nx;
        nor[v + 1] = ny;
        nor[v + 2] = nz;
      }
    }
    let f = 0;
    for (let i = 0; i + 1 < m; i++) {
      for (let j = 0; j < n; j++) {
        const a = i * n + j, b = i * n + ((j + 1) % n), c = a + n, d = b + n;
        // Counter-clockwise seen from outside (the ring turns from r to t x r).
        index[f++] = a;
        index[f++] = b;
        index[f++] = c;
        index[f++] = b;
        index[f++] = d;
        index[f++] = c;
      }
    }
    // Caps: a fan of the end ring's vertices (own copies, flat normals).
    let base = m * n;
    for (const end of [capStart ? 0 : -1, capEnd ? m - 1 : -1]) {
      if (end < 0) continue;
      const sign = end === 0 ? -1 : 1;
      const tn = [sign * ts[end][0], sign * ts[end][1], sign * ts[end][2]];
      pos.set(cs[end], 3 * base);
      nor.set(tn, 3 * base);
      for (let j = 0; j < n; j++) {
        pos.set(pos.subarray(3 * (end * n + j), 3 * (end * n + j) + 3), 3 * (base + 1 + j));
        nor.set(tn, 3 * (base + 1 + j));
      }
      for (let j = 0; j < n; j++) {
        const a = base + 1 + j, b = base + 1 + ((j + 1) % n);
        index[f++] = base;
        index[f++] = sign > 0 ? a : b;
        index[f++] = sign > 0 ? b : a;
      }
      base += n + 1;
    }
    const g = new T.BufferGeometry();
    g.setAttribute("position", new T.BufferAttribute(pos, 3));
    g.setAttribute("normal", new T.BufferAttribute(nor, 3));
    g.setIndex(new T.BufferAttribute(index, 1));
    g.computeBoundingSphere();
    return { geometry: g, triangles: tris };
  }

  /* A chunk as a ribbon: two vertices a ring (centre, tangent, side -1 / +1),
   * spread to +-R across the view by the ribbon shader. */
  function ribbonMesh(tube, k0, k1, level) {
    const us = ringParams(k0, k1, level.rings);
    const m = us.length;
    const pos = new Float32Array(6 * m), tan = new Float32Array(6 * m), side = new Float32Array(2 * m);
    for (let i = 0; i < m; i++) {
      const [c, t] = pointAt(tube, us[i]);
      for (let e = 0; e < 2; e++) {
        pos.set(c, 6 * i + 3 * e);
        tan.set(t, 6 * i + 3 * e);
        side[2 * i + e] = e ? 1 : -1;
      }
    }
    const index = new Uint32Array(6 * (m - 1));
    for (let i = 0, f = 0; i + 1 < m; i++) {
      const a = 2 * i;
      index.set([a, a + 2, a + 1, a + 1, a + 2, a + 3], f);
      f += 6;
    }
    const g = new T.BufferGeometry();
    g.setAttribute("position", new T.BufferAttribute(pos, 3));
    g.setAttribute("axis", new T.BufferAttribute(tan, 3));
    g.setAttribute("side", new T.BufferAttribute(side, 1));
    g.setIndex(new T.BufferAttribute(index, 1));
    g.computeBoundingSphere();
    return { geometry: g, triangles: 2 * (m - 1) };
  }

  function chunkTriangles(tube, k0, k1, level) {
    const m = ringParams(k0, k1, level.rings).length;
    if (level.ribbon) return 2 * (m - 1);
    const caps = (k0 === 0 ? 1 : 0) + (k1 === tube.segments ? 1 : 0);
    return 2 * level.sides * (m - 1) + caps * level.sides;
  }

  // ------------------------------------------------------------ page

  /* Change a text only when it changes (no relayout of the page in a frame that needs none). */
  function setText(id, text) {
    const el = document.getElementById(id);
    if (el.textContent !== text) el.textContent = text;
  }

  const data = JSON.parse(document.getElementById("knitcad-data").textContent);
  const R = data.radius;
  const palette = data.palette;
  const rows = data.pattern;
  const viewKeys = data.views.map((v) => v.key);

  const canvasBox = document.getElementById("model");
  // No multisampling: at rest the page draws at twice the screen's resolution
  // (the browser filters it down), and while the view moves at the fraction
  // of it that keeps the frame rate up (see frame()).
  const renderer = new T.WebGLRenderer({ antialias: false });
  const DPR = window.devicePixelRatio || 1;
  const REST_RATIO = Math.min(2 * DPR, 3);
  renderer.setPixelRatio(REST_RATIO);
  renderer.localClippingEnabled = true;
  renderer.setClearColor(0xffffff, 1);
  canvasBox.appendChild(renderer.domElement);

  const scene = new T.Scene();
  const camera = new T.OrthographicCamera(-1, 1, 1, -1, -1e5, 1e5);
  scene.add(camera);
  const controls = new T.OrbitControls(camera, renderer.domElement);
  controls.enableDamping = false;
  controls.zoomToCursor = true;
  controls.screenSpacePanning = true;

  /* The tubes' shading: Lambert per vertex (Gouraud) from two lights that
   * ride with the camera, on the palette's sRGB colour as the preview shades
   * it (colour x (ambient + diffuse)). Per vertex, so the fragment shader
   * only writes a colour: software WebGL is bound by its fragments. */
  const SHADE_VERTEX = `
    uniform vec3 colour;
    varying vec3 vColour;
    #include <clipping_planes_pars_vertex>
    void main() {
      vec4 mvPosition = modelViewMatrix * vec4(position, 1.0);
      vec3 n = normalize(normalMatrix * normal);
      float key = max(dot(n, normalize(vec3(-0.35, 0.55, 1.0))), 0.0);
      float fill = max(dot(n, normalize(vec3(0.4, -0.3, 0.6))), 0.0);
      vColour = min(colour * (0.30 + 0.62 * key + 0.16 * fill), vec3(1.0));
      gl_Position = projectionMatrix * mvPosition;
      #include <clipping_planes_vertex>
    }`;
  const SHADE_FRAGMENT = `
    varying vec3 vColour;
    #include <clipping_planes_pars_fragment>
    void main() {
      #include <clipping_planes_fragment>
      gl_FragColor = vec4(vColour, 1.0);
    }`;

  const RIBBON_VERTEX = `
    uniform float radius;
    attribute vec3 axis;
    attribute float side;
    varying float vSide;
    varying vec3 vAcross;
    void main() {
      vec4 mvPosition = modelViewMatrix * vec4(position, 1.0);
      vec3 t = normalize(normalMatrix * axis);
      vec3 across = cross(t, vec3(0.0, 0.0, 1.0));
      float l = length(across);
      across = l > 1e-4 ? across / l : vec3(1.0, 0.0, 0.0);
      mvPosition.xyz += side * radius * across;
      vSide = side;
      vAcross = across;
      gl_Position = projectionMatrix * mvPosition;
    }`;
  const RIBBON_FRAGMENT = `
    uniform vec3 colour;
    varying float vSide;
    varying vec3 vAcross;
    void main() {
      float s = clamp(vSide, -1.0, 1.0);
      vec3 n = normalize(vAcross) * s + vec3(0.0, 0.0, sqrt(1.0 - s * s));
      float key = max(dot(n, normalize(vec3(-0.35, 0.55, 1.0))), 0.0);
      float fill = max(dot(n, normalize(vec3(0.4, -0.3, 0.6))), 0.0);
      gl_FragColor = vec4(min(colour * (0.30 + 0.62 * key + 0.16 * fill), vec3(1.0)), 1.0);
    }`;
  const ribbons = new Map();
  function ribbonMaterial(colour) {
    if (!ribbons.has(colour)) {
      const rgb = palette[colour % palette.length];
      ribbons.set(colour, new T.ShaderMaterial({
        uniforms: { colour: { value: new T.Vector3(rgb[0], rgb[1], rgb[2]) }, radius: { value: R } },
        vertexShader: RIBBON_VERTEX,
        fragmentShader: RIBBON_FRAGMENT,
        side: T.DoubleSide,
      }));
    }
    return ribbons.get(colour);
  }

  /* Materials by palette colour: the tube, and for a cut view its inside,
   * seen through the cut as the flat section of the solid (a darker shade). */
  const materials = new Map();
  function material(colour, clip, back) {
    const key = colour + "/" + (clip ? "c" : "") + (back ? "b" : "");
    if (!materials.has(key)) {
      const rgb = palette[colour % palette.length];
      const mat = new T.ShaderMaterial({
        uniforms: { colour: { value: new T.Vector3(rgb[0], rgb[1], rgb[2]).multiplyScalar(back ? 0.55 : 1.0) } },
        vertexShader: back ? SHADE_VERTEX.replace("0.30 + 0.62 * key + 0.16 * fill", "1.0") : SHADE_VERTEX,
        fragmentShader: SHADE_FRAGMENT,
        side: back ? T.BackSide : T.FrontSide,
        clipping: !!clip,
      });
      if (clip) mat.clippingPlanes = clip;
      materials.set(key, mat);
    }
    return materials.get(key);
  }

  function clipPlanes(clip) {
    if (!clip) return null;
    return [
      new T.Plane(new T.Vector3(1, 0, 0), -clip.x[0]),
      new T.Plane(new T.Vector3(-1, 0, 0), clip.x[1]),
      new T.Plane(new T.Vector3(0, 1, 0), -clip.y[0]),
      new T.Plane(new T.Vector3(0, -1, 0), clip.y[1]),
    ];
  }

  /* Tubes are drawn in chunks of whole segments (about CHUNKS in a view), so
   * that chunks off screen are culled and each chunk's level is built only
   * once it is seen. */
  const CHUNKS = 192;
  const BUDGET = data.max_triangles;

  /* The drawn scene of one (state, view): chunks, picking data, bounding box. */
  function buildScene(stateIndex, key) {
    const view = loadView(data.states[stateIndex].views[key]);
    const planes = clipPlanes(view.clip);
    const group = new T.Group();
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    const beyond = [false, false, false, false];
    const total = view.tubes.reduce((n, t) => n + t.segments, 0);
    const size = Math.max(64, Math.ceil(total / CHUNKS));
    const chunks = [];
    for (const tube of view.tubes) {
      reference(tube, view.clip, lo, hi, beyond);
      const parts = Math.ceil(tube.segments / size);
      for (let p = 0; p < parts; p++) {
        // Chunk ends on whole stitches (16 segments), so every level's rings fall on the same nodes.
        const cut = (q) => (q === parts ? tube.segments : Math.min(tube.segments, 16 * Math.round((q * tube.segments) / parts / 16)));
        const k0 = cut(p), k1 = cut(p + 1);
        if (k1 <= k0) continue;
        // Bounding sphere of the chunk's control points, plus R.
        const c = [0, 0, 0];
        for (let i = 3 * k0; i <= 3 * k1; i++) for (let a = 0; a < 3; a++) c[a] += tube.control[3 * i + a] / (3 * (k1 - k0) + 1);
        let r2 = 0;
        for (let i = 3 * k0; i <= 3 * k1; i++) {
          const dx = tube.control[3 * i] - c[0], dy = tube.control[3 * i + 1] - c[1], dz = tube.control[3 * i + 2] - c[2];
          r2 = Math.max(r2, dx * dx + dy * dy + dz * dz);
        }
        chunks.push({ tube: tube, k0: k0, k1: k1, sphere: new T.Sphere(new T.Vector3(c[0], c[1], c[2]), Math.sqrt(r2) + R), meshes: [], shown: -1, tris: LEVELS.map((l) => chunkTriangles(tube, k0, k1, l)) });
      }
    }
    if (view.clip) {
      // A tube leaving the box is cut by its face: the drawn surface reaches the plane.
      lo[0] = beyond[0] ? view.clip.x[0] : Math.max(lo[0], view.clip.x[0]);
      hi[0] = beyond[1] ? view.clip.x[1] : Math.min(hi[0], view.clip.x[1]);
      lo[1] = beyond[2] ? view.clip.y[0] : Math.max(lo[1], view.clip.y[0]);
      hi[1] = beyond[3] ? view.clip.y[1] : Math.min(hi[1], view.clip.y[1]);
      group.add(boxEdges(view.clip, lo[2], hi[2]));
    }
    return { group: group, view: view, planes: planes, chunks: chunks, level: -1, triangles: 0, bbox: { min: lo, max: hi }, picker: makePicker(view) };
  }

  /* Show every chunk in view at the finest level the tubes' size on screen
   * asks for and the triangle budget allows; hide the others. */
  const frustum = new T.Frustum();
  const projView = new T.Matrix4();
  function updateLevels(sc) {
    camera.updateMatrixWorld();
    projView.multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse);
    frustum.setFromProjectionMatrix(projView);
    const radiusPx = R * pixelsPerMm() * renderer.getPixelRatio();
    const lowest = sc.planes ? FIRST_TUBE : 0;
    let level = Math.max(lowest, LEVEL_RADIUS_PX.findIndex((limit) => radiusPx < limit));
    const seen = sc.chunks.filter((c) => frustum.intersectsSphere(c.sphere));
    const budget = atRest ? BUDGET : Math.min(BUDGET, MOTION_BUDGET);
    while (level > lowest && seen.reduce((n, c) => n + c.tris[level], 0) > budget) level--;
    const visible = new Set(seen);
    let triangles = 0;
    for (const c of sc.chunks) {
      const want = visible.has(c) ? level : -1;
      if (want === c.shown) {
        if (want >= 0) triangles += c.tris[want];
        continue;
      }
      if (c.shown >= 0) for (const m of c.meshes[c.shown]) m.visible = false;
      if (want >= 0) {
        if (!c.meshes[want]) {
          const lv = LEVELS[want];
          let ms;
          if (lv.ribbon) ms = [new T.Mesh(ribbonMesh(c.tube, c.k0, c.k1, lv).geometry, ribbonMaterial(c.tube.colour))];
          else {
            const g = chunkMesh(c.tube, c.k0, c.k1, lv, R).geometry;
            ms = [new T.Mesh(g, material(c.tube.colour, sc.planes, false))];
            if (sc.planes) ms.push(new T.Mesh(g, material(c.tube.colour, sc.planes, true)));
          }
          for (const m of ms) {
            m.frustumCulled = false; // culled here, per chunk
            sc.group.add(m);
          }
          c.meshes[want] = ms;
        }
        for (const m of c.meshes[want]) m.visible = true;
        triangles += c.tris[want];
      }
      c.shown = want;
    }
    sc.level = level;
    sc.triangles = triangles;
    hook.triangles = triangles;
    const lv = LEVELS[level];
    hook.level = { index: level, ribbon: !!lv.ribbon, rings: lv.rings, sides: lv.ribbon ? 0 : lv.sides, radius_px: radiusPx, chunks_drawn: seen.length, chunks: sc.chunks.length };
    setText("counts", sc.view.tubes.length + " tubes, " + triangles.toLocaleString("en") + " triangles (" +
      (lv.ribbon ? "ribbons" : lv.sides + " sides") + ", " + lv.rings + " rings a segment)");
  }

  function boxEdges(clip, z0, z1) {
    const [x0, x1] = clip.x, [y0, y1] = clip.y;
    const c = [
      [x0, y0], [x1, y0], [x1, y1], [x0, y1],
    ];
    const v = [];
    for (let i = 0; i < 4; i++) {
      const a = c[i], b = c[(i + 1) % 4];
      v.push(a[0], a[1], z0, b[0], b[1], z0, a[0], a[1], z1, b[0], b[1], z1, a[0], a[1], z0, a[0], a[1], z1);
    }
    const g = new T.BufferGeometry();
    g.setAttribute("position", new T.BufferAttribute(new Float32Array(v), 3));
    return new T.LineSegments(g, new T.LineBasicMaterial({ color: 0x444444 }));
  }

  // ------------------------------------------------------------ picking

  /* Ray against the tubes, on the CPU: bounding spheres of the Bezier
   * segments (control hull + R) first, then the segment sampled finely. */
  function makePicker(view) {
    const spheres = [];
    for (const tube of view.tubes) {
      const p = tube.control;
      for (let k = 0; k < tube.segments; k++) {
        let cx = 0, cy = 0, cz = 0;
        for (let q = 0; q < 4; q++) {
          cx += p[9 * k + 3 * q] / 4;
          cy += p[9 * k + 3 * q + 1] / 4;
          cz += p[9 * k + 3 * q + 2] / 4;
        }
        let r2 = 0;
        for (let q = 0; q < 4; q++) {
          const dx = p[9 * k + 3 * q] - cx, dy = p[9 * k + 3 * q + 1] - cy, dz = p[9 * k + 3 * q + 2] - cz;
          r2 = Math.max(r2, dx * dx + dy * dy + dz * dz);
        }
        spheres.push([tube.index, k, cx, cy, cz, Math.sqrt(r2) + R]);
      }
    }
    return function pick(origin, dir) {
      let best = null;
      const pt = [0, 0, 0], d = [0, 0, 0];
      for (const s of spheres) {
        const wx = s[2] - origin[0], wy = s[3] - origin[1], wz = s[4] - origin[2];
        const along = wx * dir[0] + wy * dir[1] + wz * dir[2];
        const off2 = wx * wx + wy * wy + wz * wz - along * along;
        if (off2 > s[5] * s[5]) continue;
        if (best && along - s[5] > best.depth) continue;
        const tube = view.tubes[s[0]];
        for (let q = 0; q <= 24; q++) {
          bezier(tube.control, s[1], q / 24, pt, d);
          if (view.clip && !(pt[0] >= view.clip.x[0] && pt[0] <= view.clip.x[1] && pt[1] >= view.clip.y[0] && pt[1] <= view.clip.y[1]))
            continue;
          const vx = pt[0] - origin[0], vy = pt[1] - origin[1], vz = pt[2] - origin[2];
          const a = vx * dir[0] + vy * dir[1] + vz * dir[2];
          const o2 = vx * vx + vy * vy + vz * vz - a * a;
          if (o2 > R * R) continue;
          const depth = a - Math.sqrt(R * R - o2);
          if (!best || depth < best.depth) best = { tube: s[0], segment: s[1], t: q / 24, depth: depth };
        }
      }
      return best;
    };
  }

  function stitchAt(tube, segment) {
    let run = tube.stitches[0];
    for (const s of tube.stitches) {
      if (s[0] <= segment) run = s;
      else break;
    }
    const col = run[1];
    const row = tube.row;
    const kind = rows[row][col] === "k" ? "knit" : "purl";
    return { column: col, row: row, kind: kind, tile: [run[2], tube.tile_row] };
  }

  // ------------------------------------------------------------ state

  const scenes = new Map();
  let current = null;
  let stateIndex = 0;
  let viewKey = viewKeys[0];
  let highlight = null;
  let dirty = true;

  function show(si, key) {
    const id = si + "/" + key;
    if (!scenes.has(id)) scenes.set(id, buildScene(si, key));
    if (current) scene.remove(current.group);
    current = scenes.get(id);
    scene.add(current.group);
    stateIndex = si;
    viewKey = key;
    clearHighlight();
    hook.tubes = current.view.tubes.length;
    hook.bbox = current.bbox;
    hook.view = key;
    hook.state = si;
    hook.strain = data.states[si].strain;
    dirty = true;
  }

  function fitCamera(direction) {
    const b = scenes.get("0/" + viewKey).bbox;
    const c = [(b.min[0] + b.max[0]) / 2, (b.min[1] + b.max[1]) / 2, (b.min[2] + b.max[2]) / 2];
    const size = Math.hypot(b.max[0] - b.min[0], b.max[1] - b.min[1], b.max[2] - b.min[2]);
    controls.target.set(c[0], c[1], c[2]);
    const dist = 2 * size + 10;
    camera.position.set(c[0] + direction[0] * dist, c[1] + direction[1] * dist, c[2] + direction[2] * dist);
    camera.up.set(0, 1, 0);
    // Frame the fabric's X-Y extent (with a margin) whatever the canvas' aspect.
    const w = renderer.domElement.clientWidth || 1, h = renderer.domElement.clientHeight || 1;
    const half = 0.56 * Math.max(b.max[0] - b.min[0], ((b.max[1] - b.min[1]) * w) / h);
    camera.left = -half;
    camera.right = half;
    camera.top = (half * h) / w;
    camera.bottom = (-half * h) / w;
    camera.zoom = 1;
    camera.updateProjectionMatrix();
    camera.lookAt(controls.target);
    controls.update();
    dirty = true;
  }

  function resize() {
    const w = canvasBox.clientWidth, h = canvasBox.clientHeight;
    renderer.setSize(w, h, true);
    const half = (camera.right - camera.left) / 2;
    camera.top = (half * h) / Math.max(w, 1);
    camera.bottom = -camera.top;
    camera.updateProjectionMatrix();
    dirty = true;
  }

  // ------------------------------------------------------------ scale bar

  function pixelsPerMm() {
    const h = renderer.domElement.clientHeight || 1;
    return (h * camera.zoom) / (camera.top - camera.bottom);
  }

  function updateScaleBar() {
    const ppm = pixelsPerMm();
    const target = 120 / ppm; // about 120 px
    const p10 = Math.pow(10, Math.floor(Math.log10(target)));
    let len = p10;
    for (const f of [1, 2, 5, 10]) if (f * p10 <= target) len = f * p10;
    const bar = document.getElementById("scalebar-bar");
    const width = (len * ppm).toFixed(1) + "px";
    if (bar.style.width !== width) bar.style.width = width;
    setText("scalebar-label", (len >= 1 ? len.toFixed(0) : len.toPrecision(1)) + " mm");
    hook.scaleBar = { mm: len, pixels: len * ppm };
  }

  // ------------------------------------------------------------ chart

  const SVGNS = "http://www.w3.org/2000/svg";
  function drawChart() {
    const svg = document.getElementById("chart");
    const nr = rows.length, nc = Math.max(...rows.map((r) => r.length));
    const cell = 10;
    const font = 0.38 * cell * Math.max(1, Math.max(nr, nc) / 16);
    const left = 1.7 * cell + 1.9 * font, bottom = 0.4 * cell + 1.2 * font;
    svg.setAttribute("viewBox", -left + " " + -0.2 * cell + " " + (nc * cell + left + 0.2 * cell) + " " + (nr * cell + bottom));
    const el = (name, attrs) => {
      const e = document.createElementNS(SVGNS, name);
      for (const k in attrs) e.setAttribute(k, attrs[k]);
      svg.appendChild(e);
      return e;
    };
    for (let j = 0; j < nr; j++) {
      const y = (nr - 1 - j) * cell; // row 0 at the bottom
      const rgb = palette[j % palette.length].map((v) => Math.round(255 * v));
      const tint = rgb.map((v) => Math.round(0.78 * 255 + 0.22 * v));
      el("rect", { x: -1.4 * cell, y: y, width: 1.1 * cell, height: cell, fill: "rgb(" + rgb + ")" });
      for (let i = 0; i < rows[j].length; i++) {
        const k = rows[j][i] === "k";
        const f = k ? tint : tint.map((v) => Math.round(0.85 * v));
        el("rect", { x: i * cell, y: y, width: cell, height: cell, fill: "rgb(" + f + ")", stroke: "#595959", "stroke-width": 0.4, id: "chart-" + i + "-" + j });
        if (k)
          el("polyline", { points: [i * cell + 2.5, y + 2.2, i * cell + 5, y + 7.8, i * cell + 7.5, y + 2.2].join(" "), fill: "none", stroke: "#1a1a1a", "stroke-width": 1.1, "stroke-linecap": "round" });
        else el("line", { x1: i * cell + 2, y1: y + 5, x2: i * cell + 8, y2: y + 5, stroke: "#1a1a1a", "stroke-width": 1.4, "stroke-linecap": "round" });
      }
    }
    // Row and column numbers, at most about 16 of each.
    const rs = Math.max(1, Math.ceil(nr / 16)), cs = Math.max(1, Math.ceil(nc / 16));
    for (let j = 0; j < nr; j += rs) {
      const t = el("text", { x: -1.6 * cell, y: (nr - 1 - j) * cell + 0.7 * cell, "font-size": font, "text-anchor": "end", fill: "#444" });
      t.textContent = String(j);
    }
    for (let i = 0; i < nc; i += cs) {
      const t = el("text", { x: i * cell + 0.5 * cell, y: nr * cell + 0.2 * cell + font, "font-size": font, "text-anchor": "middle", fill: "#444" });
      t.textContent = String(i);
    }
    const mark = el("rect", { x: 0, y: 0, width: cell, height: cell, fill: "none", stroke: "#000", "stroke-width": 1.8, visibility: "hidden", id: "chart-mark" });
    return function markStitch(col, row) {
      if (col === null) {
        mark.setAttribute("visibility", "hidden");
        return;
      }
      mark.setAttribute("x", col * cell);
      mark.setAttribute("y", (nr - 1 - row) * cell);
      mark.setAttribute("visibility", "visible");
    };
  }

  // ------------------------------------------------------------ hover

  function clearHighlight() {
    if (highlight) {
      scene.remove(highlight);
      highlight.geometry.dispose();
      highlight = null;
      dirty = true;
    }
  }

  function highlightStitch(tube, col, tileA) {
    clearHighlight();
    const segs = [];
    for (let k = 0; k < tube.segments; k++) {
      const s = stitchAt(tube, k);
      if (s.column === col && s.tile[0] === tileA) segs.push(k);
    }
    if (!segs.length) return;
    const k0 = segs[0], k1 = segs[segs.length - 1] + 1;
    const part = { segments: k1 - k0, control: tube.control.subarray(9 * k0, 9 * k1 + 3) };
    reference(part, null, [0, 0, 0], [0, 0, 0], []);
    const g = chunkMesh(part, 0, part.segments, { rings: 4, sides: 12 }, 1.12 * R).geometry;
    highlight = new T.Mesh(g, highlightMaterial(current.planes));
    scene.add(highlight);
    dirty = true;
  }

  const highlights = new Map();
  function highlightMaterial(planes) {
    const key = planes ? "clip" : "free";
    if (!highlights.has(key)) {
      highlights.set(key, new T.ShaderMaterial({
        uniforms: { colour: { value: new T.Vector3(1.0, 0.88, 0.3) } },
        vertexShader: SHADE_VERTEX,
        fragmentShader: SHADE_FRAGMENT,
        clipping: !!planes,
        clippingPlanes: planes,
      }));
    }
    return highlights.get(key);
  }

  let markStitch = null;
  let pointer = null;
  function hover() {
    if (!pointer) return;
    const rect = renderer.domElement.getBoundingClientRect();
    const ndc = new T.Vector3(((pointer[0] - rect.left) / rect.width) * 2 - 1, -((pointer[1] - rect.top) / rect.height) * 2 + 1, -1);
    pointer = null;
    const o = ndc.clone().unproject(camera);
    const dir = new T.Vector3();
    camera.getWorldDirection(dir);
    const hit = current.picker([o.x, o.y, o.z], [dir.x, dir.y, dir.z]);
    const info = document.getElementById("hover");
    if (!hit) {
      info.textContent = "\u00a0";
      hook.hover = null;
      markStitch(null);
      clearHighlight();
      return;
    }
    const tube = current.view.tubes[hit.tube];
    const s = stitchAt(tube, hit.segment);
    const tile = tube.tile_row !== null && tube.tile_row !== undefined ? " (repeat " + s.tile[0] + ", " + s.tile[1] + ")" : "";
    info.textContent = tube.name + ": stitch column " + s.column + ", row " + s.row + tile + ", " + s.kind;
    hook.hover = { name: tube.name, column: s.column, row: s.row, kind: s.kind, tile: s.tile, segment: hit.segment };
    markStitch(s.column, s.row);
    highlightStitch(tube, s.column, s.tile[0]);
  }

  // ------------------------------------------------------------ frames

  function draw() {
    updateLevels(current);
    renderer.render(scene, camera);
    updateScaleBar();
    frames++;
  }

  /* Quality: a change (orbit, zoom, pan, hover) draws at once at the motion
   * ratio; REST_MS after the last change the view is drawn again at the rest
   * ratio. The motion ratio steps through MOTION_RATIOS with the frame times
   * while the view moves: a step down after two frames slower than SLOW_MS,
   * a step up after six faster than FAST_MS (few steps, so the drawing
   * buffer is seldom reallocated and the levels of detail seldom change). */
  const REST_MS = 250, SLOW_MS = 75, FAST_MS = 40;
  const MOTION_RATIOS = [0.25, 0.35, 0.5, 0.7, 1].map((r) => r * Math.min(DPR, 2));
  let motionStep = 2;
  let slow = 0, fast = 0;
  let lastChange = -Infinity, lastFrame = null, atRest = true;
  let frames = 0;
  const frameTimes = [];
  let spin = null;
  function setRatio(r) {
    if (Math.abs(renderer.getPixelRatio() - r) > 1e-6) {
      renderer.setPixelRatio(r);
      renderer.setSize(canvasBox.clientWidth, canvasBox.clientHeight, true);
    }
  }
  function adapt(dt) {
    slow = dt > SLOW_MS ? slow + 1 : 0;
    fast = dt < FAST_MS ? fast + 1 : 0;
    if (slow >= 2 && motionStep > 0) {
      motionStep--;
      slow = 0;
    } else if (fast >= 6 && motionStep < MOTION_RATIOS.length - 1) {
      motionStep++;
      fast = 0;
    }
  }
  function frame(now) {
    requestAnimationFrame(frame);
    if (spin) {
      spin(now);
      dirty = true;
    }
    if (pointer) hover();
    if (dirty) {
      dirty = false;
      if (!atRest && lastFrame !== null) adapt(now - lastFrame);
      lastChange = now;
      atRest = false;
      setRatio(MOTION_RATIOS[motionStep]);
      draw();
      lastFrame = now;
      if (spin) frameTimes.push(now);
    } else if (!atRest && now - lastChange > REST_MS) {
      atRest = true;
      lastFrame = null;
      setRatio(REST_RATIO);
      draw();
    }
    hook.atRest = atRest;
    hook.pixelRatio = renderer.getPixelRatio();
  }

  /* Orbit the camera about the target by `degrees` per frame for `seconds`;
   * resolve with the frame rate measured from requestAnimationFrame times. */
  hook.orbitBenchmark = function (seconds, degrees) {
    const step = ((degrees || 2) * Math.PI) / 180;
    frameTimes.length = 0;
    return new Promise(function (resolve) {
      let start = null;
      spin = function (now) {
        if (start === null) start = now;
        const off = camera.position.clone().sub(controls.target);
        off.applyAxisAngle(new T.Vector3(0, 1, 0), step);
        off.applyAxisAngle(new T.Vector3(1, 0, 0).applyQuaternion(camera.quaternion), step * 0.3);
        camera.position.copy(controls.target).add(off);
        camera.lookAt(controls.target);
        if (now - start > 1000 * seconds) {
          spin = null;
          const t = frameTimes.slice(1);
          const dt = [];
          for (let i = 1; i < t.length; i++) dt.push(t[i] - t[i - 1]);
          dt.sort((a, b) => a - b);
          const span = (t[t.length - 1] - t[0]) / 1000;
          resolve({ frames: t.length - 1, seconds: span, fps: (t.length - 1) / span, median_ms: dt[Math.floor(dt.length / 2)], triangles: current.triangles, pixel_ratio: renderer.getPixelRatio(), level: hook.level });
        }
      };
    });
  };

  /* Milliseconds per frame of `n` renders, each finished (a pixel read back). */
  hook.timeRender = function (n) {
    const gl = renderer.getContext();
    const px = new Uint8Array(4);
    const t0 = performance.now();
    for (let i = 0; i < n; i++) {
      draw();
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
    }
    return (performance.now() - t0) / n;
  };

  // ------------------------------------------------------------ controls

  function setupUi() {
    document.getElementById("face").addEventListener("click", () => fitCamera([0, 0, 1]));
    document.getElementById("back").addEventListener("click", () => fitCamera([0, 0, -1]));
    const views = document.getElementById("views");
    if (viewKeys.length > 1) {
      for (const v of data.views) {
        const b = document.createElement("button");
        b.textContent = v.label;
        b.id = "view-" + v.key;
        b.addEventListener("click", function () {
          show(stateIndex, v.key);
          for (const o of views.querySelectorAll("button")) o.classList.toggle("on", o === b);
          fitCamera(currentDirection());
        });
        views.appendChild(b);
      }
      views.querySelector("button").classList.add("on");
    }
    const slider = document.getElementById("strain");
    if (data.states.length > 1) {
      document.getElementById("states").hidden = false;
      slider.max = String(data.states.length - 1);
      const label = document.getElementById("strain-label");
      const setLabel = (i) => (label.textContent = data.states[i].label);
      setLabel(0);
      slider.addEventListener("input", function () {
        const i = Number(slider.value);
        setLabel(i);
        show(i, viewKey);
      });
    }
    renderer.domElement.addEventListener("pointermove", (e) => {
      pointer = [e.clientX, e.clientY];
    });
    renderer.domElement.addEventListener("pointerleave", () => {
      document.getElementById("hover").textContent = "\u00a0";
      markStitch(null);
      clearHighlight();
    });
    controls.addEventListener("change", () => (dirty = true));
    window.addEventListener("resize", resize);
  }

  function currentDirection() {
    const d = camera.position.clone().sub(controls.target).normalize();
    return [d.x, d.y, d.z];
  }

  hook.viewFrom = (side) => fitCamera(side === "back" ? [0, 0, -1] : [0, 0, 1]);
  hook.setView = (key) => document.getElementById("view-" + key).click();
  hook.cameraDirection = function () {
    const d = new T.Vector3();
    camera.getWorldDirection(d);
    return [d.x, d.y, d.z];
  };
  hook.sample = (tube, us) => samplePoints(current.view.tubes[tube], us);
  /* The ring centres of a tube at the reference rate (every level's rings are among them). */
  hook.rings = function (tube) {
    const t = current.view.tubes[tube];
    const us = ringParams(0, t.segments, REFERENCE);
    return { u: us, points: samplePoints(t, us) };
  };
  hook.tubeNames = () => current.view.tubes.map((t) => t.name);
  /* Page pixel (CSS px from the top left of the page) of a model point. */
  hook.project = function (p) {
    const v = new T.Vector3(p[0], p[1], p[2]).project(camera);
    const rect = renderer.domElement.getBoundingClientRect();
    return [rect.left + ((v.x + 1) / 2) * rect.width, rect.top + ((1 - v.y) / 2) * rect.height, v.z];
  };
  hook.canvasRect = function () {
    const r = renderer.domElement.getBoundingClientRect();
    return { left: r.left, top: r.top, width: r.width, height: r.height };
  };
  hook.framesDrawn = () => frames;
  /* Zoom by `factor` about the orbit target (as the wheel does, without the pointer). */
  hook.zoom = function (factor) {
    camera.zoom *= factor;
    camera.updateProjectionMatrix();
    controls.update();
    dirty = true;
  };

  try {
    document.getElementById("title").textContent = data.title;
    document.getElementById("subtitle").textContent = data.subtitle;
    markStitch = drawChart();
    setupUi();
    resize();
    show(0, viewKey);
    fitCamera([0, 0, 1]);
    draw();
    dirty = false;
    hook.atRest = true;
    hook.readyMs = performance.now();
    hook.ready = true;
    requestAnimationFrame(frame);
  } catch (e) {
    fail(e && e.stack ? e.stack : e);
  }
})();
