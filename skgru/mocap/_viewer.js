// The motion viewer of skgru.mocap.save_html: stick figures drawn on 2-D
// canvases through a perspective camera that orbits a target point.
// The page's data (skeleton, frames as base64 float32) is the JSON element
// #skgru-motion-data; window.skgruViewer exposes what is drawn.
(function () {
  "use strict";

  var DATA = JSON.parse(document.getElementById("skgru-motion-data").textContent);
  var DEG = Math.PI / 180;
  var NEAR = 1e-3 * DATA.height;        // the camera's near plane, in the data's units
  var SPEEDS = [0.1, 0.25, 0.5, 1, 2, 4];
  var names = DATA.skeleton.names;
  var parents = DATA.skeleton.parents;
  var sides = DATA.skeleton.sides;
  var nJoints = names.length;
  var nFrames = DATA.nFrames;

  // ------------------------------------------------------------------ data

  function decodeFloats(text) {
    var raw = atob(text);
    var bytes = new Uint8Array(raw.length);
    for (var i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    if (new Uint8Array(new Uint16Array([1]).buffer)[0] === 1) {
      return new Float32Array(bytes.buffer);
    }
    // A big-endian machine reads the little-endian numbers one by one.
    var view = new DataView(bytes.buffer);
    var out = new Float32Array(bytes.length / 4);
    for (var j = 0; j < out.length; j++) out[j] = view.getFloat32(4 * j, true);
    return out;
  }

  // The camera follows a smoothed floor track of the root, so that the
  // pelvis's sway within a stride does not shake the picture.
  function smoothTrack(pos, n, halfWindow) {
    var track = new Float64Array(2 * n);
    for (var t = 0; t < n; t++) {
      var sx = 0, sy = 0, count = 0;
      for (var s = Math.max(0, t - halfWindow); s <= Math.min(n - 1, t + halfWindow); s++) {
        sx += pos[3 * nJoints * s];
        sy += pos[3 * nJoints * s + 1];
        count++;
      }
      track[2 * t] = sx / count;
      track[2 * t + 1] = sy / count;
    }
    return track;
  }

  var halfWindow = Math.max(0, Math.round(0.25 * DATA.frameRate));
  var motions = DATA.motions.map(function (m) {
    var pos = decodeFloats(m.positions);
    var n = m.nFrames;
    var track = smoothTrack(pos, n, halfWindow);
    var cx = 0, cy = 0;
    for (var t = 0; t < n; t++) { cx += track[2 * t]; cy += track[2 * t + 1]; }
    cx /= n; cy /= n;
    var extent = 0;
    for (var u = 0; u < n; u++) {
      extent = Math.max(extent, Math.hypot(track[2 * u] - cx, track[2 * u + 1] - cy));
    }
    return { label: m.label, n: n, pos: pos, track: track, centre: [cx, cy], extent: extent };
  });

  // ----------------------------------------------------------------- state

  var state = {
    frame: 0,
    playing: false,
    clock: 0,          // frames since the start, fractional, while playing
    last: null,        // the animation's previous time stamp (ms)
    speed: 1,
    loop: true,
    follow: true,
    azimuth: DATA.camera.azimuth,
    elevation: DATA.camera.elevation,
    zoom: 1,
    target: null,      // a fixed target for every panel, set through setView
    distance: null     // a fixed distance, set through setView
  };

  // ---------------------------------------------------------------- camera

  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) {
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  }
  function unit(a) { var l = Math.hypot(a[0], a[1], a[2]); return [a[0] / l, a[1] / l, a[2] / l]; }

  function shownFrame(m) { return Math.min(state.frame, m.n - 1); }

  function camera(index) {
    var m = motions[index];
    var panel = panels[index];
    var f = shownFrame(m);
    var zMid = DATA.floorZ + 0.5 * DATA.height;
    var target, distance;
    if (state.target) {
      target = state.target.slice();
    } else if (state.follow) {
      target = [m.track[2 * f], m.track[2 * f + 1], zMid];
    } else {
      target = [m.centre[0], m.centre[1], zMid];
    }
    if (state.distance) {
      distance = state.distance;
    } else if (state.follow || state.target) {
      distance = DATA.camera.distance * state.zoom;
    } else {
      // The whole walk in view.
      var fit = 1.15 * (m.extent + 0.5 * DATA.height) / Math.tan(0.5 * DATA.camera.fov * DEG);
      distance = Math.max(DATA.camera.distance, fit) * state.zoom;
    }
    var az = state.azimuth * DEG, el = state.elevation * DEG;
    var eye = [target[0] + distance * Math.cos(el) * Math.cos(az),
               target[1] + distance * Math.cos(el) * Math.sin(az),
               target[2] + distance * Math.sin(el)];
    var forward = unit(sub(target, eye));
    var right = unit(cross(forward, [0, 0, 1]));
    var up = cross(right, forward);
    var width = panel.width, height = panel.height;
    return {
      eye: eye, target: target, distance: distance, forward: forward, right: right, up: up,
      azimuth: state.azimuth, elevation: state.elevation, fov: DATA.camera.fov,
      focal: 0.5 * height / Math.tan(0.5 * DATA.camera.fov * DEG),
      cx: 0.5 * width, cy: 0.5 * height, width: width, height: height, near: NEAR
    };
  }

  // Camera coordinates (right, up, depth) of a world point.
  function toCamera(cam, p) {
    var v = sub(p, cam.eye);
    return [dot(v, cam.right), dot(v, cam.up), dot(v, cam.forward)];
  }

  function toScreen(cam, c) {
    return [cam.cx + cam.focal * c[0] / c[2], cam.cy - cam.focal * c[1] / c[2]];
  }

  // A world segment on the screen, cut at the near plane; null when behind.
  function segment(cam, a, b) {
    var ca = toCamera(cam, a), cb = toCamera(cam, b);
    if (ca[2] < cam.near && cb[2] < cam.near) return null;
    if (ca[2] < cam.near || cb[2] < cam.near) {
      var s = (cam.near - ca[2]) / (cb[2] - ca[2]);
      var cut = [ca[0] + s * (cb[0] - ca[0]), ca[1] + s * (cb[1] - ca[1]), cam.near];
      if (ca[2] < cam.near) ca = cut; else cb = cut;
    }
    return [toScreen(cam, ca), toScreen(cam, cb)];
  }

  // ---------------------------------------------------------------- layout

  function element(tag, attributes, text) {
    var node = document.createElement(tag);
    for (var key in attributes) node.setAttribute(key, attributes[key]);
    if (text !== undefined) node.textContent = text;
    return node;
  }

  var root = document.getElementById("skgru-viewer");
  root.dataset.nFrames = String(nFrames);
  root.dataset.nMotions = String(motions.length);
  var header = element("header");
  header.appendChild(element("h1", {}, DATA.title));
  var legend = element("p", { "class": "legend" });
  [["left", "left limbs"], ["right", "right limbs"], ["center", "trunk"]].forEach(function (item) {
    var key = element("span", { "class": "key" });
    var swatch = element("span", { "class": "swatch" });
    swatch.style.background = DATA.colours[item[0]];
    key.appendChild(swatch);
    key.appendChild(document.createTextNode(item[1]));
    legend.appendChild(key);
  });
  header.appendChild(legend);
  root.appendChild(header);

  var strip = element("div", { "class": "panels" });
  var panels = motions.map(function (m, i) {
    var figure = element("figure", { "class": "panel" });
    figure.appendChild(element("figcaption", {}, m.label));
    var canvas = element("canvas", {
      "data-motion": String(i), "data-frame": "0",
      "aria-label": "motion " + (i + 1) + ": " + m.label, "role": "img"
    });
    figure.appendChild(canvas);
    strip.appendChild(figure);
    return { canvas: canvas, context: canvas.getContext("2d"), width: 0, height: 0,
             joints: [], drawnFrame: 0 };
  });
  root.appendChild(strip);

  var controls = element("div", { "class": "controls" });
  var playButton = element("button", { id: "skgru-play", type: "button" }, "\u25B6 Play");
  var slider = element("input", {
    id: "skgru-slider", type: "range", min: "0", max: String(nFrames - 1), step: "1",
    value: "0", "aria-label": "frame"
  });
  var readout = element("span", { id: "skgru-readout", "class": "readout" });
  var speedLabel = element("label", {}, "speed ");
  var speedMenu = element("select", { id: "skgru-speed" });
  SPEEDS.forEach(function (s) {
    var option = element("option", { value: String(s) }, s + "\u00D7");
    if (s === 1) option.selected = true;
    speedMenu.appendChild(option);
  });
  speedLabel.appendChild(speedMenu);
  function checkbox(id, text, checked) {
    var label = element("label");
    var box = element("input", { id: id, type: "checkbox" });
    box.checked = checked;
    label.appendChild(box);
    label.appendChild(document.createTextNode(" " + text));
    return { label: label, box: box };
  }
  var follow = checkbox("skgru-follow", "follow", true);
  var loop = checkbox("skgru-loop", "loop", true);
  var resetButton = element("button", { id: "skgru-reset", type: "button" }, "reset view");
  [playButton, slider, readout, speedLabel, follow.label, loop.label, resetButton].forEach(
    function (node) { controls.appendChild(node); });
  root.appendChild(controls);

  var unitText = DATA.units ? " " + DATA.units : "";
  root.appendChild(element("p", { "class": "help" },
    "Drag a panel to orbit, wheel to zoom; space plays and pauses, \u2190 \u2192 step a frame. " +
    "Floor grid: " + DATA.gridGap + unitText + "."));

  function layout() {
    var available = Math.max(160, root.clientWidth);
    // 12 px between panels and a 1 px border around each canvas; below 160 px
    // a panel is too small to see a figure, and the panels wrap instead.
    var perPanel = Math.floor((available - 12 * (motions.length - 1)) / motions.length) - 2;
    var width = Math.max(160, Math.min(560, perPanel));
    var height = Math.round(Math.max(240, Math.min(1.1 * width, 540,
                                                   window.innerHeight - 170)));
    var ratio = window.devicePixelRatio || 1;
    panels.forEach(function (panel) {
      panel.width = width;
      panel.height = height;
      panel.canvas.style.width = width + "px";
      panel.canvas.style.height = height + "px";
      panel.canvas.width = Math.round(width * ratio);
      panel.canvas.height = Math.round(height * ratio);
      panel.context.setTransform(ratio, 0, 0, ratio, 0, 0);
    });
  }

  // --------------------------------------------------------------- drawing

  function worldJoint(m, f, j) {
    var k = 3 * (nJoints * f + j);
    return [m.pos[k], m.pos[k + 1], m.pos[k + 2]];
  }

  function drawFloor(ctx, cam, m, f) {
    var gap = DATA.gridGap, z = DATA.floorZ;
    var reach = 2.0 * DATA.height + (state.follow || state.target ? 0 : m.extent);
    var cx = cam.target[0], cy = cam.target[1];
    var x0 = Math.ceil((cx - reach) / gap), x1 = Math.floor((cx + reach) / gap);
    var y0 = Math.ceil((cy - reach) / gap), y1 = Math.floor((cy + reach) / gap);
    ctx.save();
    ctx.strokeStyle = DATA.floorColour;
    ctx.globalAlpha = 0.45;
    ctx.lineWidth = 1;
    ctx.beginPath();
    var lines = [];
    for (var i = x0; i <= x1; i++) lines.push([[i * gap, cy - reach, z], [i * gap, cy + reach, z]]);
    for (var k = y0; k <= y1; k++) lines.push([[cx - reach, k * gap, z], [cx + reach, k * gap, z]]);
    lines.forEach(function (line) {
      var s = segment(cam, line[0], line[1]);
      if (s) { ctx.moveTo(s[0][0], s[0][1]); ctx.lineTo(s[1][0], s[1][1]); }
    });
    ctx.stroke();
    // The root's track on the floor so far: drift and turns show at a glance.
    ctx.globalAlpha = 0.6;
    ctx.strokeStyle = "#999999";
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    for (var t = 1; t <= f; t++) {
      var s2 = segment(cam, [m.track[2 * t - 2], m.track[2 * t - 1], z],
                       [m.track[2 * t], m.track[2 * t + 1], z]);
      if (s2) { ctx.moveTo(s2[0][0], s2[0][1]); ctx.lineTo(s2[1][0], s2[1][1]); }
    }
    ctx.stroke();
    ctx.restore();
  }

  function drawPanel(index) {
    var m = motions[index], panel = panels[index], ctx = panel.context;
    var f = shownFrame(m);
    var cam = camera(index);
    ctx.clearRect(0, 0, panel.width, panel.height);
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, panel.width, panel.height);
    drawFloor(ctx, cam, m, f);

    var inCamera = [], screen = [];
    for (var j = 0; j < nJoints; j++) {
      var c = toCamera(cam, worldJoint(m, f, j));
      inCamera.push(c);
      screen.push(c[2] > cam.near ? toScreen(cam, c) : null);
    }
    // Bones and joints far to near, so that the nearer limbs cover the others.
    var items = [];
    for (var b = 0; b < nJoints; b++) {
      if (parents[b] >= 0) {
        items.push({ depth: 0.5 * (inCamera[b][2] + inCamera[parents[b]][2]), bone: b });
      }
      items.push({ depth: inCamera[b][2] - 1e-6 * DATA.height, joint: b });
    }
    items.sort(function (a, b) { return b.depth - a.depth; });
    ctx.save();
    if (state.frame > m.n - 1) ctx.globalAlpha = 0.45;   // this motion has ended
    ctx.lineCap = "round";
    items.forEach(function (item) {
      if (item.bone !== undefined) {
        var s = segment(cam, worldJoint(m, f, parents[item.bone]), worldJoint(m, f, item.bone));
        if (!s) return;
        ctx.strokeStyle = DATA.colours[sides[item.bone]];
        ctx.lineWidth = 3;
        ctx.beginPath();
        ctx.moveTo(s[0][0], s[0][1]);
        ctx.lineTo(s[1][0], s[1][1]);
        ctx.stroke();
      } else if (screen[item.joint]) {
        ctx.fillStyle = DATA.colours[sides[item.joint]];
        ctx.beginPath();
        ctx.arc(screen[item.joint][0], screen[item.joint][1], 3.5, 0, 2 * Math.PI);
        ctx.fill();
      }
    });
    ctx.restore();

    ctx.fillStyle = "#555555";
    ctx.font = "12px sans-serif";
    ctx.textBaseline = "top";
    if (state.frame > m.n - 1) {
      ctx.fillText("ended at frame " + (m.n - 1), 8, 8);
    }
    panel.joints = screen;
    panel.drawnFrame = f;
    panel.canvas.dataset.frame = String(f);
  }

  function timeText(frame) {
    var text = "frame " + frame + " / " + (nFrames - 1);
    if (DATA.timeKnown) text += " \u00B7 " + (frame / DATA.frameRate).toFixed(2) + " s";
    return text;
  }

  function draw() {
    for (var i = 0; i < panels.length; i++) drawPanel(i);
    slider.value = String(state.frame);
    readout.textContent = timeText(state.frame);
    document.body.dataset.frame = String(state.frame);
    playButton.textContent = state.playing ? "\u275A\u275A Pause" : "\u25B6 Play";
    document.body.dataset.playing = state.playing ? "true" : "false";
  }

  // -------------------------------------------------------------- playback

  function setFrame(k) {
    k = Math.round(Number(k));
    if (!isFinite(k)) return;
    state.frame = Math.max(0, Math.min(nFrames - 1, k));
    state.clock = state.frame;
    draw();
  }

  function tick(now) {
    if (!state.playing) return;
    if (state.last !== null) {
      state.clock += (now - state.last) / 1000 * DATA.frameRate * state.speed;
    }
    state.last = now;
    var k = Math.floor(state.clock);
    if (k > nFrames - 1) {
      if (state.loop && nFrames > 1) {
        state.clock = state.clock % nFrames;
        k = Math.floor(state.clock);
      } else {
        k = nFrames - 1;
        state.playing = false;
      }
    }
    if (k !== state.frame || !state.playing) {
      state.frame = k;
      draw();
    }
    if (state.playing) window.requestAnimationFrame(tick);
  }

  function play() {
    if (state.playing) return;
    if (state.frame >= nFrames - 1) state.frame = 0;   // play again from the start
    state.playing = true;
    state.clock = state.frame;
    state.last = null;
    draw();
    window.requestAnimationFrame(tick);
  }

  function pause() {
    state.playing = false;
    draw();
  }

  function setSpeed(s) {
    s = Number(s);
    if (!(s > 0)) return;
    state.speed = s;
    speedMenu.value = String(s);
  }

  function setView(options) {
    options = options || {};
    if (options.azimuth !== undefined) state.azimuth = Number(options.azimuth);
    if (options.elevation !== undefined) {
      state.elevation = Math.max(-10, Math.min(89, Number(options.elevation)));
    }
    if (options.zoom !== undefined) state.zoom = Math.max(0.05, Math.min(50, Number(options.zoom)));
    if (options.follow !== undefined) { state.follow = !!options.follow; follow.box.checked = state.follow; }
    if (options.target !== undefined) state.target = options.target ? options.target.map(Number) : null;
    if (options.distance !== undefined) state.distance = options.distance ? Number(options.distance) : null;
    draw();
  }

  function resetView() {
    state.azimuth = DATA.camera.azimuth;
    state.elevation = DATA.camera.elevation;
    state.zoom = 1;
    state.target = null;
    state.distance = null;
    draw();
  }

  // ---------------------------------------------------------------- events

  playButton.addEventListener("click", function () { if (state.playing) pause(); else play(); });
  slider.addEventListener("input", function () { state.playing = false; setFrame(slider.value); });
  speedMenu.addEventListener("change", function () { setSpeed(speedMenu.value); });
  follow.box.addEventListener("change", function () { state.follow = follow.box.checked; draw(); });
  loop.box.addEventListener("change", function () { state.loop = loop.box.checked; });
  resetButton.addEventListener("click", resetView);

  var drag = null;
  panels.forEach(function (panel) {
    var canvas = panel.canvas;
    canvas.addEventListener("pointerdown", function (e) {
      drag = { x: e.clientX, y: e.clientY, azimuth: state.azimuth, elevation: state.elevation };
      if (canvas.setPointerCapture) canvas.setPointerCapture(e.pointerId);
      e.preventDefault();
    });
    canvas.addEventListener("pointermove", function (e) {
      if (!drag) return;
      // Dragging right turns the figure as if taken by the hand: the camera
      // goes round the other way.
      state.azimuth = drag.azimuth - 0.4 * (e.clientX - drag.x);
      state.elevation = Math.max(-10, Math.min(89, drag.elevation + 0.4 * (e.clientY - drag.y)));
      draw();
    });
    function release() { drag = null; }
    canvas.addEventListener("pointerup", release);
    canvas.addEventListener("pointercancel", release);
    canvas.addEventListener("wheel", function (e) {
      e.preventDefault();
      var step = e.deltaMode === 1 ? 40 * e.deltaY : e.deltaY;   // lines or pixels
      state.zoom = Math.max(0.05, Math.min(50, state.zoom * Math.exp(0.0015 * step)));
      if (state.distance) state.distance *= Math.exp(0.0015 * step);
      draw();
    }, { passive: false });
  });

  document.addEventListener("keydown", function (e) {
    var tag = e.target && e.target.tagName;
    var box = tag === "INPUT" && e.target.type !== "range";
    if (e.key === " ") {
      // Buttons, menus and boxes keep the space bar (a focused button plays
      // on it by itself).
      if (tag === "BUTTON" || tag === "SELECT" || box) return;
      e.preventDefault();
      if (state.playing) pause(); else play();
    } else if (e.key === "ArrowRight" || e.key === "ArrowLeft") {
      // The slider moves itself, and its input event shows the frame.
      if (tag === "SELECT" || tag === "INPUT") return;
      e.preventDefault();
      state.playing = false;
      setFrame(state.frame + (e.key === "ArrowRight" ? 1 : -1));
    }
  });

  window.addEventListener("resize", function () { layout(); draw(); });

  // ------------------------------------------------------------------- API

  window.skgruViewer = {
    nFrames: nFrames,
    nMotions: motions.length,
    frameRate: DATA.frameRate,
    units: DATA.units,
    labels: motions.map(function (m) { return m.label; }),
    frame: function () { return state.frame; },
    setFrame: setFrame,
    play: play,
    pause: pause,
    isPlaying: function () { return state.playing; },
    speed: function () { return state.speed; },
    setSpeed: setSpeed,
    view: function () {
      return { azimuth: state.azimuth, elevation: state.elevation, zoom: state.zoom,
               follow: state.follow, target: state.target, distance: state.distance };
    },
    setView: setView,
    resetView: resetView,
    camera: camera,
    // Where each joint of motion m is drawn now: [x, y] in CSS pixels from the
    // top left of its canvas, null for a joint behind the camera.
    joints: function (m) { return panels[m].joints.map(function (p) { return p && p.slice(); }); },
    drawnFrame: function (m) { return panels[m].drawnFrame; },
    canvas: function (m) { return panels[m].canvas; },
    errors: window.skgruErrors || []
  };

  layout();
  draw();
  document.body.dataset.ready = "true";
})();
