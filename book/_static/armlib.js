/* The book's pages on screen (armlib.css styles what this marks).

   - A display equation wider than its box scrolls in it: the box (MathJax's) gets the class
     armlib-scrolls, which draws a shadow on the side that has more (its cue).
   - Numbers in printed output are kept whole (no "5.7e-" / "05" across two lines).
   - On a narrow screen the problem box is folded to its first lines, so that the
     first screen reaches the answer; a button opens it.
   - The right-hand contents marks the section in view.
   - A figure opens at full size when tapped or clicked.
   - A control whose aria-label hides its visible text ("Search", "Toggle hidden
     content") is named by that text instead.
   window.armlibScreen.ready resolves once MathJax has typeset and the marks are set. */
(function () {
  "use strict";
  const NARROW = "(max-width: 575.98px)";

  function markScrolling() {
    for (const box of document.querySelectorAll('mjx-container[display="true"]')) {
      const wide = box.scrollWidth > box.clientWidth + 1;
      box.classList.toggle("armlib-scrolls", wide);
      if (wide) box.setAttribute("tabindex", "0");   // a scrolling box can be scrolled from the keyboard
      else if (box.getAttribute("tabindex") === "0") box.removeAttribute("tabindex");
    }
  }

  const NUMBER = /[-+\u2212]?\d+(?:\.\d+)?(?:e[-+\u2212]?\d+)?%?/gi;
  function keepNumbersWhole(root) {
    const walker = document.createTreeWalker(root, NodeFilter.SHOW_TEXT);
    const texts = [];
    for (let n = walker.nextNode(); n; n = walker.nextNode()) texts.push(n);
    for (const t of texts) {
      const s = t.textContent;
      if (!/\d[.e][-+\u2212]?\d|[-\u2212]\d/i.test(s)) continue;
      const frag = document.createDocumentFragment();
      let at = 0;
      for (const m of s.matchAll(NUMBER)) {
        if (!/[-+.\u2212]/.test(m[0]) || m[0].length < 3) continue;
        frag.append(s.slice(at, m.index));
        const span = document.createElement("span");
        span.className = "armlib-nobr";
        span.textContent = m[0];
        frag.append(span);
        at = m.index + m[0].length;
      }
      if (at === 0) continue;
      frag.append(s.slice(at));
      t.replaceWith(frag);
    }
  }

  function foldProblem() {
    const article = document.querySelector("article.bd-article");
    const box = article && article.querySelector("section > .admonition");
    const answer = article && [...article.querySelectorAll("h2")].find(h => /^answer in brief/i.test(h.textContent.trim()));
    if (!box || !answer || !(box.compareDocumentPosition(answer) & Node.DOCUMENT_POSITION_FOLLOWING)) return;
    box.classList.add("armlib-folded");
    box.id = box.id || "armlib-problem";
    const button = document.createElement("button");
    button.type = "button";
    button.className = "armlib-unfold";
    button.setAttribute("aria-expanded", "false");
    button.setAttribute("aria-controls", box.id);
    button.textContent = "Show the whole problem";
    button.addEventListener("click", () => {
      const open = box.classList.toggle("armlib-folded");
      button.setAttribute("aria-expanded", String(!open));
      button.textContent = open ? "Show the whole problem" : "Fold the problem";
    });
    box.after(button);
  }

  // The right-hand contents: the current section is the last whose heading is above 30 % of
  // the window. The theme watches each link's target, and a label's empty <span> before a
  // heading (a MyST target) never intersects, so its marking stuck; here a target is its
  // section's heading.
  function followContents() {
    const links = [...document.querySelectorAll("#pst-page-toc-nav a.nav-link[href^='#']")];
    if (!links.length) return;
    const heading = el => {
      const sec = el.matches("section") ? el : el.closest("section");
      return (sec && sec.querySelector(":scope > :is(h1,h2,h3,h4,h5,h6)")) || el;
    };
    const pairs = links.map(a => [document.getElementById(decodeURIComponent(a.hash.slice(1))), a])
        .filter(([el]) => el).map(([el, a]) => [heading(el), a]);
    let queued = false;
    function update() {
      queued = false;
      const line = window.innerHeight * 0.3;
      let a = pairs[0][1], best = -Infinity;
      for (const [h, link] of pairs) {
        const top = h.getBoundingClientRect().top;
        if (top <= line && top > best) { best = top; a = link; }
      }
      if (window.innerHeight + window.scrollY >= document.documentElement.scrollHeight - 2)
        a = pairs[pairs.length - 1][1];
      const active = document.querySelectorAll("#pst-page-toc-nav a.active");
      if (active.length === 1 && active[0] === a) return;
      for (const x of document.querySelectorAll("#pst-page-toc-nav .active")) {
        x.classList.remove("active");
        x.removeAttribute("aria-current");
      }
      a.classList.add("active");
      a.setAttribute("aria-current", "true");
      for (let el = a.parentElement; el && el.id !== "pst-page-toc-nav"; el = el.parentElement)
        if (el.matches("li")) el.classList.add("active");
    }
    const later = () => { if (!queued) { queued = true; requestAnimationFrame(update); } };
    window.addEventListener("scroll", later, {passive: true});
    // the theme's own marking may come after this page's: put it right again
    new MutationObserver(later).observe(document.getElementById("pst-page-toc-nav"),
                                        {subtree: true, attributes: true, attributeFilter: ["class"]});
    update();
  }

  function fullSizeFigures() {
    for (const img of document.querySelectorAll("article.bd-article :is(figure, .cell_output) img")) {
      if (img.closest("a, .armlib-frames, div.animation") || img.src.startsWith("data:")) continue;
      const a = document.createElement("a");
      a.href = img.getAttribute("src");
      a.className = "armlib-full-size";
      a.title = "Open the figure at full size";
      img.replaceWith(a);
      a.append(img);
    }
  }

  function nameByVisibleText() {
    for (const el of document.querySelectorAll("button[aria-label], summary[aria-label]")) {
      const text = el.innerText.replace(/\s+/g, " ").trim();
      if (text && !el.getAttribute("aria-label").toLowerCase().includes(text.toLowerCase()))
        el.removeAttribute("aria-label");
    }
    // the colour-mode button's icons carry their titles (Light, Dark, System Settings): they name it
    for (const el of document.querySelectorAll(".theme-switch-button[aria-label]")) el.removeAttribute("aria-label");
  }

  document.addEventListener("DOMContentLoaded", () => {
    for (const pre of document.querySelectorAll("div.cell_output pre")) keepNumbersWhole(pre);
    const narrow = window.matchMedia(NARROW);   // folded once the window is narrow (CSS unfolds it when wide)
    if (narrow.matches) foldProblem();
    else narrow.addEventListener("change", e => { if (e.matches) foldProblem(); }, {once: true});
    fullSizeFigures();
  });
  window.addEventListener("load", nameByVisibleText);

  const ready = new Promise(resolve => {
    window.addEventListener("load", async () => {
      if (window.MathJax && MathJax.startup && MathJax.startup.promise) await MathJax.startup.promise;
      markScrolling();
      followContents();
      window.addEventListener("resize", markScrolling);
      resolve();
    });
  });
  window.armlibScreen = {ready, markScrolling};
})();
