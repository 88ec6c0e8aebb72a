// Real-time preview of the animation, played by the page from
// results/preview.json + results/texture.png (format: docs/studio-api.md):
// each frame, vertex v moves to sum_b w_b (T_b v), then by `view` into output
// pixels; its depth is sum_b w_b z_b with z_b = s_b |jointDepth[child of b]|
// (s_b = -1 when a joint of the bone's limb has a negative depth); larger z is
// nearer. Drawn as texture-mapped triangles with a depth buffer: WebGL when
// available, else a software rasterizer (canvas 2D ImageData + z-buffer).

function parseBackground(bg) {
  if (!bg || bg === 'transparent') return null;
  if (bg === 'white') return [255, 255, 255];
  if (bg === 'black') return [0, 0, 0];
  const m = /^#?([0-9a-f]{6})$/i.exec(bg);
  if (m) { const v = parseInt(m[1], 16); return [(v >> 16) & 255, (v >> 8) & 255, v & 255]; }
  return null;
}

// ---------------------------------------------------------------------------
// Software renderer: z-buffer (strictly larger z wins, so on equal z the lower
// triangle index stays in front), samples on texels with alpha 0 discarded,
// bilinear premultiplied texture lookup, 2x2 supersampling for small outputs.

class SoftwareRenderer {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    this.kind = 'software';
  }

  setup(P, texData, texImage, scale = 1) {
    // drawn at the size it is shown (scale), at most 640 px on the longest
    // side, 2x2 samples per pixel when that stays cheap
    this.k = Math.min(scale, 640 / Math.max(P.output.width, P.output.height));
    const W = Math.max(1, Math.round(P.output.width * this.k)), H = Math.max(1, Math.round(P.output.height * this.k));
    this.W = W; this.H = H;
    this.ss = W * H <= 200000 ? 2 : 1;
    this.SW = W * this.ss; this.SH = H * this.ss;
    this.canvas.width = W; this.canvas.height = H;
    this.work = document.createElement('canvas');
    this.work.width = this.SW; this.work.height = this.SH;
    this.wctx = this.work.getContext('2d');
    this.img = this.wctx.createImageData(this.SW, this.SH);
    this.zbuf = new Float32Array(this.SW * this.SH);
    this.cbuf = new Float32Array(this.SW * this.SH * 4);
    // texture: premultiplied float RGBA + straight alpha
    const tw = texData.width, th = texData.height, src = texData.data;
    this.tw = tw; this.th = th;
    this.talpha = new Uint8Array(tw * th);
    this.tex = new Float32Array(tw * th * 4);
    for (let i = 0; i < tw * th; i++) {
      const a = src[i * 4 + 3];
      this.talpha[i] = a;
      const f = a / 255;
      this.tex[i * 4] = src[i * 4] * f;
      this.tex[i * 4 + 1] = src[i * 4 + 1] * f;
      this.tex[i * 4 + 2] = src[i * 4 + 2] * f;
      this.tex[i * 4 + 3] = a;
    }
    // when the view shrinks the texture by r >= 2 per sample, colours come
    // from a 2^L times smaller box-filtered copy (L = floor(log2 r)), so a big
    // sketch does not alias
    const [va, vb, , vd, ve] = P.view;
    const r = 1 / (Math.sqrt(Math.abs(va * ve - vb * vd)) * this.k * this.ss || 1);
    const L = r >= 2 ? Math.min(6, Math.floor(Math.log2(r))) : 0;
    let lt = this.tex, lw = tw, lh = th;
    for (let l = 0; l < L && lw > 1 && lh > 1; l++) {
      const nw = Math.ceil(lw / 2), nh = Math.ceil(lh / 2), nt = new Float32Array(nw * nh * 4);
      for (let y = 0; y < nh; y++) for (let x = 0; x < nw; x++) {
        let n = 0; const o = (y * nw + x) * 4;
        for (let dy = 0; dy < 2; dy++) for (let dx = 0; dx < 2; dx++) {
          const sx = 2 * x + dx, sy = 2 * y + dy;
          if (sx >= lw || sy >= lh) continue;
          const s = (sy * lw + sx) * 4;
          nt[o] += lt[s]; nt[o + 1] += lt[s + 1]; nt[o + 2] += lt[s + 2]; nt[o + 3] += lt[s + 3]; n++;
        }
        nt[o] /= n; nt[o + 1] /= n; nt[o + 2] /= n; nt[o + 3] /= n;
      }
      lt = nt; lw = nw; lh = nh;
    }
    this.ctex = lt; this.cw = lw; this.ch = lh; this.cscale = lw / tw;
    this.faces = P.faces;
    this.uv = P.vertices;
  }

  draw(pos, z, bg) {
    const { SW, SH, zbuf, cbuf, talpha, tw, th } = this;
    const tex = this.ctex, cw = this.cw, ch = this.ch, cs = this.cscale;
    const ss = this.ss * this.k;
    zbuf.fill(-Infinity);
    cbuf.fill(0);
    const uv = this.uv;
    for (const f of this.faces) {
      let i0 = f[0], i1 = f[1], i2 = f[2];
      let x0 = pos[2 * i0] * ss, y0 = pos[2 * i0 + 1] * ss;
      let x1 = pos[2 * i1] * ss, y1 = pos[2 * i1 + 1] * ss;
      let x2 = pos[2 * i2] * ss, y2 = pos[2 * i2 + 1] * ss;
      let area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
      if (!(Math.abs(area) > 1e-9)) continue;
      if (area < 0) { // make the edge functions positive inside
        let t = x1; x1 = x2; x2 = t; t = y1; y1 = y2; y2 = t; t = i1; i1 = i2; i2 = t; area = -area;
      }
      const minX = Math.max(0, Math.floor(Math.min(x0, x1, x2))), maxX = Math.min(SW - 1, Math.ceil(Math.max(x0, x1, x2)));
      const minY = Math.max(0, Math.floor(Math.min(y0, y1, y2))), maxY = Math.min(SH - 1, Math.ceil(Math.max(y0, y1, y2)));
      if (minX > maxX || minY > maxY) continue;
      const inv = 1 / area;
      const z0 = z[i0], z1 = z[i1], z2 = z[i2];
      const u0 = uv[i0][0], v0 = uv[i0][1], u1 = uv[i1][0], v1 = uv[i1][1], u2 = uv[i2][0], v2 = uv[i2][1];
      // edge function e_k(x, y) = A_k x + B_k y + C_k, for the edge opposite vertex k
      const A0 = y1 - y2, B0 = x2 - x1, C0 = x1 * y2 - x2 * y1;
      const A1 = y2 - y0, B1 = x0 - x2, C1 = x2 * y0 - x0 * y2;
      const A2 = y0 - y1, B2 = x1 - x0, C2 = x0 * y1 - x1 * y0;
      // top-left rule: on an edge, keep the sample only for top or left edges
      const tl0 = A0 > 0 || (A0 === 0 && B0 < 0), tl1 = A1 > 0 || (A1 === 0 && B1 < 0), tl2 = A2 > 0 || (A2 === 0 && B2 < 0);
      for (let py = minY; py <= maxY; py++) {
        const cy = py + 0.5;
        let cx = minX + 0.5;
        let e0 = A0 * cx + B0 * cy + C0, e1 = A1 * cx + B1 * cy + C1, e2 = A2 * cx + B2 * cy + C2;
        let row = py * SW + minX;
        for (let px = minX; px <= maxX; px++, row++, e0 += A0, e1 += A1, e2 += A2) {
          if (e0 < 0 || e1 < 0 || e2 < 0) continue;
          if ((e0 === 0 && !tl0) || (e1 === 0 && !tl1) || (e2 === 0 && !tl2)) continue;
          const b0 = e0 * inv, b1 = e1 * inv, b2 = 1 - b0 - b1;
          const zz = b0 * z0 + b1 * z1 + b2 * z2;
          if (!(zz > zbuf[row])) continue;
          let u = b0 * u0 + b1 * u1 + b2 * u2, v = b0 * v0 + b1 * v1 + b2 * v2;
          // nearest texel: transparency test
          let nx = Math.floor(u), ny = Math.floor(v);
          if (nx < 0) nx = 0; else if (nx >= tw) nx = tw - 1;
          if (ny < 0) ny = 0; else if (ny >= th) ny = th - 1;
          if (talpha[ny * tw + nx] === 0) continue;
          // bilinear (texel centres at +0.5) in the colour level, clamped to the edge
          u = u * cs - 0.5; v = v * cs - 0.5;
          const fx = Math.floor(u), fy = Math.floor(v);
          const ax = u - fx, ay = v - fy;
          let xa = fx, xb = fx + 1, ya = fy, yb = fy + 1;
          if (xa < 0) xa = 0; else if (xa >= cw) xa = cw - 1;
          if (xb < 0) xb = 0; else if (xb >= cw) xb = cw - 1;
          if (ya < 0) ya = 0; else if (ya >= ch) ya = ch - 1;
          if (yb < 0) yb = 0; else if (yb >= ch) yb = ch - 1;
          const p00 = (ya * cw + xa) * 4, p10 = (ya * cw + xb) * 4, p01 = (yb * cw + xa) * 4, p11 = (yb * cw + xb) * 4;
          const w00 = (1 - ax) * (1 - ay), w10 = ax * (1 - ay), w01 = (1 - ax) * ay, w11 = ax * ay;
          const o = row * 4;
          cbuf[o] = tex[p00] * w00 + tex[p10] * w10 + tex[p01] * w01 + tex[p11] * w11;
          cbuf[o + 1] = tex[p00 + 1] * w00 + tex[p10 + 1] * w10 + tex[p01 + 1] * w01 + tex[p11 + 1] * w11;
          cbuf[o + 2] = tex[p00 + 2] * w00 + tex[p10 + 2] * w10 + tex[p01 + 2] * w01 + tex[p11 + 2] * w11;
          cbuf[o + 3] = tex[p00 + 3] * w00 + tex[p10 + 3] * w10 + tex[p01 + 3] * w01 + tex[p11 + 3] * w11;
          zbuf[row] = zz;
        }
      }
    }
    // resolve: over the background colour, or straight alpha when transparent
    const out = this.img.data;
    const n = SW * SH;
    if (bg) {
      for (let i = 0, o = 0; i < n; i++, o += 4) {
        const a = cbuf[o + 3] / 255, k = 1 - a;
        out[o] = cbuf[o] + bg[0] * k; out[o + 1] = cbuf[o + 1] + bg[1] * k; out[o + 2] = cbuf[o + 2] + bg[2] * k; out[o + 3] = 255;
      }
    } else {
      for (let i = 0, o = 0; i < n; i++, o += 4) {
        const a = cbuf[o + 3];
        if (a <= 0) { out[o] = out[o + 1] = out[o + 2] = out[o + 3] = 0; continue; }
        const k = 255 / a;
        out[o] = cbuf[o] * k; out[o + 1] = cbuf[o + 1] * k; out[o + 2] = cbuf[o + 2] * k; out[o + 3] = a;
      }
    }
    this.wctx.putImageData(this.img, 0, 0);
    const c = this.ctx;
    c.setTransform(1, 0, 0, 1, 0, 0);
    c.clearRect(0, 0, this.W, this.H);
    c.imageSmoothingEnabled = true;
    c.imageSmoothingQuality = 'high';
    c.drawImage(this.work, 0, 0, this.W, this.H);
  }
}

// ---------------------------------------------------------------------------
// WebGL renderer: the same triangles with a depth buffer (LESS on -z in
// triangle order, so on equal z the first triangle stays in front).

const VS = `
attribute vec2 aPos; attribute float aZ; attribute vec2 aUV;
uniform vec2 uSize; uniform float uZScale;
varying vec2 vUV;
void main() {
  vUV = aUV;
  gl_Position = vec4(aPos.x / uSize.x * 2.0 - 1.0, 1.0 - aPos.y / uSize.y * 2.0, clamp(-aZ * uZScale, -0.999, 0.999), 1.0);
}`;
const FS = `
precision mediump float;
uniform sampler2D uTex; uniform sampler2D uNearest;
varying vec2 vUV;
void main() {
  if (texture2D(uNearest, vUV).a <= 0.0) discard;
  gl_FragColor = texture2D(uTex, vUV);
}`;

class WebGLRenderer {
  static create(canvas) {
    let gl = null;
    try {
      const o = { alpha: true, depth: true, antialias: true, premultipliedAlpha: true, preserveDrawingBuffer: true, failIfMajorPerformanceCaveat: false };
      gl = canvas.getContext('webgl', o) || canvas.getContext('experimental-webgl', o);
    } catch (e) { gl = null; }
    if (!gl) return null;
    try { return new WebGLRenderer(canvas, gl); } catch (e) { console.warn('WebGL preview unavailable:', e); return null; }
  }

  constructor(canvas, gl) {
    this.canvas = canvas; this.gl = gl; this.kind = 'webgl';
    const sh = (type, src) => {
      const s = gl.createShader(type); gl.shaderSource(s, src); gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      return s;
    };
    const p = gl.createProgram();
    gl.attachShader(p, sh(gl.VERTEX_SHADER, VS)); gl.attachShader(p, sh(gl.FRAGMENT_SHADER, FS));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    this.prog = p;
    this.loc = {
      aPos: gl.getAttribLocation(p, 'aPos'), aZ: gl.getAttribLocation(p, 'aZ'), aUV: gl.getAttribLocation(p, 'aUV'),
      uSize: gl.getUniformLocation(p, 'uSize'), uZScale: gl.getUniformLocation(p, 'uZScale'),
      uTex: gl.getUniformLocation(p, 'uTex'), uNearest: gl.getUniformLocation(p, 'uNearest'),
    };
    this.bufPos = gl.createBuffer(); this.bufZ = gl.createBuffer(); this.bufUV = gl.createBuffer();
  }

  _texture(image, filter, mip = false) {
    const gl = this.gl;
    const t = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, t);
    gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, true);
    let src = image, minFilter = filter;
    if (mip) {
      // WebGL 1 mipmaps need power-of-two sizes: a resized copy (texture
      // coordinates are normalised, so the size does not matter to them)
      const max = Math.min(4096, gl.getParameter(gl.MAX_TEXTURE_SIZE));
      const pot = (n) => Math.min(max, 2 ** Math.ceil(Math.log2(Math.max(1, n))));
      const c = document.createElement('canvas');
      c.width = pot(image.naturalWidth || image.width); c.height = pot(image.naturalHeight || image.height);
      const cx = c.getContext('2d');
      cx.imageSmoothingQuality = 'high';
      cx.drawImage(image, 0, 0, c.width, c.height);
      src = c;
      minFilter = gl.LINEAR_MIPMAP_LINEAR;
    }
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, gl.RGBA, gl.UNSIGNED_BYTE, src);
    if (mip) gl.generateMipmap(gl.TEXTURE_2D);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, minFilter);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, filter);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    return t;
  }

  release() {
    const gl = this.gl;
    for (const t of [this.tex, this.texN]) if (t) gl.deleteTexture(t);
    this.tex = this.texN = null;
    const ext = gl.getExtension('WEBGL_lose_context');
    if (ext) ext.loseContext();
  }

  setup(P, texData, texImage, scale = 1) {
    const gl = this.gl;
    for (const t of [this.tex, this.texN]) if (t) gl.deleteTexture(t);
    // canvas at the size it is shown (scale); positions stay in output px
    this.OW = P.output.width; this.OH = P.output.height;
    const mx = gl.getParameter(gl.MAX_VIEWPORT_DIMS);
    const ks = Math.min(scale, mx[0] / this.OW, mx[1] / this.OH, 4096 / Math.max(this.OW, this.OH));
    this.W = Math.max(1, Math.round(this.OW * ks)); this.H = Math.max(1, Math.round(this.OH * ks));
    this.canvas.width = this.W; this.canvas.height = this.H;
    this.tex = this._texture(texImage, gl.LINEAR, true);
    this.texN = this._texture(texImage, gl.NEAREST);
    this.faces = P.faces;
    const n = P.faces.length * 3;
    this.n = n;
    this.pos = new Float32Array(n * 2);
    this.z = new Float32Array(n);
    const uv = new Float32Array(n * 2);
    const tw = P.texture.width, th = P.texture.height;
    let k = 0;
    for (const f of P.faces) for (const i of f) { uv[k++] = P.vertices[i][0] / tw; uv[k++] = P.vertices[i][1] / th; }
    gl.bindBuffer(gl.ARRAY_BUFFER, this.bufUV);
    gl.bufferData(gl.ARRAY_BUFFER, uv, gl.STATIC_DRAW);
  }

  draw(pos, z, bg, zScale) {
    const gl = this.gl, L = this.loc;
    let k = 0, m = 0;
    for (const f of this.faces) for (const i of f) { this.pos[k++] = pos[2 * i]; this.pos[k++] = pos[2 * i + 1]; this.z[m++] = z[i]; }
    gl.viewport(0, 0, this.W, this.H);
    if (bg) gl.clearColor(bg[0] / 255, bg[1] / 255, bg[2] / 255, 1); else gl.clearColor(0, 0, 0, 0);
    gl.clearDepth(1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST); gl.depthFunc(gl.LESS); gl.depthMask(true);
    gl.enable(gl.BLEND); gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
    gl.useProgram(this.prog);
    gl.uniform2f(L.uSize, this.OW, this.OH);
    gl.uniform1f(L.uZScale, zScale);
    gl.activeTexture(gl.TEXTURE0); gl.bindTexture(gl.TEXTURE_2D, this.tex); gl.uniform1i(L.uTex, 0);
    gl.activeTexture(gl.TEXTURE1); gl.bindTexture(gl.TEXTURE_2D, this.texN); gl.uniform1i(L.uNearest, 1);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.bufPos); gl.bufferData(gl.ARRAY_BUFFER, this.pos, gl.DYNAMIC_DRAW);
    gl.enableVertexAttribArray(L.aPos); gl.vertexAttribPointer(L.aPos, 2, gl.FLOAT, false, 0, 0);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.bufZ); gl.bufferData(gl.ARRAY_BUFFER, this.z, gl.DYNAMIC_DRAW);
    gl.enableVertexAttribArray(L.aZ); gl.vertexAttribPointer(L.aZ, 1, gl.FLOAT, false, 0, 0);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.bufUV);
    gl.enableVertexAttribArray(L.aUV); gl.vertexAttribPointer(L.aUV, 2, gl.FLOAT, false, 0, 0);
    gl.drawArrays(gl.TRIANGLES, 0, this.n);
  }
}

// ---------------------------------------------------------------------------

export class Preview {
  /** stage: element the canvas is fitted into. onFrame(f) is called on every frame change. */
  constructor(stage, { onFrame = () => {}, onState = () => {} } = {}) {
    this.stage = stage;
    this.onFrame = onFrame;
    this.onState = onState;
    this.P = null;
    this.frame = 0;
    this.playing = false;
    this.speed = 1;
    this.loop = true;
    this.want = 'auto';   // auto | webgl | software
    this.bg = null;
    this._raf = 0;
    this._ro = new ResizeObserver(() => this._fit());
    this._ro.observe(stage);
  }

  get frames() { return this.P ? this.P.output.frames : 0; }
  get fps() { return this.P ? this.P.output.fps || 24 : 24; }
  get rendererKind() { return this.renderer ? this.renderer.kind : 'none'; }

  /** P: parsed preview.json; texImage: loaded texture.png <img>; background: 'transparent' | 'white' | '#rrggbb' */
  load(P, texImage, background) {
    this.pause();
    this.P = P;
    this.texImage = texImage;
    const c = document.createElement('canvas');
    c.width = P.texture.width || texImage.naturalWidth; c.height = P.texture.height || texImage.naturalHeight;
    const cx = c.getContext('2d');
    cx.drawImage(texImage, 0, 0, c.width, c.height);
    this.texData = cx.getImageData(0, 0, c.width, c.height);
    // sparse weights per vertex
    const V = P.vertices.length;
    this.wIdx = new Array(V); this.wVal = new Array(V);
    for (let i = 0; i < V; i++) {
      const row = P.weights[i] || [];
      const idx = [], val = [];
      for (let b = 0; b < row.length; b++) if (row[b] > 0) { idx.push(b); val.push(row[b]); }
      this.wIdx[i] = idx; this.wVal[i] = val;
    }
    this.pos = new Float32Array(V * 2);
    this.z = new Float32Array(V);
    this.serverDepth = P.jointDepth.slice();
    this.depth = P.jointDepth.slice();
    this.setBackground(background);
    this._updateDepth();
    this._makeRenderer();
    this.frame = Math.min(this.frame, this.frames - 1);
    if (this.frame < 0) this.frame = 0;
    this.render();
  }

  setBackground(bg) {
    this.bg = parseBackground(bg);
    this.stage.classList.toggle('transparent-bg', !this.bg);
    if (this.P) this.render();
  }

  setRenderer(kind) { this.want = kind; if (this.P) { this._makeRenderer(); this.render(); } }

  _makeRenderer() {
    const wantGl = this.want !== 'software';
    // keep a working renderer of the wanted kind (a page keeps few WebGL contexts)
    if (this.renderer && (this.renderer.kind === 'webgl') === wantGl) {
      this._setupScale = this._scale();
      this.renderer.setup(this.P, this.texData, this.texImage, this._setupScale);
      this._fit();
      this.onState();
      return;
    }
    if (this.renderer && this.renderer.release) this.renderer.release();
    if (this.canvas) this.canvas.remove();
    const fresh = () => {
      const c = document.createElement('canvas');
      c.className = 'preview-canvas';
      this.stage.appendChild(c);
      return c;
    };
    this.canvas = fresh();
    let r = wantGl ? WebGLRenderer.create(this.canvas) : null;
    if (!r) {
      if (wantGl) { this.canvas.remove(); this.canvas = fresh(); }  // a canvas that tried WebGL may not give 2D
      r = new SoftwareRenderer(this.canvas);
    }
    this._setupScale = this._scale();
    r.setup(this.P, this.texData, this.texImage, this._setupScale);
    this.renderer = r;
    this.canvas.dataset.renderer = r.kind;
    this._fit();
    this.onState();
  }

  /** Output px -> canvas px: the size the preview is shown at (device pixels), at least 1. */
  _scale() {
    const aw = this.stage.clientWidth, ah = this.stage.clientHeight;
    if (!this.P || aw < 10 || ah < 10) return 1;
    const s = Math.min(aw / this.P.output.width, ah / this.P.output.height) * (window.devicePixelRatio || 1);
    return Math.max(1, Math.min(4, s));
  }

  _fit() {
    if (!this.canvas || !this.P) return;
    const aw = this.stage.clientWidth, ah = this.stage.clientHeight;
    if (aw < 10 || ah < 10) return;
    const W = this.P.output.width, H = this.P.output.height;
    const s = Math.min(aw / W, ah / H);
    this.canvas.style.width = Math.floor(W * s) + 'px';
    this.canvas.style.height = Math.floor(H * s) + 'px';
    // re-draw at the new size when it changed by more than 15%
    const want = this._scale();
    if (this.renderer && this._setupScale && Math.abs(want / this._setupScale - 1) > 0.15) {
      clearTimeout(this._refit);
      this._refit = setTimeout(() => {
        this._setupScale = this._scale();
        this.renderer.setup(this.P, this.texData, this.texImage, this._setupScale);
        this.render();
      }, 120);
    }
  }

  /** Depth per joint (numbers); applied at once. */
  setJointDepth(j, d) { this.depth[j] = d; this._updateDepth(); this.render(); }
  resetDepth() { this.depth = this.serverDepth.slice(); this._updateDepth(); this.render(); }
  changedDepths() { return this.depth.map((d, j) => (d !== this.serverDepth[j] ? j : -1)).filter((j) => j >= 0); }

  _updateDepth() {
    const P = this.P;
    const B = P.bones.length;
    const zb = new Float64Array(B);
    for (let b = 0; b < B; b++) {
      const limb = (P.boneLimbJoints && P.boneLimbJoints[b]) || [P.bones[b][1]];
      const neg = limb.some((j) => this.depth[j] < 0);
      zb[b] = (neg ? -1 : 1) * Math.abs(this.depth[P.bones[b][1]]);
    }
    let maxAbs = 1;
    for (let i = 0; i < this.z.length; i++) {
      const idx = this.wIdx[i], val = this.wVal[i];
      let s = 0;
      for (let k = 0; k < idx.length; k++) s += val[k] * zb[idx[k]];
      this.z[i] = s;
      if (Math.abs(s) > maxAbs) maxAbs = Math.abs(s);
    }
    this.zScale = 1 / (maxAbs + 1);
  }

  _deform(f) {
    const P = this.P;
    const T = P.boneTransforms[Math.max(0, Math.min(P.boneTransforms.length - 1, f))];
    const [va, vb, vc, vd, ve, vf] = P.view;
    const V = P.vertices;
    for (let i = 0; i < V.length; i++) {
      const x = V[i][0], y = V[i][1];
      const idx = this.wIdx[i], val = this.wVal[i];
      let X = 0, Y = 0;
      for (let k = 0; k < idx.length; k++) {
        const t = T[idx[k]], w = val[k];
        X += w * (t[0] * x + t[1] * y + t[2]);
        Y += w * (t[3] * x + t[4] * y + t[5]);
      }
      if (idx.length === 0) { X = x; Y = y; }
      this.pos[2 * i] = va * X + vb * Y + vc;
      this.pos[2 * i + 1] = vd * X + ve * Y + vf;
    }
  }

  render() {
    if (!this.P || !this.renderer) return;
    this._deform(this.frame);
    this.renderer.draw(this.pos, this.z, this.bg, this.zScale);
  }

  setFrame(f) {
    if (!this.P) return;
    f = Math.max(0, Math.min(this.frames - 1, f | 0));
    this.frame = f;
    this._t = f;
    this.render();
    this.onFrame(f);
  }

  play() {
    if (!this.P || this.playing) return;
    if (this.frame >= this.frames - 1 && !this.loop) this.frame = 0;
    this.playing = true;
    this._t = this.frame;
    this._last = performance.now();
    const tick = (now) => {
      if (!this.playing) return;
      const dt = Math.min(0.25, (now - this._last) / 1000);
      this._last = now;
      this._t += dt * this.fps * this.speed;
      let f = Math.floor(this._t);
      if (f >= this.frames) {
        if (this.loop) { this._t -= this.frames * Math.floor(this._t / this.frames); f = Math.floor(this._t); }
        else { f = this.frames - 1; this.playing = false; this.onState(); }
      }
      if (f !== this.frame) { this.frame = f; this.render(); this.onFrame(f); }
      if (this.playing) this._raf = requestAnimationFrame(tick);
    };
    this._raf = requestAnimationFrame(tick);
    this.onState();
  }

  pause() {
    this.playing = false;
    cancelAnimationFrame(this._raf);
    this.onState();
  }

  toggle() { if (this.playing) this.pause(); else this.play(); }
}
