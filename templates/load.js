/* Grid2Guide kiosk page, load.js: the data scripts the page reads as it goes (file:// has no
   fetch: each is a script tag that fills window.G2G_DATA[key]), namely the piece files and the
   zone files, and the routes over them: the overlay's search (routes.js) from a POI with what
   is closed shut, the route found, and a kiosk's preload of every file it will need.
   Uses from G2GPage: V, R (routes.js), state; closedSet (closures.js). */
(function () {
  "use strict";
  var G = window.G2GPage, V = G.V, R = G.R, state = G.state;

  var PRELOAD_AT_ONCE = 8;          // piece files a waiting kiosk reads at the same time

  var loading = Object.create(null);
  function load(key, src) {
    /* A data script (file:// has no fetch): resolves once window.G2G_DATA[key] is there. */
    if (Object.prototype.hasOwnProperty.call(window.G2G_DATA, key)) return Promise.resolve();
    if (!loading[key]) {
      loading[key] = new Promise(function (resolve, reject) {
        var s = document.createElement("script");
        s.src = src;
        s.onload = function () {
          Object.prototype.hasOwnProperty.call(window.G2G_DATA, key) ? resolve() : reject(new Error("no data in " + src));
        };
        s.onerror = function () { delete loading[key]; reject(new Error("cannot load " + src)); };
        document.head.appendChild(s);
      });
    }
    return loading[key];
  }

  var lastSearch = { key: null, st: null };
  function searchFrom(i, profile, closed) {
    /* The overlay search from POI i with ``closed`` shut (portal ids and zone:<id>: the
       zones' files loaded by ``prepare``), kept for the next call with the same (a "nearest"
       tap chooses among its targets, then draws one). */
    var key = i + "|" + profile + "|" + Object.keys(closed).sort().join(",");
    R.setZones(zonesOf(closed));
    if (lastSearch.key !== key) lastSearch = { key: key, st: R.search(i, R.openHops(profile, closed)) };
    return lastSearch.st;
  }

  function zonesOf(closed) {
    /* The indices of the zones ``closed`` names (zone:<id>). */
    var out = [];
    (V.zones || []).forEach(function (z, k) { if (closed["zone:" + z.id]) out.push(k); });
    return out;
  }
  function prepare(closed) {
    /* The files of the zones ``closed`` names, loaded and swapped in (routes.js). */
    var zs = zonesOf(closed);
    return Promise.all(zs.map(function (z) { var f = R.zoneFile(z); return load(f[0], f[1]); }))
      .then(function () { R.setZones(zs); });
  }

  function findRoute(origin, dest, profile, closed) {
    /* The route over the open overlay (routes.js), its piece files loaded first; null when
       there is none. */
    var i = R.poiIndex[origin.id], j = R.poiIndex[dest.id];
    return Promise.all([load(R.poiKey(i), R.poiSrc(i)), prepare(closed)]).then(function () {
      var st = searchFrom(i, profile, closed), way = R.choose(st, j);
      if (!way) return null;
      var items = R.chain(st, j, way);
      return Promise.all(R.needs(items).map(function (n) { return load(n[0], n[1]); })).then(function () {
        R.setZones(zonesOf(closed));                     // (another search may have swapped others in meanwhile)
        var route = R.compose(st, j, way, items, profile);
        route.portals = items.filter(function (it) { return it.hop !== undefined; })
          .map(function (it) { return V.portals[V.overlay.hop_portal[it.hop]].id; });
        return route;
      });
    });
  }

  function preload() {
    /* A kiosk shows routes from one place all day: read its piece file and every portal exit's
       while it waits, PRELOAD_AT_ONCE at a time (an airport has hundreds), so no tap waits for
       a file; then search from it once (kept for the first tap, as a "nearest" tap keeps its
       own) and say the page is ready. */
    var i = R.poiIndex[state.origin.id], queue = [[R.poiKey(i), R.poiSrc(i)]].concat(R.exitFiles()), lanes = [];
    var next = function () {
      var f = queue.shift();
      return f ? load(f[0], f[1]).catch(function () {}).then(next) : Promise.resolve();
    };
    for (var k = 0; k < PRELOAD_AT_ONCE; k++) lanes.push(next());
    var closed = G.closedSet();          // once: the search uses the zones' files prepare loaded
    Promise.all(lanes).then(function () { return prepare(closed); }).then(function () {
      searchFrom(i, state.profile, closed);
      document.body.dataset.ready = "true";
    });
  }

  Object.assign(G, { load: load, searchFrom: searchFrom, zonesOf: zonesOf, prepare: prepare, findRoute: findRoute,
                     preload: preload });
})();
