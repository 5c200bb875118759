// Inlined at the top of viser's client page by app/web/viewer.py, before viser's own script.
//
// viser draws its background-image quad over the whole canvas in every frame, even when no
// background image is set: its fragment shader then discards every pixel. In software WebGL
// (SwiftShader: no GPU, as in the browser tests and on many classroom machines) that quad
// alone cost ~3.5 ms of a 20-25 ms frame (docs/web.md, "What a frame costs in the browser").
// RLPR Lab never sets a background image, but the quad is hidden only while it has nothing
// to show, so one set by viser still shows.
//
// three.js announces every renderer it creates to window.__THREE_DEVTOOLS__ (its devtools
// hook): the render of each frame first checks the quad. `window.rlprViewer` is for tests.
(() => {
  "use strict";
  const state = (window.rlprViewer = { renderer: null, backgroundQuad: null });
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
      return render.call(this, scene, camera);
    };
  });
})();
