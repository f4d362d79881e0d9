// handeye-view's page: the eye's view (the camera topic, one image after
// another), the state (joints against their limits, percepts, events, the
// e-stop) twice a second, and the commands, all from handeye-view's own
// server (nothing is fetched from elsewhere).
"use strict";

const $ = (id) => document.getElementById(id);
const view = { frame: 0, width: 1024, height: 768, estopped: null, lastEvent: 0 };

// The image: the next is asked for once the last has loaded (about the
// daemon's rate; never a pile of requests).
function nextImage() {
  const img = $("camera");
  const started = performance.now();
  const url = "camera.jpg?t=" + Date.now();
  const probe = new Image();
  probe.onload = () => {
    img.src = probe.src;
    view.width = probe.naturalWidth;
    view.height = probe.naturalHeight;
    setTimeout(nextImage, Math.max(0, 150 - (performance.now() - started)));
  };
  probe.onerror = () => setTimeout(nextImage, 500);
  probe.src = url;
}

function fmt(x, d = 3) {
  return typeof x === "number" ? x.toFixed(d) : "–";
}

function bar(j) {
  if (typeof j.min !== "number" || j.max <= j.min) return "";
  const at = (x) => Math.max(0, Math.min(100, (100 * (x - j.min)) / (j.max - j.min)));
  return `<span class="bar"><span class="m" style="left:${at(j.position)}%"></span>` +
         `<span class="c" style="left:${at(j.command)}%"></span></span> ${fmt(j.min, 2)}..${fmt(j.max, 2)}`;
}

// A network's recent error over the last reports, on its own scale.
function plot(canvas, values) {
  const g = canvas.getContext("2d");
  g.fillStyle = "#262a2e";
  g.fillRect(0, 0, canvas.width, canvas.height);
  if (values.length < 2) return;
  const top = Math.max(...values) || 1;
  g.strokeStyle = "#6cf";
  g.beginPath();
  values.forEach((v, i) => {
    const x = (i * (canvas.width - 1)) / (values.length - 1);
    const y = canvas.height - 2 - (v / top) * (canvas.height - 6);
    i === 0 ? g.moveTo(x, y) : g.lineTo(x, y);
  });
  g.stroke();
  g.fillStyle = "#9ab";
  g.font = "10px sans-serif";
  g.fillText(`max ${top.toPrecision(3)}`, 4, 11);
}

function showState(s) {
  const d = $("daemon");
  const estopped = s.estopped === true;
  view.estopped = estopped;
  d.textContent = s.daemon ? `handeyed ${s.daemon.version}, ${s.daemon.state}` + (estopped ? " — E-STOPPED" : "")
                           : "no daemon answers";
  d.classList.toggle("estopped", estopped);
  d.dataset.estopped = String(estopped);
  $("estop").classList.toggle("on", estopped);
  const body = $("joints").querySelector("tbody");
  body.innerHTML = s.joints.map((j) =>
    `<tr data-joint="${j.name}"><td>${j.name}</td><td class="measured">${fmt(j.position)}</td>` +
    `<td class="commanded">${fmt(j.command)}</td><td>${bar(j)}</td></tr>`).join("");
  $("behaviours").querySelector("tbody").innerHTML = s.behaviours.map((b) =>
    `<tr data-behaviour="${b.name}" class="${b.busy ? "busy" : ""}"><td>${b.name}${b.reflex ? " (reflex)" : ""}</td>` +
    `<td>${b.enabled ? (b.suspended ? "suspended: " : "") + b.phase : "inactive"}</td>` +
    `<td>${b.busy ? (100 * b.progress).toFixed(0) + "%" : ""}</td></tr>`).join("");
  const learners = $("learners");
  for (const n of s.learners) {
    let box = learners.querySelector(`[data-network="${n.network}"]`);
    if (!box) {
      box = document.createElement("div");
      box.dataset.network = n.network;
      box.innerHTML = `<div class="text"></div><canvas width="300" height="48"></canvas>`;
      learners.appendChild(box);
    }
    box.querySelector(".text").textContent =
      `${n.network} (${n.plugin}${n.active ? "" : ", inactive"}): ${n.samples} samples learned, ${n.stored} stored, ` +
      `${n.local_models.join("/")} receptive fields, recent error ${fmt(n.recent_error, 4)}` +
      (n.training_progress > 0 ? `, training ${(100 * n.training_progress).toFixed(0)}%` : "");
    plot(box.querySelector("canvas"), n.errors);
  }
  const p = s.percepts;
  $("percepts").innerHTML = !p ? "none yet" : p.items.length === 0 ? `frame ${p.frame}: nothing salient` :
    `frame ${p.frame}` + (p.hand_found ? ", the hand tracker sees the hand" : "") + "<br>" +
    p.items.map((it, i) => `${i}: (${fmt(it.u, 0)}, ${fmt(it.v, 0)}) px, ${it.area}` +
      (it.position_root ? `, at (${it.position_root.map((x) => fmt(x)).join(", ")}) m` : "")).join("<br>");
  if (s.image) {
    view.frame = s.image.frame;
    $("image-info").textContent = `frame ${s.image.frame}, ${(s.image.bytes / 1000).toFixed(0)} KB, ` +
                                   `drawn in ${(s.image.draw_us / 1000).toFixed(1)} ms`;
  }
  const list = $("events");
  for (const e of s.events) {
    if (e.seq <= view.lastEvent) continue;
    view.lastEvent = e.seq;
    const li = document.createElement("li");
    li.className = e.kind;
    li.textContent = `${e.kind}: ${e.text}`;
    list.insertBefore(li, list.firstChild);
  }
  while (list.children.length > 50) list.removeChild(list.lastChild);
}

async function poll() {
  try {
    const r = await fetch("state.json", { cache: "no-store" });
    showState(await r.json());
  } catch (e) {
    $("daemon").textContent = "handeye-view does not answer";
  }
  setTimeout(poll, 250);
}

async function send(command) {
  const answer = $("answer");
  answer.textContent = `${command.kind}…`;
  try {
    const r = await fetch("command", { method: "POST", headers: { "Content-Type": "application/json" },
                                       body: JSON.stringify(command) });
    const a = await r.json();
    answer.textContent = `${command.kind}: ${a.outcome}: ${a.reason}` +
                         (a.target ? `\n(target ${a.target.map((x) => fmt(x)).join(", ")} m, ${a.from || "given"})` : "");
    answer.dataset.outcome = a.outcome;
  } catch (e) {
    answer.textContent = `${command.kind}: no answer (${e})`;
  }
}

$("camera").addEventListener("click", (ev) => {
  const img = ev.currentTarget;
  const rect = img.getBoundingClientRect();
  const u = ((ev.clientX - rect.left) * view.width) / rect.width;
  const v = ((ev.clientY - rect.top) * view.height) / rect.height;
  send({ kind: $("click-action").value, u, v });
});
$("estop").addEventListener("click", () => send({ kind: "estop" }));
$("release").addEventListener("click", () => send({ kind: "estop_release" }));
$("babble").addEventListener("click", () => send({ kind: "babble", count: Number($("babble-count").value) }));
for (const k of ["explore", "confirm", "reject", "home", "stop", "workspace"])
  $(k).addEventListener("click", () => send({ kind: k }));

nextImage();
poll();
