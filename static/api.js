// The API page, /docs: Swagger UI when the browser can fetch it from its CDN; without
// internet (a classroom network, a lab machine) a plain index of the API, read from
// /openapi.json, instead of a blank page.
"use strict";

const SPEC_URL = "/openapi.json";
const CDN_WAIT_MS = 6000; // a CDN that neither answers nor fails is given up after this
const METHODS = ["get", "post", "put", "patch", "delete", "head"];

let started = false;

function startSwagger() {
  started = true;
  document.getElementById("offline").hidden = true;
  const bundle = window.SwaggerUIBundle;
  bundle({
    url: SPEC_URL, dom_id: "#swagger-ui", layout: "BaseLayout", deepLinking: true,
    presets: [bundle.presets.apis, bundle.SwaggerUIStandalonePreset],
  });
}

function element(tag, className, text) {
  const node = document.createElement(tag);
  if (className) node.className = className;
  if (text !== undefined) node.textContent = text;
  return node;
}

function operationEntry(method, path, op) {
  const entry = element("div", "op");
  const line = element("div", "line");
  const badge = element("span", "method", method.toUpperCase());
  badge.dataset.method = method;
  line.append(badge, element("span", "path", path), element("span", "summary", op.summary || ""));
  entry.appendChild(line);
  const codes = Object.keys(op.responses || {}).join(", ");
  const parts = [];
  if (op.description) parts.push(op.description.split("\n\n")[0]);
  if (op.requestBody) parts.push(`body: ${Object.keys(op.requestBody.content || {}).join(", ")}`);
  if (codes) parts.push(`answers: ${codes}`);
  if (parts.length) entry.appendChild(element("p", "more", parts.join("\n")));
  return entry;
}

async function showIndex() {
  const main = document.getElementById("offline");
  main.hidden = false;
  const loading = document.getElementById("loading");
  let spec;
  try {
    const response = await fetch(SPEC_URL);
    if (!response.ok) throw new Error(`HTTP ${response.status}`);
    spec = await response.json();
  } catch (error) {
    loading.textContent = `could not read ${SPEC_URL} (${error.message})`;
    return;
  }
  if (started) return;
  loading.remove();
  const index = document.getElementById("index");
  const groups = new Map(); // tag -> entries, in the description's order
  for (const [path, item] of Object.entries(spec.paths || {})) {
    for (const method of METHODS) {
      const op = item[method];
      if (!op) continue;
      const tag = (op.tags && op.tags[0]) || "server and sessions";
      if (!groups.has(tag)) groups.set(tag, []);
      groups.get(tag).push(operationEntry(method, path, op));
    }
  }
  for (const [tag, entries] of groups) {
    index.appendChild(element("h2", "", tag));
    index.append(...entries);
  }
}

function startOrIndex() {
  if (started) return;
  if (typeof window.SwaggerUIBundle === "function") startSwagger();
  else if (document.getElementById("offline").hidden) showIndex();
}

window.addEventListener("load", startOrIndex); // every script has run, or failed to load
setTimeout(() => { if (typeof window.SwaggerUIBundle !== "function") startOrIndex(); },
           CDN_WAIT_MS);
