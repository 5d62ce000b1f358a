/* Grid2Guide kiosk page, i18n.js: the page's words in the language shown (state.lang): its own
   words (ui: the phrase file's language.ui), the names of POIs, floors, zones and portals, the
   route's steps (the phrasebook, data/phrases.js) and its summary (data/summaries.js), and
   relabel, which says everything on the page again in another language.
   Uses from G2GPage: V, P, S, R (R.Reader), state, byId, floorById, $; forwardUp (map.js) and
   sayNearest (nearest.js). */
(function () {
  "use strict";
  var G = window.G2GPage, V = G.V, P = G.P, S = G.S, R = G.R, state = G.state, byId = G.byId, floorById = G.floorById,
      $ = G.$;

  function nm(item) { return (item.names && item.names[state.lang]) || item.name; }
  function helpText() { return V.help[state.lang] || ""; }   // venue.toml's help, in the language shown
  function ui(key, values) {
    /* The page's own words in the language shown (its phrase file's language.ui), {name}s filled. */
    var text = (V.language[state.lang] || V.language[V.languages[0]]).ui[key];
    return text.replace(/\{(\w+)\}/g, function (m, k) { return values && k in values ? String(values[k]) : m; });
  }

  function spoken(m) {
    /* Metres as the steps say them (text/_kernels.py, spoken). */
    var u = m < 10 ? 1 : m < 50 ? 5 : m < 200 ? 10 : 50;
    return Math.max(1, u * Math.floor(m / u + 0.5));
  }
  function routeNumbers(route) {
    /* The route's metres and whole minutes as its steps and its summary say them
       (summary.numbers), for the header and the summary alike. */
    return { distance: String(spoken(route.distance_m)), minutes: String(Math.max(1, Math.floor(route.time_s / 60 + 0.5))) };
  }

  function routeSummary(route, lang) {
    /* The book's entry for the route's shape, or the plain one written from its parts (a
       shape no single closure makes: summary.render_key). */
    var book = S.text[lang] || S.text[V.languages[0]], dest = byId.get(route.target);
    var id = S.ids[route.summaryKey], entry, said = dest.said && dest.said[lang];   // [subject, "sg" | "pl" | ""]
    if (id !== undefined && !(said && said[1])) entry = book[id];   /* "": the book's entry serves it (any_name) */
    else {           /* a destination with grammar: the entry whose verb agrees (summary.subject) */
      var w = S.parts[lang] || S.parts[V.languages[0]], key = route.summaryKey.split("|"), named = said && said[1] ? "_named" : "";
      var parts = key[0] ? key[0].split(",").map(function (r) { return w.rides[r]; }) : [];
      entry = parts.length ? w["travel" + named].split("{portals}").join(parts.join(w.then)) : w["walk" + named];
      entry = entry.split("{side}").join(w.side[+key[1]]).split("{be}").join(named ? w.be[said[1]] : "");
      entry = entry.charAt(0).toUpperCase() + entry.slice(1);
    }
    var values = routeNumbers(route);
    values.destination = said ? said[0] : (dest.names && dest.names[lang]) || dest.name;
    return entry.replace(/\{(destination|distance|minutes)\}/g, function (_, k, at) {
      var v = values[k];     /* a capital where the destination begins a sentence (summary.as_format) */
      return k === "destination" && /(^|[.!?]\s+)$/.test(entry.slice(0, at)) ? v.charAt(0).toUpperCase() + v.slice(1) : v;
    });
  }

  var decoded = Object.create(null);
  function lineOf(lang, id) {
    /* A line of the phrasebook (site.phrases_file): the lines themselves, or a variant's
       literal pieces with its values between them, the first letter a capital. */
    var book = P[lang] || P[lang = V.languages[0]];
    if (Array.isArray(book)) return book[id];
    var memo = decoded[lang] || (decoded[lang] = []);
    if (memo[id] === undefined) {
      var r = new R.Reader(book.l[id]), pieces = book.t[r.next()], text = pieces[0];
      for (var k = 1; k < pieces.length; k++) text += book.v[r.next()] + pieces[k];
      memo[id] = text.charAt(0).toUpperCase() + text.slice(1);
    }
    return memo[id];
  }

  function routeText(route, lang) {
    return route.lines.map(function (id, i) { return (i + 1) + ". " + lineOf(lang, id); });
  }

  function kindWords(lang) { return V.kind_words[lang] || V.kind_words[V.languages[0]]; }

  function isolate(text) { return "\u2068" + text + "\u2069"; }   // a name keeps its own order in any line
  function portalName(p) {
    /* "Lift (Ground Floor – First Floor)": its name in the language shown, else the language's
       word for its kind ("den Aufzug"), and the floors it joins. */
    var floors = [], own = (p.names && p.names[state.lang]) || (state.lang === V.languages[0] && p.name);
    p.cells.forEach(function (c) { var f = nm(floorById.get(c[0])); if (floors.indexOf(f) < 0) floors.push(f); });
    return ui("portal_at", { portal: isolate(own || ui("the_portal", { portal: kindWords(state.lang).portal[p.kind] })),
                             floors: floors.map(isolate).join(" – ") });
  }

  function relabel() {
    /* Everything the page says in the language shown; Arabic lays the page out right to left
       (the map stays a map: its panels keep dir="ltr"). */
    var info = V.language[state.lang], html = document.documentElement;
    html.lang = state.lang; html.dir = info.dir;
    document.title = V.title + " — " + ui("wayfinding");
    Array.prototype.forEach.call(document.querySelectorAll("[data-ui]"), function (e) { e.textContent = ui(e.dataset.ui); });
    Array.prototype.forEach.call(document.querySelectorAll("[data-ui-label]"), function (e) {
      e.setAttribute("aria-label", ui(e.dataset.uiLabel)); });
    Array.prototype.forEach.call(document.querySelectorAll("[data-ui-placeholder]"), function (e) {
      e.placeholder = ui(e.dataset.uiPlaceholder); });
    $("lang").value = state.lang;
    V.floors.forEach(function (f) {
      $("title-" + f.id).textContent = nm(f);
      $("map-" + f.id).setAttribute("aria-label", ui("map_of", { floor: nm(f) }) + (G.forwardUp() !== null ? ui("turned") : ""));
    });
    V.kinds.forEach(function (k) { $("kind-" + k).lastChild.textContent = kindWords(state.lang).labels[k]; });
    G.sayNearest();
    if (state.origin) { $("origin").value = nm(state.origin); $("here").textContent = ui("here", { name: nm(state.origin) }); }
    if (state.dest) $("dest").value = nm(state.dest);
  }

  Object.assign(G, { nm: nm, helpText: helpText, ui: ui, spoken: spoken, routeNumbers: routeNumbers,
                     routeSummary: routeSummary, lineOf: lineOf, routeText: routeText, kindWords: kindWords,
                     isolate: isolate, portalName: portalName, relabel: relabel });
})();
