// ergc report.html: draws a run, a comparison or a sweep from the inline JSON data (no network).
// Every plot maps data to pixels by px = ox + sx·u, py = oy − sy·v (v = log10 on a log axis); each
// <svg> carries its ox, oy, sx, sy and axes as data attributes, and each marker its world position.
(function () {
  'use strict';
  var D = JSON.parse(document.getElementById('ergc-data').textContent);
  var NS = 'http://www.w3.org/2000/svg';
  var C = D.colors;

  function num(v) {
    if (typeof v === 'number') return v;
    return v === 'inf' ? Infinity : v === '-inf' ? -Infinity : NaN;
  }
  function nums(a) { return (a || []).map(num); }
  function fmt(v, d) {
    v = num(v);
    if (v === null || v === undefined || isNaN(v)) return '—';
    if (!isFinite(v)) return v > 0 ? '∞' : '−∞';
    return String(+v.toPrecision(d || 4));
  }
  function svg(tag, attrs, parent) {
    var e = document.createElementNS(NS, tag);
    for (var k in attrs) if (attrs[k] !== undefined) e.setAttribute(k, attrs[k]);
    if (parent) parent.appendChild(e);
    return e;
  }
  function html(tag, attrs, parent, text) {
    var e = document.createElement(tag);
    for (var k in attrs) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    if (parent) parent.appendChild(e);
    return e;
  }
  function niceStep(span, n) {
    var raw = span / n, p = Math.pow(10, Math.floor(Math.log10(raw))), m = raw / p;
    return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
  }
  function ticks(lo, hi, n) {
    if (!(hi > lo)) return [lo];
    var s = niceStep(hi - lo, n), out = [];
    for (var v = Math.ceil(lo / s) * s; v <= hi + 1e-9 * s; v += s) out.push(Math.abs(v) < 1e-12 * s ? 0 : v);
    return out;
  }
  // Index of the last sample at or before time T.
  function at(t, T) {
    var lo = 0, hi = t.length - 1;
    if (hi < 0) return -1;
    if (T < t[0]) return 0;
    while (lo < hi) { var mid = (lo + hi + 1) >> 1; if (t[mid] <= T + 1e-9) lo = mid; else hi = mid - 1; }
    return lo;
  }

  // The part of convex polygon `poly` where c·p + d ≥ 0 (Sutherland–Hodgman against one edge).
  function clipHalfPlane(poly, c, d) {
    var out = [], g = function (p) { return c[0] * p[0] + c[1] * p[1] + d; };
    for (var k = 0; k < poly.length; k++) {
      var a = poly[k], b = poly[(k + 1) % poly.length], fa = g(a), fb = g(b);
      if (fa >= 0) out.push(a);
      if ((fa >= 0) !== (fb >= 0)) { var s = fa / (fa - fb); out.push([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]); }
    }
    return out;
  }
  // The segment of the line c·p + d = 0 inside convex polygon `poly` (null if it misses it).
  function chord(poly, c, d) {
    var pts = [], g = function (p) { return c[0] * p[0] + c[1] * p[1] + d; };
    for (var k = 0; k < poly.length; k++) {
      var a = poly[k], b = poly[(k + 1) % poly.length], fa = g(a), fb = g(b);
      if (fa === 0) pts.push(a);
      if ((fa < 0 && fb > 0) || (fa > 0 && fb < 0)) { var s = fa / (fa - fb); pts.push([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]); }
    }
    if (pts.length < 2) return null;
    var far = pts[0], best = -1;
    pts.forEach(function (p) { var e = Math.hypot(p[0] - pts[0][0], p[1] - pts[0][1]); if (e > best) { best = e; far = p; } });
    return best > 0 ? [pts[0], far] : null;
  }

  // A plot frame of size w×h mapping [u0,u1]×[v0,v1]; equal: one scale on both axes.
  function frame(parent, w, h, u0, u1, v0, v1, equal, opts) {
    var L = 58, R = 14, T = opts.caption ? 24 : 10, B = 36;
    var pw = w - L - R, ph = h - T - B;
    var sx = pw / Math.max(u1 - u0, 1e-12), sy = ph / Math.max(v1 - v0, 1e-12);
    var ox, oy;
    if (equal) {
      var s = Math.min(sx, sy); sx = sy = s;
      ox = L + pw / 2 - s * (u0 + u1) / 2; oy = T + ph / 2 + s * (v0 + v1) / 2;
      u0 = (L - ox) / s; u1 = (L + pw - ox) / s; v1 = (oy - T) / s; v0 = (oy - T - ph) / s;
    } else {
      ox = L - sx * u0; oy = T + ph + sy * v0;
    }
    var root = svg('svg', { width: w, height: h, viewBox: '0 0 ' + w + ' ' + h, 'class': opts.cls || 'plot',
      'data-ox': ox, 'data-oy': oy, 'data-sx': sx, 'data-sy': sy, 'data-u': opts.u, 'data-v': opts.v,
      'data-log': opts.log ? 'true' : 'false' }, parent);
    if (opts.caption) svg('text', { x: L, y: 16, 'class': 'caption' }, root).textContent = opts.caption;
    var P = function (u, v) { return [ox + sx * u, oy - sy * v]; };
    var clipId = 'c' + Math.random().toString(36).slice(2);
    var cp = svg('clipPath', { id: clipId }, svg('defs', {}, root));
    svg('rect', { x: L, y: T, width: pw, height: ph }, cp);
    var grid = svg('g', { 'class': 'grid' }, root);
    ticks(u0, u1, equal ? 5 : 8).forEach(function (u) {
      var x = P(u, 0)[0];
      svg('line', { x1: x, x2: x, y1: T, y2: T + ph, stroke: C.grid }, grid);
      svg('text', { x: x, y: T + ph + 14, 'class': 'tick', 'text-anchor': 'middle' }, grid).textContent = fmt(u, 6);
    });
    var vt = opts.log ? ticks(Math.ceil(v0), Math.floor(v1), 6).filter(function (v) { return v === Math.round(v); }) : ticks(v0, v1, 5);
    vt.forEach(function (v) {
      var y = P(0, v)[1];
      svg('line', { x1: L, x2: L + pw, y1: y, y2: y, stroke: C.grid }, grid);
      svg('text', { x: L - 4, y: y + 4, 'class': 'tick', 'text-anchor': 'end' }, grid).textContent = opts.log ? fmt(Math.pow(10, v), 3) : fmt(v, 6);
    });
    svg('rect', { x: L, y: T, width: pw, height: ph, 'class': 'box' }, root);
    svg('text', { x: L + pw / 2, y: h - 4, 'class': 'label', 'text-anchor': 'middle' }, root).textContent = opts.ulabel;
    svg('text', { x: 12, y: T + ph / 2, 'class': 'label', 'text-anchor': 'middle', transform: 'rotate(-90 12 ' + (T + ph / 2) + ')' }, root).textContent = opts.vlabel;
    var body = svg('g', { 'clip-path': 'url(#' + clipId + ')' }, root);
    return { root: root, body: body, P: P, u0: u0, u1: u1, v0: v0, v1: v1, T: T, ph: ph, L: L, pw: pw };
  }

  // A polyline through (u[k], v[k]), broken where a value is not finite.
  function line(f, u, v, attrs) {
    var d = '', pen = false;
    for (var k = 0; k < u.length; k++) {
      var a = u[k], b = v[k];
      if (!isFinite(a) || !isFinite(b)) { pen = false; continue; }
      var p = f.P(a, b);
      d += (pen ? 'L' : 'M') + p[0].toFixed(1) + ' ' + p[1].toFixed(1);
      pen = true;
    }
    attrs.d = d; attrs.fill = 'none';
    return svg('path', attrs, f.body);
  }
  // Every dash pattern is the data's (C.dash, C.roles[…].dash): a series and its legend swatch
  // are drawn with the same one.
  function legend(parent, entries) {
    var box = html('div', { 'class': 'legend' }, parent);
    entries.forEach(function (e) {
      var item = html('span', { 'class': 'item', 'data-series': e.label }, box);
      var s = svg('svg', { width: 26, height: 12 }, item);
      if (e.patch) svg('rect', { x: 1, y: 1, width: 24, height: 10, fill: e.color, 'fill-opacity': e.fill, stroke: e.color, 'stroke-dasharray': e.dash || undefined }, s);
      else if (e.dot) svg('circle', { cx: 13, cy: 6, r: e.radius || 4, fill: e.filled ? e.color : '#fff', stroke: e.color, 'stroke-width': 2 }, s);
      else if (e.diamond) svg('polygon', { points: '7,6 13,0 19,6 13,12', fill: '#fff', stroke: e.color, 'stroke-width': 2 }, s);
      else svg('line', { x1: 1, x2: 25, y1: 6, y2: 6, stroke: e.color, 'stroke-width': e.width || 2, 'stroke-dasharray': e.dash || undefined }, s);
      html('span', {}, item, e.label);
    });
  }
  // Labels placed without collisions, by the rule trajectory.svg uses (docs/reports.md#labels):
  // in order of priority (0 region names, 1 waypoints, 2 time marks) each label takes its first
  // candidate corner whose box lies inside the data area, overlaps no label placed before it nor
  // any mark, and crosses no drawn path; failing that the first that only crosses a path; each
  // candidate is also tried moved just inside the area. A name that fits nowhere takes the first
  // free box, else its first candidate moved inside the area; a time label that fits nowhere is
  // left out (its mark stays). Boxes are the texts' own (getBBox), in the plot's pixels.
  function nameCandidates(top, bottom, left, right, w, h) {
    var mid = (left[1] + right[1]) / 2;
    return [[top[0] - w / 2, top[1] - h - 2], [bottom[0] - w / 2, bottom[1] + 2], [right[0] + 3, mid - h / 2], [left[0] - w - 3, mid - h / 2],
      [top[0] - w / 2, top[1] + 3], [bottom[0] - w / 2, bottom[1] - h - 3], [top[0] - w / 2, mid - h / 2]];
  }
  function markCandidates(c, w, h) {
    var out = [];
    [6, 14].forEach(function (d) {
      out.push([c[0] + d, c[1] - h - d / 2], [c[0] + d, c[1] + d / 2], [c[0] - w - d, c[1] - h - d / 2], [c[0] - w - d, c[1] + d / 2],
        [c[0] - w / 2, c[1] - h - d], [c[0] - w / 2, c[1] + d], [c[0] + d, c[1] - h / 2], [c[0] - w - d, c[1] - h / 2]);
    });
    return out;
  }
  function boxAround(c, r) { return { x0: c[0] - r, y0: c[1] - r, x1: c[0] + r, y1: c[1] + r }; }
  function overlaps(a, b) { return a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1; }
  function within(a, o) { return a.x0 >= o.x0 && a.x1 <= o.x1 && a.y0 >= o.y0 && a.y1 <= o.y1; }
  // Whether segment p–q meets box b (Liang–Barsky).
  function segmentHits(b, p, q) {
    var t0 = 0, t1 = 1, dx = q[0] - p[0], dy = q[1] - p[1];
    var edges = [[-dx, p[0] - b.x0], [dx, b.x1 - p[0]], [-dy, p[1] - b.y0], [dy, b.y1 - p[1]]];
    for (var k = 0; k < 4; k++) {
      var pk = edges[k][0], qk = edges[k][1];
      if (pk === 0) { if (qk < 0) return false; continue; }
      var r = qk / pk;
      if (pk < 0) { if (r > t1) return false; if (r > t0) t0 = r; } else { if (r < t0) return false; if (r < t1) t1 = r; }
    }
    return true;
  }
  // A label: its text element (measured, hidden until placed) and the candidates `corners(w, h)`.
  function label(f, text, cls, color, priority, corners, attrs) {
    var e = svg('text', Object.assign({ x: 0, y: 0, 'class': cls, fill: color, visibility: 'hidden' }, attrs || {}), f.body);
    e.textContent = text;
    var bb = e.getBBox();
    return { e: e, priority: priority, w: bb.width, h: bb.height, dx: bb.x, dy: bb.y, candidates: corners(bb.width, bb.height) };
  }
  function place(f, labels, keepOut, lines) {
    var area = { x0: f.L, y0: f.T, x1: f.L + f.pw, y1: f.T + f.ph };
    var order = labels.slice().sort(function (a, b) { return a.priority - b.priority; });
    var placed = [];
    order.forEach(function (l) {
      var clamp = function (c) { return [Math.min(Math.max(c[0], area.x0), Math.max(area.x1 - l.w, area.x0)), Math.min(Math.max(c[1], area.y0), Math.max(area.y1 - l.h, area.y0))]; };
      var boxes = l.candidates.concat(l.candidates.map(clamp)).map(function (c) { return { c: c, b: { x0: c[0], y0: c[1], x1: c[0] + l.w, y1: c[1] + l.h } }; });
      var free = function (o) { return within(o.b, area) && !placed.some(function (p) { return overlaps(p.b, o.b); }); };
      var clear = function (o) { return !keepOut.some(function (k) { return overlaps(k, o.b); }); };
      var crosses = function (o) {
        return lines.some(function (ln) { for (var k = 0; k + 1 < ln.length; k++) if (segmentHits(o.b, ln[k], ln[k + 1])) return true; return false; });
      };
      var find = function (ok) { for (var k = 0; k < boxes.length; k++) if (ok(boxes[k])) return boxes[k]; return null; };
      var pick = find(function (o) { return free(o) && clear(o) && !crosses(o); }) || find(function (o) { return free(o) && clear(o); }) ||
        (l.priority === 0 ? find(free) || boxes[l.candidates.length] : null);
      if (!pick) { l.e.parentNode.removeChild(l.e); return; }
      placed.push({ b: pick.b });
      // On a white backing, so that a label over a fill or a path stays readable.
      var back = svg('rect', { x: pick.b.x0 - 1, y: pick.b.y0, width: l.w + 2, height: l.h, fill: '#fff', 'fill-opacity': 0.75, 'class': 'label-back' });
      f.body.insertBefore(back, l.e);
      l.e.setAttribute('x', (pick.c[0] - l.dx).toFixed(1));
      l.e.setAttribute('y', (pick.c[1] - l.dy).toFixed(1));
      l.e.removeAttribute('visibility');
    });
  }
  // The pixels of a drawn path (consecutive points on one pixel kept once), for `place`.
  function pixels(f, u, v) {
    var out = [], last = null;
    for (var k = 0; k < u.length; k++) {
      if (!isFinite(u[k]) || !isFinite(v[k])) continue;
      var p = f.P(u[k], v[k]), q = [Math.round(p[0]), Math.round(p[1])];
      if (!last || last[0] !== q[0] || last[1] !== q[1]) { out.push(p); last = q; }
    }
    return out;
  }
  // A time as the marks label it: `5 s`, `2.5 s` (three decimals at most).
  function seconds(t) { return String(+t.toFixed(3)); }

  function cursor(f) {
    return svg('line', { 'class': 'cursor', y1: f.T, y2: f.T + f.ph, x1: f.L, x2: f.L }, f.root);
  }
  function moveCursor(f, line_, u) {
    var x = f.P(u, 0)[0];
    line_.setAttribute('x1', x); line_.setAttribute('x2', x);
  }
  function range(arrays, log) {
    var lo = Infinity, hi = -Infinity;
    arrays.forEach(function (a) { a.forEach(function (v) { if (isFinite(v) && (!log || v > 0)) { lo = Math.min(lo, v); hi = Math.max(hi, v); } }); });
    if (!isFinite(lo)) return log ? [-3, 0] : [-1, 1];
    if (log) {
      var f = Math.floor(Math.log10(lo) - 0.15), c = Math.ceil(Math.log10(hi) + 0.15);
      return [Math.max(f, c - 9), Math.max(c, f + 1)];
    }
    var pad = 0.08 * Math.max(hi - lo, 1e-6);
    return [lo - pad, hi + pad];
  }

  var controls = html('div', { id: 'controls' }, document.body);
  var play = html('button', { id: 'play', type: 'button' }, controls, '▶ play');
  var slider = html('input', { id: 'slider', type: 'range', min: 0, step: 1, value: 0, 'aria-label': 'time' }, controls);
  var readout = html('span', { id: 'time' }, controls);
  var note = html('p', { id: 'decimation', 'class': 'note' }, document.body);
  var verdict = html('p', { id: 'verdict' }, document.body);
  var update, steps, playMs;

  if (D.page === 'sweep') sweepPage(); else runPage();

  function runPage() {
    var runs = D.runs.map(function (r) {
      return { d: r, t: nums(r.t), y: r.y.map(nums), g: r.g.map(nums), ref: r.reference.map(nums), dsm: nums(r.dsm),
        gc: nums(r.governor_clearance), cl: r.clearance.map(function (c) { return { name: c.name, v: nums(c.values) }; }),
        slack: nums(r.slack), cj: r.conjuncts, report: r.report };
    });
    var master = runs.reduce(function (a, b) { return b.t.length > a.t.length ? b : a; });
    var T = master.t, t1 = T[T.length - 1] || 1;
    var compare = runs.length > 1;
    var dec = D.decimation;
    note.setAttribute('data-every', dec.every);
    note.setAttribute('data-samples', dec.samples);
    var held = dec.trace_rows ? 'trace.csv holds ' + dec.trace_rows + ' of them (thinned when written); the numbers are from every sample.' : 'trace.csv has them all.';
    note.textContent = dec.every > 1
      ? 'The page shows every ' + dec.every + '-th of ' + dec.samples + ' samples (and the last); ' + held + ' Values rounded to 4 significant digits, positions and times to 6.'
      : 'The page shows all ' + dec.samples + ' samples; ' + held + ' Values rounded to 4 significant digits, positions and times to 6.';
    runs.forEach(function (r, k) {
      var v = r.report.verdict, ok = v.safe && v.satisfied;
      var s = html('span', { 'class': 'verdict ' + (ok ? 'ok' : 'bad'), 'data-run': k, 'data-safe': v.safe, 'data-satisfied': v.satisfied }, verdict,
        (compare ? r.d.label + ': ' : '') + v.summary);
      s.title = v.satisfaction;
    });
    // What the compiler said before the run, under the verdict (each code where it points).
    var said = runs[0].report.compile_events || [];
    if (said.length) {
      var box = html('ul', { id: 'compile-events', 'class': 'warnings' }, document.body);
      said.forEach(function (e) {
        html('li', { 'data-code': e.code }, box, 'warning[' + e.code + ']' + (e.start ? ' at line ' + e.start.line + ':' + e.start.column : '') + ' before the run: ' + e.message);
      });
    }
    // How the compiler lowered a choice, a dwell or a patrol; the verdict is on the spec as written.
    var asc = runs[0].report.compiled_as;
    if (asc) {
      var cbox = html('div', { id: 'compiled-as', 'class': 'note' }, document.body);
      html('p', {}, cbox, 'Compiled as alternative ' + asc.chosen + ' of ' + asc.alternatives.length + ' (' + asc.reason + '); the verdict is on the spec as written:');
      var ul = html('ul', {}, cbox);
      asc.rewrites.forEach(function (w) {
        html('li', { 'data-kinds': w.kinds.join(' ') }, ul, 'line ' + w.start.line + ':' + w.start.column + ' ' + w.clause + ' (' + w.kinds.join(' + ') + ') as ' + w.tasks.join(' & ') + ', because: ' + w.reason);
      });
      var ol = html('ol', { 'class': 'alternatives' }, cbox);
      asc.alternatives.forEach(function (a, k) {
        html('li', { 'data-chosen': k + 1 === asc.chosen }, ol, (k + 1 === asc.chosen ? 'compiled: ' : '') + a.tasks.join(' & ') + ' (' +
          (a.travel === null ? 'no planned route' : 'planned route ' + fmt(a.travel) + ' m') + (a.too_slow ? ', misses a window at the governor\'s largest speed' : '') + '): ' + a.outcome);
      });
    }
    // Wide-screen layout: the verdict and the numbers on top, then the scene and the time plots
    // side by side (wrapping below each other on a narrow window).
    var summary = html('div', { id: 'summary' }, document.body);
    var main = html('div', { id: 'main' }, document.body);
    var cursors = [], markers = [];
    var scene = html('div', { id: 'scene' }, main);
    var sc = D.scene;
    // The plan (the governor's nominal path g_nom and the reach stages' waypoints with t*),
    // drawn dotted over the traces.
    var plan = sc.plan ? { t: nums(sc.plan.t), g: sc.plan.g.map(nums), waypoints: sc.plan.waypoints } : null;
    function drawPlan(f, pick, where, labels, keepOut, lines) {
      if (plan.g.length) {
        var uv = pick(plan.g);
        if (uv[0] && uv[1]) lines.push(pixels(f, uv[0], uv[1]));
        if (uv[0] && uv[1]) line(f, uv[0], uv[1], { stroke: C.plan, 'stroke-width': 2, 'stroke-dasharray': C.dash.plan, 'class': 'plan', 'data-series': 'plan g_nom (governor guide)' });
      }
      var groups = [];
      plan.waypoints.forEach(function (w) {
        var q = where(w);
        if (!isFinite(q[0]) || !isFinite(q[1])) return;
        var p = f.P(q[0], q[1]);
        var g = groups.filter(function (o) { return Math.abs(o.p[0] - p[0]) <= 4 && Math.abs(o.p[1] - p[1]) <= 4; })[0];
        if (g) g.t.push(num(w.t)); else groups.push({ p: p, t: [num(w.t)] });
      });
      groups.forEach(function (o) {
        var p = o.p, d = [[p[0] - 6, p[1]], [p[0], p[1] - 6], [p[0] + 6, p[1]], [p[0], p[1] + 6]];
        var text = 't* ' + (o.t.length > 3 ? fmt(o.t[0]) + ' … ' + fmt(o.t[o.t.length - 1]) + ' s (' + o.t.length + ')' : o.t.map(fmt).join(', ') + ' s');
        var e = svg('polygon', { 'class': 'waypoint', points: d.map(function (q) { return q.join(','); }).join(' '), fill: '#fff', stroke: C.plan, 'stroke-width': 2,
          'data-t': o.t.join(' ') }, f.body);
        svg('title', {}, e).textContent = 'planned waypoint, ' + text;
        keepOut.push(boxAround(p, 7));
        labels.push(label(f, text, 'plan-label', C.plan_text, 1, function (w, h) { return markCandidates(p, w, h); }));
      });
    }
    var paths = [], timeStep = null;
    runs.forEach(function (r, k) {
      if (r.g.length) paths.push({ cols: r.g, color: C.governor, dash: C.dash.governor, width: 2, label: (compare ? r.d.label + ' ' : '') + 'governor g', who: 'governor', run: k });
      if (r.ref.length) paths.push({ cols: r.ref, color: C.reference, width: 1, label: 'reference x_d', run: k });
    });
    for (var k = runs.length - 1; k >= 0; k--) paths.push({ cols: runs[k].y, color: runs[k].d.color, width: 2, label: (compare ? runs[k].d.label + ' ' : '') + runs[k].d.agent, who: 'agent', run: k });
    if (sc.views.length) {
      var size = sc.p === 2 ? [560, 520] : [360, 380];
      sc.views.forEach(function (vw) {
        var f = frame(scene, size[0], size[1], num(vw.lo[0]), num(vw.hi[0]), num(vw.lo[1]), num(vw.hi[1]), true,
          { caption: sc.p === 3 ? vw.caption : undefined, u: vw.u, v: vw.v, ulabel: vw.u_name + ' [m]', vlabel: vw.v_name + ' [m]', cls: 'plot view' });
        // A half-plane c·(u, v) + d ≥ 0: its side of the view shaded (no stroke), and its
        // boundary line, clipped to the view, drawn as a region of its role's outline; nothing at the
        // view's edges.
        var viewBox = [[f.u0, f.v0], [f.u1, f.v0], [f.u1, f.v1], [f.u0, f.v1]];
        vw.planes.forEach(function (pl) {
          var role = C.roles[pl.role], c = [num(pl.normal[0]), num(pl.normal[1])], d = num(pl.offset);
          var side = clipHalfPlane(viewBox, c, d);
          if (side.length >= 3) svg('polygon', { 'class': 'plane-side', points: side.map(function (p) { return f.P(p[0], p[1]).join(','); }).join(' '),
            fill: role.color, 'fill-opacity': role.fill, stroke: 'none' }, f.body);
          var seg = chord(viewBox, c, d);
          if (seg) {
            var a = f.P(seg[0][0], seg[0][1]), b = f.P(seg[1][0], seg[1][1]);
            svg('line', { 'class': 'boundary', x1: a[0], y1: a[1], x2: b[0], y2: b[1], stroke: role.color, 'stroke-width': 1.5, 'stroke-dasharray': role.dash || undefined,
              'data-c0': c[0], 'data-c1': c[1], 'data-d': d, 'data-role': pl.role }, f.body);
          }
        });
        vw.regions.forEach(function (rg) {
          var role = C.roles[rg.role];
          var draw = function (shape, a) {
            if (shape.circle) {
              var c = f.P(num(shape.circle[0]), num(shape.circle[1]));
              a.cx = c[0]; a.cy = c[1]; a.r = f.P(num(shape.circle[2]), 0)[0] - f.P(0, 0)[0];
              return svg('circle', a, f.body);
            }
            a.points = shape.points.map(function (p) { return f.P(num(p[0]), num(p[1])).join(','); }).join(' ');
            return svg('polygon', a, f.body);
          };
          var e = draw(rg.shape, { 'class': 'region', 'data-name': rg.name, fill: role.fill > 0 ? role.color : 'none', 'fill-opacity': role.fill, stroke: role.color, 'stroke-dasharray': role.dash || undefined });
          svg('title', {}, e).textContent = rg.name + ' (' + role.label + ')';
          if (rg.inflated) draw(rg.inflated, { 'class': 'inflated', fill: 'none', stroke: role.color, 'stroke-dasharray': C.dash.arm });
        });
        // Every region and obstacle is named beside its outline (above it, else below, right,
        // left, then inside), the labels placed last so that none covers another.
        var labels = [], keepOut = [], lines = [];
        vw.regions.forEach(function (rg) {
          var s = rg.shape, lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
          var pts = s.circle ? [[num(s.circle[0]) - num(s.circle[2]), num(s.circle[1]) - num(s.circle[2])], [num(s.circle[0]) + num(s.circle[2]), num(s.circle[1]) + num(s.circle[2])]]
            : s.points.map(function (p) { return [num(p[0]), num(p[1])]; });
          pts.forEach(function (p) { lo = [Math.min(lo[0], p[0]), Math.min(lo[1], p[1])]; hi = [Math.max(hi[0], p[0]), Math.max(hi[1], p[1])]; });
          var mx = (lo[0] + hi[0]) / 2, my = (lo[1] + hi[1]) / 2;
          var top = f.P(mx, hi[1]), bottom = f.P(mx, lo[1]), left = f.P(lo[0], my), right = f.P(hi[0], my);
          labels.push(label(f, rg.name, 'name', C.roles[rg.role].color, 0, function (w, h) { return nameCandidates(top, bottom, left, right, w, h); }, { 'data-name': rg.name }));
        });
        var pick = function (cols) { return [cols[vw.u], cols[vw.v]]; };
        scenePaths(f, paths, pick, lines);
        timeMarks(f, pick, labels, keepOut);
        if (plan) drawPlan(f, pick, function (w) { return [num(w.point[vw.u]), num(w.point[vw.v])]; }, labels, keepOut, lines);
        var first = pick(runs[0].y);
        if (first[0] && first[0].length) keepOut.push(boxAround(f.P(first[0][0], first[1][0]), 7));
        place(f, labels, keepOut, lines);
      });
    } else {
      for (var a = 0; a < sc.p; a++) (function (axis) {
        var cols = []; paths.forEach(function (p) { if (p.cols[axis]) cols.push(p.cols[axis]); });
        if (plan && plan.g[axis]) cols.push(plan.g[axis]);
        var bands = sc.bands.filter(function (b) { return b.axis === axis; });
        var yr = range(cols.concat(bands.map(function (b) { return nums(b.band); })), false);
        var f = frame(scene, 640, 230, 0, t1, yr[0], yr[1], false, { u: 't', v: axis, ulabel: 't [s]', vlabel: sc.axes[axis] + ' [m]', cls: 'plot view' });
        bands.forEach(function (b) {
          var col = b.kind === 'F' ? C.goal : C.keep_in;
          var lo = Math.max(num(b.band[0]), f.v0), hi = Math.min(num(b.band[1]), f.v1);
          var p0 = f.P(num(b.window[0]), hi), p1 = f.P(Math.min(num(b.window[1]), t1), lo);
          svg('rect', { x: p0[0], y: p0[1], width: p1[0] - p0[0], height: p1[1] - p0[1], fill: col, 'fill-opacity': b.kind === 'F' ? 0.25 : 0.12, stroke: col }, f.body);
        });
        var labels = [], keepOut = [], lines = [];
        scenePaths(f, paths, function (cols, r) { return [runs[r].t, cols[axis]]; }, lines);
        if (plan) drawPlan(f, function (cols) { return [plan.t, cols[axis]]; }, function (w) { return [num(w.t), num(w.point[axis])]; }, labels, keepOut, lines);
        place(f, labels, keepOut, lines);
        var c = cursor(f); cursors.push(function (t) { moveCursor(f, c, t); });
      })(a);
    }
    var le = [];
    ['goal', 'dwell', 'keep_in', 'avoid', 'obstacle', 'unchosen', 'unused'].forEach(function (name) {
      var used = sc.views.some(function (v) { return v.regions.some(function (r) { return r.role === name; }) || v.planes.some(function (p) { return p.role === name; }); });
      if (used) { var r = C.roles[name]; le.push({ patch: true, color: r.color, fill: r.fill, dash: r.dash, label: r.label }); }
    });
    if (sc.views.some(function (v) { return v.regions.some(function (r) { return r.inflated; }); }))
      le.push({ patch: true, color: C.roles.obstacle.color, fill: 0, dash: C.dash.arm, label: 'obstacle + arm' });
    paths.slice().reverse().forEach(function (p) { le.push({ color: p.color, dash: p.dash, width: p.width, label: p.label }); });
    if (plan && plan.g.length) le.push({ color: C.plan, dash: C.dash.plan, width: 2, label: 'plan g_nom (governor guide)' });
    if (plan && plan.waypoints.length) le.push({ diamond: true, color: C.plan, label: 'planned waypoint at t*' });
    le.push({ dot: true, color: C.start, label: 'start' });
    if (timeStep) le.push({ dot: true, filled: true, radius: 2.5, color: runs[0].d.color, label: 'time, every ' + seconds(timeStep) + ' s' });
    le.push({ dot: true, filled: true, color: C.agent, label: 'at the slider time (marker)' });
    legend(scene, le);

    // Time marks along the first run's agent path, as trajectory.svg's: a dot at the kept sample
    // nearest each multiple of the step (1, 2 or 5 times a power of ten, about six per run),
    // marks closer than 6 % of the view's half-size to the previous one joined into one labelled
    // range (`30–80 s`) where the agent stands still.
    function timeMarks(f, pick, labels, keepOut) {
      var r = runs[0], uv = pick(r.y), step = niceStep(t1, 6), marks = [];
      if (!uv[0] || !uv[1] || !(step > 0)) return;
      var near = 0.06 * Math.max(f.u1 - f.u0, f.v1 - f.v0) / 2;
      for (var k = 1; k * step <= t1 + 1e-9; k++) {
        var target = k * step, i = at(r.t, target);
        if (i + 1 < r.t.length && Math.abs(r.t[i + 1] - target) < Math.abs(target - r.t[i])) i += 1;
        if (marks.length && marks[marks.length - 1].i === i) continue;
        var u = uv[0][i], v = uv[1][i];
        if (!isFinite(u) || !isFinite(v)) continue;
        var last = marks[marks.length - 1];
        // Labelled with the multiple of the step (the page keeps every k-th sample only).
        if (last && Math.hypot(u - last.u, v - last.v) < near) { last.t1 = target; last.i = i; }
        else marks.push({ i: i, u: u, v: v, t0: target, t1: target });
      }
      marks.forEach(function (m) {
        var c = f.P(m.u, m.v);
        svg('circle', { cx: c[0], cy: c[1], r: 3, fill: r.d.color, 'class': 'time-mark', 'data-t': m.t0 }, f.body);
        keepOut.push(boxAround(c, 4));
        var text = m.t1 > m.t0 ? seconds(m.t0) + '–' + seconds(m.t1) + ' s' : seconds(m.t0) + ' s';
        labels.push(label(f, text, 'time-label', r.d.color, 2, function (w, h) { return markCandidates(c, w, h); }));
      });
      timeStep = step;
    }
    function scenePaths(f, paths, pick, lines) {
      paths.forEach(function (p) {
        var uv = pick(p.cols, p.run);
        if (!uv[0] || !uv[1]) return;
        lines.push(pixels(f, uv[0], uv[1]));
        line(f, uv[0], uv[1], { stroke: p.color, 'stroke-width': p.width, 'stroke-dasharray': p.dash, 'class': 'path', 'data-series': p.label });
      });
      var first = pick(runs[0].y, 0);
      if (first[0] && first[0].length) {
        var s = f.P(first[0][0], first[1][0]);
        svg('circle', { cx: s[0], cy: s[1], r: 6, fill: '#fff', stroke: C.start, 'stroke-width': 2, 'class': 'start' }, f.body);
      }
      paths.forEach(function (p) {
        if (!p.who) return;
        var m = svg('circle', { r: p.who === 'agent' ? 6 : 5, fill: p.color, stroke: p.who === 'agent' ? '#fff' : '#000', 'stroke-width': 1.5,
          'class': 'marker', 'data-run': p.run, 'data-who': p.who }, f.root);
        markers.push(function (T) {
          var r = runs[p.run], j = at(r.t, T), uv = pick(p.cols, p.run);
          var u = uv[0][j], v = uv[1][j], q = f.P(u, v);
          m.setAttribute('cx', q[0].toFixed(2)); m.setAttribute('cy', q[1].toFixed(2));
          m.setAttribute('data-t', r.t[j]); m.setAttribute('data-u', u); m.setAttribute('data-v', v);
          m.setAttribute('visibility', isFinite(u) && isFinite(v) ? 'visible' : 'hidden');
        });
      });
    }

    var plots = html('div', { id: 'plots' }, main);
    function timePanel(title, series, opts) {
      opts = opts || {};
      var box = html('div', { 'class': 'panel', 'data-plot': opts.id || title }, plots);
      var log = !!opts.log;
      var yr = range(series.map(function (s) { return s.v; }), log);
      var f = frame(box, 640, 210, 0, t1, yr[0], yr[1], false, { caption: title, u: 't', v: opts.id || title, ulabel: 't [s]', vlabel: opts.vlabel || 'value', log: log });
      (opts.before || function () {})(f);
      if (!log && f.v0 < 0 && f.v1 > 0) line(f, [0, t1], [0, 0], { stroke: '#000', 'stroke-width': 1 });
      series.forEach(function (s) {
        var v = log ? s.v.map(function (x) { return x > 0 ? Math.log10(x) : NaN; }) : s.v;
        var e = line(f, s.t, v, { stroke: s.color, 'stroke-width': s.width || 2, 'stroke-dasharray': s.dash, 'class': 'series', 'data-series': s.series || s.label });
        svg('title', {}, e).textContent = s.label;
        if (log) s.t.forEach(function (t, k) {
          if (s.v[k] <= 0) { var p = f.P(t, f.v0); svg('line', { x1: p[0], x2: p[0], y1: p[1], y2: p[1] - 8, stroke: C.warning, 'stroke-width': 2, 'data-series': 'Δ ≤ 0' }, f.body); }
        });
      });
      var c = cursor(f);
      var val = html('div', { 'class': 'value' }, box);
      cursors.push(function (T) {
        moveCursor(f, c, T);
        val.textContent = series.filter(function (s) { return !s.quiet; }).map(function (s) { return s.label + ' = ' + fmt(s.v[at(s.t, T)]); }).join(',  ');
      });
      legend(box, series.filter(function (s) { return !s.quiet; }).map(function (s) { return { color: s.color, dash: s.dash, width: s.width, label: s.label }; }).concat(opts.legend || []));
    }
    var pre = function (r) { return compare ? r.d.label + ' ' : ''; };
    var dsm = runs.filter(function (r) { return r.dsm.length; });
    if (dsm.length) timePanel('dynamic safety margin Δ (log scale; Δ ≤ 0 marked on the floor)', dsm.map(function (r) {
      return { label: pre(r) + 'Δ', color: r.d.color, t: r.t, v: r.dsm };
    }), { log: true, id: 'dsm', vlabel: 'Δ', legend: dsm.some(function (r) { return r.dsm.some(function (v) { return v <= 0; }); }) ? [{ color: C.warning, label: 'Δ ≤ 0' }] : [] });
    if (runs.some(function (r) { return r.cl.length || r.gc.length; })) {
      var cs = [];
      runs.forEach(function (r) {
        if (!compare) r.cl.forEach(function (c) { cs.push({ label: 'to ' + c.name, series: 'agent to each obstacle', color: '#b4b4b4', width: 1, t: r.t, v: c.v, quiet: true }); });
        if (r.cl.length) {
          var mins = r.t.map(function (_, k) { return r.cl.reduce(function (m, c) { return Math.min(m, c.v[k]); }, Infinity); });
          cs.push({ label: pre(r) + 'agent clearance (nearest obstacle)', color: r.d.color, t: r.t, v: mins });
        }
        if (r.gc.length) cs.push({ label: pre(r) + 'governor clearance d_s', color: C.governor, dash: C.dash.governor, t: r.t, v: r.gc });
      });
      timePanel('clearances', cs, { id: 'clearance', vlabel: 'clearance [m]', legend: compare ? [] : [{ color: '#b4b4b4', width: 1, label: 'agent to each obstacle' }] });
    }
    (runs[0].cj || []).forEach(function (c0, i) {
      var ss = [];
      runs.forEach(function (r) {
        var c = r.cj[i];
        if (!c) return;
        if (c.barrier.length) ss.push({ label: pre(r) + 'barrier b(g, t)', color: C.governor, dash: C.dash.governor, t: r.t, v: nums(c.barrier) });
        ss.push({ label: pre(r) + 'robustness on y', color: r.d.color, t: r.t, v: nums(c.robustness) });
      });
      var shared = runs[0].cj.filter(function (o) { return o.clause === c0.clause; }).length > 1;
      var title = c0.clause + (shared ? (c0.kind === 'G' ? ' [G part]' : ' [F part]') : '');
      timePanel(title, ss, { id: 'conjunct-' + i, before: function (f) {
        var col = c0.kind === 'F' ? C.goal : C.keep_in;
        var a = f.P(num(c0.window[0]), f.v1), b = f.P(Math.min(num(c0.window[1]), t1), f.v0);
        svg('rect', { x: a[0], y: a[1], width: Math.max(b[0] - a[0], 0), height: b[1] - a[1], fill: col, 'fill-opacity': 0.12 }, f.body);
        var ts = num(c0.t_star);
        if (isFinite(ts)) line(f, [ts, ts], [f.v0, f.v1], { stroke: C.goal, 'stroke-dasharray': C.dash.t_star, 'class': 't-star', 'data-series': 't*' });
        var r = runs[0];
        r.slack.forEach(function (s, k) {
          if (s > 1e-9) { var p = f.P(r.t[k], f.v1), q = f.P(r.t[Math.min(k + 1, r.t.length - 1)], f.v1); svg('rect', { x: p[0], y: p[1], width: Math.max(q[0] - p[0], 1), height: 6, fill: C.warning, 'fill-opacity': 0.7 }, f.body); }
        });
      }, vlabel: 'ρ, b [m]', legend: [{ patch: true, color: c0.kind === 'F' ? C.goal : C.keep_in, fill: 0.12, label: 'window [' + fmt(c0.window[0]) + ', ' + fmt(c0.window[1]) + ']' }]
        .concat(isFinite(num(c0.t_star)) ? [{ color: C.goal, dash: C.dash.t_star, width: 1, label: 't*' }] : [])
        .concat(runs[0].slack.some(function (s) { return s > 1e-9; }) ? [{ patch: true, color: C.warning, fill: 0.7, label: 'slack used' }] : []) });
    });
    if (runs.some(function (r) { return r.slack.some(function (s) { return s > 1e-9; }); }))
      timePanel('task slack s', runs.map(function (r) { return { label: pre(r) + 'slack', color: r.d.color, t: r.t, v: r.slack }; }), { id: 'slack', vlabel: 's' });

    numbers(runs, summary);
    steps = T.length; playMs = 15000;
    update = function (i) {
      var t = T[i];
      readout.setAttribute('data-t', t);
      readout.setAttribute('data-index', i);
      readout.textContent = 't = ' + t.toFixed(2) + ' s of ' + fmt(t1) + ' s';
      markers.forEach(function (m) { m(t); });
      cursors.forEach(function (c) { c(t); });
    };
  }

  function numbers(runs, parent) {
    var table = html('table', { id: 'numbers' }, parent);
    var head = html('tr', {}, table);
    html('th', {}, head, '');
    runs.forEach(function (r) { html('th', {}, head, r.d.label + ' (' + r.d.controller + ')'); });
    var rows = [];
    function row(name, f) { rows.push([name, runs.map(function (r) { try { return f(r.report); } catch (e) { return '—'; } })]); }
    var when = function (v) { return v === null || v === undefined ? '—' : fmt(v) + ' s'; };
    row('verdict', function (p) { return p.verdict.summary; });
    row('satisfaction', function (p) { return p.verdict.satisfaction; });
    row('robustness (agent)', function (p) { return fmt(p.agent.robustness); });
    row('robustness (governor)', function (p) { return p.governor ? fmt(p.governor.robustness) : '—'; });
    runs[0].report.agent.conjuncts.forEach(function (c, i) {
      row(c.clause, function (p) { var d = p.agent.conjuncts[i]; return 'ρ = ' + fmt(d.robustness) + (d.satisfied ? ', ok' : ', VIOLATED') + (d.first_time !== null ? ', first at ' + when(d.first_time) : ''); });
    });
    row('completion t_g, t_a', function (p) {
      var any = p.completion.t_g !== null || p.completion.t_a !== null;
      return when(p.completion.t_g) + ', ' + when(p.completion.t_a) + (p.completion.note ? ' (' + p.completion.note + ')' : '') +
        (any && !p.verdict.satisfied ? ' (reach tasks only: the spec is VIOLATED)' : '');
    });
    row('min Δ', function (p) { return p.dsm ? fmt(p.dsm.min) + ' at ' + when(p.dsm.at) + (p.dsm.negative_samples ? ', ' + p.dsm.negative_samples + ' samples < 0' : '') : '—'; });
    row('min Δ between samples', function (p) { return p.continuous_dsm ? fmt(p.continuous_dsm.min) + ' at ' + when(p.continuous_dsm.at) : '—'; });
    row('min clearance', function (p) {
      if (!p.clearance.length) return '—';
      var m = p.clearance.reduce(function (a, b) { return num(b.min) < num(a.min) ? b : a; });
      return fmt(m.min) + ' to ' + m.obstacle + ' at ' + when(m.at);
    });
    row('min clearance between samples', function (p) { return p.continuous_clearance ? fmt(p.continuous_clearance.min) + ' to ' + p.continuous_clearance.obstacle + ' at ' + when(p.continuous_clearance.at) : '—'; });
    row('min governor clearance', function (p) { return p.governor_clearance ? fmt(p.governor_clearance.min) + ' at ' + when(p.governor_clearance.at) : '—'; });
    row('max slack', function (p) { return fmt(p.slack.max) + ' (' + p.slack.samples + ' samples)'; });
    row('max |u|, max speed', function (p) { return (p.max_input ? fmt(p.max_input.max) : '—') + ', ' + (p.max_speed ? fmt(p.max_speed.max) : '—'); });
    row('gains K', function (p) {
      var g = p.gains;
      if (!g) return '—';
      var values = g.per_axis.length ? g.names.map(function (n, k) { return n + ' = ' + fmt(g.per_axis[k]); }).join(', ') : 'K (' + g.k.length + ' × ' + (g.k[0] || []).length + ')';
      var d = g.design;
      return values + ' (' + g.source + (d ? ': ω = ' + fmt(d.omega) + ' rad/s, ζ = ' + fmt(d.zeta) + ', predicted ' + fmt(d.predicted_time) + ' s for a ' + fmt(d.distance) + ' m move' +
        (d.bang_bang !== null ? ', bang-bang bound ' + fmt(d.bang_bang) + ' s' : '') : '') + ')';
    });
    row('samples, dt, horizon', function (p) { return p.samples + ', ' + fmt(p.dt) + ' s, ' + fmt(p.horizon) + ' s'; });
    // The quadrotor's vehicle section: extremes as "value at t", clearances per obstacle (between
    // substeps), parameters as key value.
    var show = function (v) {
      if (v === null || v === undefined) return '—';
      if (typeof v === 'number' || typeof v === 'string') return typeof v === 'number' ? fmt(v) : v;
      if (typeof v === 'boolean') return String(v);
      if (Array.isArray(v)) return v.map(show).join('; ');
      if ('value' in v && 'at' in v) return fmt(v.value) + ' at ' + when(v.at);
      if ('obstacle' in v) return v.obstacle + ' ' + show(v.substeps || v.samples);
      return Object.keys(v).filter(function (k) { return typeof v[k] !== 'object' || Array.isArray(v[k]) && typeof v[k][0] === 'number'; })
        .map(function (k) { return k + ' ' + (Array.isArray(v[k]) ? v[k].map(fmt).join(', ') : show(v[k])); }).join(', ');
    };
    if (runs[0].report.vehicle) Object.keys(runs[0].report.vehicle).forEach(function (key) {
      if (key === 'schema' || key === 'conventions') return;
      row('vehicle: ' + key.replace(/_/g, ' '), function (p) { return p.vehicle ? show(p.vehicle[key]) : '—'; });
    });
    row('before the run', function (p) {
      var c = p.compile_events || [];
      return c.length ? c.map(function (e) { return e.code + (e.start ? ' (line ' + e.start.line + ':' + e.start.column + ')' : '') + ': ' + e.message; }).join('; ') : 'nothing said';
    });
    row('events', function (p) { return p.events.length ? p.events.map(function (e) { return e.code + ': ' + e.message; }).join('; ') : 'none'; });
    rows.forEach(function (r) {
      var tr = html('tr', {}, table);
      html('th', {}, tr, r[0]);
      r[1].forEach(function (v) { html('td', {}, tr, v); });
    });
  }

  function sweepPage() {
    var P = D.points, params = D.params;
    var ok = P.filter(function (p) { return p.summary && p.summary.safe && p.summary.satisfied; }).length;
    note.textContent = 'A sweep keeps one summary per run, no traces: one line per grid point and controller (the HOCBF at its best α), the slider steps through them.';
    // The headline counts grid points and controllers apart: n points × m controllers = the runs.
    var pointIds = {}, controllerNames = [];
    P.forEach(function (p) { pointIds[p.point] = true; if (controllerNames.indexOf(p.controller) < 0) controllerNames.push(p.controller); });
    var nPoints = Object.keys(pointIds).length, nControllers = controllerNames.length;
    var plural = function (n, one, many) { return n + ' ' + (n === 1 ? one : many); };
    var head = plural(nPoints, 'grid point', 'grid points') + ' × ' + plural(nControllers, 'controller', 'controllers') + ' (' + controllerNames.join(', ') + ')';
    if (nPoints * nControllers !== P.length) head += ', ' + plural(P.length, 'run', 'runs');
    else head += ' = ' + plural(P.length, 'run', 'runs');
    html('span', { 'class': 'verdict ' + (ok === P.length ? 'ok' : 'bad'), id: 'headline', 'data-points': nPoints, 'data-controllers': nControllers,
      'data-runs': P.length, 'data-ok': ok }, verdict, head + ': ' + ok + ' safe and satisfied, ' + (P.length - ok) + ' not');
    var table = html('table', { id: 'points' }, document.body);
    var cols = params.concat(['controller', 'α', 'status', 'safe', 'satisfied', 'robustness', 't_a', 'min clearance', 'min Δ', 'max slack']);
    var head = html('tr', {}, table);
    cols.forEach(function (c) { html('th', {}, head, c); });
    var trs = P.map(function (p, i) {
      var s = p.summary || {};
      var tr = html('tr', { 'class': 'point', 'data-index': i }, table);
      p.values.forEach(function (v) { html('td', {}, tr, fmt(v, 6)); });
      [p.controller, p.alphas ? fmt(p.alphas[0]) + ', ' + fmt(p.alphas[1]) : '—', p.status,
        p.summary ? String(s.safe) : '—', p.summary ? String(s.satisfied) : '—', fmt(s.robustness), fmt(s.t_a), fmt(s.min_clearance), fmt(s.min_dsm), fmt(s.max_slack)]
        .forEach(function (v) { html('td', {}, tr, v); });
      return tr;
    });
    var x = P.map(function (p) { return num(p.values[0]); });
    var x0 = Math.min.apply(null, x), x1 = Math.max.apply(null, x);
    if (!(x1 > x0)) { x0 -= 0.5; x1 += 0.5; }
    var pad = 0.03 * (x1 - x0);
    var plots = html('div', { id: 'plots' }, document.body);
    var cursors = [];
    [['robustness', 'robustness'], ['min_clearance', 'min clearance'], ['min_dsm', 'min Δ'], ['max_slack', 'max slack'], ['t_a', 't_a [s]']].forEach(function (q) {
      var v = P.map(function (p) { return p.summary ? num(p.summary[q[0]]) : NaN; });
      if (!v.some(isFinite)) return;
      var box = html('div', { 'class': 'panel', 'data-plot': q[0] }, plots);
      var yr = range([v], false);
      var f = frame(box, 640, 210, x0 - pad, x1 + pad, yr[0], yr[1], false, { caption: q[1] + ' over ' + params[0], u: params[0], v: q[0], ulabel: params[0], vlabel: q[1] });
      D.series.forEach(function (s) {
        var idx = []; P.forEach(function (p, i) { if (p.series === s.label) idx.push(i); });
        line(f, idx.map(function (i) { return x[i]; }), idx.map(function (i) { return v[i]; }), { stroke: s.color, 'stroke-width': 2, 'class': 'series', 'data-series': s.label });
        idx.forEach(function (i) {
          if (!isFinite(v[i])) return;
          var p = f.P(x[i], v[i]), good = P[i].summary && P[i].summary.safe && P[i].summary.satisfied;
          svg('circle', { cx: p[0], cy: p[1], r: 4, fill: good ? s.color : '#fff', stroke: s.color, 'stroke-width': 2 }, f.body);
        });
      });
      var c = cursor(f);
      cursors.push(function (i) { moveCursor(f, c, x[i]); });
      legend(box, D.series.map(function (s) { return { color: s.color, label: s.label }; }).concat([{ dot: true, filled: true, color: C.agent, label: 'safe and satisfied' }, { dot: true, color: C.agent, label: 'not' }]));
    });
    steps = P.length; playMs = Math.min(600 * P.length, 15000);
    update = function (i) {
      var p = P[i];
      readout.setAttribute('data-index', i);
      readout.textContent = 'point ' + (i + 1) + ' of ' + P.length + ': ' + params.map(function (n, k) { return n + ' = ' + fmt(p.values[k], 6); }).join(', ') + ', ' + p.controller;
      trs.forEach(function (tr, k) { tr.className = k === i ? 'point current' : 'point'; });
      cursors.forEach(function (c) { c(i); });
    };
  }

  slider.max = Math.max(steps - 1, 0);
  var timer = null;
  function show(i) { slider.value = i; update(i); }
  slider.addEventListener('input', function () { update(+slider.value); });
  play.addEventListener('click', function () {
    if (timer !== null) { cancelAnimationFrame(timer); timer = null; play.textContent = '▶ play'; return; }
    if (+slider.value >= steps - 1) show(0);
    var start = performance.now(), from = +slider.value;
    play.textContent = '❚❚ pause';
    var tick = function (now) {
      var i = Math.min(steps - 1, from + Math.floor((now - start) / playMs * steps));
      if (i !== +slider.value) show(i);
      if (i >= steps - 1) { timer = null; play.textContent = '▶ play'; return; }
      timer = requestAnimationFrame(tick);
    };
    timer = requestAnimationFrame(tick);
  });
  if (steps > 0) show(0);
})();
