/* lighting-compare report: image comparison (wipe, flip, exposure) and the error-map variant choice.
   Works from file:// (no requests: the image table is inline JSON). */
(function () {
  "use strict";

  function byId(id) { return document.getElementById(id); }

  // Error maps: show one variant's row at a time (all of them without JS and in print).
  var mapSelect = byId("map-variant");
  if (mapSelect) {
    var showMaps = function () {
      document.querySelectorAll(".map-row").forEach(function (row) {
        row.classList.toggle("is-hidden", row.getAttribute("data-variant") !== mapSelect.value);
      });
    };
    mapSelect.addEventListener("change", showMaps);
    showMaps();
  }

  var dataEl = byId("image-data");
  if (!dataEl) { return; }
  var data = JSON.parse(dataEl.textContent);
  var ev = "0";
  function src(key) {
    var im = data.images[key];
    return im.png[ev] || im.png["0"];
  }
  function label(key) { return data.images[key].label; }

  // Every tonemapped image follows the exposure control.
  function updateGallery() {
    document.querySelectorAll("img.tonemapped[data-key]").forEach(function (img) {
      var key = img.getAttribute("data-key");
      if (data.images[key]) { img.src = src(key); }
    });
  }

  var selA = byId("cmp-a"), selB = byId("cmp-b"), slider = byId("cmp-slider");
  var top = byId("cmp-top"), bottom = byId("cmp-bottom"), line = byId("cmp-line");
  var view = byId("cmp-view"), flipButton = byId("cmp-flip"), exposure = byId("cmp-exposure");
  var tagA = byId("cmp-label-a"), tagB = byId("cmp-label-b");
  if (!selA || !selB || !slider || !top || !bottom) { return; }

  function setWipe(value) {
    var v = Math.max(0, Math.min(100, Number(value)));
    top.style.clipPath = "inset(0 " + (100 - v) + "% 0 0)";
    line.style.left = v + "%";
  }
  function update() {
    top.src = src(selA.value);
    bottom.src = src(selB.value);
    top.alt = "A: " + label(selA.value);
    bottom.alt = "B: " + label(selB.value);
    tagA.textContent = "A: " + label(selA.value);
    tagB.textContent = "B: " + label(selB.value);
  }
  function flip() {
    var a = selA.value;
    selA.value = selB.value;
    selB.value = a;
    update();
  }

  selA.addEventListener("change", update);
  selB.addEventListener("change", update);
  slider.addEventListener("input", function () { setWipe(slider.value); });
  flipButton.addEventListener("click", flip);
  exposure.addEventListener("change", function () {
    ev = exposure.value;
    update();
    updateGallery();
  });
  document.addEventListener("keydown", function (e) {
    var tag = (e.target && e.target.tagName) || "";
    if ((e.key === "f" || e.key === "F") && tag !== "SELECT" && tag !== "INPUT" && !e.ctrlKey && !e.metaKey && !e.altKey) {
      flip();
    }
  });

  // Drag on the image to wipe.
  function fromPointer(e) {
    var r = view.getBoundingClientRect();
    if (r.width <= 0) { return; }
    var v = 100 * (e.clientX - r.left) / r.width;
    slider.value = String(Math.max(0, Math.min(100, v)));
    setWipe(slider.value);
  }
  var dragging = false;
  view.addEventListener("pointerdown", function (e) {
    dragging = true;
    if (view.setPointerCapture) { view.setPointerCapture(e.pointerId); }
    fromPointer(e);
  });
  view.addEventListener("pointermove", function (e) { if (dragging) { fromPointer(e); } });
  view.addEventListener("pointerup", function () { dragging = false; });
  view.addEventListener("pointercancel", function () { dragging = false; });

  update();
  setWipe(slider.value);
})();
