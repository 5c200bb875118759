// The landing page's teaching shortcuts, acting on the viewer in the iframe (same origin).
//
// Everything goes through the panel's own widgets, exactly as a click by the person would
// (so the session, the presenter rule and the server's checks are the usual ones):
//   - keys: W / Up drive forward, A / Left and D / Right turn, Q / E turn on the spot.
//     viser moves its camera with W/A/D, Q/E and the arrows; those keys are taken here first.
//   - hovering (or tapping) a bit chip of psi_r picks that bit in "Explain bit"; leaving
//     the chips picks "off" again.
//   - window.rlprLab.demo(name) / .lesson(name): start a demo or a lesson (the landing page's
//     menus use them).
"use strict";

const DRIVE_KEYS = {
  KeyW: ["Drive", "forward"], ArrowUp: ["Drive", "forward"],
  KeyA: ["Drive", "left"], ArrowLeft: ["Drive", "left"],
  KeyD: ["Drive", "right"], ArrowRight: ["Drive", "right"],
  KeyQ: ["Turn on the spot", "⟲ 15°"], KeyE: ["Turn on the spot", "⟳ 15°"],
};
const KEY_REPEAT_MS = 120; // a held key drives at most this often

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

let lastKey = 0;
function onKey(event) {
  const binding = DRIVE_KEYS[event.code];
  if (!binding || event.ctrlKey || event.metaKey || event.altKey || typing(event.target)) return;
  event.stopImmediatePropagation(); // before viser's camera keys (listeners on the document)
  event.preventDefault();
  if (event.type !== "keydown") return;
  const now = performance.now();
  if (event.repeat && now - lastKey < KEY_REPEAT_MS) return;
  lastKey = now;
  const doc = viewerDocument();
  if (doc) clickButton(doc, binding[0], binding[1]);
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
    chipTimer = setTimeout(() => pickBit(doc, "off"), 600);
  }, true);
}

function attach() {
  const frame = document.getElementById("viewer");
  const win = frame && frame.contentWindow;
  const doc = viewerDocument();
  if (!win || !doc) return;
  // the same function is added once per target; the first (blank) document of the frame
  // may share its window with the viewer's, but not its document
  for (const type of ["keydown", "keyup"]) win.addEventListener(type, onKey, true);
  if (doc.__rlprChips) return;
  doc.__rlprChips = true;
  watchChips(doc);
}

for (const type of ["keydown", "keyup"]) window.addEventListener(type, onKey, true);
document.getElementById("viewer").addEventListener("load", attach);
attach();

window.rlprLab = {
  // start demo NAME / lesson NAME by pressing its button in the panel (true if found)
  demo: (name) => { const doc = viewerDocument(); return !!doc && clickButton(doc, null, name); },
  lesson: (name) => { const doc = viewerDocument(); return !!doc && clickButton(doc, null, name); },
};
