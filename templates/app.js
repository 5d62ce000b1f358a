/* Grid2Guide kiosk page: no network, no framework. All venue text goes in as textContent. */
(function () {
  "use strict";
  var V = window.G2G_VENUE;
  var SVGNS = "http://www.w3.org/2000/svg";
  var params = new URLSearchParams(location.search);
  var kiosk = params.get("kiosk");
  var state = { origin: null, dest: null, profile: params.get("profile") === "step_free" ? "step_free" : "default",
                lang: V.languages[0], floor: null, route: null };
  var P = window.G2G_PHRASES, S = window.G2G_SUMMARIES;
  var byId = new Map(), floorById = new Map();
  V.pois.forEach(function (p) { byId.set(p.id, p); });
  V.floors.forEach(function (f) { floorById.set(f.id, f); });
  window.G2G_DATA = window.G2G_DATA || {};
  var $ = function (id) { return document.getElementById(id); };
  // the map's units: a cell is KX wide and KY tall (1 and 1 but for oblong cells)
  var KY = V.cell_shape[0], KX = V.cell_shape[1];
  function at(rc) { return [(rc[1] + 0.5) * KX, (rc[0] + 0.5) * KY]; }   // a cell's centre on the map

  function nm(item) { return (item.names && item.names[state.lang]) || item.name; }
  function tabLabel(f) { return f.short_name || nm(f); }

  function fold(s) { return s.normalize("NFD").replace(/[\u0300-\u036f]/g, "").toLowerCase(); }

  var ALPHABET = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";
  var DIGIT = Object.create(null);
  for (var a = 0; a < ALPHABET.length; a++) DIGIT[ALPHABET[a]] = a;

  function decodeRoute(s, origin, target, profile) {
    /* The inverse of site.encode_route: zigzag varints, 5 bits a character. */
    var pos = 0;
    function next() {
      var z = 0, shift = 0, d;
      do { d = DIGIT[s[pos++]]; z += (d & 31) * Math.pow(2, shift); shift += 5; } while (d & 32);
      return z % 2 ? -(z + 1) / 2 : z / 2;
    }
    var dm = next(), n = next(), lines = [], floors = [], i;
    for (i = 0; i < n; i++) lines.push(next());
    for (i = 0; i < n; i++) floors.push(V.floors[next()].id);
    var legs = [], nl = next(), r = origin.cell[0], c = origin.cell[1];
    for (var l = 0; l < nl; l++) {
      var floor = V.floors[next()].id, np = next(), poly = [];
      for (i = 0; i < np; i++) { r += next(); c += next(); poly.push([r, c]); }
      legs.push({ floor: floor, polyline: poly });
    }
    var distance = dm / 10, summary = next();
    return { origin: origin.id, target: target.id, distance_m: distance,
             time_s: Number((distance / V.speed_mps[profile]).toFixed(1)),
             legs: legs, lines: lines, floors: floors, summary: summary };
  }

  function spoken(m) {
    /* Metres as the steps say them (_steps.spoken). */
    var u = m < 10 ? 1 : m < 50 ? 5 : m < 200 ? 10 : 50;
    return Math.max(1, u * Math.floor(m / u + 0.5));
  }

  function routeSummary(route, lang) {
    var book = S[lang] || S[V.languages[0]], dest = byId.get(route.target);
    var values = { destination: (dest.names && dest.names[lang]) || dest.name, distance: String(spoken(route.distance_m)),
                   minutes: String(Math.max(1, Math.floor(route.time_s / 60 + 0.5))) };
    return book[route.summary].replace(/\{(destination|distance|minutes)\}/g, function (_, k) { return values[k]; });
  }

  function routeText(route, lang) {
    var book = P[lang] || P[V.languages[0]];
    return route.lines.map(function (id, i) { return (i + 1) + ". " + book[id]; });
  }

  function loadRoutes(profile, origin) {
    var key = profile + "/" + origin;
    if (Object.prototype.hasOwnProperty.call(window.G2G_DATA, key)) return Promise.resolve(window.G2G_DATA[key]);
    return new Promise(function (resolve, reject) {
      var s = document.createElement("script");
      s.src = "data/routes/" + profile + "/" + encodeURIComponent(origin) + ".js";
      s.onload = function () {
        Object.prototype.hasOwnProperty.call(window.G2G_DATA, key) ? resolve(window.G2G_DATA[key]) : reject(new Error("no data"));
      };
      s.onerror = function () { reject(new Error("cannot load " + s.src)); };
      document.head.appendChild(s);
    });
  }

  function matches(q, exclude) {
    var f = fold(q.trim());
    var out = V.pois.filter(function (p) {
      if (p.id === exclude) return false;
      if (!f) return true;
      var hay = [nm(p), p.name, p.category].concat(p.aliases || []).map(fold);
      return hay.some(function (h) { return h.indexOf(f) !== -1; });
    });
    out.sort(function (a, b) {
      var sa = fold(nm(a)).indexOf(f) === 0 ? 0 : 1, sb = fold(nm(b)).indexOf(f) === 0 ? 0 : 1;
      return sa - sb || nm(a).localeCompare(nm(b));
    });
    return out.slice(0, 12);
  }

  function combobox(input, list, onPick, excludeFn) {
    var active = -1, items = [];
    function close() { list.hidden = true; input.setAttribute("aria-expanded", "false"); active = -1; }
    function show() {
      items = matches(input.value, excludeFn());
      list.textContent = "";
      items.forEach(function (p, i) {
        var li = document.createElement("li");
        li.id = list.id + "-" + i;
        li.setAttribute("role", "option");
        li.dataset.poi = p.id;
        li.appendChild(document.createTextNode(nm(p)));
        var small = document.createElement("small");
        small.textContent = p.category + " · " + nm(floorById.get(p.floor));
        li.appendChild(small);
        li.addEventListener("mousedown", function (e) { e.preventDefault(); pick(i); });
        list.appendChild(li);
      });
      list.hidden = items.length === 0;
      input.setAttribute("aria-expanded", String(!list.hidden));
    }
    function mark() {
      Array.prototype.forEach.call(list.children, function (li, i) { li.setAttribute("aria-selected", String(i === active)); });
      if (active >= 0) input.setAttribute("aria-activedescendant", list.id + "-" + active);
    }
    function pick(i) { var p = items[i]; if (!p) return; input.value = nm(p); close(); onPick(p); }
    input.addEventListener("input", show);
    input.addEventListener("focus", show);
    input.addEventListener("blur", function () { setTimeout(close, 100); });
    input.addEventListener("keydown", function (e) {
      if (e.key === "ArrowDown") { if (list.hidden) show(); active = Math.min(active + 1, items.length - 1); mark(); e.preventDefault(); }
      else if (e.key === "ArrowUp") { active = Math.max(active - 1, 0); mark(); e.preventDefault(); }
      else if (e.key === "Enter") { pick(active >= 0 ? active : 0); e.preventDefault(); }
      else if (e.key === "Escape") { close(); }
    });
  }

  function el(tag, attrs, ns) {
    var n = ns ? document.createElementNS(SVGNS, tag) : document.createElement(tag);
    Object.keys(attrs || {}).forEach(function (k) { n.setAttribute(k, attrs[k]); });
    return n;
  }

  var overlays = {};

  function forwardUp() {
    /* On a kiosk with a facing, the maps turn so that up is the way the reader faces. */
    var o = kiosk && byId.get(kiosk);
    return o && typeof o.facing === "number" ? o.facing : null;
  }

  function buildPanels() {
    /* Floor panels and their images are made once; a route only redraws the overlays. The
       tabs go in ordinal order (the venue lists floors so). */
    var panels = $("panels"), tabs = $("tabs"), turn = forwardUp();
    V.floors.forEach(function (f) {
      var tab = el("button", { type: "button", role: "tab", id: "tab-" + f.id, "aria-controls": "panel-" + f.id });
      tab.addEventListener("click", function () { showFloor(f.id); });
      tabs.appendChild(tab);
      var panel = el("div", { "class": "panel", id: "panel-" + f.id, role: "tabpanel", "aria-labelledby": "tab-" + f.id });
      var h = el("h2", { id: "title-" + f.id }); panel.appendChild(h);
      var fw = f.cols * KX, fh = f.rows * KY, cx = fw / 2, cy = fh / 2, box = [0, 0, fw, fh];
      if (turn !== null) {
        var a = turn * Math.PI / 180, w = Math.abs(fw * Math.cos(a)) + Math.abs(fh * Math.sin(a)),
            hh = Math.abs(fw * Math.sin(a)) + Math.abs(fh * Math.cos(a));
        box = [cx - w / 2, cy - hh / 2, w, hh];
      }
      var svg = el("svg", { viewBox: box.join(" "), role: "img", id: "map-" + f.id }, true);
      var map = el("g", { "class": "map", transform: turn !== null ? "rotate(" + (-turn) + " " + cx + " " + cy + ")" : "" }, true);
      map.appendChild(el("image", { href: f.image, x: 0, y: 0, width: fw, height: fh, preserveAspectRatio: "none" }, true));
      overlays[f.id] = el("g", { "class": "overlay" }, true);
      map.appendChild(overlays[f.id]);
      svg.appendChild(map);
      panel.appendChild(svg);
      panels.appendChild(panel);
    });
    relabel();
  }

  function relabel() {
    V.floors.forEach(function (f) {
      $("title-" + f.id).textContent = nm(f);
      $("map-" + f.id).setAttribute("aria-label", "Map of " + nm(f) + (forwardUp() !== null ? ", turned so that up is the way you face" : ""));
    });
    if (state.origin) { $("origin").value = nm(state.origin); $("here").textContent = "You are here: " + nm(state.origin); }
    if (state.dest) $("dest").value = nm(state.dest);
  }

  function youAreHere(g, p, r) {
    /* An arrow at the kiosk pointing the way the reader faces: up, once the map is turned. */
    var x = at(p.cell)[0], y = at(p.cell)[1];
    g.appendChild(el("polygon", { "class": "you-are-here", fill: "#1b7f3b", stroke: "#fff", "stroke-width": r / 3,
                                  points: [x, y - 2 * r, x + r, y + r, x, y + 0.4 * r, x - r, y + r].join(" "),
                                  transform: "rotate(" + forwardUp() + " " + x + " " + y + ")" }, true));
  }

  function drawPanels(route) {
    var legsByFloor = new Map();
    (route ? route.legs : []).forEach(function (leg) {
      if (!legsByFloor.has(leg.floor)) legsByFloor.set(leg.floor, []);
      legsByFloor.get(leg.floor).push(leg.polyline);
    });
    V.floors.forEach(function (f) {
      var g = overlays[f.id];
      g.textContent = "";
      $("tab-" + f.id).textContent = tabLabel(f) + (legsByFloor.has(f.id) ? " •" : "");
      var sw = Math.max(f.cols * KX, f.rows * KY) / 160;
      (legsByFloor.get(f.id) || []).forEach(function (poly) {
        var pts = poly.map(function (rc) { return at(rc).join(","); }).join(" ");
        g.appendChild(el("polyline", { "class": "route", points: pts, "stroke-width": sw }, true));
      });
      if (route) {
        var a = byId.get(route.origin), b = byId.get(route.target);
        route.legs.forEach(function (leg, i) {
          if (leg.floor !== f.id) return;
          var first = leg.polyline[0], last = leg.polyline[leg.polyline.length - 1];
          if (i > 0) marker(g, first, "#6a1b9a", sw * 2.2, "portal-marker");
          if (i < route.legs.length - 1) marker(g, last, "#6a1b9a", sw * 2.2, "portal-marker");
        });
        if (a.floor === f.id && forwardUp() === null) marker(g, [a.cell[0], a.cell[1]], "#1b7f3b", sw * 2.6, "start-marker");
        if (b.floor === f.id) marker(g, [b.cell[0], b.cell[1]], "#d1341f", sw * 2.6, "end-marker");
      }
      if (forwardUp() !== null && byId.get(kiosk).floor === f.id) youAreHere(g, byId.get(kiosk), sw * 2.6);
    });
  }

  function marker(svg, rc, color, r, cls) {
    svg.appendChild(el("circle", { cx: at(rc)[0], cy: at(rc)[1], r: r, fill: color, stroke: "#fff", "stroke-width": r / 3, "class": cls }, true));
  }

  function showFloor(id) {
    state.floor = id;
    V.floors.forEach(function (f) {
      $("panel-" + f.id).hidden = f.id !== id;
      $("tab-" + f.id).setAttribute("aria-selected", String(f.id === id));
    });
  }

  function fmtTime(s) { var m = Math.max(1, Math.round(s / 60)); return m + " min"; }

  function showRoute() {
    var t0 = performance.now();
    var summary = $("summary"), steps = $("steps");
    steps.textContent = ""; summary.textContent = ""; $("route-summary").textContent = "";
    $("qr").hidden = true;
    if (!state.origin || !state.dest) { drawPanels(null); showFloor((state.origin || V.pois[0]).floor); return Promise.resolve(); }
    var origin = state.origin, dest = state.dest, profile = state.profile;
    return loadRoutes(profile, origin.id).then(function (data) {
      if (state.origin !== origin || state.dest !== dest || state.profile !== profile) return;
      var k = V.pois.indexOf(dest);
      var route = data[k] ? decodeRoute(data[k], origin, dest, profile) : null;
      state.route = route;
      if (!route) {
        var warn = el("span", { "class": "warn" });
        warn.textContent = profile === "step_free" ? "No step-free route to " + nm(dest) + ". Turn off “Step-free route” or ask at the information desk."
                                                  : "No route to " + nm(dest) + " from here.";
        summary.appendChild(warn);
        drawPanels(null); showFloor(dest.floor);
        return;
      }
      summary.textContent = "About " + Math.round(route.distance_m) + " m · " + fmtTime(route.time_s);
      $("route-summary").textContent = routeSummary(route, state.lang);
      routeText(route, state.lang).forEach(function (line, i) {
        var li = el("li", { tabindex: "0", "data-floor": route.floors[i] });
        li.textContent = line;
        li.addEventListener("click", function () { if (li.dataset.floor) showFloor(li.dataset.floor); });
        li.addEventListener("keydown", function (e) { if (e.key === "Enter" && li.dataset.floor) showFloor(li.dataset.floor); });
        steps.appendChild(li);
      });
      drawPanels(route);
      showFloor(route.legs[0].floor);
      if (kiosk && V.public_url) showQr(V.public_url.replace(/\/+$/, "") + "/index.html?from=" +
                                        encodeURIComponent(origin.id) + "&to=" + encodeURIComponent(dest.id));
      window.G2G_LAST_RENDER_MS = performance.now() - t0;
      document.body.dataset.routeShown = origin.id + ">" + dest.id;
    }).catch(function (err) { summary.textContent = "Route data missing: " + err.message; });
  }

  function showQr(url) {
    /* Drawn here from the deep link (the vendored qrcode-generator), one SVG path. */
    var qr = qrcode(0, "M");
    qr.addData(unescape(encodeURIComponent(url)), "Byte");
    qr.make();
    var n = qr.getModuleCount(), size = n + 4, d = [];
    for (var y = 0; y < n; y++) {
      for (var x = 0; x < n; x++) {
        if (!qr.isDark(y, x)) continue;
        var x0 = x;
        while (x + 1 < n && qr.isDark(y, x + 1)) x++;
        d.push("M" + (x0 + 2) + " " + (y + 2) + "h" + (x - x0 + 1) + "v1h-" + (x - x0 + 1) + "z");
      }
    }
    var box = $("qr-img"); box.textContent = "";
    var svg = el("svg", { viewBox: "0 0 " + size + " " + size, role: "img", "aria-label": "QR code for this route" }, true);
    svg.appendChild(el("rect", { width: size, height: size, fill: "#fff" }, true));
    svg.appendChild(el("path", { d: d.join(""), fill: "#000" }, true));
    box.appendChild(svg);
    $("qr").hidden = false;
  }

  function updateUrl() {
    var p = new URLSearchParams();
    if (kiosk) p.set("kiosk", kiosk); else if (state.origin) p.set("from", state.origin.id);
    if (state.dest) p.set("to", state.dest.id);
    if (state.profile === "step_free") p.set("profile", "step_free");
    try { history.replaceState(null, "", "?" + p.toString()); } catch (e) { /* file:// in some browsers */ }
  }

  function setDest(p) { state.dest = p; updateUrl(); return showRoute(); }
  function setOrigin(p) { state.origin = p; updateUrl(); return showRoute(); }

  function reset() {
    state.dest = null; $("dest").value = "";
    if (!kiosk) { state.origin = null; $("origin").value = ""; }
    updateUrl(); showRoute();
  }

  function init() {
    document.title = V.title + " — wayfinding";
    buildPanels();
    var langSel = $("lang");
    langSel.addEventListener("change", function () { state.lang = langSel.value; relabel(); showRoute(); });
    var sf = $("stepfree");
    sf.checked = state.profile === "step_free";
    sf.addEventListener("change", function () { state.profile = sf.checked ? "step_free" : "default"; updateUrl(); showRoute(); });
    combobox($("dest"), $("dest-list"), setDest, function () { return state.origin && state.origin.id; });
    combobox($("origin"), $("origin-list"), setOrigin, function () { return state.dest && state.dest.id; });
    $("reset").addEventListener("click", reset);
    $("print").addEventListener("click", function () { window.print(); });
    if ("speechSynthesis" in window) {
      var sp = $("speak"); sp.hidden = false;
      sp.addEventListener("click", function () {
        var text = [$("route-summary").textContent].concat(Array.prototype.map.call($("steps").children,
          function (li) { return li.textContent; })).join(" ").trim();
        if (!text) return;
        window.speechSynthesis.cancel();
        var u = new SpeechSynthesisUtterance(text); u.lang = state.lang; window.speechSynthesis.speak(u);
      });
    }
    if (kiosk && byId.has(kiosk)) {
      state.origin = byId.get(kiosk);
      $("origin-box").hidden = true;
      $("here").hidden = false;
      var idle;
      var arm = function () { clearTimeout(idle); idle = setTimeout(reset, (V.idle_reset_s || 90) * 1000); };
      ["pointerdown", "keydown", "input"].forEach(function (ev) { document.addEventListener(ev, arm, true); });
      arm();
    } else if (byId.has(params.get("from"))) {
      state.origin = byId.get(params.get("from"));
    }
    var to = params.get("to");
    if (byId.has(to)) state.dest = byId.get(to);
    relabel();
    showRoute();
  }
  window.G2G = { setDest: function (id) { $("dest").value = nm(byId.get(id)); return setDest(byId.get(id)); },
                 setOrigin: function (id) { return setOrigin(byId.get(id)); },
                 route: function () { return state.route && { legs: state.route.legs, distance_m: state.route.distance_m,
                                                              time_s: state.route.time_s, text: routeText(state.route, state.lang),
                                                              summary: routeSummary(state.route, state.lang) }; } };
  init();
})();
