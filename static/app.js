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
  } catch (error) {
    status.textContent = `server unreachable (${error.message})`;
    status.dataset.state = "error";
  }
}

showHealth();
setInterval(showHealth, 10000);
