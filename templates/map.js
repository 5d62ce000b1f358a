/* Grid2Guide kiosk page, map.js: the SVG map. One panel per floor with its tab (made once:
   the plan, painted once, under the layers a route redraws), the closed zones hatched, the
   route's legs, its start, end and floor changes with their words, "You are here", and a
   kiosk's map turned so that up is the way its reader faces.
   Uses from G2GPage: V, kiosk, state, byId, floorById, $, el; nm, ui, kindWords,
   relabel (i18n.js), zonesOf (load.js), closedSet (closures.js), markScale, frameMap (frame.js).
   Gives frame.js planBoxes and overlays, filled by buildPanels. */
(function () {
  "use strict";
  var G = window.G2GPage, V = G.V, kiosk = G.kiosk, state = G.state, byId = G.byId, floorById = G.floorById, $ = G.$,
      el = G.el;

  // the map's units: a cell is KX wide and KY tall (1 and 1 but for oblong cells)
  var KY = V.cell_shape[0], KX = V.cell_shape[1];
  function at(rc) { return [(rc[1] + 0.5) * KX, (rc[0] + 0.5) * KY]; }   // a cell's centre on the map

  function tabLabel(f) { return f.short_name || G.nm(f); }
  function tabName(f, order) {
    /* A floor tab's accessible name: what it shows first ("1 · Ground Floor"), so that a voice
       user can say what they see (WCAG 2.5.3), then the full name when the tab shows a short
       one, then ", part 1 of the route". */
    var shows = (order >= 0 ? (order + 1) + " · " : "") + tabLabel(f);
    return shows + (tabLabel(f) !== G.nm(f) ? G.ui("gap") + G.nm(f) : "") + (order >= 0 ? G.ui("part", { n: order + 1 }) : "");
  }

  var overlays = {}, planBoxes = {}, zoneLayers = {};   // per floor: its route layer, the whole (turned) plan's box,
                                                         // the closed zones' layer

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
      // the plan and the route are two stacked SVGs with one box: the plan's is a layer of its
      // own, painted once, so drawing a route repaints only the route
      var rotate = turn !== null ? "rotate(" + (-turn) + " " + cx + " " + cy + ")" : "";
      var stage = el("div", { "class": "stage" });
      planBoxes[f.id] = box;
      var plan = el("svg", { viewBox: box.join(" "), "class": "plan", "aria-hidden": "true" }, true);
      var under = el("g", { transform: rotate }, true);
      under.appendChild(el("image", { href: f.image, x: 0, y: 0, width: fw, height: fh, preserveAspectRatio: "none" }, true));
      plan.appendChild(under);
      var svg = el("svg", { viewBox: box.join(" "), role: "img", id: "map-" + f.id, "class": "over" }, true);
      var map = el("g", { "class": "map", transform: rotate }, true);
      var w = Math.max(fw, fh) / 90, defs = el("defs", {}, true), hatch = el("pattern", {
        id: "hatch-" + V.floors.indexOf(f), patternUnits: "userSpaceOnUse", width: w, height: w,
        patternTransform: "rotate(45)" }, true);
      hatch.appendChild(el("rect", { width: w / 2.5, height: w, "class": "hatch" }, true));
      defs.appendChild(hatch);
      svg.appendChild(defs);
      zoneLayers[f.id] = el("g", { "class": "zones" }, true);
      overlays[f.id] = el("g", { "class": "overlay" }, true);
      map.appendChild(zoneLayers[f.id]);
      map.appendChild(overlays[f.id]);
      svg.appendChild(map);
      stage.appendChild(plan);
      stage.appendChild(svg);
      panel.appendChild(stage);
      panels.appendChild(panel);
    });
    G.relabel();
  }

  function youAreHere(g, p, r) {
    /* An arrow at the kiosk pointing the way the reader faces: up, once the map is turned. */
    var x = at(p.cell)[0], y = at(p.cell)[1];
    g.appendChild(el("polygon", { "class": "you-are-here", fill: "#1b7f3b", stroke: "#fff", "stroke-width": r / 3,
                                  points: [x, y - 2 * r, x + r, y + r, x, y + 0.4 * r, x - r, y + r].join(" "),
                                  transform: "rotate(" + forwardUp() + " " + x + " " + y + ")" }, true));
  }

  function drawZones() {
    /* Each closed zone hatched on its floor (closed by status.js or by its hours). */
    var shut = G.zonesOf(G.closedSet());
    V.floors.forEach(function (f, k) {
      var g = zoneLayers[f.id];
      g.textContent = "";
      shut.forEach(function (z) {
        var zone = V.zones[z];
        if (zone.floor !== f.id) return;
        var shape = el("polygon", { "class": "zone-closed", fill: "url(#hatch-" + k + ")", "data-zone": zone.id,
          points: zone.polygon.map(function (rc) { return [rc[1] * KX, rc[0] * KY].join(","); }).join(" "),
          "stroke-width": Math.max(f.cols * KX, f.rows * KY) / 300 }, true);
        var title = el("title", {}, true);
        title.textContent = G.nm(zone);
        shape.appendChild(title);
        g.appendChild(shape);
      });
    });
  }

  function drawPanels(route) {
    drawZones();
    var legsByFloor = new Map();
    (route ? route.legs : []).forEach(function (leg) {
      if (!legsByFloor.has(leg.floor)) legsByFloor.set(leg.floor, []);
      legsByFloor.get(leg.floor).push(leg.polyline);
    });
    var onRoute = route ? floorsInOrder(route) : [];
    V.floors.forEach(function (f) {
      var g = overlays[f.id];
      g.textContent = "";
      var order = onRoute.indexOf(f.id), tab = $("tab-" + f.id);
      tab.textContent = (order >= 0 ? (order + 1) + " · " : "") + tabLabel(f);
      tab.classList.toggle("on-route", order >= 0);
      tab.setAttribute("aria-label", tabName(f, order));
      var sw = Math.max(f.cols * KX, f.rows * KY) / 160 * G.markScale(f);
      (legsByFloor.get(f.id) || []).forEach(function (poly) {
        var pts = poly.map(function (rc) { return at(rc).join(","); }).join(" ");
        g.appendChild(el("polyline", { "class": "route", points: pts, "stroke-width": sw }, true));
      });
      if (route) {
        var a = byId.get(route.origin), b = byId.get(route.target);
        route.legs.forEach(function (leg, i) {
          if (leg.floor !== f.id) return;
          var first = leg.polyline[0], last = leg.polyline[leg.polyline.length - 1];
          if (i > 0 && route.legs[i - 1].floor !== f.id) marker(g, first, sw * 2.2, "portal-marker");
          var next = route.legs[i + 1];
          if (next && next.floor !== f.id) {           // where the route changes floor: which way, and to where
            marker(g, last, sw * 2.2, "portal-marker");
            portalLabel(g, last, f, floorById.get(next.floor), sw);
          }
        });
        if (a.floor === f.id && forwardUp() === null) marker(g, [a.cell[0], a.cell[1]], sw * 2.6, "start-marker");
        if (b.floor === f.id) {                        // a diamond: not by colour alone
          var c = at(b.cell), r = sw * 3.2;
          g.appendChild(el("polygon", { "class": "end-marker", stroke: "#fff", "stroke-width": r / 4,
                                        points: [c[0], c[1] - r, c[0] + r, c[1], c[0], c[1] + r, c[0] - r, c[1]].join(" ") }, true));
        }
      }
      if (forwardUp() !== null && byId.get(kiosk).floor === f.id) youAreHere(g, byId.get(kiosk), sw * 2.6);
      if (!route) hereMark(g, f, sw);
    });
  }

  function floorsInOrder(route) {
    var out = [];
    route.legs.forEach(function (leg) { if (out.indexOf(leg.floor) < 0) out.push(leg.floor); });
    return out;
  }

  var portalAt = new Map();
  V.portals.forEach(function (p) { p.cells.forEach(function (c) { portalAt.set(c.join(","), p); }); });

  function portalLabel(g, rc, from, to, sw) {
    /* "escalator up to First Floor" beside the portal the route takes. */
    var p = portalAt.get([from.id, rc[0], rc[1]].join(","));
    if (!p) return;
    var w = G.kindWords(state.lang), mark = p.kind === "walkway" ? w.walk : w.mark;   // a walkway: no up or down
    mapLabel(g, rc, from, sw, "portal-label", mark.replace("{portal}", w.portal[p.kind])
      .replace("{updown}", w.updown[to.ordinal > from.ordinal ? "up" : "down"]).replace("{floor}", to.to[state.lang] || to.to[V.languages[0]]));
  }

  function mapLabel(g, rc, f, sw, cls, words) {
    /* Words just above cell ``rc`` on floor ``f``'s map: centred on it and kept inside the
       plan, or, on a map turned forward-up, turned back so that they read upright. */
    var pt = at(rc), width = f.cols * KX, turn = forwardUp();
    var x = turn === null ? Math.min(Math.max(pt[0], width * 0.25), width * 0.75) : pt[0];
    var attrs = { x: x, y: Math.max(pt[1] - sw * 3.5, sw * 4.5), "class": cls, "text-anchor": "middle",
                  "font-size": sw * 4.5, "stroke-width": sw * 1.4,
                  direction: V.language[state.lang].dir };                // the map is ltr, an Arabic label is not
    if (turn !== null) attrs.transform = "rotate(" + turn + " " + pt[0] + " " + pt[1] + ")";
    var text = el("text", attrs, true);
    text.textContent = words;                                           // venue names as text, never markup
    g.appendChild(text);
  }

  function hereMark(g, f, sw) {
    /* No route yet: "You are here" at the origin (the kiosk, or the place chosen), on its floor
       (a kiosk that faces a way has its arrow there already). */
    var o = state.origin;
    if (!o || o.floor !== f.id) return;
    if (forwardUp() === null) marker(g, o.cell, sw * 2.6, "start-marker");
    mapLabel(g, o.cell, f, sw, "here-label", G.ui("here", { name: G.nm(o) }));
  }

  function marker(svg, rc, r, cls) {
    svg.appendChild(el("circle", { cx: at(rc)[0], cy: at(rc)[1], r: r, stroke: "#fff", "stroke-width": r / 3, "class": cls }, true));
  }

  function showFloor(id) {
    state.floor = id;
    V.floors.forEach(function (f) {
      $("panel-" + f.id).hidden = f.id !== id;
      $("tab-" + f.id).setAttribute("aria-selected", String(f.id === id));
    });
    G.frameMap(id);
  }

  Object.assign(G, { planBoxes: planBoxes, overlays: overlays, forwardUp: forwardUp, buildPanels: buildPanels,
                     drawPanels: drawPanels, showFloor: showFloor });
})();
