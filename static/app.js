// The landing page's header line: what the server reports at /api/health.
"use strict";

async function showHealth() {
  const status = document.getElementById("status");
  try {
    const response = await fetch("/api/health");
    if (!response.ok) throw new Error(`HTTP ${response.status}`);
    const health = await response.json();
    const running = health.workers_running < health.workers
      ? `${health.workers_running} of ${health.workers}` : `${health.workers}`;
    const processes = health.workers > 1 ? ` · ${running} processes` : "";
    const mode = health.shared ? "shared session" : `one session per tab${processes}`;
    const placeholder = health.world_source === "placeholder" ? " (placeholder)" : "";
    // the server's world, where every new tab starts: a demo or a lesson may show another,
    // and the panel's World field says which
    status.textContent = `new tabs start in ${health.world}${placeholder} · ${mode}`;
    status.dataset.state = "ok";
    compilingNote(health.kernels === "compiling");
    if (health.kernels === "compiling") { // a new machine: the viewer waits for them
      status.textContent = "preparing the simulator…";
      status.dataset.state = "loading";
      setTimeout(showHealth, 2000);
    }
  } catch (error) {
    status.textContent = `server unreachable (${error.message})`;
    status.dataset.state = "error";
  }
}

// the whole sentence under the header while the kernels compile (the status line is short)
function compilingNote(on) {
  let note = document.getElementById("kernels-note");
  if (!on) {
    if (note) note.remove();
    return;
  }
  if (note) return;
  note = document.createElement("p");
  note.id = "kernels-note";
  note.className = "note";
  note.setAttribute("role", "status");
  note.textContent = "Preparing the simulator for this machine: its kernels compile once, " +
    "in about half a minute. The scene and the panel appear when they are ready.";
  document.querySelector("header").after(note);
}

showHealth();
setInterval(showHealth, 10000);
