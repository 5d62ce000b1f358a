/* Grid2Guide kiosk page, page.js: the page's one shared namespace, window.G2GPage. No network,
   no framework; all venue text goes in as textContent.
   The page is classic scripts (file:// has no modules), loaded by index.html in this order:
     vendor/qrcode.js, routes.js   the QR encoder and the route search (G2GRoutes), before
     page.js        this file: the venue's data (V, P, S, R), lookups by id, the state the
                    address opens the page with, and the DOM helpers $ and el
     i18n.js        the page's words in the language shown: ui, names, the steps and summary
     load.js        the data scripts (piece and zone files) and the route over them
     hours.js       what the opening hours close now
     closures.js    data/status.js, what is closed now, the banner, why there is no route
     nearest.js     the one-tap buttons: the nearest of a kind
     search.js      the search boxes (combobox)
     map.js         the SVG map: floor panels, tabs, the route and its marks
     frame.js       the map's view on a framed (portrait) screen
     directions.js  the route shown: summary, steps, no-route words
     qr.js          the QR code of the route's deep link
     app.js         the address, the modes, the idle reset, and the wiring that starts it all
   Each script is an IIFE that adds its functions to G2GPage. A script reads the data of this
   one (aliased at load) and calls the others' functions as G.name(...) at run time, not
   while it loads; so this file comes first of the page's own (after routes.js), and app.js,
   which starts the page, last. */
(function () {
  "use strict";
  var V = window.G2G_VENUE;
  var SVGNS = "http://www.w3.org/2000/svg";
  var params = new URLSearchParams(location.search);
  var kiosk = params.get("kiosk");
  var state = { origin: null, dest: null, profile: params.get("profile") === "step_free" ? "step_free" : "default",
                lang: languageOf(params.get("lang") || ""), floor: null, route: null, closedShown: null, nearest: null,
                views: viewsOf(params), reach: params.get("reach") === "low" ? "low" : "" };

  function languageOf(tag) {
    /* &lang=: one of the venue's languages as phrasing.language_of reads a tag ("ar-SA" is ar,
       "zh-CN" zh-Hans), else the venue's first. */
    var have = Object.create(null), parts = tag.replace(/_/g, "-").toLowerCase().split("-"), want;
    V.languages.forEach(function (l) { have[l.toLowerCase()] = l; });
    if (have[parts.join("-")]) return have[parts.join("-")];
    want = parts[0] !== "zh" ? parts[0]
      : parts.slice(1).some(function (p) { return ["hant", "tw", "hk", "mo"].indexOf(p) >= 0; }) ? "zh-hant" : "zh-hans";
    return have[want] || (parts[0] === "zh" && have["zh-hans"]) || V.languages[0];
  }
  function viewsOf(p) {
    /* &view=large, &view=contrast, combinable (&view=large,contrast or twice). */
    var out = [];
    p.getAll("view").join(",").split(",").forEach(function (v) {
      if ((v === "large" || v === "contrast") && out.indexOf(v) < 0) out.push(v);
    });
    return out.sort();
  }

  var byId = new Map(), floorById = new Map();
  V.pois.forEach(function (p) { byId.set(p.id, p); });
  V.floors.forEach(function (f) { floorById.set(f.id, f); });
  window.G2G_DATA = window.G2G_DATA || {};
  var $ = function (id) { return document.getElementById(id); };

  var portalById = new Map(), zoneById = new Map(), zonesAt = new Map();     // POI id -> the zones it stands in
  V.portals.forEach(function (p) { portalById.set(p.id, p); });
  (V.zones || []).forEach(function (z, k) {
    zoneById.set(z.id, z);
    (z.pois || []).forEach(function (id) { zonesAt.set(id, (zonesAt.get(id) || []).concat([k])); });
  });

  function el(tag, attrs, ns) {
    var n = ns ? document.createElementNS(SVGNS, tag) : document.createElement(tag);
    Object.keys(attrs || {}).forEach(function (k) { n.setAttribute(k, attrs[k]); });
    return n;
  }

  window.G2GPage = {
    V: V, P: window.G2G_PHRASES, S: window.G2G_SUMMARIES, R: window.G2GRoutes,   // data/*.js and routes.js
    params: params, kiosk: kiosk, state: state,
    byId: byId, floorById: floorById, portalById: portalById, zoneById: zoneById, zonesAt: zonesAt,
    $: $, el: el
  };
})();
