// Hybrid Planner Studio: the small client-side part viser does not offer (loaded once per page by
// studio/client_js.py through an <img onerror> in a GUI HTML element).
//
// * keyboard shortcuts (space play/pause, s step, r reset, f follow, c centre, m measure, ? help);
// * a help overlay;
// * the cursor readout (world x, y in metres, grid cell, costmap cost) and a scale bar;
// * a measuring tool (two clicks; distance, dx, dy, heading);
// * markers that keep a minimum on-screen size (robot, goal, start, lookahead);
// * map editing strokes (brush / rectangle) while the server's edit mode is on;
// * number boxes: an unparsable entry ("abc", "", "-", ".", "nan") is reported to the server,
//   which answers with a message and puts the value in force back.
//
// Messages to the server go through one hidden text control (its uuid is in #hp-config):
// a JSON object {cmd, seq, ...} as that control's value (viser's own GuiUpdateMessage).
(function () {
  "use strict";
  if (window.__hp) return;
  const hp = (window.__hp = {
    seq: 0,
    measure: null, // null (off) or {a: [x, y] | null, b: [x, y] | null}
    help: false,
    cfgText: "",
    cfg: null,
    infoText: "",
    info: null,
    cost: null,
    costKey: null,
    stroke: null,
    lastCursor: null,
    pendingBoxes: {},
    replyText: "",
  });

  // ------------------------------------------------------------------ config and messages
  function readCfg() {
    const el = document.getElementById("hp-config");
    const t = el ? el.getAttribute("data-cfg") || "" : "";
    if (t !== hp.cfgText) {
      hp.cfgText = t;
      try {
        hp.cfg = t ? JSON.parse(t) : null;
      } catch (e) {
        hp.cfg = null;
      }
    }
    return hp.cfg;
  }
  function readInfo() {
    const el = document.getElementById("hp-mapinfo");
    const t = el ? el.getAttribute("data-info") || "" : "";
    if (t !== hp.infoText) {
      hp.infoText = t;
      try {
        hp.info = t ? JSON.parse(t) : null;
      } catch (e) {
        hp.info = null;
      }
      loadCost();
    }
    return hp.info;
  }
  async function loadCost() {
    const info = hp.info;
    if (!info || !info.cost || info.cost_key === hp.costKey) return;
    const key = info.cost_key;
    try {
      const bin = Uint8Array.from(atob(info.cost), (c) => c.charCodeAt(0));
      const ds = new DecompressionStream("deflate");
      const buf = await new Response(new Blob([bin]).stream().pipeThrough(ds)).arrayBuffer();
      if (hp.info && hp.info.cost_key === key) {
        hp.cost = new Uint8Array(buf);
        hp.costKey = key;
      }
    } catch (e) {
      hp.cost = null;
    }
  }
  hp.send = function (cmd, args) {
    const cfg = readCfg();
    const m = window.__viserMutable;
    if (!cfg || !m || !m.sendMessage) return false;
    const body = Object.assign({ cmd: cmd, seq: ++hp.seq }, args || {});
    m.sendMessage({
      type: "GuiUpdateMessage",
      uuid: cfg.bridge,
      updates: { value: JSON.stringify(body) },
    });
    return true;
  };

  // ------------------------------------------------------------------ geometry
  function frameNode() {
    const m = window.__viserMutable;
    if (!m || !m.nodeRefFromName) return null;
    const grid = m.nodeRefFromName["/map/grid"];
    return grid && grid.parent ? grid.parent : null; // "/map": the world frame of the studio
  }
  // World (x, y) in metres on the ground plane under a client pixel, or null.
  hp.worldAt = function (clientX, clientY) {
    const m = window.__viserMutable;
    const ref = frameNode();
    if (!m || !m.camera || !m.canvas || !ref) return null;
    const cam = m.camera;
    const r = m.canvas.getBoundingClientRect();
    const nx = ((clientX - r.left) / r.width) * 2 - 1;
    const ny = -((clientY - r.top) / r.height) * 2 + 1;
    const V = cam.position.constructor;
    ref.updateWorldMatrix(true, false);
    const a = new V();
    cam.getWorldPosition(a);
    const b = new V(nx, ny, 0.5).unproject(cam);
    ref.worldToLocal(a);
    ref.worldToLocal(b);
    const dz = b.z - a.z;
    if (Math.abs(dz) < 1e-12) return null;
    const s = -a.z / dz;
    if (!(s > 0)) return null;
    return [a.x + s * (b.x - a.x), a.y + s * (b.y - a.y)];
  };
  // Client pixel of a world point (x, y, z), or null.
  hp.screenOf = function (x, y, z) {
    const m = window.__viserMutable;
    const ref = frameNode();
    if (!m || !m.camera || !m.canvas || !ref) return null;
    const V = m.camera.position.constructor;
    ref.updateWorldMatrix(true, false);
    const v = ref.localToWorld(new V(x, y, z || 0));
    v.project(m.camera);
    const r = m.canvas.getBoundingClientRect();
    return [r.left + ((v.x + 1) / 2) * r.width, r.top + ((1 - v.y) / 2) * r.height];
  };
  // Metres per screen pixel at the centre of the canvas.
  hp.metresPerPixel = function () {
    const m = window.__viserMutable;
    if (!m || !m.canvas) return null;
    const r = m.canvas.getBoundingClientRect();
    const cx = r.left + r.width / 2;
    const cy = r.top + r.height / 2;
    const p = hp.worldAt(cx, cy);
    const q = hp.worldAt(cx + 100, cy);
    if (!p || !q) return null;
    return Math.hypot(q[0] - p[0], q[1] - p[1]) / 100;
  };
  function cellOf(x, y) {
    const info = readInfo();
    if (!info) return null;
    const ix = Math.floor((x - info.origin[0]) / info.resolution);
    const iy = Math.floor((y - info.origin[1]) / info.resolution);
    const inside = ix >= 0 && iy >= 0 && ix < info.width && iy < info.height;
    return { ix: ix, iy: iy, inside: inside, info: info };
  }
  function costText(c) {
    if (c === 254) return "254 lethal";
    if (c === 253) return "253 inscribed";
    if (c === 255) return "255 unknown";
    if (c === 0) return "0 free";
    return String(c);
  }
  hp.describe = function (x, y) {
    let s = "x " + x.toFixed(2) + " m, y " + y.toFixed(2) + " m";
    const cell = cellOf(x, y);
    if (cell) {
      if (!cell.inside) {
        s += " \u00b7 outside the map";
      } else {
        s += " \u00b7 cell (" + cell.ix + ", " + cell.iy + ")";
        if (hp.cost && hp.cost.length === cell.info.width * cell.info.height) {
          s += " \u00b7 cost " + costText(hp.cost[cell.iy * cell.info.width + cell.ix]);
        }
      }
    }
    return s;
  };

  // ------------------------------------------------------------------ overlays
  function box(id, css) {
    let el = document.getElementById(id);
    if (!el) {
      el = document.createElement("div");
      el.id = id;
      el.style.cssText =
        "position:fixed;z-index:150;pointer-events:none;font:12px/1.35 system-ui,sans-serif;" +
        "color:#111;background:rgba(255,255,255,0.88);border:1px solid #999;border-radius:4px;" +
        "padding:2px 6px;white-space:nowrap;" +
        (css || "");
      document.body.appendChild(el);
    }
    return el;
  }
  function canvasRect() {
    const m = window.__viserMutable;
    return m && m.canvas ? m.canvas.getBoundingClientRect() : null;
  }
  function placeReadout() {
    const r = canvasRect();
    if (!r) return;
    const el = box("hp-cursor");
    el.style.left = r.left + 8 + "px";
    el.style.top = r.bottom - 26 + "px";
    if (!el.textContent) el.textContent = "move the mouse over the map";
  }
  const NICE = [1, 2, 5];
  function niceLength(target) {
    const p = Math.pow(10, Math.floor(Math.log10(target)));
    let best = p;
    for (const k of NICE) if (k * p <= target) best = k * p;
    return best;
  }
  function fmtMetres(v) {
    if (v >= 1000) return v / 1000 + " km";
    if (v >= 1) return v + " m";
    return Math.round(v * 100) + " cm";
  }
  function drawScaleBar() {
    const r = canvasRect();
    const mpp = hp.metresPerPixel();
    const el = box("hp-scalebar", "background:rgba(255,255,255,0.75);");
    if (!r || !mpp) {
      el.style.display = "none";
      return;
    }
    const len = niceLength(mpp * 120);
    const px = Math.round(len / mpp);
    el.style.display = "block";
    el.innerHTML =
      '<div style="width:' +
      px +
      'px;height:6px;border:2px solid #111;border-top:none"></div>' +
      '<div style="text-align:center">' +
      fmtMetres(len) +
      "</div>";
    el.dataset.metres = String(len);
    el.dataset.pixels = String(px);
    el.style.left = r.left + 8 + "px";
    el.style.top = r.bottom - 66 + "px";
  }
  let overlayCanvas = null;
  function overlay() {
    const r = canvasRect();
    if (!r) return null;
    if (!overlayCanvas) {
      overlayCanvas = document.createElement("canvas");
      overlayCanvas.id = "hp-overlay";
      overlayCanvas.style.cssText = "position:fixed;z-index:140;pointer-events:none;";
      document.body.appendChild(overlayCanvas);
    }
    const c = overlayCanvas;
    if (c.width !== Math.round(r.width) || c.height !== Math.round(r.height)) {
      c.width = Math.round(r.width);
      c.height = Math.round(r.height);
    }
    c.style.left = r.left + "px";
    c.style.top = r.top + "px";
    return c;
  }
  function drawOverlay() {
    const c = overlay();
    if (!c) return;
    const r = canvasRect();
    const g = c.getContext("2d");
    g.clearRect(0, 0, c.width, c.height);
    const meas = hp.measure;
    const el = box("hp-measure", "background:rgba(255,250,220,0.95);");
    if (meas && meas.a) {
      const b = meas.b || hp.lastCursor;
      const pa = hp.screenOf(meas.a[0], meas.a[1], 0);
      g.lineWidth = 3;
      g.strokeStyle = "#e07000";
      g.fillStyle = "#e07000";
      if (pa) {
        g.beginPath();
        g.arc(pa[0] - r.left, pa[1] - r.top, 5, 0, 2 * Math.PI);
        g.fill();
      }
      if (b) {
        const pb = hp.screenOf(b[0], b[1], 0);
        if (pa && pb) {
          g.beginPath();
          g.moveTo(pa[0] - r.left, pa[1] - r.top);
          g.lineTo(pb[0] - r.left, pb[1] - r.top);
          g.stroke();
          g.beginPath();
          g.arc(pb[0] - r.left, pb[1] - r.top, 5, 0, 2 * Math.PI);
          g.fill();
        }
        const dx = b[0] - meas.a[0];
        const dy = b[1] - meas.a[1];
        const d = Math.hypot(dx, dy);
        const deg = (Math.atan2(dy, dx) * 180) / Math.PI;
        el.textContent =
          "distance " +
          d.toFixed(3) +
          " m (dx " +
          dx.toFixed(2) +
          " m, dy " +
          dy.toFixed(2) +
          " m, heading " +
          deg.toFixed(1) +
          "\u00b0)" +
          (meas.b ? "" : " \u2014 click the second point");
        el.dataset.distance = d.toFixed(4);
      }
    } else if (meas) {
      el.textContent = "Measure: click the first point (m or Esc to stop)";
      el.dataset.distance = "";
    }
    if (meas) {
      el.style.display = "block";
      el.style.left = r.left + 8 + "px";
      el.style.top = r.top + 8 + "px";
    } else {
      el.style.display = "none";
    }
    const st = hp.stroke;
    if (st && st.shape === "rectangle" && st.a && st.b) {
      const p = hp.screenOf(st.a[0], st.a[1], 0);
      const q = hp.screenOf(st.b[0], st.b[1], 0);
      const p2 = hp.screenOf(st.a[0], st.b[1], 0);
      const q2 = hp.screenOf(st.b[0], st.a[1], 0);
      if (p && q && p2 && q2) {
        g.lineWidth = 2;
        g.strokeStyle = "#d02090";
        g.beginPath();
        g.moveTo(p[0] - r.left, p[1] - r.top);
        g.lineTo(q2[0] - r.left, q2[1] - r.top);
        g.lineTo(q[0] - r.left, q[1] - r.top);
        g.lineTo(p2[0] - r.left, p2[1] - r.top);
        g.closePath();
        g.stroke();
      }
    }
  }
  const HELP = [
    ["space", "play / pause"],
    ["s", "step one control period"],
    ["r", "reset the run"],
    ["f", "follow the robot (on / off)"],
    ["c", "centre the view on the robot"],
    ["m", "measuring tool (click two points)"],
    ["z / y", "undo / redo a parameter change"],
    ["?", "this help"],
    ["Esc", "close help, stop measuring"],
    ["mouse", "click: what \u201cclick sets\u201d says (goal, start, obstacle); drag the gizmo " +
      "to move the goal; right-drag pans, wheel zooms"],
    ["edit map", "Map tab: tick \u201cedit on the map\u201d, then drag to paint or draw a rectangle"],
  ];
  function showHelp(on) {
    hp.help = on;
    let el = document.getElementById("hp-help");
    if (!on) {
      if (el) el.style.display = "none";
      return;
    }
    if (!el) {
      el = document.createElement("div");
      el.id = "hp-help";
      el.style.cssText =
        "position:fixed;z-index:300;left:50%;top:50%;transform:translate(-50%,-50%);" +
        "background:rgba(255,255,255,0.97);border:1px solid #888;border-radius:8px;" +
        "box-shadow:0 4px 24px rgba(0,0,0,0.25);padding:14px 18px;" +
        "font:13px/1.5 system-ui,sans-serif;color:#111;max-width:520px";
      let rows = "";
      for (const [k, v] of HELP) {
        rows +=
          '<tr><td style="padding:1px 12px 1px 0;white-space:nowrap"><kbd style="border:1px solid #aaa;' +
          'border-radius:3px;padding:0 4px;background:#f3f3f3">' +
          k +
          "</kbd></td><td>" +
          v +
          "</td></tr>";
      }
      el.innerHTML =
        '<div style="font-weight:600;margin-bottom:6px">Hybrid Planner Studio: keys and mouse</div>' +
        "<table>" +
        rows +
        "</table>" +
        '<div style="margin-top:6px;color:#555">The bottom-left box shows the world position, ' +
        "grid cell and costmap cost under the cursor; the bar at the bottom right is the " +
        "scale. Press ? or Esc to close.</div>";
      el.addEventListener("click", () => showHelp(false));
      document.body.appendChild(el);
    }
    el.style.display = "block";
  }
  hp.showHelp = showHelp;

  // ------------------------------------------------------------------ markers
  const MIN_MARKERS = {
    "/robot": 9,
    "/footprint": 9,
    "/goal": 7,
    "/start": 7,
    "/lookahead": 4,
  };
  function keepMarkersVisible() {
    const m = window.__viserMutable;
    const cfg = readCfg();
    if (!m || !m.nodeRefFromName || !cfg) return;
    const mpp = hp.metresPerPixel();
    if (!mpp) return;
    const sizes = cfg.marker_radius || {};
    let changed = false;
    for (const name in MIN_MARKERS) {
      const obj = m.nodeRefFromName[name];
      const size = sizes[name];
      if (!obj || !size) continue;
      const k = Math.max(1, (MIN_MARKERS[name] * mpp) / size);
      if (Math.abs(obj.scale.x - k) > 1e-3 * k) {
        obj.scale.set(k, k, 1);
        changed = true;
      }
    }
    if (changed && m.requestRender) m.requestRender();
  }

  // ------------------------------------------------------------------ number boxes
  const NUMBER = /^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*$/;
  // Candidate control ids around a number box (a slider's box sits beside the slider that
  // carries the control's uuid); the server picks the one it knows.
  function controlIds(input) {
    const ids = [];
    if (input.id) ids.push(input.id);
    let el = input;
    for (let i = 0; i < 6 && el; i++) {
      el = el.parentElement;
      if (!el) break;
      if (el.id) ids.push(el.id);
      for (const c of el.querySelectorAll("[id]")) if (c.id && ids.indexOf(c.id) < 0) ids.push(c.id);
      if (ids.length > 40) break;
    }
    return ids.slice(0, 40);
  }
  function checkNumberBox(input) {
    if (!input || input.tagName !== "INPUT") return;
    if (input.getAttribute("inputmode") !== "decimal" && input.getAttribute("inputmode") !== "numeric")
      return;
    const text = input.value || input.__hpTyped || "";
    input.__hpTyped = "";
    if (NUMBER.test(input.value)) return;
    if (hp.send("invalid_number", { ids: controlIds(input), text: text.slice(0, 60) }))
      hp.pendingBoxes[hp.seq] = input;
  }
  // The box's content when the user left it (Enter or blur); the server puts the value back.
  document.addEventListener(
    "keydown",
    (ev) => {
      const t = ev.target;
      if (!t || t.tagName !== "INPUT") return;
      if (ev.key === "Enter") checkNumberBox(t);
      else if (ev.ctrlKey || ev.metaKey || ev.altKey) return; // Ctrl+a selects, types nothing
      else if (ev.key.length === 1) t.__hpTyped = (t.__hpTyped || "") + ev.key;
      else if ((ev.key === "Backspace" || ev.key === "Delete") && !t.value) t.__hpTyped = "";
    },
    true,
  );
  document.addEventListener(
    "focusin",
    (ev) => {
      if (ev.target && ev.target.tagName === "INPUT") ev.target.__hpTyped = "";
    },
    true,
  );
  document.addEventListener("focusout", (ev) => checkNumberBox(ev.target), true);

  // ------------------------------------------------------------------ keys
  function typing(ev) {
    const t = ev.target;
    if (!t || !t.tagName) return false;
    const tag = t.tagName.toLowerCase();
    return tag === "input" || tag === "textarea" || tag === "select" || t.isContentEditable;
  }
  hp.toggleMeasure = function (on) {
    hp.measure = (on === undefined ? !hp.measure : on) ? { a: null, b: null } : null;
    drawOverlay();
  };
  document.addEventListener("keydown", (ev) => {
    if (typing(ev) || ev.ctrlKey || ev.metaKey || ev.altKey) return;
    const k = ev.key;
    let handled = true;
    if (k === " ") hp.send("key", { key: "space" });
    else if (k === "s" || k === "r" || k === "f" || k === "c" || k === "z" || k === "y")
      hp.send("key", { key: k });
    else if (k === "m") hp.toggleMeasure();
    else if (k === "?") showHelp(!hp.help);
    else if (k === "Escape") {
      showHelp(false);
      hp.toggleMeasure(false);
    } else handled = false;
    if (handled) {
      ev.preventDefault();
      ev.stopPropagation();
    }
  });

  // ------------------------------------------------------------------ pointer on the map
  function onCanvas(ev) {
    const m = window.__viserMutable;
    return m && m.canvas && ev.target === m.canvas;
  }
  function editing() {
    const cfg = readCfg();
    return cfg && cfg.edit && cfg.edit.on ? cfg.edit : null;
  }
  window.addEventListener(
    "pointerdown",
    (ev) => {
      if (!onCanvas(ev) || ev.button !== 0) return;
      const w = hp.worldAt(ev.clientX, ev.clientY);
      if (!w) return;
      if (hp.measure) {
        if (!hp.measure.a || hp.measure.b) hp.measure = { a: w, b: null };
        else hp.measure.b = w;
        drawOverlay();
        ev.stopPropagation();
        ev.preventDefault();
        return;
      }
      const edit = editing();
      if (edit) {
        hp.stroke = { shape: edit.shape, a: w, b: w, pts: [w] };
        ev.stopPropagation();
        ev.preventDefault();
      }
    },
    true,
  );
  window.addEventListener(
    "pointermove",
    (ev) => {
      if (!onCanvas(ev) && !hp.stroke) return;
      const w = hp.worldAt(ev.clientX, ev.clientY);
      if (!w) return;
      hp.lastCursor = w;
      placeReadout();
      const el = box("hp-cursor");
      el.textContent = hp.describe(w[0], w[1]);
      el.dataset.x = String(w[0]);
      el.dataset.y = String(w[1]);
      if (hp.stroke) {
        hp.stroke.b = w;
        if (hp.stroke.shape !== "rectangle") {
          const last = hp.stroke.pts[hp.stroke.pts.length - 1];
          if (Math.hypot(w[0] - last[0], w[1] - last[1]) > 0.02) hp.stroke.pts.push(w);
          if (hp.stroke.pts.length >= 24) {
            hp.send("paint", { pts: hp.stroke.pts });
            hp.stroke.pts = [w];
            hp.stroke.sent = true;
          }
        }
        ev.stopPropagation();
        ev.preventDefault();
      }
      if (hp.measure || hp.stroke) drawOverlay();
    },
    true,
  );
  window.addEventListener(
    "pointerup",
    (ev) => {
      const st = hp.stroke;
      if (!st) return;
      hp.stroke = null;
      if (st.shape === "rectangle") hp.send("rectangle", { a: st.a, b: st.b });
      else hp.send("paint", { pts: st.pts, end: true });
      drawOverlay();
      ev.stopPropagation();
      ev.preventDefault();
    },
    true,
  );

  // Answers meant for this page only (#hp-reply): put a number box back to the value in force.
  function setBox(input, text) {
    const setter = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
    setter.call(input, text);
    input.dispatchEvent(new Event("input", { bubbles: true }));
    input.dispatchEvent(new Event("change", { bubbles: true }));
  }
  function readReply() {
    const el = document.getElementById("hp-reply");
    const t = el ? el.getAttribute("data-reply") || "" : "";
    if (t === hp.replyText) return;
    hp.replyText = t;
    let r = null;
    try {
      r = JSON.parse(t);
    } catch (e) {
      return;
    }
    if (r && r.restore !== undefined && hp.pendingBoxes[r.seq]) {
      const input = hp.pendingBoxes[r.seq];
      delete hp.pendingBoxes[r.seq];
      if (document.activeElement !== input || !NUMBER.test(input.value)) setBox(input, String(r.restore));
    }
  }
  new MutationObserver(() => readReply()).observe(document.body, {
    subtree: true,
    childList: true,
    attributes: true,
    attributeFilter: ["data-reply"],
  });

  // ------------------------------------------------------------------ periodic work
  function tick() {
    try {
      readReply();
      readInfo();
      placeReadout();
      drawScaleBar();
      keepMarkersVisible();
      if (hp.measure) drawOverlay();
    } catch (e) {
      /* the scene is not ready yet */
    }
  }
  setInterval(tick, 200);
  hp.ready = true;
})();
