// The wisar_env replay page: draws a wisar-replay recording (wisar_env/viz/recording.py) on
// one canvas per episode, on one shared clock. No dependencies; the data is in #wisar-data.
(function () {
  "use strict";

  const doc = JSON.parse(document.getElementById("wisar-data").textContent);
  const episodes = doc.episodes;
  const $ = (id) => document.getElementById(id);
  const COLORS = { robot: "#1f2a44", person: "#c62828", curve: "#111111", clue: "#f5f0e1",
                   found: "#f2b705", obstacle: "#3b3b3b", shelter: "#6d4c41", off: "#d9d9d9" };
  const show = { curves: true, trails: true, person: true, clues: true };
  const cm = (v) => v / 100;

  // ------------------------------------------------------------------ the shared clock
  // The clock's instants are every episode's recorded times, merged; a panel shows its last
  // recorded instant at or before the clock (its own when they coincide, as they do here).
  const times = Array.from(new Set(episodes.flatMap((e) => e.t_s))).sort((a, b) => a - b);
  function stepAt(ep, t) {
    const ts = ep.t_s;
    let lo = 0, hi = ts.length - 1;
    if (t < ts[0]) return 0;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (ts[mid] <= t) lo = mid; else hi = mid - 1;
    }
    return lo;
  }

  // ------------------------------------------------------------------ the view (shared)
  function actionBounds() {
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    const add = (x, y) => { x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); };
    for (const ep of episodes) {
      add(cm(ep.map.lkp_cm[0]), cm(ep.map.lkp_cm[1]));
      for (const row of ep.robots_cm) for (let i = 0; i < row.length; i += 2) add(cm(row[i]), cm(row[i + 1]));
      for (const p of ep.person_cm) add(cm(p[0]), cm(p[1]));
      for (const p of ep.person_before_cm) add(cm(p[0]), cm(p[1]));
      for (const pr of ep.predictions) {
        const c = pr.contours_dm[pr.contours_dm.length - 1];
        for (let i = 0; i < c.length; i += 2) add(c[i] / 10, c[i + 1] / 10);
      }
    }
    const b = episodes[0].map.bounds_m;
    const mx = 0.08 * Math.max(x1 - x0, y1 - y0, 50);
    x0 = Math.max(b[0], x0 - mx); x1 = Math.min(b[1], x1 + mx);
    y0 = Math.max(b[2], y0 - mx); y1 = Math.min(b[3], y1 + mx);
    const side = Math.max(x1 - x0, y1 - y0);
    const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    return { cx: cx, cy: cy, side: side };
  }
  const view = actionBounds();
  const home = Object.assign({}, view);

  // ------------------------------------------------------------------ panels
  const panels = episodes.map((ep, k) => makePanel(ep, k));
  function makePanel(ep, k) {
    const sec = document.createElement("section");
    sec.className = "panel";
    sec.dataset.policy = ep.title.policy;
    const h = document.createElement("h2");
    const o = ep.outcome;
    const head = ep.t_s[0];
    const out = o.found
      ? "found at t = " + o.found_at_s.toFixed(0) + " s (" + fmtClock(o.found_at_s - head) + " into the search)"
      : "not found";
    h.innerHTML = "<span class=policy></span> <span class='outcome" + (o.found ? " found" : "") + "'></span>";
    h.querySelector(".policy").textContent = ep.title.policy;
    h.querySelector(".outcome").textContent = "\u2014 " + out;
    const canvas = document.createElement("canvas");
    canvas.id = "panel-" + k;
    sec.append(h, canvas);
    $("panels").append(sec);
    const img = new Image();
    const terrain = ep.map.terrain;
    const panel = { ep: ep, canvas: canvas, ctx: canvas.getContext("2d"), img: null, step: 0,
                    drawn: {}, px: 0, pointer: null, imgFailed: false };
    if (terrain !== null && terrain !== undefined) {
      img.onload = () => { panel.img = img; draw(); };
      img.onerror = () => { panel.imgFailed = true; console.warn("the terrain image did not load"); };
      img.src = doc.terrains[terrain];
    }
    attachMouse(panel);
    return panel;
  }

  function layout() {
    const n = panels.length;
    const avail = Math.max(280, (window.innerWidth - 32 - 12 * (n - 1)) / n - 14);
    const px = Math.floor(Math.min(avail, 720, window.innerHeight - 230 > 280 ? window.innerHeight - 230 : 720));
    const dpr = window.devicePixelRatio || 1;
    for (const p of panels) {
      p.px = px;
      p.canvas.style.width = px + "px";
      p.canvas.style.height = px + "px";
      p.canvas.width = Math.round(px * dpr);
      p.canvas.height = Math.round(px * dpr);
      p.ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    }
  }

  // metres -> CSS pixels of a panel
  const sx = (p, x) => (x - (view.cx - view.side / 2)) / view.side * p.px;
  const sy = (p, y) => ((view.cy + view.side / 2) - y) / view.side * p.px;

  // ------------------------------------------------------------------ drawing
  let index = 0;
  function draw() {
    const t = times[index];
    for (const p of panels) { drawPanel(p, t); if (p.pointer) hover(p, p.pointer); }
    $("time").value = String(index);
    const head = episodes[0].t_s[0];
    $("clock").textContent = "t = " + t.toFixed(0) + " s \u00b7 search " + fmtClock(t - head) +
      " \u00b7 step " + index + " / " + (times.length - 1);
  }

  function fmtClock(s) {
    const sign = s < 0 ? "-" : "";
    s = Math.abs(Math.round(s));
    const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), r = s % 60;
    return sign + h + ":" + String(m).padStart(2, "0") + ":" + String(r).padStart(2, "0");
  }

  function polyline(ctx, p, xs, scale, close) {
    ctx.beginPath();
    for (let i = 0; i < xs.length; i += 2) {
      const X = sx(p, xs[i] / scale), Y = sy(p, xs[i + 1] / scale);
      if (i === 0) ctx.moveTo(X, Y); else ctx.lineTo(X, Y);
    }
    if (close) ctx.closePath();
    ctx.stroke();
  }

  function drawPanel(p, t) {
    const ep = p.ep, ctx = p.ctx, W = p.px;
    const k = stepAt(ep, t);
    p.step = k;
    const drawn = { curves: 0, trails: 0, person: false, clues: 0, robots: 0 };
    ctx.fillStyle = COLORS.off;
    ctx.fillRect(0, 0, W, W);
    const b = ep.map.bounds_m;
    if (p.img) {
      ctx.imageSmoothingEnabled = true;
      ctx.drawImage(p.img, sx(p, b[0]), sy(p, b[3]), sx(p, b[1]) - sx(p, b[0]), sy(p, b[2]) - sy(p, b[3]));
    }
    // obstacles (dashed until known to the team) and shelters
    ctx.lineWidth = 1.4;
    ctx.strokeStyle = COLORS.obstacle;
    for (const o of ep.map.obstacles) {
      const known = o[3] !== null && o[3] <= t;
      ctx.setLineDash(known ? [] : [5, 4]);
      ctx.beginPath();
      ctx.arc(sx(p, cm(o[0])), sy(p, cm(o[1])), cm(o[2]) / view.side * W, 0, 2 * Math.PI);
      ctx.stroke();
    }
    ctx.setLineDash([]);
    ctx.fillStyle = COLORS.shelter;
    for (const s of ep.map.shelters_cm) ctx.fillRect(sx(p, cm(s[0])) - 4, sy(p, cm(s[1])) - 4, 8, 8);
    // the isoprobability curves of the prediction in force, and their control points
    const pr = ep.predictions[ep.prediction_of_step[k]];
    if (show.curves) {
      ctx.strokeStyle = COLORS.curve;
      ctx.lineWidth = 1;
      pr.contours_dm.forEach((c, j) => {  // the inner (likelier) curves darker
        ctx.globalAlpha = 0.9 - 0.55 * j / Math.max(pr.contours_dm.length - 1, 1);
        polyline(ctx, p, c, 10, true);
        drawn.curves++;
      });
      ctx.globalAlpha = 0.75;
      ctx.fillStyle = COLORS.curve;
      for (const row of pr.points_cm) {
        for (let i = 0; i < row.length; i += 2) ctx.fillRect(sx(p, cm(row[i])) - 1, sy(p, cm(row[i + 1])) - 1, 2, 2);
      }
      ctx.globalAlpha = 1;
    }
    // the LKP (white star) and the curves' origin when a clue moved it (white diamond)
    marker(ctx, "star", sx(p, cm(ep.map.lkp_cm[0])), sy(p, cm(ep.map.lkp_cm[1])), 7, "#fff");
    const org = pr.origin_cm;
    if (org[0] !== ep.map.lkp_cm[0] || org[1] !== ep.map.lkp_cm[1]) {
      marker(ctx, "diamond", sx(p, cm(org[0])), sy(p, cm(org[1])), 6, "#fff");
    }
    // clues: dropped ones (light), found ones (gold star)
    if (show.clues) {
      for (const c of ep.clues) {
        if (c[2] > t) continue;
        const found = c[3] !== null && c[3] <= t;
        marker(ctx, found ? "star" : "dot", sx(p, cm(c[0])), sy(p, cm(c[1])), found ? 7 : 3.5,
               found ? COLORS.found : COLORS.clue);
        drawn.clues++;
      }
    }
    // robots: trails to now, then the robots
    const R = ep.title.n_robots;
    if (show.trails) {
      ctx.lineWidth = 1.3;
      for (let r = 0; r < R; r++) {
        ctx.strokeStyle = hue(r, R, 0.8);
        ctx.beginPath();
        for (let s = 0; s <= k; s++) {
          const X = sx(p, cm(ep.robots_cm[s][2 * r])), Y = sy(p, cm(ep.robots_cm[s][2 * r + 1]));
          if (s === 0) ctx.moveTo(X, Y); else ctx.lineTo(X, Y);
        }
        ctx.stroke();
        drawn.trails++;
      }
    }
    const row = ep.robots_cm[k];
    for (let r = 0; r < R; r++) {
      ctx.fillStyle = hue(r, R, 1);
      ctx.strokeStyle = "#fff";
      ctx.lineWidth = 1;
      ctx.beginPath();
      ctx.arc(sx(p, cm(row[2 * r])), sy(p, cm(row[2 * r + 1])), 4.5, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
      drawn.robots++;
    }
    // the person: the head start's path and the walk to now, then the person (red x)
    if (show.person) {
      ctx.strokeStyle = COLORS.person;
      ctx.lineWidth = 1.5;
      ctx.setLineDash([4, 3]);
      ctx.beginPath();
      const path = ep.person_before_cm.concat(ep.person_cm.slice(0, k + 1));
      path.forEach((q, i) => { const X = sx(p, cm(q[0])), Y = sy(p, cm(q[1])); if (i) ctx.lineTo(X, Y); else ctx.moveTo(X, Y); });
      ctx.stroke();
      ctx.setLineDash([]);
      const q = ep.person_cm[k];
      marker(ctx, "x", sx(p, cm(q[0])), sy(p, cm(q[1])), 6, COLORS.person);
      drawn.person = true;
    }
    if (ep.found_step !== null && k >= ep.found_step) {
      const q = ep.person_cm[ep.found_step];
      ctx.strokeStyle = COLORS.found;
      ctx.lineWidth = 3;
      ctx.beginPath();
      ctx.arc(sx(p, cm(q[0])), sy(p, cm(q[1])), 11, 0, 2 * Math.PI);
      ctx.stroke();
    }
    scaleBar(ctx, W);
    const end = ep.t_s[ep.t_s.length - 1];
    if (t > end) {  // the clock has passed this episode's end (its find): it holds its last instant
      const label = "episode over at t = " + end.toFixed(0) + " s";
      ctx.font = "12px system-ui, sans-serif";
      ctx.fillStyle = "rgba(255,255,255,.85)";
      ctx.fillRect(W - ctx.measureText(label).width - 22, 8, ctx.measureText(label).width + 14, 22);
      ctx.fillStyle = "#1f2a44";
      ctx.fillText(label, W - ctx.measureText(label).width - 15, 23);
    }
    p.drawn = drawn;
  }

  function hue(r, n, a) { return "hsla(" + Math.round(220 + 300 * r / Math.max(n, 1)) % 360 + ",70%,38%," + a + ")"; }

  function marker(ctx, kind, x, y, s, fill) {
    ctx.fillStyle = fill;
    ctx.strokeStyle = "#222";
    ctx.lineWidth = 1;
    ctx.beginPath();
    if (kind === "dot") {
      ctx.arc(x, y, s, 0, 2 * Math.PI);
    } else if (kind === "diamond") {
      ctx.moveTo(x, y - s); ctx.lineTo(x + s, y); ctx.lineTo(x, y + s); ctx.lineTo(x - s, y); ctx.closePath();
    } else if (kind === "star") {
      for (let i = 0; i < 10; i++) {
        const a = -Math.PI / 2 + i * Math.PI / 5, rr = i % 2 ? s * 0.45 : s;
        if (i) ctx.lineTo(x + rr * Math.cos(a), y + rr * Math.sin(a)); else ctx.moveTo(x + rr * Math.cos(a), y + rr * Math.sin(a));
      }
      ctx.closePath();
    } else if (kind === "x") {
      ctx.strokeStyle = fill;
      ctx.lineWidth = 2.5;
      ctx.moveTo(x - s, y - s); ctx.lineTo(x + s, y + s); ctx.moveTo(x + s, y - s); ctx.lineTo(x - s, y + s);
      ctx.stroke();
      return;
    }
    ctx.fill();
    ctx.stroke();
  }

  function scaleBar(ctx, W) {
    const target = view.side / 5;
    const pow = Math.pow(10, Math.floor(Math.log10(target)));
    const len = [1, 2, 5, 10].map((m) => m * pow).filter((v) => v <= target).pop() || pow;
    const px = len / view.side * W;
    const x = 12, y = W - 14;
    ctx.fillStyle = "rgba(255,255,255,.8)";
    ctx.fillRect(x - 6, y - 18, px + 12, 26);
    ctx.strokeStyle = "#111";
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x, y - 4); ctx.lineTo(x, y); ctx.lineTo(x + px, y); ctx.lineTo(x + px, y - 4);
    ctx.stroke();
    ctx.fillStyle = "#111";
    ctx.font = "11px system-ui, sans-serif";
    ctx.fillText(len >= 1000 ? len / 1000 + " km" : len + " m", x + 2, y - 6);
  }

  // ------------------------------------------------------------------ mouse: zoom, pan, hover
  function attachMouse(p) {
    const c = p.canvas;
    let drag = null;
    c.addEventListener("wheel", (e) => {
      e.preventDefault();
      const r = c.getBoundingClientRect();
      const mx = view.cx - view.side / 2 + (e.clientX - r.left) / p.px * view.side;
      const my = view.cy + view.side / 2 - (e.clientY - r.top) / p.px * view.side;
      const lines = e.deltaMode === 1 ? 16 : e.deltaMode === 2 ? 400 : 1;  // px per unit
      const side = Math.min(Math.max(view.side * Math.exp(e.deltaY * lines * 0.0015), 20), 4 * home.side);
      const f = side / view.side;  // the zoom actually made, after the limits
      view.side = side;
      view.cx = mx + (view.cx - mx) * f;
      view.cy = my + (view.cy - my) * f;
      draw();
    }, { passive: false });
    c.addEventListener("pointerdown", (e) => { drag = { x: e.clientX, y: e.clientY }; c.classList.add("dragging"); });
    window.addEventListener("pointerup", () => { drag = null; c.classList.remove("dragging"); });
    c.addEventListener("pointermove", (e) => {
      if (drag) {
        view.cx -= (e.clientX - drag.x) / p.px * view.side;
        view.cy += (e.clientY - drag.y) / p.px * view.side;
        drag = { x: e.clientX, y: e.clientY };
        draw();
      }
      p.pointer = { clientX: e.clientX, clientY: e.clientY };
      hover(p, e);
    });
    c.addEventListener("pointerleave", () => { p.pointer = null; $("tooltip").style.display = "none"; });
    c.addEventListener("dblclick", () => { Object.assign(view, home); draw(); });
  }

  function hover(p, e) {
    const r = p.canvas.getBoundingClientRect();
    const hx = e.clientX - r.left, hy = e.clientY - r.top;
    const row = p.ep.robots_cm[p.step];
    let best = null, bestD = 10;
    for (let i = 0; i < p.ep.title.n_robots; i++) {
      const d = Math.hypot(sx(p, cm(row[2 * i])) - hx, sy(p, cm(row[2 * i + 1])) - hy);
      if (d < bestD) { bestD = d; best = "robot " + i + ": x = " + cm(row[2 * i]).toFixed(2) + " m, y = " + cm(row[2 * i + 1]).toFixed(2) + " m"; }
    }
    const q = p.ep.person_cm[p.step];
    if (show.person && Math.hypot(sx(p, cm(q[0])) - hx, sy(p, cm(q[1])) - hy) < bestD) {
      best = "person: x = " + cm(q[0]).toFixed(2) + " m, y = " + cm(q[1]).toFixed(2) + " m";
    }
    const tip = $("tooltip");
    if (best) {
      tip.textContent = best;
      tip.style.left = e.clientX + 14 + "px";
      tip.style.top = e.clientY + 10 + "px";
      tip.style.display = "block";
    } else {
      tip.style.display = "none";
    }
  }

  // ------------------------------------------------------------------ controls
  let playing = false, timer = null;
  function seek(i) {
    index = Math.max(0, Math.min(times.length - 1, Math.round(i)));
    draw();
  }
  function setPlaying(on) {
    playing = on;
    $("play").innerHTML = on ? "&#10074;&#10074;" : "&#9654;";
    $("play").setAttribute("aria-label", on ? "pause" : "play");
    if (timer) { clearInterval(timer); timer = null; }
    if (on) {
      if (index >= times.length - 1) seek(0);
      timer = setInterval(() => {
        if (index >= times.length - 1) { setPlaying(false); return; }
        seek(index + 1);
      }, 1000 / Number($("speed").value));
    }
  }
  $("time").max = String(times.length - 1);
  $("time").addEventListener("input", (e) => seek(Number(e.target.value)));
  $("play").addEventListener("click", () => setPlaying(!playing));
  $("back").addEventListener("click", () => { setPlaying(false); seek(index - 1); });
  $("fwd").addEventListener("click", () => { setPlaying(false); seek(index + 1); });
  $("speed").addEventListener("change", () => { if (playing) setPlaying(true); });
  for (const name of Object.keys(show)) {
    $("show-" + name).addEventListener("change", (e) => { show[name] = e.target.checked; draw(); });
  }
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "SELECT" || e.target.tagName === "INPUT") return;  // their own keys
    if (e.key === " ") { e.preventDefault(); setPlaying(!playing); }
    else if (e.key === "ArrowRight") { setPlaying(false); seek(index + 1); }
    else if (e.key === "ArrowLeft") { setPlaying(false); seek(index - 1); }
  });
  window.addEventListener("resize", () => { layout(); draw(); });

  // ------------------------------------------------------------------ header and legend
  const t0 = episodes[0].title;
  $("meta").textContent = [
    "task " + t0.task, "episode " + t0.index, "seed " + t0.seed, t0.n_robots + " robots",
    "person " + t0.target_speed_mps.toFixed(3) + " m/s at " + (t0.target_heading_rad * 180 / Math.PI).toFixed(0) + "\u00b0",
    "curves at " + episodes[0].predictions[0].levels.map((v) => Math.round(100 * v) + "%").join(" "),
  ].join(" \u00b7 ");
  $("legend").innerHTML = [
    ["<svg width=22 height=10><line x1=0 y1=5 x2=22 y2=5 stroke='#111' /></svg>", "isoprobability curve"],
    ["<svg width=12 height=12><circle cx=6 cy=6 r=4.5 fill='" + hue(0, 1, 1) + "' stroke='#fff'/></svg>", "robot (hover: id, position)"],
    ["<svg width=22 height=10><line x1=0 y1=5 x2=22 y2=5 stroke='" + hue(0, 1, .8) + "' stroke-width=1.3 /></svg>", "robot trail"],
    ["<svg width=12 height=12><path d='M1 1L11 11M11 1L1 11' stroke='#c62828' stroke-width=2.5 /></svg>", "person and path"],
    ["<svg width=14 height=14><circle cx=7 cy=7 r=6 fill='none' stroke='#f2b705' stroke-width=3 /></svg>", "found"],
    ["<svg width=10 height=10><circle cx=5 cy=5 r=3.5 fill='#f5f0e1' stroke='#222'/></svg>", "clue not found yet"],
    ["<svg width=14 height=14><polygon points='7,0 9,5 14,5 10,8 12,14 7,10 2,14 4,8 0,5 5,5' fill='#f2b705' stroke='#222'/></svg>", "clue found"],
    ["<svg width=14 height=14><polygon points='7,0 9,5 14,5 10,8 12,14 7,10 2,14 4,8 0,5 5,5' fill='#fff' stroke='#222'/></svg>", "last known position"],
    ["<svg width=14 height=14><circle cx=7 cy=7 r=6 fill='none' stroke='#3b3b3b' stroke-dasharray='3 2'/></svg>", "obstacle (dashed: not yet known)"],
    ["<svg width=10 height=10><rect width=8 height=8 x=1 y=1 fill='#6d4c41'/></svg>", "shelter"],
  ].map((x) => "<span>" + x[0] + x[1] + "</span>").join("");

  // ------------------------------------------------------------------ for tests and benchmarks
  window.wisarReplay = {
    ready: false,
    readyMs: null,
    times: times,
    seek: seek,
    // where the point (x_m, y_m) of panel k is on the screen (client pixels)
    toScreen: (k, x, y) => {
      const p = panels[k], r = p.canvas.getBoundingClientRect();
      return [r.left + sx(p, x), r.top + sy(p, y)];
    },
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    state: () => ({
      index: index,
      t_s: times[index],
      clock: $("clock").textContent,
      playing: playing,
      layers: Object.assign({}, show),
      panels: panels.map((p) => ({
        policy: p.ep.title.policy,
        step: p.step,
        robots_cm: p.ep.robots_cm[p.step].slice(),
        person_cm: p.ep.person_cm[p.step].slice(),
        drawn: Object.assign({}, p.drawn),
        terrain_loaded: p.img !== null || p.ep.map.terrain === null,
      })),
    }),
    // scrub through n frames, one seek per animation frame; resolves to the frame rate and
    // the mean time a seek takes to draw every panel, ms
    benchScrub: (n) => new Promise((resolve) => {
      const stamps = [], work = [];
      let i = 0;
      function frame(ts) {
        stamps.push(ts);
        const a = performance.now();
        seek(i % times.length);
        work.push(performance.now() - a);
        i++;
        if (i < n) requestAnimationFrame(frame);
        else resolve({ fps: 1000 * (stamps.length - 1) / (stamps[stamps.length - 1] - stamps[0]),
                       draw_ms: work.reduce((s, v) => s + v, 0) / work.length, frames: n });
      }
      requestAnimationFrame(frame);
    }),
  };

  layout();
  draw();
  const loaded = panels.map((p) => p.ep.map.terrain === null ? Promise.resolve() :
    new Promise((res) => { const wait = () => (p.img || p.imgFailed ? res() : setTimeout(wait, 5)); wait(); }));
  Promise.all(loaded).then(() => {
    draw();
    window.wisarReplay.ready = true;
    window.wisarReplay.readyMs = performance.now();
  });
})();
