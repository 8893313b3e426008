/* The book on paper (with print.css): what a stylesheet alone cannot do.

   A matplotlib animation (Animation.to_jshtml: a div.animation whose frames
   live in the page's script, in the player object anim<id>) cannot play on
   paper. After the page has loaded, each one gets a strip of N_PRINTED of its
   frames, evenly spaced from the first to the last; print.css shows the strip
   only in print and hides the player there.

   window.armlibPrint.ready resolves once every animation on the page has its
   strip and the strip's images are decoded (the PDF build waits for it). */
(function () {
  "use strict";
  const N_PRINTED = 5;
  const WAIT_MS = 10000;

  function frameIndices(count, n) {
    if (count <= n) return [...Array(count).keys()];
    return [...Array(n).keys()].map(k => Math.round(k * (count - 1) / (n - 1)));
  }

  // the strip for one div.animation, or null while its player is not built yet
  function strip(anim) {
    const img = anim.querySelector("img[id^='_anim_img']");
    const player = img && window["anim" + img.id.slice("_anim_img".length)];
    if (!player || !player.frames || !player.frames.length) return null;
    const frames = player.frames;
    const box = document.createElement("div");
    box.className = "armlib-print-frames";
    const row = document.createElement("div");
    row.className = "armlib-print-frames-row";
    for (const i of frameIndices(frames.length, N_PRINTED)) {
      const im = document.createElement("img");
      im.src = frames[i].src;
      im.alt = `animation frame ${i + 1} of ${frames.length}`;
      row.append(im);
    }
    const note = document.createElement("p");
    note.className = "armlib-print-frames-note";
    note.textContent = `The animation on paper: ${row.children.length} of its ` +
        `${frames.length} frames, evenly spaced from the first to the last.`;
    box.append(row, note);
    return box;
  }

  function addStrips() {
    const pending = [];
    for (const anim of document.querySelectorAll("div.animation")) {
      if (anim.nextElementSibling && anim.nextElementSibling.classList.contains("armlib-print-frames"))
        continue;
      const box = strip(anim);
      if (box) anim.after(box); else pending.push(anim);
    }
    return pending.length;
  }

  const ready = new Promise((resolve, reject) => {
    window.addEventListener("load", () => {
      const t0 = Date.now();
      (function poll() {
        const left = addStrips();
        if (left === 0) {
          const imgs = [...document.querySelectorAll(".armlib-print-frames img")];
          Promise.all(imgs.map(i => i.decode())).then(() => resolve(imgs.length), reject);
        } else if (Date.now() - t0 > WAIT_MS) {
          reject(new Error(`print.js: ${left} animation(s) without a player after ${WAIT_MS} ms`));
        } else {
          setTimeout(poll, 50);
        }
      })();
    });
  });
  ready.catch(err => console.error(err.message));
  window.armlibPrint = {ready, frameIndices};
})();
