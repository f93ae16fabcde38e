// dcoupling view: the page's code (written for this project; no library, nothing fetched).
// The data comes inline: #dcv-meta (JSON) and base64 little-endian arrays (#dcv-times: float64
// frame times; #dcv-states: uint16 codes [frame][agent][channel], value = lo + code * step with
// #dcv-scales: float64 [agent][channel][lo, step], 65535 missing; #dcv-metric: float32 V or W).
// window.dcouplingView exposes the state the browser tests read (tests/viewer).
(function () {
  'use strict';
  const started = performance.now();
  const meta = JSON.parse(document.getElementById('dcv-meta').textContent);
  const $ = (id) => document.getElementById(id);

  function blob(id, Type) {
    const el = $('dcv-' + id);
    if (!el) return null;
    const text = atob(el.textContent.trim());
    el.textContent = '';
    const bytes = new Uint8Array(text.length);
    for (let i = 0; i < text.length; ++i) bytes[i] = text.charCodeAt(i);
    return new Type(bytes.buffer);
  }

  // ---- colours: agent k as in the static figures (8 colours), a ramp over the index beyond
  const PALETTE = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40],
                   [148, 103, 189], [140, 86, 75], [227, 119, 194], [23, 190, 207]];
  const RAMP_STEPS = 16;
  function rampColour(u) {  // blue -> green -> yellow -> red, u in [0, 1]
    const stops = [[49, 54, 149], [69, 117, 180], [116, 173, 209], [102, 189, 99], [254, 224, 50], [244, 109, 67], [165, 0, 38]];
    const x = Math.min(1, Math.max(0, u)) * (stops.length - 1);
    const i = Math.min(stops.length - 2, Math.floor(x)), f = x - i;
    return stops[i].map((c, j) => Math.round(c + f * (stops[i + 1][j] - c)));
  }
  const css = (c, a) => a === undefined ? 'rgb(' + c[0] + ',' + c[1] + ',' + c[2] + ')'
                                        : 'rgba(' + c[0] + ',' + c[1] + ',' + c[2] + ',' + a + ')';
  function fmt(v) {
    if (v === null || v === undefined || Number.isNaN(v)) return '-';
    if (typeof v === 'string') return v;
    const a = Math.abs(v);
    if (a !== 0 && (a < 1e-3 || a >= 1e5)) return v.toExponential(3);
    return String(Number(v.toPrecision(6)));
  }
  function niceStep(raw) {
    const p = Math.pow(10, Math.floor(Math.log10(raw)));
    for (const m of [1, 2, 5, 10]) if (m * p >= raw) return m * p;
    return 10 * p;
  }

  const canvas = $('dcv-canvas'), ctx = canvas.getContext('2d');
  const tip = $('dcv-tip'), info = $('dcv-info');
  const api = { ready: false, kind: meta.kind, meta: meta, drawCount: 0 };
  window.dcouplingView = api;
  $('dcv-title').textContent = meta.title || 'dcoupling';

  function sizeCanvas(c, context) {
    const r = c.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(r.width * dpr)), h = Math.max(1, Math.round(r.height * dpr));
    if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
    context.setTransform(dpr, 0, 0, dpr, 0, 0);
    return { w: r.width, h: r.height };
  }

  if (meta.kind === 'sweep') sweepPage(); else runPage();

  // =====================================================================================
  function runPage() {
    const n = meta.dimension, m = meta.agents, F = meta.frames;
    const channels = meta.channels, C = channels.length;
    const times = blob('times', Float64Array) || new Float64Array(0);
    const codes = blob('states', Uint16Array) || new Uint16Array(0);
    const scales = blob('scales', Float64Array) || new Float64Array(0);
    const metric = blob('metric', Float32Array);
    const decoded = performance.now();
    const estOffset = channels.indexOf('est_' + channels[0]);
    const headingChannel = channels.indexOf('heading');
    const metricWidth = meta.metric_per_agent ? m : 1;
    const fewAgents = m <= 16;
    const agentRgb = [];
    for (let k = 0; k < m; ++k)
      agentRgb.push(m <= 16 ? PALETTE[k % 8] : rampColour(Math.floor(k * RAMP_STEPS / m) / (RAMP_STEPS - 1)));
    const colourKeys = [];  // agents grouped by colour: one fill per colour
    { const map = new Map();
      for (let k = 0; k < m; ++k) { const key = css(agentRgb[k]); if (!map.has(key)) map.set(key, []); map.get(key).push(k); }
      for (const [key, list] of map) colourKeys.push({ colour: key, agents: list }); }
    const radius = m <= 16 ? 6 : m <= 200 ? 4 : 3;
    const axisNames = n <= 3 ? ['x', 'y', 'z'].slice(0, n) : Array.from({ length: n }, (_, i) => 'x' + (i + 1));
    const panes = n >= 3 ? [[0, 1], [0, 2]] : [[0, Math.min(1, n - 1)]];
    const duration = F > 1 ? times[F - 1] - times[0] : 1;

    const at = (f, k, c) => {
      const q = codes[(f * m + k) * C + c];
      if (q === 65535) return NaN;
      const s = 2 * (k * C + c);
      return scales[s] + q * scales[s + 1];
    };
    // While playing, the markers move between kept frames (state.alpha of the way to the next).
    const cur = (k, c) => {
      const f = state.frame, v = at(f, k, c);
      if (!(state.alpha > 0) || f + 1 >= F) return v;
      let d = at(f + 1, k, c) - v;
      if (c === headingChannel) d = ((d + 540) % 360) - 180;  // degrees: the short way round
      return v + state.alpha * d;
    };
    const state = { frame: 0, alpha: 0, t: F ? times[0] : 0, playing: false, speed: 1, scale: 1, centre: new Array(n).fill(0),
                    hover: -1, showEst: estOffset >= 0, showTrail: true, showShape: true };
    if (estOffset < 0) $('dcv-show-est').parentElement.classList.add('hidden');
    if (meta.task !== 'formation') $('dcv-show-shape').parentElement.classList.add('hidden');

    // ---- the scene's fixed points
    const anchors = Array.isArray(meta.anchors) ? meta.anchors : [];
    const targets = Array.isArray(meta.targets) ? meta.targets : [];
    const equilibria = Array.isArray(meta.equilibria) ? meta.equilibria : [];
    const waypoints = Array.isArray(meta.waypoints) ? meta.waypoints : [];
    const shapes = Array.isArray(meta.shapes) ? meta.shapes : [];
    const safety = typeof meta.safety_radius === 'number' && meta.safety_radius > 0 ? meta.safety_radius : 0;

    // ---- layout: one pane (2-D) or x-y beside x-z (3-D), sharing the scale and x
    let panesRect = [], stage = { w: 1, h: 1 };
    function layout() {
      stage = sizeCanvas(canvas, ctx);
      const gap = 16, margin = { l: 52, r: 12, t: 22, b: 34 };
      const w = (stage.w - gap * (panes.length - 1)) / panes.length;
      panesRect = panes.map((axes, i) => ({ axes: axes, x0: i * (w + gap) + margin.l, y0: margin.t,
                                            w: Math.max(10, w - margin.l - margin.r), h: Math.max(10, stage.h - margin.t - margin.b) }));
    }
    function toPixel(p, X, Y) {
      const r = panesRect[p], [a, b] = r.axes;
      return [r.x0 + r.w / 2 + (X - state.centre[a]) * state.scale, r.y0 + r.h / 2 - (Y - state.centre[b]) * state.scale];
    }
    function toWorld(p, px, py) {
      const r = panesRect[p], [a, b] = r.axes;
      return [state.centre[a] + (px - r.x0 - r.w / 2) / state.scale, state.centre[b] - (py - r.y0 - r.h / 2) / state.scale];
    }
    function paneAt(px, py) {
      for (let p = 0; p < panesRect.length; ++p) {
        const r = panesRect[p];
        if (px >= r.x0 && px <= r.x0 + r.w && py >= r.y0 && py <= r.y0 + r.h) return p;
      }
      return -1;
    }
    // Bounds over every frame, the scene points and the estimates (when shown).
    const lo = new Array(n).fill(Infinity), hi = new Array(n).fill(-Infinity);
    function grow(point) { if (!point) return; for (let i = 0; i < n; ++i) if (Number.isFinite(point[i])) { lo[i] = Math.min(lo[i], point[i]); hi[i] = Math.max(hi[i], point[i]); } }
    for (let k = 0; k < m; ++k) for (let i = 0; i < n; ++i) {  // each agent's own range, from its scale
      const s = 2 * (k * C + i);
      if (scales[s + 1] === 0 && at(0, k, i) !== scales[s]) continue;  // no value at all
      lo[i] = Math.min(lo[i], scales[s]); hi[i] = Math.max(hi[i], scales[s] + 65534 * scales[s + 1]);
    }
    anchors.forEach(grow); targets.forEach(grow); equilibria.forEach(grow);
    waypoints.forEach((w) => { if (Array.isArray(w)) w.forEach((p) => grow(p.target)); });
    function fit() {
      layout();
      let scale = Infinity;
      for (const r of panesRect) {
        const [a, b] = r.axes;
        const sa = Math.max(hi[a] - lo[a], 1e-9), sb = Math.max(hi[b] - lo[b], 1e-9);
        scale = Math.min(scale, r.w * 0.9 / sa, r.h * 0.9 / sb);
      }
      if (!Number.isFinite(scale) || scale <= 0) scale = 1;
      state.scale = scale;
      for (let i = 0; i < n; ++i) state.centre[i] = Number.isFinite(lo[i]) ? (lo[i] + hi[i]) / 2 : 0;
    }

    // ---- Kabsch: the target shape in force, moved rigidly onto the current positions (2-D closed form, 3-D Horn)
    function shapeAt(t) {
      let s = null;
      for (const sh of shapes) if (sh.t <= t + 1e-12 || s === null) s = sh;
      return s ? s.points : null;
    }
    function jacobiTopEigenvector(A) {  // symmetric 4 x 4
      const a = A.map((r) => r.slice()), V = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]];
      for (let sweep = 0; sweep < 50; ++sweep) {
        let off = 0;
        for (let p = 0; p < 4; ++p) for (let q = p + 1; q < 4; ++q) off += a[p][q] * a[p][q];
        if (off < 1e-30) break;
        for (let p = 0; p < 4; ++p) for (let q = p + 1; q < 4; ++q) {
          if (Math.abs(a[p][q]) < 1e-300) continue;
          const theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
          const t = Math.sign(theta || 1) / (Math.abs(theta) + Math.sqrt(theta * theta + 1));
          const c = 1 / Math.sqrt(t * t + 1), s = t * c;
          for (let k = 0; k < 4; ++k) { const akp = a[k][p], akq = a[k][q]; a[k][p] = c * akp - s * akq; a[k][q] = s * akp + c * akq; }
          for (let k = 0; k < 4; ++k) { const apk = a[p][k], aqk = a[q][k]; a[p][k] = c * apk - s * aqk; a[q][k] = s * apk + c * aqk; }
          for (let k = 0; k < 4; ++k) { const vkp = V[k][p], vkq = V[k][q]; V[k][p] = c * vkp - s * vkq; V[k][q] = s * vkp + c * vkq; }
        }
      }
      let best = 0;
      for (let i = 1; i < 4; ++i) if (a[i][i] > a[best][best]) best = i;
      return [V[0][best], V[1][best], V[2][best], V[3][best]];
    }
    function alignedShape(f) {
      const T = shapeAt(F ? times[f] : 0);
      if (!T || T.length !== m || (n !== 2 && n !== 3)) return null;
      const cx = new Array(n).fill(0), ct = new Array(n).fill(0);
      for (let k = 0; k < m; ++k) for (let i = 0; i < n; ++i) {
        const v = at(f, k, i); if (!Number.isFinite(v)) return null;
        cx[i] += v / m; ct[i] += T[k][i] / m;
      }
      const S = [[0, 0, 0], [0, 0, 0], [0, 0, 0]];  // S[i][j] = sum (T - ct)_i (X - cx)_j
      for (let k = 0; k < m; ++k) for (let i = 0; i < n; ++i) for (let j = 0; j < n; ++j)
        S[i][j] += (T[k][i] - ct[i]) * (at(f, k, j) - cx[j]);
      let R;
      if (n === 2) {
        const th = Math.atan2(S[0][1] - S[1][0], S[0][0] + S[1][1]);
        R = [[Math.cos(th), -Math.sin(th)], [Math.sin(th), Math.cos(th)]];
      } else {
        const [xx, xy, xz] = S[0], [yx, yy, yz] = S[1], [zx, zy, zz] = S[2];
        const N = [[xx + yy + zz, yz - zy, zx - xz, xy - yx],
                   [yz - zy, xx - yy - zz, xy + yx, zx + xz],
                   [zx - xz, xy + yx, -xx + yy - zz, yz + zy],
                   [xy - yx, zx + xz, yz + zy, -xx - yy + zz]];
        const [q0, qx, qy, qz] = jacobiTopEigenvector(N);
        R = [[q0 * q0 + qx * qx - qy * qy - qz * qz, 2 * (qx * qy - q0 * qz), 2 * (qx * qz + q0 * qy)],
             [2 * (qy * qx + q0 * qz), q0 * q0 - qx * qx + qy * qy - qz * qz, 2 * (qy * qz - q0 * qx)],
             [2 * (qz * qx - q0 * qy), 2 * (qz * qy + q0 * qx), q0 * q0 - qx * qx - qy * qy + qz * qz]];
      }
      return T.map((p) => cx.map((c, i) => { let v = c; for (let j = 0; j < n; ++j) v += R[i][j] * (p[j] - ct[j]); return v; }));
    }

    function targetInForce(k, t) {
      const w = waypoints[k];
      if (Array.isArray(w) && w.length) { let now = w[0]; for (const p of w) if (p.t <= t + 1e-12) now = p; return now.target; }
      return targets[k] || null;
    }

    // ---- drawing
    function drawGrid(p) {
      const r = panesRect[p], [a, b] = r.axes;
      ctx.fillStyle = '#fff'; ctx.fillRect(r.x0, r.y0, r.w, r.h);
      const [wx0, wy1] = toWorld(p, r.x0, r.y0), [wx1, wy0] = toWorld(p, r.x0 + r.w, r.y0 + r.h);
      const step = niceStep(Math.max((wx1 - wx0) / 8, (wy1 - wy0) / 6, 1e-12));
      ctx.strokeStyle = '#e6e6e6'; ctx.lineWidth = 1; ctx.fillStyle = '#555'; ctx.font = '11px system-ui, sans-serif';
      ctx.beginPath();
      ctx.textAlign = 'center'; ctx.textBaseline = 'top';
      for (let x = Math.ceil(wx0 / step) * step; x <= wx1; x += step) {
        const [px] = toPixel(p, x, 0); ctx.moveTo(px, r.y0); ctx.lineTo(px, r.y0 + r.h); ctx.fillText(fmt(x), px, r.y0 + r.h + 4);
      }
      ctx.textAlign = 'right'; ctx.textBaseline = 'middle';
      for (let y = Math.ceil(wy0 / step) * step; y <= wy1; y += step) {
        const [, py] = toPixel(p, 0, y); ctx.moveTo(r.x0, py); ctx.lineTo(r.x0 + r.w, py); ctx.fillText(fmt(y), r.x0 - 4, py);
      }
      ctx.stroke();
      ctx.strokeStyle = '#999'; ctx.strokeRect(r.x0 + 0.5, r.y0 + 0.5, r.w - 1, r.h - 1);
      ctx.fillStyle = '#333'; ctx.textAlign = 'center'; ctx.textBaseline = 'bottom'; ctx.font = '12px system-ui, sans-serif';
      ctx.fillText(axisNames[a] + '-' + axisNames[b] + (panes.length > 1 ? ' view' : ''), r.x0 + r.w / 2, r.y0 - 4);
      ctx.textBaseline = 'top'; ctx.fillText(axisNames[a], r.x0 + r.w / 2, r.y0 + r.h + 18);
      ctx.save(); ctx.translate(r.x0 - 40, r.y0 + r.h / 2); ctx.rotate(-Math.PI / 2); ctx.textBaseline = 'middle'; ctx.fillText(axisNames[b], 0, 0); ctx.restore();
    }
    function cross(x, y, s) { ctx.moveTo(x - s, y - s); ctx.lineTo(x + s, y + s); ctx.moveTo(x - s, y + s); ctx.lineTo(x + s, y - s); }
    function drawPane(p, f) {
      const r = panesRect[p], [a, b] = r.axes, t = F ? times[f] : 0;
      drawGrid(p);
      ctx.save();
      ctx.beginPath(); ctx.rect(r.x0, r.y0, r.w, r.h); ctx.clip();
      // safety radius around each agent
      if (safety) {
        ctx.strokeStyle = 'rgba(200,0,0,0.35)'; ctx.setLineDash([4, 3]); ctx.lineWidth = 1; ctx.beginPath();
        for (let k = 0; k < m; ++k) { const [x, y] = toPixel(p, cur(k, a), cur(k, b)); if (Number.isFinite(x + y)) { ctx.moveTo(x + safety * state.scale, y); ctx.arc(x, y, safety * state.scale, 0, 2 * Math.PI); } }
        ctx.stroke(); ctx.setLineDash([]);
      }
      // homing: waypoints, targets in force, predicted equilibria; anchors
      ctx.lineWidth = 1.5;
      for (let k = 0; k < waypoints.length; ++k) {
        const w = waypoints[k]; if (!Array.isArray(w)) continue;
        ctx.strokeStyle = fewAgents ? css(agentRgb[k], 0.6) : 'rgba(90,90,90,0.5)'; ctx.beginPath();
        for (const wp of w) { const [x, y] = toPixel(p, wp.target[a], wp.target[b]); ctx.rect(x - 4, y - 4, 8, 8); }
        ctx.stroke();
      }
      // targets (crosses) and predicted equilibria x* where they differ (dashed rings): one
      // path per agent for a few agents (their colours), one path for all otherwise
      const ringR = fewAgents ? 8 : 4;
      if (!fewAgents) { ctx.strokeStyle = 'rgba(60,60,60,0.7)'; ctx.lineWidth = 1.5; ctx.beginPath(); }
      for (let k = 0; k < m; ++k) {
        const target = targetInForce(k, t); if (!target) continue;
        const [x, y] = toPixel(p, target[a], target[b]);
        if (fewAgents) { ctx.strokeStyle = css(agentRgb[k]); ctx.lineWidth = 2; ctx.beginPath(); }
        cross(x, y, fewAgents ? 6 : 3);
        const eq = equilibria[k];
        if (eq && !(Array.isArray(waypoints[k]) && waypoints[k].length) && Math.hypot(eq[a] - target[a], eq[b] - target[b]) * state.scale > 2) {
          const [ex, ey] = toPixel(p, eq[a], eq[b]);
          if (fewAgents) { ctx.stroke(); ctx.setLineDash([3, 2]); ctx.lineWidth = 1.5; ctx.beginPath(); }
          ctx.moveTo(ex + ringR, ey); ctx.arc(ex, ey, ringR, 0, 2 * Math.PI);
        }
        if (fewAgents) { ctx.stroke(); ctx.setLineDash([]); }
      }
      if (!fewAgents) ctx.stroke();
      ctx.fillStyle = '#111';
      for (const an of anchors) {
        const [x, y] = toPixel(p, an[a], an[b]);
        ctx.beginPath(); ctx.moveTo(x, y - 8); ctx.lineTo(x + 7, y); ctx.lineTo(x, y + 8); ctx.lineTo(x - 7, y); ctx.closePath(); ctx.fill();
      }
      // formation: the target shape in force, aligned to the current positions
      if (state.showShape && shapes.length) {
        const shape = alignedShape(f);
        if (shape) {
          ctx.strokeStyle = '#555'; ctx.lineWidth = 1.2;
          if (m <= 30 && m > 2) {
            ctx.setLineDash([5, 4]); ctx.beginPath();
            shape.forEach((q, i) => { const [x, y] = toPixel(p, q[a], q[b]); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
            ctx.closePath(); ctx.stroke(); ctx.setLineDash([]);
          }
          ctx.beginPath();
          const s = m <= 30 ? 8 : 5;
          for (const q of shape) { const [x, y] = toPixel(p, q[a], q[b]); ctx.moveTo(x + s, y); ctx.arc(x, y, s, 0, 2 * Math.PI); }
          ctx.stroke();
        }
      }
      // trails: a faint whole path for small runs, a fading recent trail for every agent
      if (state.showTrail && f > 0) {
        if (fewAgents && m * F <= 200000) {
          ctx.lineWidth = 1;
          for (let k = 0; k < m; ++k) {
            ctx.strokeStyle = css(agentRgb[k], 0.22); ctx.beginPath();
            let started = false;
            for (let g = 0; g <= f; ++g) { const x = at(g, k, a), y = at(g, k, b); if (!Number.isFinite(x + y)) continue; const [px, py] = toPixel(p, x, y); if (started) ctx.lineTo(px, py); else { ctx.moveTo(px, py); started = true; } }
            ctx.stroke();
          }
        }
        // Many agents: fewer, longer segments (the trail's raster cost grows with its segments).
        const span = Math.max(1, Math.round(F * 0.08)), segments = Math.min(span, m > 200 ? 8 : 24), stride = Math.max(1, Math.floor(span / segments));
        const buckets = m > 200 ? 4 : 6;
        ctx.lineWidth = fewAgents ? 2.5 : 1.2;
        for (let bucket = 0; bucket < buckets; ++bucket) {
          const alpha = 0.75 * (1 - bucket / buckets);
          const from = Math.floor(bucket * segments / buckets), to = Math.floor((bucket + 1) * segments / buckets);
          const groups = fewAgents ? colourKeys : [{ colour: 'rgb(95,115,140)', agents: null }];
          for (const g of groups) {
            ctx.strokeStyle = g.colour; ctx.globalAlpha = alpha; ctx.beginPath();
            const list = g.agents || null, count = list ? list.length : m;
            for (let j = 0; j < count; ++j) {
              const k = list ? list[j] : j;
              for (let s = from; s < to; ++s) {
                const g1 = f - s * stride, g0 = Math.max(0, g1 - stride);
                if (g1 <= 0) break;
                const x0 = at(g0, k, a), y0 = at(g0, k, b), x1 = at(g1, k, a), y1 = at(g1, k, b);
                if (!Number.isFinite(x0 + y0 + x1 + y1)) continue;
                const [p0x, p0y] = toPixel(p, x0, y0), [p1x, p1y] = toPixel(p, x1, y1);
                ctx.moveTo(p1x, p1y); ctx.lineTo(p0x, p0y);
              }
            }
            ctx.stroke();
          }
        }
        ctx.globalAlpha = 1;
      }
      // estimates: hollow circles in the agent's colour (many agents: small hollow squares, cheaper to draw)
      if (state.showEst && estOffset >= 0) {
        ctx.lineWidth = m <= 200 ? 1.5 : 1;
        const e = radius - 1;
        for (const g of colourKeys) {
          ctx.strokeStyle = g.colour; ctx.beginPath();
          for (const k of g.agents) {
            const x = cur(k, estOffset + a), y = cur(k, estOffset + b); if (!Number.isFinite(x + y)) continue;
            const [px, py] = toPixel(p, x, y);
            if (m <= 200) { ctx.moveTo(px + e, py); ctx.arc(px, py, e, 0, 2 * Math.PI); } else ctx.rect(px - e, py - e, 2 * e, 2 * e);
          }
          ctx.stroke();
        }
      }
      // agents: filled discs, a heading mark for unicycles
      for (const g of colourKeys) {
        ctx.fillStyle = g.colour; ctx.beginPath();
        for (const k of g.agents) {
          const x = cur(k, a), y = cur(k, b); if (!Number.isFinite(x + y)) continue;
          const [px, py] = toPixel(p, x, y); ctx.moveTo(px + radius, py); ctx.arc(px, py, radius, 0, 2 * Math.PI);
        }
        ctx.fill();
      }
      if (headingChannel >= 0 && a === 0 && b === 1) {
        ctx.strokeStyle = '#111'; ctx.lineWidth = 1.5; ctx.beginPath();
        for (let k = 0; k < m; ++k) {
          const x = cur(k, 0), y = cur(k, 1), h = cur(k, headingChannel) * Math.PI / 180; if (!Number.isFinite(x + y + h)) continue;
          const [px, py] = toPixel(p, x, y), L = radius + 7;
          ctx.moveTo(px + Math.cos(h) * radius, py - Math.sin(h) * radius); ctx.lineTo(px + Math.cos(h) * L, py - Math.sin(h) * L);
        }
        ctx.stroke();
      }
      if (state.hover >= 0) {
        const x = cur(state.hover, a), y = cur(state.hover, b);
        if (Number.isFinite(x + y)) { const [px, py] = toPixel(p, x, y); ctx.strokeStyle = '#000'; ctx.lineWidth = 2; ctx.beginPath(); ctx.arc(px, py, radius + 4, 0, 2 * Math.PI); ctx.stroke(); }
      }
      ctx.restore();
    }
    function draw() {
      ctx.clearRect(0, 0, stage.w, stage.h);
      for (let p = 0; p < panesRect.length; ++p) drawPane(p, state.frame);
      drawChartCursor();
      api.drawCount++;
    }

    // ---- V(t) or W(t), drawn once into an offscreen canvas; the cursor follows the slider
    const chart = $('dcv-chart'), cctx = chart.getContext('2d');
    let chartImage = null, chartBox = null;
    const chartMargin = { l: 60, r: 16, t: 14, b: 26 };
    function chartGeometry() {
      const size = sizeCanvas(chart, cctx);
      let vmin = Infinity, vmax = -Infinity, vminPos = Infinity;
      if (metric) for (let i = 0; i < metric.length; ++i) { const v = metric[i]; if (!Number.isFinite(v)) continue; vmin = Math.min(vmin, v); vmax = Math.max(vmax, v); if (v > 0) vminPos = Math.min(vminPos, v); }
      const log = Number.isFinite(vminPos);
      let y0 = log ? Math.log10(vminPos) : vmin, y1 = log ? Math.log10(Math.max(vmax, vminPos)) : vmax;
      if (!Number.isFinite(y0) || !Number.isFinite(y1)) { y0 = 0; y1 = 1; }
      if (!(y1 > y0)) { y0 -= 1; y1 += 1; }
      const pad = 0.04 * (y1 - y0);
      return { w: size.w, h: size.h, log: log, y0: y0 - pad, y1: y1 + pad, t0: F ? times[0] : 0, t1: F > 1 ? times[F - 1] : 1 };
    }
    function chartX(t) { const b = chartBox; return chartMargin.l + (t - b.t0) / Math.max(b.t1 - b.t0, 1e-12) * (b.w - chartMargin.l - chartMargin.r); }
    function chartY(v) {
      const b = chartBox; const u = b.log ? (v > 0 ? Math.log10(v) : NaN) : v;
      return b.h - chartMargin.b - (u - b.y0) / (b.y1 - b.y0) * (b.h - chartMargin.t - chartMargin.b);
    }
    function renderChart() {
      chartBox = chartGeometry();
      const b = chartBox, off = document.createElement('canvas'), dpr = window.devicePixelRatio || 1;
      off.width = Math.max(1, Math.round(b.w * dpr)); off.height = Math.max(1, Math.round(b.h * dpr));
      const g = off.getContext('2d'); g.setTransform(dpr, 0, 0, dpr, 0, 0);
      g.fillStyle = '#fff'; g.fillRect(0, 0, b.w, b.h);
      g.strokeStyle = '#e6e6e6'; g.fillStyle = '#555'; g.font = '11px system-ui, sans-serif'; g.lineWidth = 1; g.beginPath();
      const tstep = niceStep((b.t1 - b.t0) / 10 || 1);
      g.textAlign = 'center'; g.textBaseline = 'top';
      for (let t = Math.ceil(b.t0 / tstep) * tstep; t <= b.t1 + 1e-9; t += tstep) { const x = chartX(t); g.moveTo(x, chartMargin.t); g.lineTo(x, b.h - chartMargin.b); g.fillText(fmt(t), x, b.h - chartMargin.b + 3); }
      g.textAlign = 'right'; g.textBaseline = 'middle';
      const ystep = b.log ? Math.max(1, Math.ceil((b.y1 - b.y0) / 5)) : niceStep((b.y1 - b.y0) / 4);
      for (let u = Math.ceil(b.y0 / ystep) * ystep; u <= b.y1; u += ystep) {
        const y = b.h - chartMargin.b - (u - b.y0) / (b.y1 - b.y0) * (b.h - chartMargin.t - chartMargin.b);
        g.moveTo(chartMargin.l, y); g.lineTo(b.w - chartMargin.r, y); g.fillText(b.log ? '1e' + Math.round(u) : fmt(u), chartMargin.l - 4, y);
      }
      g.stroke();
      g.strokeStyle = '#999'; g.strokeRect(chartMargin.l + 0.5, chartMargin.t + 0.5, b.w - chartMargin.l - chartMargin.r - 1, b.h - chartMargin.t - chartMargin.b - 1);
      g.save(); g.translate(14, (b.h - chartMargin.b + chartMargin.t) / 2); g.rotate(-Math.PI / 2); g.textAlign = 'center'; g.fillStyle = '#333'; g.font = '12px system-ui, sans-serif';
      g.fillText(meta.metric ? meta.metric + '(t)' + (b.log ? ', log scale' : '') : 'no metrics.csv', 0, 0); g.restore();
      if (metric) {
        g.save(); g.beginPath(); g.rect(chartMargin.l, chartMargin.t, b.w - chartMargin.l - chartMargin.r, b.h - chartMargin.t - chartMargin.b); g.clip();
        const line = (get, colour, width) => {
          g.strokeStyle = colour; g.lineWidth = width; g.beginPath(); let on = false;
          for (let f = 0; f < F; ++f) { const v = get(f), y = chartY(v); if (!Number.isFinite(y)) { on = false; continue; } const x = chartX(times[f]); if (on) g.lineTo(x, y); else { g.moveTo(x, y); on = true; } }
          g.stroke();
        };
        if (metricWidth === 1) line((f) => metric[f], css(PALETTE[0]), 2);
        else if (metricWidth <= 50) for (let k = 0; k < metricWidth; ++k) line((f) => metric[f * metricWidth + k], css(agentRgb[k]), 1.5);
        else {  // many agents: the band between the smallest and largest, and the median
          const low = new Float64Array(F), high = new Float64Array(F), mid = new Float64Array(F), row = new Float64Array(metricWidth);
          for (let f = 0; f < F; ++f) { for (let k = 0; k < metricWidth; ++k) row[k] = metric[f * metricWidth + k]; row.sort(); low[f] = row[0]; high[f] = row[metricWidth - 1]; mid[f] = row[metricWidth >> 1]; }
          g.fillStyle = 'rgba(31,119,180,0.18)'; g.beginPath();
          for (let f = 0; f < F; ++f) { const x = chartX(times[f]); const y = chartY(b.log ? Math.max(high[f], Math.pow(10, b.y0)) : high[f]); if (f) g.lineTo(x, y); else g.moveTo(x, y); }
          for (let f = F - 1; f >= 0; --f) { const x = chartX(times[f]); const y = chartY(b.log ? Math.max(low[f], Math.pow(10, b.y0)) : low[f]); g.lineTo(x, y); }
          g.closePath(); g.fill();
          line((f) => mid[f], css(PALETTE[0]), 2);
          g.fillStyle = '#333'; g.textAlign = 'left'; g.textBaseline = 'top'; g.fillText('median and range over ' + metricWidth + ' agents', chartMargin.l + 6, chartMargin.t + 4);
        }
        g.restore();
      }
      chartImage = off;
    }
    function drawChartCursor() {
      if (!chartImage) return;
      cctx.setTransform(1, 0, 0, 1, 0, 0); cctx.drawImage(chartImage, 0, 0);
      const dpr = window.devicePixelRatio || 1; cctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      if (!F) return;
      const x = chartX(times[state.frame]);
      cctx.strokeStyle = '#d62728'; cctx.lineWidth = 1.5; cctx.beginPath(); cctx.moveTo(x, chartMargin.t); cctx.lineTo(x, chartBox.h - chartMargin.b); cctx.stroke();
      if (metric) {
        const k = metricWidth === 1 ? 0 : (state.hover >= 0 ? state.hover : -1);
        if (k >= 0) { const y = chartY(metric[state.frame * metricWidth + k]); if (Number.isFinite(y)) { cctx.fillStyle = '#d62728'; cctx.beginPath(); cctx.arc(x, y, 4, 0, 2 * Math.PI); cctx.fill(); } }
      }
    }

    // ---- time
    const slider = $('dcv-slider'), label = $('dcv-time'), play = $('dcv-play');
    slider.max = String(Math.max(0, F - 1));
    function frameAtTime(t) {  // last frame with times[f] <= t
      let lo2 = 0, hi2 = F - 1;
      if (F === 0) return 0;
      if (t <= times[0]) return 0;
      while (lo2 < hi2) { const mid = (lo2 + hi2 + 1) >> 1; if (times[mid] <= t) lo2 = mid; else hi2 = mid - 1; }
      return lo2;
    }
    function setFrame(f, fromTime) {
      state.frame = Math.max(0, Math.min(F - 1, Math.round(f)));
      if (!fromTime) state.t = F ? times[state.frame] : 0;
      const next = state.frame + 1 < F ? times[state.frame + 1] : NaN;
      state.alpha = fromTime && next > times[state.frame] ? Math.min(1, Math.max(0, (state.t - times[state.frame]) / (next - times[state.frame]))) : 0;
      slider.value = String(state.frame);
      label.textContent = 't = ' + fmt(F ? times[state.frame] : 0) + ' / ' + fmt(F ? times[F - 1] : 0) + '  (frame ' + (state.frame + 1) + ' of ' + F + ')';
      draw();
      if (state.hover >= 0) showTip();
    }
    slider.addEventListener('input', () => { setFrame(Number(slider.value)); });
    let last = 0;
    function tick(now) {
      if (!state.playing) return;
      const dt = last ? (now - last) / 1000 : 0; last = now;
      state.t += dt * duration / 12 * state.speed;
      if (state.t >= times[F - 1]) { state.t = times[F - 1]; state.playing = false; play.textContent = 'Play'; }
      setFrame(frameAtTime(state.t), true);
      if (state.playing) requestAnimationFrame(tick);
    }
    function toggle() {
      if (F < 2) return;
      state.playing = !state.playing; play.textContent = state.playing ? 'Pause' : 'Play';
      if (state.playing) { if (state.frame >= F - 1) setFrame(0); last = 0; requestAnimationFrame(tick); }
    }
    play.addEventListener('click', toggle);
    $('dcv-speed').addEventListener('change', (e) => { state.speed = Number(e.target.value); });
    $('dcv-show-est').addEventListener('change', (e) => { state.showEst = e.target.checked; draw(); });
    $('dcv-show-trail').addEventListener('change', (e) => { state.showTrail = e.target.checked; draw(); });
    $('dcv-show-shape').addEventListener('change', (e) => { state.showShape = e.target.checked; draw(); });
    $('dcv-fit').addEventListener('click', () => { fit(); draw(); });
    document.addEventListener('keydown', (e) => {
      if (e.target.tagName === 'SELECT') return;
      if (e.key === ' ') { e.preventDefault(); toggle(); }
      else if (e.key === 'f') { fit(); draw(); }
      else if (e.target !== slider && (e.key === 'ArrowRight' || e.key === 'ArrowLeft')) setFrame(state.frame + (e.key === 'ArrowRight' ? 1 : -1));
    });
    const chartToTime = (e) => { const r = chart.getBoundingClientRect(); const b = chartBox; const u = (e.clientX - r.left - chartMargin.l) / (b.w - chartMargin.l - chartMargin.r); setFrame(frameAtTime(b.t0 + u * (b.t1 - b.t0))); };
    let chartDrag = false;
    chart.addEventListener('mousedown', (e) => { chartDrag = true; chartToTime(e); });
    window.addEventListener('mouseup', () => { chartDrag = false; });
    chart.addEventListener('mousemove', (e) => { if (chartDrag) chartToTime(e); });

    // ---- zoom, pan, hover
    let drag = null;
    canvas.addEventListener('wheel', (e) => {
      e.preventDefault();
      const r = canvas.getBoundingClientRect(), px = e.clientX - r.left, py = e.clientY - r.top, p = paneAt(px, py);
      if (p < 0) return;
      const [wx, wy] = toWorld(p, px, py), factor = Math.exp(-e.deltaY * 0.0015);
      state.scale *= factor;
      const [a, b] = panesRect[p].axes, [nx, ny] = toWorld(p, px, py);
      state.centre[a] += wx - nx; state.centre[b] += wy - ny;
      draw();
    }, { passive: false });
    canvas.addEventListener('mousedown', (e) => {
      const r = canvas.getBoundingClientRect(), p = paneAt(e.clientX - r.left, e.clientY - r.top);
      if (p >= 0) { drag = { p: p, x: e.clientX, y: e.clientY }; canvas.classList.add('dragging'); }
    });
    window.addEventListener('mouseup', () => { drag = null; canvas.classList.remove('dragging'); });
    function nearestAgent(px, py) {
      let best = -1, bestD = 12 * 12;
      for (let p = 0; p < panesRect.length; ++p) {
        const [a, b] = panesRect[p].axes;
        for (let k = 0; k < m; ++k) {
          const [x, y] = toPixel(p, at(state.frame, k, a), at(state.frame, k, b)), d = (x - px) * (x - px) + (y - py) * (y - py);
          if (d < bestD) { bestD = d; best = k; }
        }
      }
      return best;
    }
    let tipAt = [0, 0];
    function showTip() {
      const k = state.hover, f = state.frame;
      if (k < 0) { tip.hidden = true; return; }
      const pos = [], est = [];
      for (let i = 0; i < n; ++i) { pos.push(fmt(at(f, k, i))); if (estOffset >= 0) est.push(fmt(at(f, k, estOffset + i))); }
      let text = 'agent ' + k + '   t = ' + fmt(times[f]) + '\nposition (' + pos.join(', ') + ')';
      if (estOffset >= 0) text += '\nestimate (' + est.join(', ') + ')';
      if (headingChannel >= 0) text += '\nheading ' + fmt(at(f, k, headingChannel)) + ' deg';
      const target = meta.task === 'homing' ? targetInForce(k, times[f]) : null;
      if (target) text += '\ntarget (' + target.map(fmt).join(', ') + ')';
      if (metric) text += '\n' + meta.metric + ' = ' + fmt(metric[f * metricWidth + (metricWidth === 1 ? 0 : k)]);
      tip.textContent = text; tip.hidden = false;
      tip.style.left = Math.min(tipAt[0] + 14, stage.w - tip.offsetWidth - 4) + 'px'; tip.style.top = Math.max(0, tipAt[1] - tip.offsetHeight - 8) + 'px';
    }
    canvas.addEventListener('mousemove', (e) => {
      const r = canvas.getBoundingClientRect(), px = e.clientX - r.left, py = e.clientY - r.top;
      if (drag) {
        const [a, b] = panesRect[drag.p].axes;
        state.centre[a] -= (e.clientX - drag.x) / state.scale; state.centre[b] += (e.clientY - drag.y) / state.scale;
        drag.x = e.clientX; drag.y = e.clientY; draw(); return;
      }
      const k = nearestAgent(px, py); tipAt = [px, py];
      if (k !== state.hover) { state.hover = k; draw(); }
      showTip();
    });
    canvas.addEventListener('mouseleave', () => { if (state.hover >= 0) { state.hover = -1; tip.hidden = true; draw(); } });
    window.addEventListener('resize', () => { const keep = state.scale; layout(); state.scale = keep; renderChart(); draw(); });

    // ---- legend and the run's description
    const legend = [];
    const swatch = (html, text) => legend.push('<div>' + html + '<span>' + text + '</span></div>');
    swatch('<i style="background:' + css(agentRgb[0]) + ';border-radius:5px"></i>', 'agents (true position)' + (m > 16 ? ', coloured by index' : ''));
    if (estOffset >= 0) swatch('<i style="border:2px solid ' + css(agentRgb[0]) + ';border-radius:5px"></i>', meta.task === 'homing' ? 'estimate (anchor frame)' : 'distance-coupled estimate');
    if (anchors.length) swatch('<i style="background:#111;transform:rotate(45deg) scale(0.7)"></i>', 'anchors');
    if (targets.length) swatch('<b style="width:14px;text-align:center">&#x2715;</b>', waypoints.some(Array.isArray) ? 'target in force (squares: waypoints)' : 'targets x_eq');
    if (shapes.length) swatch('<i style="border:1px dashed #555"></i>', 'target formation, aligned (Kabsch)');
    if (headingChannel >= 0) swatch('<i style="border-top:2px solid #111;height:0"></i>', 'heading');
    if (safety) swatch('<i style="border:1px dashed #c00;border-radius:5px"></i>', 'safety radius ' + fmt(safety));
    $('dcv-legend').innerHTML = legend.join('');
    const statusBits = [meta.task + (meta.law ? ' (' + meta.law + ')' : ''), n + '-D', m + ' agent' + (m === 1 ? '' : 's'), meta.status];
    if (meta.agent_model && meta.agent_model.dynamics) statusBits.push(meta.agent_model.dynamics);
    $('dcv-status').textContent = statusBits.filter(Boolean).join(' · ');
    info.textContent = (meta.scenario ? 'scenario ' + meta.scenario + '; ' : '') + F + ' frames' +
      (meta.recorded_steps > F ? ' (thinned evenly from ' + meta.recorded_steps + ' recorded steps)' : '') +
      '. Drag to pan, wheel to zoom, hover an agent for its numbers, click or drag the chart to move in time; space plays.';

    // ---- the test and benchmark hooks
    Object.defineProperty(api, 'frame', { get: () => state.frame });
    Object.defineProperty(api, 'playing', { get: () => state.playing });
    Object.assign(api, {
      frames: F, agents: m, dimension: n, panes: panes.length,
      time: (f) => times[f === undefined ? state.frame : f],
      setFrame: (f) => setFrame(f),
      position: (k, f) => { const q = []; for (let i = 0; i < n; ++i) q.push(at(f === undefined ? state.frame : f, k, i)); return q; },
      estimate: (k, f) => { if (estOffset < 0) return null; const q = []; for (let i = 0; i < n; ++i) q.push(at(f === undefined ? state.frame : f, k, estOffset + i)); return q; },
      worldToPixel: (p, x, y) => { const r = canvas.getBoundingClientRect(), [px, py] = toPixel(p, x, y); return [r.left + px, r.top + py]; },
      paneAxes: (p) => panesRect[p].axes.slice(),
      agentColour: (k) => agentRgb[k].slice(),
      markerRadius: radius,
      alignedShape: (f) => alignedShape(f === undefined ? state.frame : f),
      metricAt: (f, k) => metric ? metric[f * metricWidth + (k || 0)] : null,
      play: () => { if (!state.playing) toggle(); }, pause: () => { if (state.playing) toggle(); },
      benchDraw: (count) => { const t0 = performance.now(); for (let i = 0; i < count; ++i) { state.frame = (state.frame + 1) % Math.max(1, F); draw(); } return (performance.now() - t0) / count; },
    });
    fit(); renderChart();
    const prepared = performance.now();
    setFrame(0);
    api.readyAt = performance.now();  // since navigation start: what bench/viewer.py reports
    api.timings = { scriptStart: started, decodeMs: decoded - started, prepareMs: prepared - decoded, firstDrawMs: api.readyAt - prepared };
    api.ready = true;
  }

  // =====================================================================================
  function sweepPage() {
    document.body.classList.add('sweep');
    const cols = {};
    for (const c of meta.columns) cols[c.name] = c.values;
    const names = meta.columns.map((c) => c.name);
    const trialsAt = names.indexOf('trials');
    const axes = (trialsAt > 0 ? names.slice(0, trialsAt) : names.slice(0, 1)).slice(0, 2);
    const valueName = names.find((s) => s === 'diverged_fraction') || names.find((s) => s.startsWith('diverged_fraction')) || names[names.length - 1];
    const rows = cols[names[0]].length;
    const value = (i) => Number(cols[valueName][i]);
    const predicted = (i) => {  // 1 stable, 0 not, null unknown
      if (cols.predicted_stable) return Number(cols.predicted_stable[i]) ? 1 : 0;
      if (cols.prediction) return cols.prediction[i] === 'stable' ? 1 : 0;
      return null;
    };
    // The diverged fraction's colour: white (none) through yellow and orange to dark red (all).
    const FRACTION_STOPS = [[255, 255, 255], [254, 224, 144], [253, 174, 97], [244, 109, 67], [215, 48, 39], [165, 0, 38]];
    const colourOf = (u) => {
      if (!Number.isFinite(u)) return [200, 200, 200];
      const x = Math.min(1, Math.max(0, u)) * (FRACTION_STOPS.length - 1), i = Math.min(FRACTION_STOPS.length - 2, Math.floor(x)), f = x - i;
      return FRACTION_STOPS[i].map((c, j) => Math.round(c + f * (FRACTION_STOPS[i + 1][j] - c)));
    };
    const uniq = (vals) => Array.from(new Set(vals.map(Number))).sort((p, q) => p - q);
    const xs = uniq(cols[axes[0]]), ys = axes.length > 1 ? uniq(cols[axes[1]]) : null;
    let box = null, selected = -1;
    const margin = { l: 70, r: 90, t: 30, b: 50 };
    $('dcv-status').textContent = 'sweep: ' + rows + ' grid points over ' + axes.join(' x ') + '; ' + valueName +
      (axes.length > 1 ? ' as colour, hatched where the prediction is not stable' : ', shaded where the prediction is not stable, bars: 95% Wilson interval');

    function geometry() {
      const s = sizeCanvas(canvas, ctx);
      box = { w: s.w, h: s.h, x0: margin.l, y0: margin.t, pw: Math.max(10, s.w - margin.l - margin.r), ph: Math.max(10, s.h - margin.t - margin.b) };
    }
    const xpad = xs.length > 1 ? 0.04 * (xs[xs.length - 1] - xs[0]) : 0.5;
    const xr = [xs[0] - xpad, xs[xs.length - 1] + xpad];
    const yOf = (v) => box.y0 + box.ph * (1 - (v + 0.05) / 1.1);  // fractions in [-0.05, 1.05]
    function px(x) { const span = xr[1] - xr[0]; return box.x0 + (span > 0 ? (x - xr[0]) / span : 0.5) * box.pw; }
    // 2 axes: cell edges halfway between grid values
    function edges(vals) { const e = []; for (let i = 0; i <= vals.length; ++i) { if (vals.length === 1) { e.push(i ? vals[0] + 0.5 : vals[0] - 0.5); continue; } const lo = i ? vals[i - 1] : vals[0] - (vals[1] - vals[0]) / 2, hi = i < vals.length ? vals[i] : vals[vals.length - 1] + (vals[vals.length - 1] - vals[vals.length - 2]) / 2; e.push(i === 0 ? lo : i === vals.length ? hi : (lo + hi) / 2); } return e; }
    const ex = edges(xs), ey = ys ? edges(ys) : null;
    function cellRect(i) {
      const xi = xs.indexOf(Number(cols[axes[0]][i])), yi = ys.indexOf(Number(cols[axes[1]][i]));
      const sx = (v) => box.x0 + (v - ex[0]) / (ex[ex.length - 1] - ex[0]) * box.pw, sy = (v) => box.y0 + box.ph - (v - ey[0]) / (ey[ey.length - 1] - ey[0]) * box.ph;
      const x0 = sx(ex[xi]), x1 = sx(ex[xi + 1]), y0 = sy(ey[yi + 1]), y1 = sy(ey[yi]);
      return [x0, y0, x1 - x0, y1 - y0];
    }
    function pointAt(i) {  // centre of the mark of row i (canvas coordinates)
      if (ys) { const [x, y, w, h] = cellRect(i); return [x + w / 2, y + h / 2]; }
      return [px(Number(cols[axes[0]][i])), yOf(value(i))];
    }
    function axisText() {
      ctx.fillStyle = '#333'; ctx.font = '12px system-ui, sans-serif'; ctx.textAlign = 'center'; ctx.textBaseline = 'top';
      ctx.fillText(axes[0], box.x0 + box.pw / 2, box.y0 + box.ph + 24);
      ctx.save(); ctx.translate(18, box.y0 + box.ph / 2); ctx.rotate(-Math.PI / 2); ctx.textBaseline = 'middle';
      ctx.fillText(ys ? axes[1] : valueName, 0, 0); ctx.restore();
    }
    function draw() {
      geometry();
      ctx.clearRect(0, 0, box.w, box.h);
      ctx.font = '11px system-ui, sans-serif'; ctx.fillStyle = '#555';
      if (ys) {
        for (let i = 0; i < rows; ++i) {
          const [x, y, w, h] = cellRect(i);
          ctx.fillStyle = css(colourOf(value(i))); ctx.fillRect(x, y, w + 0.5, h + 0.5);
        }
        // predicted unstable cells: hatched
        ctx.save(); ctx.beginPath();
        for (let i = 0; i < rows; ++i) if (predicted(i) === 0) { const [x, y, w, h] = cellRect(i); ctx.rect(x, y, w, h); }
        ctx.clip(); ctx.strokeStyle = 'rgba(0,0,0,0.45)'; ctx.lineWidth = 1; ctx.beginPath();
        for (let d = -box.h; d < box.w; d += 8) { ctx.moveTo(d, box.h); ctx.lineTo(d + box.h, 0); }
        ctx.stroke(); ctx.restore();
        const ticks = (vals, horizontal) => {
          const every = Math.max(1, Math.ceil(vals.length / 12));
          vals.forEach((v, j) => {
            if (j % every) return;
            if (horizontal) { ctx.textAlign = 'center'; ctx.textBaseline = 'top'; const x = box.x0 + (v - ex[0]) / (ex[ex.length - 1] - ex[0]) * box.pw; ctx.fillText(fmt(v), x, box.y0 + box.ph + 4); }
            else { ctx.textAlign = 'right'; ctx.textBaseline = 'middle'; const y = box.y0 + box.ph - (v - ey[0]) / (ey[ey.length - 1] - ey[0]) * box.ph; ctx.fillText(fmt(v), box.x0 - 4, y); }
          });
        };
        ctx.fillStyle = '#555'; ticks(xs, true); ticks(ys, false);
        // colour bar
        const bx = box.x0 + box.pw + 20;
        for (let j = 0; j < 100; ++j) { ctx.fillStyle = css(colourOf(j / 99)); ctx.fillRect(bx, box.y0 + box.ph * (1 - (j + 1) / 100), 14, box.ph / 100 + 1); }
        ctx.fillStyle = '#333'; ctx.textAlign = 'left'; ctx.textBaseline = 'middle'; ctx.fillText('1', bx + 18, box.y0); ctx.fillText('0', bx + 18, box.y0 + box.ph);
        ctx.save(); ctx.translate(bx + 40, box.y0 + box.ph / 2); ctx.rotate(-Math.PI / 2); ctx.textAlign = 'center'; ctx.fillText(valueName + ' (hatched: predicted not stable)', 0, 0); ctx.restore();
      } else {
        // predicted band: shaded where the prediction is not stable
        ctx.fillStyle = 'rgba(214,39,40,0.12)';
        for (let j = 0; j < xs.length; ++j) {
          const i = cols[axes[0]].findIndex((v) => Number(v) === xs[j]);
          if (predicted(i) !== 0) continue;
          const l = j ? (px(xs[j - 1]) + px(xs[j])) / 2 : box.x0, r = j + 1 < xs.length ? (px(xs[j]) + px(xs[j + 1])) / 2 : box.x0 + box.pw;
          ctx.fillRect(l, box.y0, r - l, box.ph);
        }
        ctx.strokeStyle = '#e6e6e6'; ctx.beginPath();
        ctx.textAlign = 'right'; ctx.textBaseline = 'middle'; ctx.fillStyle = '#555';
        for (let v = 0; v <= 1.0001; v += 0.2) { const y = yOf(v); ctx.moveTo(box.x0, y); ctx.lineTo(box.x0 + box.pw, y); ctx.fillText(fmt(Math.round(v * 10) / 10), box.x0 - 4, y); }
        const step = niceStep((xr[1] - xr[0]) / 8 || 1);
        ctx.textAlign = 'center'; ctx.textBaseline = 'top';
        for (let x = Math.ceil(xr[0] / step) * step; x <= xr[1] + 1e-9; x += step) { ctx.moveTo(px(x), box.y0); ctx.lineTo(px(x), box.y0 + box.ph); ctx.fillText(fmt(x), px(x), box.y0 + box.ph + 4); }
        ctx.stroke();
        // Wilson 95% interval of each fraction, the curve, the points
        const order = Array.from({ length: rows }, (_, i) => i).sort((p, q) => Number(cols[axes[0]][p]) - Number(cols[axes[0]][q]));
        ctx.strokeStyle = 'rgba(31,119,180,0.6)'; ctx.lineWidth = 1; ctx.beginPath();
        for (const i of order) {
          const N = Number(cols.trials ? cols.trials[i] : 0), u = value(i);
          if (!(N > 0) || !Number.isFinite(u)) continue;
          const z = 1.96, c = (u + z * z / (2 * N)) / (1 + z * z / N), hw = z * Math.sqrt(u * (1 - u) / N + z * z / (4 * N * N)) / (1 + z * z / N);
          const x = px(Number(cols[axes[0]][i])); ctx.moveTo(x, yOf(Math.min(1, c + hw))); ctx.lineTo(x, yOf(Math.max(0, c - hw)));
        }
        ctx.stroke();
        ctx.strokeStyle = css(PALETTE[0]); ctx.lineWidth = 2; ctx.beginPath();
        order.forEach((i, j) => { const [x, y] = pointAt(i); if (j) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
        ctx.stroke();
        for (const i of order) { const [x, y] = pointAt(i); ctx.fillStyle = css(colourOf(value(i))); ctx.beginPath(); ctx.arc(x, y, 5, 0, 2 * Math.PI); ctx.fill(); ctx.strokeStyle = '#333'; ctx.lineWidth = 1; ctx.stroke(); }
      }
      ctx.strokeStyle = '#999'; ctx.lineWidth = 1; ctx.strokeRect(box.x0 + 0.5, box.y0 + 0.5, box.pw - 1, box.ph - 1);
      axisText();
      if (selected >= 0) { const [x, y] = pointAt(selected); ctx.strokeStyle = '#000'; ctx.lineWidth = 2; ctx.beginPath(); ctx.arc(x, y, 9, 0, 2 * Math.PI); ctx.stroke(); }
      api.drawCount++;
    }
    function rowText(i) { return names.map((nm) => nm + ' = ' + fmt(cols[nm][i])).join('\n'); }
    function select(i) {
      selected = i;
      info.textContent = i >= 0 ? rowText(i) : 'Click a ' + (ys ? 'cell' : 'point') + ' for its numbers.';
      draw();
    }
    function rowAt(x, y) {
      let best = -1, bestD = Infinity;
      for (let i = 0; i < rows; ++i) {
        if (ys) { const [cx, cy, w, h] = cellRect(i); if (x >= cx && x <= cx + w && y >= cy && y <= cy + h) return i; continue; }
        const [px2, py2] = pointAt(i), d = Math.abs(px2 - x) + 0.2 * Math.abs(py2 - y);
        if (d < bestD) { bestD = d; best = i; }
      }
      return ys ? -1 : (bestD < 40 ? best : -1);
    }
    canvas.addEventListener('click', (e) => { const r = canvas.getBoundingClientRect(); select(rowAt(e.clientX - r.left, e.clientY - r.top)); });
    canvas.addEventListener('mousemove', (e) => {
      const r = canvas.getBoundingClientRect(), i = rowAt(e.clientX - r.left, e.clientY - r.top);
      if (i < 0) { tip.hidden = true; return; }
      tip.textContent = rowText(i); tip.hidden = false;
      tip.style.left = Math.min(e.clientX - r.left + 14, box.w - tip.offsetWidth - 4) + 'px'; tip.style.top = Math.max(0, e.clientY - r.top - tip.offsetHeight - 8) + 'px';
    });
    canvas.addEventListener('mouseleave', () => { tip.hidden = true; });
    window.addEventListener('resize', draw);
    $('dcv-legend').classList.add('hidden');
    Object.assign(api, {
      rows: rows, axes: axes, valueName: valueName,
      value: value, predicted: predicted, colourOf: colourOf,
      row: (i) => { const o = {}; for (const nm of names) o[nm] = cols[nm][i]; return o; },
      rowToPixel: (i) => { const r = canvas.getBoundingClientRect(), [x, y] = pointAt(i); return [r.left + x, r.top + y]; },
    });
    Object.defineProperty(api, 'selected', { get: () => selected });
    select(-1);
    api.readyAt = performance.now();
    api.ready = true;
  }
})();
