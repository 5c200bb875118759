// The landing page's teaching shortcuts, acting on the viewer in the iframe (same origin).
//
// Everything goes through the panel's own widgets, exactly as a click by the person would
// (so the session, the presenter rule and the server's checks are the usual ones):
//   - keys: W / Up drive forward, A / Left and D / Right turn, Q / E turn on the spot.
//     viser moves its camera with W/A/D, Q/E and the arrows; those keys are taken here first.
//   - hovering (or tapping) a bit chip of psi_r picks that bit in "Explain bit"; leaving
//     the chips picks "off" again.
//   - a tap on the scene is a click (viser 1.1.1 drags nodes by touch but makes no scene
//     click of a tap): it places the robot or names a region, as a click does.
//   - the header's "Demos" and "Lessons" menus (from /api/teaching), and /?demo=<slug> or
//     /?lesson=<name>: press that demo's or lesson's button once the viewer has drawn it.
//   - links: any other address (/?world=office&rho=10&pose=3,5,0&lesson=1-regions&step=3,
//     app/web/teaching/links.py) goes into the panel's "Scene link" field, which sets the
//     scene up; what the server could not open is shown under the header. The header's
//     "Copy link" presses the panel's and copies the link it writes.
"use strict";

const DRIVE_KEYS = {
  KeyW: ["Drive", "forward"], ArrowUp: ["Drive", "forward"],
  KeyA: ["Drive", "left"], ArrowLeft: ["Drive", "left"],
  KeyD: ["Drive", "right"], ArrowRight: ["Drive", "right"],
  KeyQ: ["Turn on the spot", "⟲ 15°"], KeyE: ["Turn on the spot", "⟳ 15°"],
};
const PRESS_GAP_MS = 120;
// Presses are spaced at least this far apart: viser's panel sends at most one message per
// 50 ms and keeps only the newest of those waiting, so faster presses would be lost.

function viewerDocument() {
  const frame = document.getElementById("viewer");
  try {
    return frame && frame.contentDocument;
  } catch (error) {
    return null; // not the same origin: nothing to do
  }
}

// The row of a viser widget: the element holding its label, then its Flex row.
function widgetRow(doc, label) {
  for (const element of doc.querySelectorAll("label, p, div, span")) {
    if (element.children.length === 0 && element.textContent.trim() === label) {
      const row = element.closest('[class*="Flex-root"]');
      if (row) return row;
    }
  }
  return null;
}

function clickButton(doc, label, text) {
  const scope = label ? widgetRow(doc, label) : doc;
  if (!scope) return false;
  for (const button of scope.querySelectorAll("button")) {
    if (button.textContent.trim() === text) {
      button.click();
      return true;
    }
  }
  return false;
}

function typing(target) {
  if (!target || !target.tagName) return false;
  const tag = target.tagName.toLowerCase();
  return tag === "input" || tag === "textarea" || tag === "select" || target.isContentEditable;
}

const presses = [];
let pressing = false;
function press(label, text) {
  if (presses.length > 8) return; // a held key does not pile up presses
  presses.push([label, text]);
  if (!pressing) nextPress();
}

function nextPress() {
  const next = presses.shift();
  if (!next) {
    pressing = false;
    return;
  }
  pressing = true;
  const doc = viewerDocument();
  if (doc) clickButton(doc, next[0], next[1]);
  setTimeout(nextPress, PRESS_GAP_MS);
}

function onKey(event) {
  const binding = DRIVE_KEYS[event.code];
  if (!binding || event.ctrlKey || event.metaKey || event.altKey || typing(event.target)) return;
  event.stopImmediatePropagation(); // before viser's camera keys (listeners on the document)
  event.preventDefault();
  if (event.type === "keydown" && (!event.repeat || presses.length === 0)) {
    press(binding[0], binding[1]);
  }
}

let chipTimer = null;
function pickBit(doc, bit) {
  clearTimeout(chipTimer);
  clickButton(doc, "Explain bit", bit);
}

function watchChips(doc) {
  const chipOf = (target) => (target && target.closest ? target.closest("[data-bit]") : null);
  doc.addEventListener("pointerover", (event) => {
    const chip = chipOf(event.target);
    if (chip && chipOf(event.relatedTarget) !== chip) pickBit(doc, chip.dataset.bit);
  }, true);
  doc.addEventListener("click", (event) => {
    const chip = chipOf(event.target);
    if (chip) pickBit(doc, chip.dataset.bit);
  }, true);
  doc.addEventListener("pointerout", (event) => {
    if (!chipOf(event.target) || chipOf(event.relatedTarget)) return;
    clearTimeout(chipTimer);
    // the chips are redrawn whenever a bit changes: only a pointer that is really off
    // every chip turns the explanation off
    chipTimer = setTimeout(() => {
      if (!doc.querySelector("[data-bit]:hover")) pickBit(doc, "off");
    }, 600);
  }, true);
}

// a short, still, one-finger touch on the scene becomes the mouse click viser listens for
const TAP_MS = 400, TAP_PX = 12;
function watchTaps(doc) {
  let tap = null;
  doc.addEventListener("touchstart", (event) => {
    const touch = event.touches[0];
    tap = event.touches.length === 1 && event.target.tagName === "CANVAS"
      ? { x: touch.clientX, y: touch.clientY, t: performance.now() } : null;
  }, { capture: true, passive: true });
  doc.addEventListener("touchmove", (event) => {
    const touch = event.touches[0];
    if (tap && (event.touches.length > 1 || Math.hypot(touch.clientX - tap.x,
                                                        touch.clientY - tap.y) > TAP_PX)) {
      tap = null;
    }
  }, { capture: true, passive: true });
  doc.addEventListener("touchend", (event) => {
    if (!tap || event.touches.length > 0 || performance.now() - tap.t > TAP_MS) return;
    const { x, y } = tap;
    tap = null;
    const target = doc.elementFromPoint(x, y);
    if (!target || target.tagName !== "CANVAS") return;
    const options = { bubbles: true, cancelable: true, clientX: x, clientY: y, button: 0,
                      pointerId: 1, pointerType: "mouse", isPrimary: true };
    target.dispatchEvent(new PointerEvent("pointerdown", { ...options, buttons: 1 }));
    target.dispatchEvent(new PointerEvent("pointerup", { ...options, buttons: 0 }));
    target.dispatchEvent(new MouseEvent("click", { ...options, buttons: 0 }));
  }, { capture: true, passive: true });
}

function attach() {
  const frame = document.getElementById("viewer");
  const win = frame && frame.contentWindow;
  const doc = viewerDocument();
  if (!win || !doc) return;
  // the same function is added once per target; the first (blank) document of the frame
  // may share its window with the viewer's, but not its document
  for (const type of ["keydown", "keyup"]) win.addEventListener(type, onKey, true);
  win.addEventListener("keydown", closeMenusOnEscape, true);
  win.addEventListener("pointerdown", () => closeMenus(), true);
  if (doc.__rlprChips) return;
  doc.__rlprChips = true;
  watchChips(doc);
  watchTaps(doc);
}

for (const type of ["keydown", "keyup"]) window.addEventListener(type, onKey, true);
document.getElementById("viewer").addEventListener("load", attach);
attach();

// --- demos and lessons: the header's menus, /?demo=<slug> and /?lesson=<name> -------------
// They press the demo's or lesson's button in the panel, once the viewer has drawn it.
function pressWhenReady(label, timeoutMs = 60000) {
  const start = performance.now();
  return new Promise((resolve) => {
    const tryOnce = () => {
      const doc = viewerDocument();
      if (doc && clickButton(doc, null, label)) return resolve(true);
      if (performance.now() - start > timeoutMs) return resolve(false);
      setTimeout(tryOnce, 300);
    };
    tryOnce();
  });
}

function menuItem(label, detail, onPick) {
  const item = document.createElement("li");
  const button = document.createElement("button");
  button.type = "button";
  button.textContent = label;
  const small = document.createElement("small");
  small.textContent = detail;
  button.appendChild(small);
  button.addEventListener("click", () => {
    for (const menu of document.querySelectorAll(".menu")) menu.open = false;
    onPick();
  });
  item.appendChild(button);
  return item;
}

async function buildMenus() {
  let teaching;
  try {
    const response = await fetch("/api/teaching");
    if (!response.ok) throw new Error(`HTTP ${response.status}`);
    teaching = await response.json();
  } catch (error) {
    for (const menu of document.querySelectorAll(".menu")) menu.hidden = true;
    return;
  }
  const demos = document.querySelector("#demos ul");
  for (const demo of teaching.demos) {
    demos.appendChild(menuItem(demo.label, demo.text, () => pressWhenReady(demo.label)));
  }
  const lessons = document.querySelector("#lessons ul");
  for (const lesson of teaching.lessons) {
    const detail = `${lesson.steps} steps · ${lesson.summary}`;
    lessons.appendChild(menuItem(lesson.label, detail, () => pressWhenReady(lesson.label)));
  }
  const params = new URLSearchParams(window.location.search);
  const demo = teaching.demos.find((d) => d.slug === params.get("demo"));
  const lesson = teaching.lessons.find((l) => l.name === params.get("lesson"));
  const linked = [...params.keys()].some((key) => key !== "demo" && key !== "lesson");
  if (demo) pressWhenReady(demo.label);
  else if (linked && (lesson || !params.has("lesson"))) openLink(window.location.search);
  else if (lesson) pressWhenReady(lesson.label);
  const unknown = [["demo", params.get("demo"), !demo, teaching.demos.map((d) => d.slug)],
                   ["lesson", params.get("lesson"), !lesson,
                    teaching.lessons.map((l) => l.name)]]
    .find(([, asked, missing]) => asked !== null && missing);
  if (unknown) {
    const [kind, asked, , known] = unknown;
    showNote(`no ${kind} "${asked}" on this server (known: ${known.join(", ")})`);
  }
}

// --- links --------------------------------------------------------------------------------
const LINK_FIELD = "Scene link";

function linkInput(doc) {
  const row = doc && widgetRow(doc, LINK_FIELD);
  return row ? row.querySelector("input, textarea") : null;
}

// a value typed into a viser text field: React listens to the input event, not to .value
function typeInto(input, text) {
  const proto = input.ownerDocument.defaultView.HTMLInputElement.prototype;
  Object.getOwnPropertyDescriptor(proto, "value").set.call(input, text);
  input.dispatchEvent(new Event("input", { bubbles: true }));
}

// the panel's answer under the field: "Link opened: ..." or "Link not opened: ..."
function linkAnswer(doc) {
  for (const element of doc.querySelectorAll("p, div")) {
    const text = element.textContent.trim();
    if (element.children.length <= 12 && /^Link (not )?opened:/.test(text)) return text;
  }
  return null;
}

function openLink(link, timeoutMs = 60000) {
  const start = performance.now();
  const tryOnce = () => {
    const doc = viewerDocument();
    const input = linkInput(doc);
    if (input) {
      typeInto(input, link);
      waitForAnswer(doc, start, timeoutMs);
    } else if (performance.now() - start < timeoutMs) {
      setTimeout(tryOnce, 300);
    } else {
      showNote("the link was not opened: the panel has no \"Scene link\" field (not " +
               "loaded yet, or a viewer of a shared session, who cannot steer)");
    }
  };
  tryOnce();
}

function waitForAnswer(doc, start, timeoutMs) {
  const answer = linkAnswer(doc);
  if (answer && answer.startsWith("Link not opened:")) {
    showNote(answer.replace(/\s*\n\s*/g, " · "));
  } else if (!answer && performance.now() - start < timeoutMs) {
    setTimeout(() => waitForAnswer(doc, start, timeoutMs), 300);
  }
}

async function copyText(text) {
  try {
    await navigator.clipboard.writeText(text);
    return true;
  } catch (error) { // not a secure context (http on a LAN address), or no permission
    const area = document.createElement("textarea");
    area.value = text;
    document.body.appendChild(area);
    area.select();
    const copied = document.execCommand && document.execCommand("copy");
    area.remove();
    return Boolean(copied);
  }
}

async function copyLink() {
  const doc = viewerDocument();
  const input = linkInput(doc);
  if (!input || !clickButton(doc, null, "Copy link")) {
    showNote("the viewer has not drawn its panel yet: try again in a moment");
    return;
  }
  const before = input.value;
  const start = performance.now();
  // the server writes the link into the field; the same scene gives the same link again
  while (input.value === before && performance.now() - start < 1500) {
    await new Promise((resolve) => setTimeout(resolve, 100));
  }
  const url = `${window.location.origin}/${input.value}`;
  const copied = await copyText(url);
  showNote(copied ? `Link copied: ${url}` : `Copy this link: ${url}`, "link-note");
}
document.getElementById("copy-link").addEventListener("click", copyLink);

// a line under the header that says what the page could not do; closed with its button
function showNote(text, id = null) {
  if (id) document.getElementById(id)?.remove();
  const note = document.createElement("p");
  if (id) note.id = id;
  note.className = "note";
  note.setAttribute("role", "status");
  note.textContent = text;
  const close = document.createElement("button");
  close.type = "button";
  close.textContent = "×";
  close.title = "close";
  close.addEventListener("click", () => note.remove());
  note.appendChild(close);
  document.querySelector("header").after(note);
}

// An open menu closes on a click outside it (in the header, or in the viewer: a click there
// does not reach this document, but it takes the focus from this window), and on Escape.
function closeMenus(except = null) {
  for (const menu of document.querySelectorAll(".menu")) {
    if (menu.open && !(except && menu.contains(except))) menu.open = false;
  }
}
document.addEventListener("click", (event) => closeMenus(event.target));
window.addEventListener("blur", () => closeMenus());
function closeMenusOnEscape(event) {
  if (event.key === "Escape") closeMenus();
}
window.addEventListener("keydown", closeMenusOnEscape, true);
buildMenus();
window.rlprLab = { press: (label) => pressWhenReady(label) };
