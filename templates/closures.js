/* Grid2Guide kiosk page, closures.js: data/status.js, read on load and every 60 s (a script
   tag, as file:// has no fetch) and checked as status.py checks it (validStatus); what is
   closed now, by it and by the hours (closedSet); the banner that says so; and the closures
   that leave no route, in words (causes, closedWords).
   Uses from G2GPage: V, R (routes.js), state, portalById, zoneById, $, el; ui, nm, isolate,
   portalName (i18n.js), load, prepare, zonesOf (load.js), hoursNow, opensWords (hours.js),
   reroute (app.js). */
(function () {
  "use strict";
  var G = window.G2GPage, V = G.V, R = G.R, state = G.state, portalById = G.portalById, zoneById = G.zoneById, $ = G.$,
      el = G.el;

  var closures = [];                 // the closures of the last status.js the page took

  // status.py's grammar (schemas/status.json, its patterns in V.status); a day the calendar has
  var TIME = new RegExp(V.status.until, "u"), TEXT = new RegExp(V.status.reason, "u");
  function realDay(t) { return +t.slice(8, 10) <= new Date(Date.UTC(+t.slice(0, 4), +t.slice(5, 7), 0)).getUTCDate(); }
  function only(obj, keys) {
    return Object.getPrototypeOf(obj) === Object.prototype && Object.keys(obj).every(function (k) { return keys.indexOf(k) >= 0; });
  }
  function validStatus(doc) {
    /* The reason a status document is not one the page can trust, or "" (status.parse's checks). */
    if (!doc || typeof doc !== "object" || doc.version !== 1 || !Array.isArray(doc.closed) || !only(doc, ["version", "closed"]))
      return "not a status document";
    var seen = Object.create(null);
    for (var i = 0; i < doc.closed.length; i++) {
      var c = doc.closed[i], at = "closed[" + i + "]";
      if (!c || typeof c !== "object" || Array.isArray(c) || !only(c, ["portal", "zone", "reason", "until"]))
        return at + ": not {portal or zone, reason, until}";
      var isZone = c.zone !== undefined;
      if (isZone === (c.portal !== undefined)) return at + ": not one of portal and zone";
      if (!isZone && (typeof c.portal !== "string" || !portalById.has(c.portal))) return at + ".portal: no such portal";
      if (isZone && (typeof c.zone !== "string" || !zoneById.has(c.zone))) return at + ".zone: no such zone";
      var what = isZone ? "zone:" + c.zone : c.portal;
      if (seen[what]) return at + (isZone ? ".zone" : ".portal") + ": closed twice";
      seen[what] = true;
      if (c.reason !== undefined && (typeof c.reason !== "string" || !TEXT.test(c.reason))) return at + ".reason: not one line of text";
      if (c.until !== undefined && (typeof c.until !== "string" || !TIME.test(c.until) || !realDay(c.until)))
        return at + ".until: not a time with its offset";
    }
    return "";
  }

  function activeClosures() {
    var now = Date.now();
    return closures.filter(function (c) { return !c.until || Date.parse(c.until) > now; });
  }

  function closedSet() {
    /* What is closed now: portal ids and zone:<id>, by status.js and by the hours. */
    var out = Object.create(null), h = G.hoursNow();
    activeClosures().forEach(function (c) { out[c.portal !== undefined ? c.portal : "zone:" + c.zone] = true; });
    h.portals.forEach(function (i) { out[V.portals[i].id] = true; });
    h.zones.forEach(function (k) { out["zone:" + V.zones[k].id] = true; });
    return out;
  }

  function loadStatus() {
    /* Re-add data/status.js; a broken or unknown file is ignored (and said on the console). */
    return new Promise(function (resolve) {
      var old = $("status-script");
      if (old) old.remove();
      window.G2G_STATUS = undefined;
      var s = document.createElement("script");
      s.id = "status-script";
      s.src = "data/status.js?t=" + Date.now();
      s.onload = function () {
        var why = validStatus(window.G2G_STATUS);
        if (why) console.warn("data/status.js ignored (" + why + "): routes as built");
        closures = why ? [] : window.G2G_STATUS.closed.slice();
        resolve();
      };
      s.onerror = function () { closures = []; resolve(); };
      document.head.appendChild(s);
    });
  }

  function until(c) {
    /* When it opens again, in the kiosk's own time, its zone said (the closure may have been
       written in another). */
    if (!c.until) return "";
    var d = new Date(Date.parse(c.until));
    return G.ui("until", { time: d.toLocaleString(state.lang, { year: "numeric", month: "short", day: "numeric", hour: "numeric",
                                                              minute: "2-digit", timeZoneName: "short", numberingSystem: "latn" }) });
  }

  function closuresKey() {
    /* What the banner and the routes show: each closure in force, its reason and its end, and
       what the hours close now. */
    var h = G.hoursNow();
    return JSON.stringify([activeClosures().map(function (c) {
      return [c.portal !== undefined ? c.portal : "zone:" + c.zone, c.reason || "", c.until || ""];
    }).sort(), h.pois, h.portals, h.zones]);
  }

  function showClosures(route, avoided) {
    /* The banner: what is closed, why, until when (a portal, a zone, or what its hours close
       now), and, when the usual route would have gone that way (``avoided``), that the route
       shown avoids it. */
    var box = $("closures"), active = activeClosures(), h = G.hoursNow(), n = 0;
    box.textContent = "";
    function line(text, reason) {
      var p = el("p");
      p.textContent = text + (reason ? G.ui("gap") + G.isolate(reason) + (/[.!?。！？]$/.test(reason) ? "" : G.ui("stop")) : "");
      box.appendChild(p);
      n++;
    }
    active.forEach(function (c) {
      if (c.zone !== undefined) line(G.ui("is_closed", { name: G.isolate(G.nm(zoneById.get(c.zone))), until: until(c) }), c.reason);
      else line(G.ui("out_of_service", { portal: G.portalName(portalById.get(c.portal)), until: until(c) }), c.reason);
    });
    h.zones.forEach(function (k) { line(G.ui("is_closed", { name: G.isolate(G.nm(V.zones[k])), until: G.opensWords(V.zones[k]) })); });
    h.portals.forEach(function (i) { line(G.ui("is_closed", { name: G.portalName(V.portals[i]), until: G.opensWords(V.portals[i]) })); });
    box.hidden = !n;
    if (n && route && avoided) {
      var note = el("p", { "class": "avoids" });
      note.textContent = G.ui(n > 1 ? "avoids_many" : "avoids");
      box.appendChild(note);
    }
  }

  function zoneUntil(k) {
    /* When zone k opens again: its closure's until, or its hours'. */
    var c = activeClosures().filter(function (c) { return c.zone === V.zones[k].id; })[0];
    return c ? until(c) : G.opensWords(V.zones[k]);
  }

  function causes(origin, targets, profile, closed) {
    /* The closures that leave ``origin`` no route to any of ``targets(closed)``: each one
       whose reopening alone gives a route back, else every closed portal the profile may use
       and every closed zone (export.Routes.causes names the same). */
    var i = R.poiIndex[origin.id], zs = (V.zones || []).filter(function (z) { return closed["zone:" + z.id]; });
    var shut = V.portals.filter(function (p) { return closed[p.id]; }).map(function (p) { return p.id; })
      .concat(zs.map(function (z) { return "zone:" + z.id; }));
    return Promise.all([G.load(R.poiKey(i), R.poiSrc(i)), G.prepare(closed)]).then(function () {
      var back = shut.filter(function (id) {
        var rest = Object.assign(Object.create(null), closed);
        delete rest[id];
        R.setZones(G.zonesOf(rest));
        var st = R.search(i, R.openHops(profile, rest));
        return targets(rest).some(function (j) { return j !== i && R.choose(st, j); });
      });
      R.setZones(G.zonesOf(closed));
      return back.length ? back : shut.filter(function (id) {
        var p = portalById.get(id);
        return !p || V.profile_kinds[profile].indexOf(p.kind) >= 0;
      });
    });
  }

  function closedWords(ids) {
    /* " while the lift by … is out of service" (" while … is closed" when a zone is among
       them), or "" for none. */
    var names = ids.map(function (id) { return portalById.has(id) ? G.portalName(portalById.get(id)) : G.isolate(G.nm(zoneById.get(id.slice(5)))); });
    var list = window.Intl && Intl.ListFormat ? new Intl.ListFormat(state.lang, { type: "conjunction" }).format(names)
      : names.join(G.ui("and"));                       // "A, B and C" as the language lists them
    var zoned = ids.some(function (id) { return !portalById.has(id); });
    return names.length ? G.ui((zoned ? "shut_" : "closed_") + (names.length > 1 ? "many" : "one"), { portals: list }) : "";
  }

  function refreshStatus() {
    /* Read data/status.js again; redraw when what is closed now differs from what the page
       shows (a closure's `until` passing, or its reason or end changed, counts). */
    return loadStatus().then(function () {
      if (state.closedShown === null || closuresKey() !== state.closedShown) return G.reroute();
    });
  }

  Object.assign(G, { validStatus: validStatus, closedSet: closedSet, closuresKey: closuresKey,
                     showClosures: showClosures, zoneUntil: zoneUntil, causes: causes, closedWords: closedWords,
                     refreshStatus: refreshStatus });
})();
