// relume-view's page. Two ways to show a model, chosen by /info.json's mode:
// - "pixels" and "dtit": the server relights; this page fetches /frame.rgb (8-bit sRGB, the
//   pixels of relight's PNG) for the current controls and draws it, one request in flight.
// - "vertices": /model.gltf (per-vertex SH transfer in _PRT_SH_n attributes) is drawn by
//   WebGL2; the map's SH coefficients are rotated about +Y here (the formula of
//   models::lighting::rotate_sh_about_y) and each vertex's radiance is the dot product of its
//   transfer with them, in the vertex shader. The image is rendered at 2×2 samples per pixel
//   into a float target and box-filtered (relight's G-buffer takes 4 jittered samples), the
//   background is the rotated map looked up bilinearly, back faces are black.
// window.relumeView exposes the state for scripts and tests.
'use strict';

const $ = (id) => document.getElementById(id);
const view = {
  info: null,
  state: { rotate: 0, map: 0, exposure: 0, terms: null, light: null, aim: null },
  shown: null, // the state of the frame on the canvas (a JSON string)
  framesDrawn: 0,
  ready: false,
  error: null,
  times: [], // arrival times (ms) of recent frames, for frames/s
  set(changes) { Object.assign(view.state, changes); syncControls(); wake(); },
};
window.relumeView = view;

let wakeUp = null;
function wake() { if (wakeUp) { const w = wakeUp; wakeUp = null; w(); } }
function changed() { return new Promise((resolve) => { wakeUp = resolve; }); }
function status(text) { $('status').textContent = text || ''; if (text) view.error = text; }
const key = () => JSON.stringify(view.state);

function recordFrame(ms) {
  const now = performance.now();
  view.times.push(now);
  while (view.times.length && view.times[0] < now - 1000) view.times.shift();
  view.framesDrawn += 1;
  $('ms').textContent = ms.toFixed(2);
  $('fps').textContent = String(view.times.length);
}
// frames/s decays to 0 when nothing is drawn.
setInterval(() => {
  const now = performance.now();
  while (view.times.length && view.times[0] < now - 1000) view.times.shift();
  $('fps').textContent = String(view.times.length);
}, 250);

function syncControls() {
  const s = view.state;
  $('rotateValue').textContent = s.rotate.toFixed(1);
  $('exposureValue').textContent = s.exposure.toFixed(1);
  $('exposure').value = s.exposure;
  $('map').value = String(s.map);
  if (s.terms !== null) { $('terms').value = s.terms; $('termsValue').textContent = s.terms; }
  if (s.light) $('lightValue').textContent = s.light.map((v) => v.toFixed(2)).join(', ');
}

function frameQuery() {
  const s = view.state;
  const q = [];
  if (view.info.mode === 'dtit') {
    if (s.light) q.push('light=' + s.light.join(','));
    if (s.aim) q.push('aim=' + s.aim.join(','));
  } else {
    q.push('rotate=' + s.rotate, 'map=' + s.map);
    if (s.terms !== null) q.push('terms=' + s.terms);
  }
  q.push('exposure=' + s.exposure);
  return q.join('&');
}

// ---- server-relit frames ----------------------------------------------------------------

// While the lighting animates, two requests are in flight, so that the server relights frame
// n + 1 while frame n travels and is drawn; otherwise one, for the controls' latest state.
async function streamFrames() {
  const canvas = $('frame2d');
  canvas.classList.remove('hidden');
  canvas.width = view.info.width;
  canvas.height = view.info.height;
  const ctx = canvas.getContext('2d');
  const image = ctx.createImageData(canvas.width, canvas.height);
  const request = () => {
    const wanted = key();
    const reply = fetch('/frame.rgb?' + frameQuery()).then(async (response) => ({
      response, body: response.ok ? new Uint8Array(await response.arrayBuffer()) : await response.text(),
    }));
    return { wanted, reply };
  };
  const inflight = [request()];
  for (;;) {
    const { wanted, reply } = inflight.shift();
    if (spinning() && inflight.length === 0) { animate(); inflight.push(request()); }
    const { response, body } = await reply;
    if (!response.ok) {
      status(body);
      if (inflight.length === 0) { await changed(); inflight.push(request()); }
      continue;
    }
    for (let i = 0, j = 0; i < body.length; i += 3, j += 4) {
      image.data[j] = body[i]; image.data[j + 1] = body[i + 1]; image.data[j + 2] = body[i + 2]; image.data[j + 3] = 255;
    }
    ctx.putImageData(image, 0, 0);
    view.shown = wanted;
    status('');
    recordFrame(parseFloat(response.headers.get('X-Relight-Ms')));
    if (inflight.length === 0) {
      if (spinning()) animate();
      else if (key() === wanted) await changed();
      inflight.push(request());
    }
  }
}

// The spin and orbit checkboxes turn the lighting a little each frame (what a drag does).
function spinning() {
  return view.info.mode === 'dtit' ? $('orbit').checked : $('spin').checked;
}

function animate() {
  const s = view.state;
  if (view.info.mode === 'dtit') {
    orbitPhase += 0.05;
    s.light = orbitLight(orbitPhase);
  } else {
    s.rotate = (s.rotate + 3) % 360;
  }
  syncControls();
}

let orbitPhase = 0;
function orbitLight(phase) {
  const [lo, hi] = view.info.bounds;
  const centre = [0, 1, 2].map((i) => 0.5 * (lo[i] + hi[i]));
  const radius = 0.25 * Math.min(hi[0] - lo[0], hi[2] - lo[2]);
  const y = view.info.lights[0].position[1];
  return [centre[0] + radius * Math.cos(phase), y, centre[2] + radius * Math.sin(phase)];
}

// ---- WebGL2 vertex SH ---------------------------------------------------------------------

const SCENE_VS = `#version 300 es
precision highp float;
in vec3 position;
in vec3 albedo;
in vec4 t0, t1, t2, t3, t4, t5, t6, t7, t8, t9, t10, t11;
uniform mat4 viewProjection;
uniform float lighting[48]; // channel-major: c * n^2 + j
uniform int floats;          // 3 * n^2
uniform int coefficients;    // n^2
uniform bool albedoApplied;
out vec3 radiance;
void main() {
  vec4 t[12] = vec4[12](t0, t1, t2, t3, t4, t5, t6, t7, t8, t9, t10, t11);
  vec3 sum = vec3(0.0);
  for (int f = 0; f < 48; ++f) {
    if (f >= floats) break;
    float value = t[f / 4][f % 4] * lighting[f];
    int c = f / coefficients;
    if (c == 0) sum.r += value; else if (c == 1) sum.g += value; else sum.b += value;
  }
  radiance = albedoApplied ? sum : sum * albedo;
  gl_Position = viewProjection * vec4(position, 1.0);
}`;

const SCENE_FS = `#version 300 es
precision highp float;
in vec3 radiance;
out vec4 color;
void main() { color = gl_FrontFacing ? vec4(radiance, 1.0) : vec4(0.0, 0.0, 0.0, 1.0); }`;

const QUAD_VS = `#version 300 es
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}`;

// The environment along each pixel's ray: Camera::ray_direction and LatLongMap::uv and
// radiance_bilinear_uv, with the rotation as a shift of u.
const BACKGROUND_FS = `#version 300 es
precision highp float;
uniform sampler2D env;
uniform mat3 toWorld;
uniform vec2 size;       // the target's pixels
uniform float tanHalf, aspect, uShift;
out vec4 color;
vec3 texel(ivec2 p) { return texelFetch(env, p, 0).rgb; }
void main() {
  vec2 film = vec2(gl_FragCoord.x, size.y - gl_FragCoord.y) / size;
  vec3 d = normalize(toWorld * vec3((2.0 * film.x - 1.0) * tanHalf * aspect, (1.0 - 2.0 * film.y) * tanHalf, -1.0));
  const float PI = 3.14159265358979;
  float theta = atan(length(d.xz), d.y);
  float u = atan(d.x, -d.z) / (2.0 * PI);
  float v = clamp(theta / PI, 0.0, 1.0);
  ivec2 wh = textureSize(env, 0);
  float px = fract(u + uShift) * float(wh.x) - 0.5;
  float py = clamp(v * float(wh.y) - 0.5, 0.0, float(wh.y - 1));
  float x0f = floor(px);
  float fx = px - x0f;
  int x0 = int(mod(x0f, float(wh.x)));
  int x1 = (x0 + 1) % wh.x;
  int y0 = min(int(floor(py)), wh.y - 1);
  int y1 = min(y0 + 1, wh.y - 1);
  float fy = py - float(y0);
  vec3 top = mix(texel(ivec2(x0, y0)), texel(ivec2(x1, y0)), fx);
  vec3 bottom = mix(texel(ivec2(x0, y1)), texel(ivec2(x1, y1)), fx);
  color = vec4(mix(top, bottom, fy), 1.0);
}`;

// Box filter of the s × s samples of each pixel, exposure, sRGB (formats::image::srgb_encode).
const RESOLVE_FS = `#version 300 es
precision highp float;
uniform sampler2D samples;
uniform int factor;
uniform float scale;
out vec4 color;
float srgb(float x) { x = clamp(x, 0.0, 1.0); return x <= 0.0031308 ? 12.92 * x : 1.055 * pow(x, 1.0 / 2.4) - 0.055; }
void main() {
  ivec2 base = ivec2(gl_FragCoord.xy) * factor;
  vec3 sum = vec3(0.0);
  for (int y = 0; y < factor; ++y)
    for (int x = 0; x < factor; ++x) sum += texelFetch(samples, base + ivec2(x, y), 0).rgb;
  vec3 linear = sum / float(factor * factor) * scale;
  color = vec4(srgb(linear.r), srgb(linear.g), srgb(linear.b), 1.0);
}`;

function compile(gl, vs, fs) {
  const program = gl.createProgram();
  for (const [type, text] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
    const shader = gl.createShader(type);
    gl.shaderSource(shader, text);
    gl.compileShader(shader);
    if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(shader));
    gl.attachShader(program, shader);
  }
  gl.linkProgram(program);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(program));
  return program;
}

function decodeDataUri(uri) {
  const text = atob(uri.slice(uri.indexOf(',') + 1));
  const bytes = new Uint8Array(text.length);
  for (let i = 0; i < text.length; ++i) bytes[i] = text.charCodeAt(i);
  return bytes.buffer;
}

// An accessor's data (tightly packed views, as relume's export writes them).
function accessorData(gltf, buffer, index) {
  const accessor = gltf.accessors[index];
  const bufferView = gltf.bufferViews[accessor.bufferView];
  const offset = (bufferView.byteOffset || 0) + (accessor.byteOffset || 0);
  const width = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4 }[accessor.type];
  const Type = accessor.componentType === 5125 ? Uint32Array : Float32Array;
  return new Type(buffer, offset, accessor.count * width);
}

function invertRigid(m) { // column-major 4×4 rotation + translation
  const r = [m[0], m[4], m[8], m[1], m[5], m[9], m[2], m[6], m[10]];
  const t = [m[12], m[13], m[14]];
  const out = new Float32Array(16);
  out[0] = r[0]; out[1] = r[1]; out[2] = r[2];
  out[4] = r[3]; out[5] = r[4]; out[6] = r[5];
  out[8] = r[6]; out[9] = r[7]; out[10] = r[8];
  out[12] = -(r[0] * t[0] + r[3] * t[1] + r[6] * t[2]);
  out[13] = -(r[1] * t[0] + r[4] * t[1] + r[7] * t[2]);
  out[14] = -(r[2] * t[0] + r[5] * t[1] + r[8] * t[2]);
  out[15] = 1;
  return out;
}

function multiply(a, b) { // column-major a · b
  const out = new Float32Array(16);
  for (let c = 0; c < 4; ++c) for (let r = 0; r < 4; ++r) {
    let s = 0;
    for (let k = 0; k < 4; ++k) s += a[k * 4 + r] * b[c * 4 + k];
    out[c * 4 + r] = s;
  }
  return out;
}

function perspective(yfov, aspect, near, far) {
  const f = 1 / Math.tan(yfov / 2);
  const out = new Float32Array(16);
  out[0] = f / aspect; out[5] = f; out[10] = (far + near) / (near - far); out[11] = -1;
  out[14] = (2 * far * near) / (near - far);
  return out;
}

// models::lighting::rotate_sh_about_y: band l's pair (m, −m) turns by mα.
function rotateSh(coeffs, order, degrees) {
  const alpha = degrees * Math.PI / 180;
  const out = coeffs.map((c) => c.slice());
  const index = (l, m) => l * l + l + m;
  for (let m = 1; m < order; ++m) {
    const s = Math.sin(m * alpha), c = Math.cos(m * alpha);
    for (let l = m; l < order; ++l) {
      const pos = index(l, m), neg = index(l, -m);
      for (let ch = 0; ch < 3; ++ch) {
        out[pos][ch] = coeffs[pos][ch] * c - coeffs[neg][ch] * s;
        out[neg][ch] = coeffs[pos][ch] * s + coeffs[neg][ch] * c;
      }
    }
  }
  return out;
}

async function drawVertices() {
  const info = view.info;
  const gltf = await (await fetch('/model.gltf')).json();
  const buffer = decodeDataUri(gltf.buffers[0].uri);
  const primitive = gltf.meshes[0].primitives[0];
  const prt = gltf.meshes[0].extras.relume_prt;
  const canvas = $('frame3d');
  canvas.classList.remove('hidden');
  const [width, height] = [info.width, info.height];
  canvas.width = width;
  canvas.height = height;
  const gl = canvas.getContext('webgl2', { preserveDrawingBuffer: true, antialias: false });
  if (!gl) throw new Error('this browser has no WebGL2');
  const floatTarget = !!gl.getExtension('EXT_color_buffer_float');
  const factor = 2;
  const programs = {
    scene: compile(gl, SCENE_VS, SCENE_FS),
    background: compile(gl, QUAD_VS, BACKGROUND_FS),
    resolve: compile(gl, QUAD_VS, RESOLVE_FS),
  };
  const vao = gl.createVertexArray();
  gl.bindVertexArray(vao);
  const attribute = (name, accessorIndex, size) => {
    const location = gl.getAttribLocation(programs.scene, name);
    if (location < 0) return;
    const b = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, b);
    gl.bufferData(gl.ARRAY_BUFFER, accessorData(gltf, buffer, accessorIndex), gl.STATIC_DRAW);
    gl.enableVertexAttribArray(location);
    gl.vertexAttribPointer(location, size, gl.FLOAT, false, 0, 0);
  };
  attribute('position', primitive.attributes.POSITION, 3);
  attribute('albedo', primitive.attributes.COLOR_0, 3);
  for (let k = 0; k < 12; ++k) {
    const name = '_PRT_SH_' + k;
    if (name in primitive.attributes) attribute('t' + k, primitive.attributes[name], 4);
    else { const l = gl.getAttribLocation(programs.scene, 't' + k); if (l >= 0) gl.vertexAttrib4f(l, 0, 0, 0, 0); }
  }
  const indices = accessorData(gltf, buffer, primitive.indices);
  const ib = gl.createBuffer();
  gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ib);
  gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, indices, gl.STATIC_DRAW);
  gl.bindVertexArray(null);

  // The camera: its node's matrix (camera to world), the scene's vertical field of view.
  const cameraNode = gltf.nodes.find((n) => n.camera !== undefined);
  const toWorld = cameraNode.matrix;
  const yfov = gltf.cameras[cameraNode.camera].perspective.yfov;
  const aspect = width / height;
  const positions = accessorData(gltf, buffer, primitive.attributes.POSITION);
  let far = 0;
  for (let i = 0; i < positions.length; i += 3) {
    far = Math.max(far, Math.hypot(positions[i] - toWorld[12], positions[i + 1] - toWorld[13], positions[i + 2] - toWorld[14]));
  }
  const viewProjection = multiply(perspective(yfov, aspect, far * 1e-4, far * 1.01 + 1e-3), invertRigid(toWorld));

  // The maps, as float textures (texelFetch only: no float filtering needed).
  const envTextures = [];
  for (let i = 0; i < info.maps.length; ++i) {
    const r = await fetch('/env.bin?map=' + i);
    const rgb = new Float32Array(await r.arrayBuffer());
    const [w, h] = info.env_sizes[i];
    const rgba = new Float32Array(w * h * 4);
    for (let p = 0; p < w * h; ++p) { rgba[4 * p] = rgb[3 * p]; rgba[4 * p + 1] = rgb[3 * p + 1]; rgba[4 * p + 2] = rgb[3 * p + 2]; rgba[4 * p + 3] = 1; }
    const t = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, t);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA32F, w, h, 0, gl.RGBA, gl.FLOAT, rgba);
    for (const p of [gl.TEXTURE_MIN_FILTER, gl.TEXTURE_MAG_FILTER]) gl.texParameteri(gl.TEXTURE_2D, p, gl.NEAREST);
    envTextures.push(t);
  }

  // The sample target, s × s per pixel.
  const target = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, target);
  gl.texImage2D(gl.TEXTURE_2D, 0, floatTarget ? gl.RGBA32F : gl.RGBA8, width * factor, height * factor, 0, gl.RGBA,
    floatTarget ? gl.FLOAT : gl.UNSIGNED_BYTE, null);
  for (const p of [gl.TEXTURE_MIN_FILTER, gl.TEXTURE_MAG_FILTER]) gl.texParameteri(gl.TEXTURE_2D, p, gl.NEAREST);
  const depth = gl.createRenderbuffer();
  gl.bindRenderbuffer(gl.RENDERBUFFER, depth);
  gl.renderbufferStorage(gl.RENDERBUFFER, gl.DEPTH_COMPONENT24, width * factor, height * factor);
  const fbo = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, target, 0);
  gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, depth);
  const emptyVao = gl.createVertexArray();
  const rotation3 = [toWorld[0], toWorld[1], toWorld[2], toWorld[4], toWorld[5], toWorld[6], toWorld[8], toWorld[9], toWorld[10]];
  $('mode').textContent = `WebGL2 · ${info.vertices} vertices · ${prt.basis} · ${floatTarget ? 'float' : '8-bit'} target · 2×2 samples`;

  const render = () => {
    const t0 = performance.now();
    const s = view.state;
    const n2 = prt.coefficients;
    const rotated = rotateSh(info.sh[s.map], prt.order, s.rotate);
    const lighting = new Float32Array(48);
    for (let c = 0; c < 3; ++c) for (let j = 0; j < n2; ++j) lighting[c * n2 + j] = rotated[j][c];

    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    gl.viewport(0, 0, width * factor, height * factor);
    gl.disable(gl.DEPTH_TEST);
    gl.useProgram(programs.background);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, envTextures[s.map]);
    gl.uniform1i(gl.getUniformLocation(programs.background, 'env'), 0);
    gl.uniformMatrix3fv(gl.getUniformLocation(programs.background, 'toWorld'), false, rotation3);
    gl.uniform2f(gl.getUniformLocation(programs.background, 'size'), width * factor, height * factor);
    gl.uniform1f(gl.getUniformLocation(programs.background, 'tanHalf'), Math.tan(yfov / 2));
    gl.uniform1f(gl.getUniformLocation(programs.background, 'aspect'), aspect);
    gl.uniform1f(gl.getUniformLocation(programs.background, 'uShift'), ((s.rotate / 360) % 1 + 1) % 1);
    gl.bindVertexArray(emptyVao);
    gl.drawArrays(gl.TRIANGLES, 0, 3);

    gl.clear(gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.useProgram(programs.scene);
    gl.uniformMatrix4fv(gl.getUniformLocation(programs.scene, 'viewProjection'), false, viewProjection);
    gl.uniform1fv(gl.getUniformLocation(programs.scene, 'lighting'), lighting);
    gl.uniform1i(gl.getUniformLocation(programs.scene, 'floats'), 3 * n2);
    gl.uniform1i(gl.getUniformLocation(programs.scene, 'coefficients'), n2);
    gl.uniform1i(gl.getUniformLocation(programs.scene, 'albedoApplied'), prt.albedo_applied ? 1 : 0);
    gl.bindVertexArray(vao);
    gl.drawElements(gl.TRIANGLES, indices.length, gl.UNSIGNED_INT, 0);

    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.viewport(0, 0, width, height);
    gl.disable(gl.DEPTH_TEST);
    gl.useProgram(programs.resolve);
    gl.bindTexture(gl.TEXTURE_2D, target);
    gl.uniform1i(gl.getUniformLocation(programs.resolve, 'samples'), 0);
    gl.uniform1i(gl.getUniformLocation(programs.resolve, 'factor'), factor);
    gl.uniform1f(gl.getUniformLocation(programs.resolve, 'scale'), Math.pow(2, s.exposure));
    gl.bindVertexArray(emptyVao);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.finish();
    return performance.now() - t0;
  };

  for (;;) {
    const wanted = key();
    const ms = render();
    view.shown = wanted;
    recordFrame(ms);
    await new Promise((r) => requestAnimationFrame(r));
    if (spinning()) animate();
    else if (key() === wanted) await changed();
  }
}

// ---- controls ---------------------------------------------------------------------------

function pointerControls(canvas) {
  let last = null;
  canvas.addEventListener('pointerdown', (e) => { last = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
  canvas.addEventListener('pointerup', () => { last = null; });
  canvas.addEventListener('pointermove', (e) => {
    if (!last) return;
    const [dx, dy] = [e.clientX - last[0], e.clientY - last[1]];
    last = [e.clientX, e.clientY];
    const s = view.state;
    if (view.info.mode === 'dtit') {
      const [lo, hi] = view.info.bounds;
      const extent = Math.max(hi[0] - lo[0], hi[2] - lo[2]);
      if (e.shiftKey) {
        const a = s.aim || view.info.lights[0].direction;
        const yaw = Math.atan2(a[0], -a[2]) + dx * 0.01;
        const pitch = Math.max(-1.5, Math.min(1.5, Math.asin(Math.max(-1, Math.min(1, a[1]))) - dy * 0.01));
        s.aim = [Math.sin(yaw) * Math.cos(pitch), Math.sin(pitch), -Math.cos(yaw) * Math.cos(pitch)];
      } else {
        const p = (s.light || view.info.lights[0].position).slice();
        p[0] += dx * extent / 512; p[2] += dy * extent / 512;
        s.light = p;
      }
    } else {
      s.rotate = ((s.rotate + dx * 0.5) % 360 + 360) % 360;
    }
    syncControls();
    wake();
  });
}

async function main() {
  try {
    const info = await (await fetch('/info.json')).json();
    view.info = info;
    $('what').textContent = info.model;
    const select = $('map');
    info.maps.forEach((name, i) => { const o = document.createElement('option'); o.value = String(i); o.textContent = name; select.appendChild(o); });
    select.addEventListener('change', () => view.set({ map: Number(select.value) }));
    $('exposure').addEventListener('input', () => view.set({ exposure: Number($('exposure').value) }));
    $('spin').addEventListener('change', wake);
    $('orbit').addEventListener('change', wake);
    if (info.terms) {
      $('termsBox').classList.remove('hidden');
      $('terms').max = String(info.terms.max);
      view.state.terms = Math.min(200, info.terms.max);
      $('terms').addEventListener('input', () => view.set({ terms: Number($('terms').value) }));
    }
    if (info.mode === 'dtit') {
      $('mapBox').classList.add('hidden');
      $('rotateBox').classList.add('hidden');
      $('lightBox').classList.remove('hidden');
      view.state.light = info.lights[0].position.slice();
    }
    syncControls();
    view.ready = true;
    if (info.mode === 'vertices') {
      pointerControls($('frame3d'));
      await drawVertices();
    } else {
      pointerControls($('frame2d'));
      $('mode').textContent = `server relight · ${info.width}×${info.height} · ${info.kind}`;
      await streamFrames();
    }
  } catch (e) {
    status(String(e && e.stack || e));
  }
}
main();
