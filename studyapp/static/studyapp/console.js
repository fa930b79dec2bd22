// The dashboard's live monitor: polls the study's live.json and redraws its figures, without reloading the page.
(() => {
  const live = document.getElementById("live");
  if (!live) return;
  const csrf = live.querySelector("input[name=csrfmiddlewaretoken]").value;
  const $ = id => document.getElementById(id);

  function cell(row, value, header) {
    const td = document.createElement(header ? "th" : "td");
    if (value instanceof Node) td.append(value); else td.textContent = value === null || value === undefined ? "–" : value;
    row.append(td);
    return td;
  }

  function table(id, headers, rows) {
    const t = $(id);
    t.replaceChildren();
    const head = document.createElement("tr");
    headers.forEach(h => cell(head, h, true));
    t.append(head);
    rows.forEach(values => {
      const tr = document.createElement("tr");
      values.forEach(v => cell(tr, v));
      t.append(tr);
    });
    return t;
  }

  function share(n, of) { return of ? `${n} of ${of} (${Math.round(100 * n / of)} %)` : "–"; }

  // Completed participants over time, from the first enrolment to now: a step line, the target at the top.
  function chart(times, target, since, now) {
    const svg = $("over-time");
    svg.replaceChildren();
    if (!since) return;
    const t0 = Date.parse(since), t1 = Math.max(Date.parse(now), t0 + 1);
    const top = Math.max(target || 0, times.length, 1);
    const x = t => (400 * (Date.parse(t) - t0) / (t1 - t0)).toFixed(1);
    const y = n => (98 - 96 * n / top).toFixed(1);
    let points = `0,${y(0)}`;
    times.forEach((t, i) => { points += ` ${x(t)},${y(i)} ${x(t)},${y(i + 1)}`; });
    points += ` 400,${y(times.length)}`;
    const line = document.createElementNS("http://www.w3.org/2000/svg", "polyline");
    line.setAttribute("points", points);
    line.setAttribute("class", "line");
    svg.append(line);
  }

  function testForm(person) {
    const form = document.createElement("form");
    form.method = "post";
    form.action = live.dataset.testRunUrl;
    for (const [name, value] of [["csrfmiddlewaretoken", csrf], ["participant", person.id],
                                 ["test", person.test ? "no" : "yes"]]) {
      const input = document.createElement("input");
      Object.assign(input, {type: "hidden", name, value});
      form.append(input);
    }
    const button = document.createElement("button");
    button.type = "submit";
    button.className = "small";
    button.textContent = person.test ? "test run: mark real" : "mark as test run";
    form.append(button);
    return form;
  }

  function trialsLink(person) {
    const a = document.createElement("a");
    a.href = live.dataset.participantUrl.replace("/0/", `/${person.id}/`);
    a.textContent = person.pseudonym;
    return a;
  }

  function draw(d) {
    $("design-note").textContent = d.design;
    $("completed").textContent = d.completed;
    $("of-target").textContent = d.target ? ` of ${d.target}` : "";
    $("active").textContent = d.active;
    $("participants").textContent = d.participants;
    $("test-runs").textContent = d.test_runs ? ` (and ${d.test_runs} test runs, not counted)` : "";
    const m = d.completion_minutes;
    $("median-minutes").textContent = m.median === null ? "–" : m.median;
    $("spread").textContent = m.q1 === null ? "" : `(quartiles ${m.q1}–${m.q3} min)`;
    chart(d.completed_over_time, d.target, d.first_enrolled, d.at);
    table("statuses", Object.keys(d.statuses), []).append((() => {
      const tr = document.createElement("tr");
      Object.values(d.statuses).forEach(v => cell(tr, v));
      return tr;
    })());
    table("per-system", ["task: system", "answered", "pending", "abandoned"],
          d.per_system.map(s => [s.system, s.answered, s.pending, s.abandoned]));
    table("side-balance", ["block", "answered", "target on the left", "chose the left"],
          d.side_balance.map(b => [b.block, b.answered, share(b.target_left, b.answered), share(b.chose_left, b.answered)]));
    const people = table("people", ["participant (trials)", "platform", "status", "stopped", "device", "answered",
                                    "attention failures", "stalls", "hidden (ms)", "median response (ms)", "chose left",
                                    "last seen", "test run"], []);
    d.people.forEach(p => {
      const tr = document.createElement("tr");
      tr.dataset.participant = p.pseudonym;
      if (p.test) tr.className = "test";
      [trialsLink(p), p.platform, p.status, p.stopped, p.device, `${p.answered} of ${p.trials}`, p.attention_failures,
       p.stalls, p.hidden_ms].forEach(v => cell(tr, v));
      const speed = cell(tr, p.median_response_ms === null ? "–" : `${p.median_response_ms}${p.speeder ? " speeder" : ""}`);
      if (p.speeder) speed.className = "flag";
      const side = cell(tr, p.left_share === null ? "–" : `${Math.round(100 * p.left_share)} %${p.one_sided ? " one-sided" : ""}`);
      if (p.one_sided) side.className = "flag";
      cell(tr, new Date(p.last_seen).toLocaleTimeString());
      cell(tr, testForm(p));
      people.append(tr);
    });
    table("per-stimulus", ["task", "pair", "system", "target side", "answered", "pending", "abandoned"],
          d.per_stimulus.map(s => [s.task, s.pair, s.system, s.target_side, s.answered, s.pending, s.abandoned]));
    $("updated").textContent = `updated ${new Date(d.at).toLocaleTimeString()}`;
    live.dataset.updated = d.at;
  }

  async function poll() {
    try {
      const response = await fetch(live.dataset.url, {credentials: "same-origin", headers: {Accept: "application/json"}});
      if (response.ok) draw(await response.json());
      else $("updated").textContent = `not updated: the server answered ${response.status}`;
    } catch (error) {
      $("updated").textContent = "not updated: the server cannot be reached";
    }
    setTimeout(poll, Number(live.dataset.everyMs) || 3000);
  }
  poll();
})();
