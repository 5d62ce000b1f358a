/* Grid2Guide kiosk page, directions.js: the route shown (showRoute): found for the origin and
   destination chosen, its distance and time, its summary (early when its hours close the
   destination now), its steps, the map, the closures banner and the controls that go with a
   route; or the plain words that there is none, and why.
   Uses from G2GPage: V, R (routes.js), state, zonesAt, $, el; ui, nm, helpText, isolate,
   routeNumbers, routeSummary, routeText (i18n.js), findRoute, zonesOf (load.js), hoursNow,
   opensAt (hours.js), closedSet, closuresKey, showClosures, zoneUntil, causes, closedWords
   (closures.js), sayNearest (nearest.js), drawPanels, showFloor (map.js), cancelQr, qrLater
   (qr.js). */
(function () {
  "use strict";
  var G = window.G2GPage, V = G.V, R = G.R, state = G.state, zonesAt = G.zonesAt, $ = G.$, el = G.el;

  function routeControls(route) {
    /* "Read aloud" (where the browser speaks) and "Print" only while a route is shown; the QR
       code comes a moment after it (qr.js: qrLater). */
    $("speak").hidden = !route || !("speechSynthesis" in window);
    $("print").hidden = !route;
  }

  function showRoute() {
    var t0 = performance.now();
    var summary = $("summary"), steps = $("steps");
    steps.textContent = ""; summary.textContent = ""; $("route-summary").textContent = "";
    $("qr").hidden = true; routeControls(null);
    document.documentElement.classList.toggle("has-dest", !!(state.origin && state.dest));   // style.css: the map's height holds
    G.cancelQr();
    if (!state.origin || !state.dest) {
      state.route = null;
      state.closedShown = G.closuresKey();
      G.showClosures(null); G.drawPanels(null); G.showFloor((state.origin || V.pois[0]).floor);
      return Promise.resolve();
    }
    var origin = state.origin, dest = state.dest, profile = state.profile, closed = G.closedSet();
    state.closedShown = G.closuresKey();
    return G.findRoute(origin, dest, profile, closed).then(function (route) {
      if (state.origin !== origin || state.dest !== dest || state.profile !== profile) return;
      state.route = route;
      G.showClosures(route, route && ridesAny(origin, dest, profile, closed));
      if (!route) return noRoute(origin, dest, profile, closed);
      summary.textContent = G.ui("about", G.routeNumbers(route));
      var shutNow = G.hoursNow().pois.indexOf(R.poiIndex[dest.id]) >= 0;    // still routed: the visitor may be early
      var opens = shutNow && G.opensAt(dest);
      var early = shutNow ? (opens ? G.ui("opens_at", { time: opens }) : G.ui("closed_now")) + G.ui("gap") : "";
      $("route-summary").textContent = early + G.routeSummary(route, state.lang);
      $("route-summary").classList.toggle("closed-now", shutNow);
      G.routeText(route, state.lang).forEach(function (line, i) {
        var li = el("li", { tabindex: "0", "data-floor": route.floors[i] });
        li.textContent = line;
        li.addEventListener("click", function () { if (li.dataset.floor) G.showFloor(li.dataset.floor); });
        li.addEventListener("keydown", function (e) { if (e.key === "Enter" && li.dataset.floor) G.showFloor(li.dataset.floor); });
        steps.appendChild(li);
      });
      G.drawPanels(route);
      G.showFloor(route.legs[0].floor);
      routeControls(route);
      G.qrLater(route, origin, dest);
      G.sayNearest();
      window.G2G_LAST_RENDER_MS = performance.now() - t0;
      document.body.dataset.routeShown = origin.id + ">" + dest.id;
    }).catch(function (err) { summary.textContent = G.ui("missing", { error: err.message }); });
  }

  function ridesAny(origin, dest, profile, closed) {
    /* Whether the route with nothing closed rides a portal of ``closed`` or takes a piece one
       of its zones replaces (the origin's piece file and the zones' are loaded by then). */
    if (!Object.keys(closed).length) return false;
    var i = R.poiIndex[origin.id], j = R.poiIndex[dest.id];
    R.setZones([]);
    var st = R.search(i, R.openHops(profile, Object.create(null))), way = R.choose(st, j);
    var items = way ? R.chain(st, j, way) : [];
    R.setZones(G.zonesOf(closed));
    return items.some(function (it) {
      return it.hop !== undefined ? !!closed[V.portals[V.overlay.hop_portal[it.hop]].id] : R.replaced(it.key, it.node);
    });
  }

  function noRoute(origin, dest, profile, closed) {
    /* Say plainly that there is no route, and, when closures are why, which ones; never draw
       a route through a closed portal. */
    var warn = el("span", { "class": "warn" });
    $("summary").appendChild(warn);
    G.drawPanels(null); G.showFloor(dest.floor);
    var what = profile === "step_free" ? "no_step_free" : "no_route";
    var help = G.helpText() ? G.ui("gap") + G.helpText()
      : (profile === "step_free" ? G.ui("gap") + G.ui("step_free_help") : "");
    var inZone = (zonesAt.get(dest.id) || []).filter(function (k) { return closed["zone:" + V.zones[k].id]; })[0];
    if (inZone !== undefined && (zonesAt.get(origin.id) || []).indexOf(inZone) < 0) {    // "Pier C is closed until 06:00"
      warn.textContent = G.ui("dest_in_zone", { name: G.nm(dest), zone: G.isolate(G.nm(V.zones[inZone])),
                                                until: G.zoneUntil(inZone) }) + G.ui("stop") + help;
      document.body.dataset.routeShown = origin.id + ">" + dest.id;
      return;
    }
    if (!Object.keys(closed).length) {
      warn.textContent = G.ui(what, { name: G.nm(dest) }) + G.ui("stop") + help;
      document.body.dataset.routeShown = origin.id + ">" + dest.id;
      return;
    }
    var j = R.poiIndex[dest.id];
    return G.causes(origin, function () { return [j]; }, profile, closed).then(function (ids) {
      warn.textContent = G.ui(what, { name: G.nm(dest) }) + G.closedWords(ids) + G.ui("stop") + help;
      document.body.dataset.routeShown = origin.id + ">" + dest.id;
    });
  }

  Object.assign(G, { showRoute: showRoute });
})();
