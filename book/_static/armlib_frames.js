// Gain-slider panels of precomputed frames (armlib.notebook.frames), for the static book.
// Plain <input type="range"> controls swap pictures that the build rendered with
// the live panel's own code. No library, no request beyond the page's own frames,
// which are fetched once the panel comes near the viewport (or is used).
(function () {
  "use strict";

  function setup(panel) {
    const script = panel.querySelector("script.armlib-frames-data");
    const img = panel.querySelector("img.armlib-frames-image");
    const status = panel.querySelector(".armlib-frames-status");
    const inputs = Array.from(panel.querySelectorAll("input.armlib-frames-range"));
    if (!script || !img || !status || !inputs.length) return;
    const data = JSON.parse(script.textContent);
    const sliders = data.sliders;
    const outputs = inputs.map((input) => input.parentElement.querySelector("output"));
    const defaults = sliders.map((s) => s.default);
    const partners = sliders.map((s) => new Set(
      data.grids.filter((g) => g.includes(s.name)).flat().filter((n) => n !== s.name)));
    let shown = defaults.slice();
    let loaded = null;

    const key = (idx) => idx.join(",");
    const describe = (idx) => sliders.map((s, i) => `${s.label} = ${s.texts[idx[i]]}`).join(", ");

    // every frame fetched and decoded once, and kept: a move then only swaps a source.
    // When all have settled, the panel's data-armlib-frames says how many decoded.
    function preload() {
      if (loaded) return;
      loaded = data.images.map((src) => {
        const im = new Image();
        im.src = src;
        return im;
      });
      Promise.allSettled(loaded.map((im) => (im.decode ? im.decode() : new Promise((ok, no) => {
        im.onload = ok;
        im.onerror = no;
      })))).then((all) => {
        const ok = all.filter((r) => r.status === "fulfilled").length;
        panel.dataset.armlibFrames = `${ok} of ${all.length} decoded`;
      });
    }

    function setControls(idx) {
      idx.forEach((k, i) => {
        inputs[i].value = String(k);
        inputs[i].setAttribute("aria-valuetext", sliders[i].texts[k]);
        outputs[i].textContent = sliders[i].texts[k];
      });
    }

    function flash(i) {
      if (outputs[i].animate)
        outputs[i].animate([{ backgroundColor: "#ffd54f" }, { backgroundColor: "transparent" }],
                           { duration: 1500 });
    }

    // the combination to show when slider j moves to want[j]: the one asked for if it
    // has a frame, else its grid partners kept and the others at their defaults, else
    // every other slider at its default
    function choose(want, j) {
      const partnersKept = want.map((k, i) => (i === j || partners[j].has(sliders[i].name) ? k : defaults[i]));
      const alone = defaults.map((k, i) => (i === j ? want[j] : k));
      for (const cand of [want, partnersKept, alone])
        if (data.frames[key(cand)]) return cand;
      return null;
    }

    function moved(j) {
      preload();
      const want = shown.slice();
      want[j] = Number(inputs[j].value);
      const pick = choose(want, j);
      const frame = pick && data.frames[key(pick)];
      if (!frame || frame.error) {  // as the live panel does: report, and go back to what is shown
        setControls(shown);
        status.textContent = `${describe(want)}: ${frame ? frame.error : "no frame"}. ` +
          `The sliders are back at ${describe(shown)}.`;
        status.style.color = "#b00";
        return;
      }
      img.src = data.images[frame.image];
      img.alt = `${data.title || "The panel's figure"} at ${describe(pick)}`;
      const snapped = pick.map((_, i) => i).filter((i) => pick[i] !== want[i]);
      setControls(pick);
      snapped.forEach(flash);
      shown = pick;
      let text = `Shown: ${describe(pick)}.`;
      if (snapped.length)
        text += ` ${snapped.map((i) => sliders[i].label).join(", ")} went back to ` +
          (snapped.length > 1 ? "their defaults" : "its default") +
          ": frames exist for one slider at a time" +
          (data.grids.length ? ` and for ${data.grids.map((g) => g.map((n) =>
            sliders.find((s) => s.name === n).label).join(" with ")).join("; ")}.` : ".");
      status.textContent = text;
      status.style.color = "";
    }

    inputs.forEach((input, j) => {
      input.disabled = false;
      input.addEventListener("input", () => moved(j));
    });
    panel.addEventListener("focusin", preload);
    panel.addEventListener("pointerdown", preload);
    if ("IntersectionObserver" in window) {
      const seen = new IntersectionObserver((entries) => {
        if (entries.some((e) => e.isIntersecting)) { preload(); seen.disconnect(); }
      }, { rootMargin: "800px" });
      seen.observe(panel);
    } else {
      preload();
    }
    panel.dataset.armlibReady = "1";
  }

  function start() { document.querySelectorAll(".armlib-frames").forEach(setup); }
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
  else start();
})();
