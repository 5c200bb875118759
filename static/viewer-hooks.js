// Inlined at the top of viser's client page by app/web/server/viewer.py, before viser's own script.
// Five changes to how viser's canvas is drawn, all for software WebGL (SwiftShader, llvmpipe:
// no GPU, as in the browser tests, in virtual machines and on many classroom machines), where
// every pixel of every frame is computed on the CPU (docs/web.md, "What a frame costs in the
// browser"). `window.rlprViewer` is for tests.
//
// 1. Multisampling. viser's canvas asks for an antialiased (MSAA x4) context. In software
//    WebGL that stores and resolves four samples per pixel: with it a page learning flat out
//    drew 10-12 frames a second here, without it 15-19, and the slider's median latency at the
//    default speed fell by a fifth. viser's labels are SDF text, so what loses its smoothing
//    is mesh edges (the robot, the regions) and, with 3., lines. With a GPU, the context keeps
//    MSAA.
//
// 2. viser draws its background-image quad over the whole canvas in every frame, even when no
//    background image is set: its fragment shader then discards every pixel. In software WebGL
//    that quad alone cost ~3.5 ms of a 20-25 ms frame. RLPR Lab never sets a background image,
//    but the quad is hidden only while it has nothing to show, so one set by viser still shows.
//    three.js announces every renderer it creates to window.__THREE_DEVTOOLS__ (its devtools
//    hook): the render of each frame first checks the quad.
//
// 3. viser draws every line of world-unit width twice: an opaque core, then a translucent
//    antialiasing fringe over it (its own second object, drawn after everything opaque). In
//    software WebGL the fringes of the default scene cost ~3 ms of a 13-16 ms render (in one
//    page, eight alternations of drawing them and not). There they are not drawn: the lines
//    keep their colour and place, about a pixel thinner, with hard edges. With a GPU they are.
//
// 4. A person's input is answered in the next frame drawn. In software WebGL a frame keeps
//    the page's one thread busy for 30-45 ms (most of it waiting for the frame's pixels), and
//    a session playing fast sends a new scene every 33 ms, so a frame was nearly always being
//    drawn when the server's answer to a typed value arrived: the answer waited for that
//    frame, then took a frame of its own. Now, from a value typed or ticked in the panel (an
//    "input" event) or a click on a button, until the batch that answers it arrives (the
//    server marks every frame that answers a command: a hidden element whose HTML carries
//    data-rlpr-answer, app.web.panel.view), the page draws no frame, for at most ANSWER_WAIT_MS
//    (100 ms); scene messages that arrive meanwhile are applied, and drawn with the answer,
//    which is always drawn before a frame is held again. A playing scene skips a frame or so
//    per input. Dragging a slider's handle (pointer events, not "input") is drawn as before.
//    The frame in which viser applies the answer is not drawn either: viser applies a batch
//    in the animation frame after it arrives, but what goes through React (the panel, most
//    scene nodes) is committed only after that frame's render, which would draw the old scene
//    and keep the page's thread for a frame; the next frame draws the answer.
//    With a GPU a frame is cheap and nothing is held back. `answers` counts what happened;
//    `answers.enabled = false` switches this off, `answers.skipApplying = false` only the
//    skipped frame (for A/B probes).
//
// 5. No frame that would draw what the canvas already shows. viser draws for 250 ms after
//    every batch, so a session playing at 10 steps/s (10 batches a second) kept software
//    WebGL drawing 60 frames a second, 50 of them the same picture: 1.35 cores of Chromium
//    here. In software WebGL a frame is drawn only while something may have changed: in the
//    FRAMES_AFTER_BATCH frames after a batch arrived (its React updates land a frame late),
//    when the camera or the canvas size has changed, within INPUT_MS of the pointer, wheel,
//    keys or touch, and at least every REDRAW_MS whatever happened. `onDemand` counts the
//    frames drawn and skipped; `onDemand.enabled = false` switches this off.
(() => {
  "use strict";
  const state = (window.rlprViewer = {
    renderer: null, scene: null, camera: null, backgroundQuad: null, webglRenderer: undefined,
    softwareWebGL: undefined,
    answers: { enabled: true, skipApplying: true, awaited: 0, answered: 0, timedOut: 0, held: 0,
      applied: 0 },
    onDemand: { enabled: true, drawn: 0, skipped: 0 },
  });

  // --- 1. no multisampling in software WebGL ---------------------------------------------
  const SOFTWARE_RENDERERS = /SwiftShader|llvmpipe|softpipe|lavapipe|Software Rasterizer|Microsoft Basic Render/i;
  const getContext = HTMLCanvasElement.prototype.getContext;
  const isSoftwareWebGL = () => {
    if (state.softwareWebGL === undefined) {
      let name = null;
      try {
        const gl = getContext.call(document.createElement("canvas"), "webgl");
        if (gl !== null) {
          const info = gl.getExtension("WEBGL_debug_renderer_info");
          name = String(gl.getParameter(info !== null ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
          const lose = gl.getExtension("WEBGL_lose_context");
          if (lose !== null) lose.loseContext();
        }
      } catch {
        // no WebGL to ask: nothing is changed
      }
      state.webglRenderer = name;
      state.softwareWebGL = name !== null && SOFTWARE_RENDERERS.test(name);
    }
    return state.softwareWebGL;
  };
  HTMLCanvasElement.prototype.getContext = function (kind, attributes) {
    if ((kind === "webgl2" || kind === "webgl") && attributes && attributes.antialias
        && isSoftwareWebGL()) {
      attributes = { ...attributes, antialias: false };
    }
    return getContext.call(this, kind, attributes);
  };

  // --- 2. viser's background quad only with a background ---------------------------------
  const isBackgroundQuad = (object) => {
    const uniforms = object.isMesh && object.material && object.material.uniforms;
    return Boolean(uniforms && uniforms.colorMap && uniforms.depthMap && uniforms.enabled);
  };
  const findQuad = (scene) => {
    let found = null;
    scene.traverse((object) => {
      if (found === null && isBackgroundQuad(object)) found = object;
    });
    return found;
  };
  // --- 3. lines without their antialiasing fringe in software WebGL ----------------------
  // viser marks a fringe's material with this define; the fringe has no props of its own
  // (no `visible`), so React never shows it again once it is hidden.
  const hideLineFringes = (scene) => {
    scene.traverse((object) => {
      const defines = object.material && object.material.defines;
      if (defines && "VISER_LINE_FRINGE" in defines) object.visible = false;
    });
  };

  // --- 4. a person's input answered in the next frame drawn ------------------------------
  const ANSWER_ATTRIBUTE = "data-rlpr-answer";
  const ANSWER_WAIT_MS = 100;
  const answers = state.answers;
  let awaitingUntil = 0; // performance.now() until which no frame is drawn, 0: none awaited
  let heldSinceDrawn = false; // a frame was held back and none drawn since
  let heldTimer = null;
  let drawNext = false; // an answer is drawn before any frame is held again
  let applying = false; // the answer has arrived: the frame that applies it is not drawn
  let batches = 0; // message batches viser's worker has handed to the page
  const onPanelInput = (event) => {
    const target = event.target;
    if (!(target instanceof Element) || target.closest("canvas") !== null) return;
    if (event.type === "click" && target.closest("button") === null) return;
    if (!answers.enabled || !isSoftwareWebGL()) return;
    awaitingUntil = performance.now() + ANSWER_WAIT_MS;
    answers.awaited++;
  };
  // "input": a value typed or ticked (not "change": Enter after typing commits a value the
  // server already has, and nothing answers it); "click": buttons
  for (const kind of ["input", "click"]) document.addEventListener(kind, onPanelInput, true);
  const isAnswer = (message) => message.type === "GuiUpdateMessage" && message.updates
    && typeof message.updates.content === "string" && message.updates.content.includes(ANSWER_ATTRIBUTE);
  // viser receives its websocket's batches in a worker and posts them to the page
  const NativeWorker = window.Worker;
  if (typeof NativeWorker === "function") {
    window.Worker = class extends NativeWorker {
      constructor(...args) {
        super(...args);
        this.addEventListener("message", (event) => {
          const data = event.data;
          if (!data || data.type !== "message_batch") return;
          batches++;
          if (awaitingUntil !== 0 && Array.isArray(data.messages) && data.messages.some(isAnswer)) {
            awaitingUntil = 0;
            applying = answers.skipApplying;
            drawNext = !applying;
            answers.answered++;
          }
        });
      }
    };
  }
  // true while a frame must wait for the answer; after the wait has run out, one frame is
  // drawn even if nothing asks for one (viser's 250 ms of frames after a batch normally do)
  const drawIfStillHeld = (renderer, scene, camera, after) => {
    if (heldTimer !== null) return;
    heldTimer = setTimeout(() => {
      heldTimer = null;
      // the wrapped render below holds it again while an answer is still awaited
      requestAnimationFrame(() => { if (heldSinceDrawn) drawAnyway(renderer, scene, camera); });
    }, after);
  };
  const holdFrame = (renderer, scene, camera) => {
    if (applying) { // this frame applies the answer; React commits it after the frame
      applying = false;
      drawNext = true;
      heldSinceDrawn = true;
      answers.applied++;
      drawIfStillHeld(renderer, scene, camera, 50); // viser normally asks for the next frame
      return true;
    }
    if (awaitingUntil === 0 || drawNext) return false;
    const left = awaitingUntil - performance.now();
    if (left <= 0) {
      awaitingUntil = 0;
      answers.timedOut++;
      return false;
    }
    answers.held++;
    heldSinceDrawn = true;
    drawIfStillHeld(renderer, scene, camera, left + 1);
    return true;
  };

  // --- 5. no frame that would draw what the canvas already shows -------------------------
  const FRAMES_AFTER_BATCH = 3;
  const INPUT_MS = 500;
  const REDRAW_MS = 250;
  const onDemand = state.onDemand;
  let lastInput = 0;
  let lastDrawn = 0;
  let drawnBatches = []; // `batches` at the last FRAMES_AFTER_BATCH frames drawn
  let drawnView = "";
  let forced = false; // drawAnyway: a held frame drawn unasked, never skipped
  for (const kind of ["pointermove", "pointerdown", "pointerup", "wheel", "keydown", "touchstart",
    "touchmove"]) {
    document.addEventListener(kind, () => { lastInput = performance.now(); },
      { capture: true, passive: true });
  }
  // the camera's own pose (its matrixWorld is brought up to date only inside the render)
  const viewOf = (renderer, camera) => {
    const canvas = renderer.domElement;
    return `${camera.position.toArray().join()}|${camera.quaternion.toArray().join()}|`
      + `${camera.projectionMatrix.elements.join()}|${canvas.width}x${canvas.height}`;
  };
  const unchanged = (renderer, camera, now) => {
    if (!onDemand.enabled || forced || !isSoftwareWebGL()) return false;
    return drawnBatches.length === FRAMES_AFTER_BATCH && drawnBatches[0] === batches
      && now - lastInput > INPUT_MS && now - lastDrawn < REDRAW_MS
      && viewOf(renderer, camera) === drawnView;
  };
  const noteDrawn = (renderer, camera, now) => {
    onDemand.drawn++;
    lastDrawn = now;
    drawnBatches.push(batches);
    if (drawnBatches.length > FRAMES_AFTER_BATCH) drawnBatches = drawnBatches.slice(1);
    drawnView = viewOf(renderer, camera);
  };
  const drawAnyway = (renderer, scene, camera) => {
    forced = true;
    try { renderer.render(scene, camera); } finally { forced = false; }
  };

  const hub = window.__THREE_DEVTOOLS__ || (window.__THREE_DEVTOOLS__ = new EventTarget());
  hub.addEventListener("observe", (event) => {
    const renderer = event.detail;
    if (!renderer || !renderer.isWebGLRenderer || state.renderer !== null) return;
    state.renderer = renderer;
    const render = renderer.render;
    renderer.render = function (scene, camera) {
      let quad = state.backgroundQuad;
      if (quad === null || quad.parent === null) {
        quad = state.backgroundQuad = scene.isScene ? findQuad(scene) : null;
      }
      if (quad !== null) quad.visible = Boolean(quad.material.uniforms.enabled.value);
      if (scene.isScene) {
        state.scene = scene;
        state.camera = camera;
        if (isSoftwareWebGL()) hideLineFringes(scene);
        if (holdFrame(this, scene, camera)) return undefined;
        const now = performance.now();
        if (unchanged(this, camera, now)) {
          onDemand.skipped++;
          return undefined;
        }
        heldSinceDrawn = drawNext = false;
        noteDrawn(this, camera, now);
      }
      return render.call(this, scene, camera);
    };
  });
})();
