"""The reading conventions of README ("How a chapter reads"), measured in Chromium.

Each chapter page is opened at 1280 x 900, the width the conventions were
written for. Checked there:

* the "Answer in brief" heading lies within the first 1,800 px, so a reader
  meets the answer on the first screen or two;
* at most 150 visible code lines (lines of code blocks that are not inside a
  collapsed toggle: cell inputs and literal blocks in the prose);
* no visible code block, input or printed output, is wider than its box
  (nothing hides behind a horizontal scrollbar);
* the page is under 15,000 px tall;
* (on every other page too) no code block wider than its box;
* no link on the page goes to a placeholder host;
* the sections follow the skeleton: the first section is "Answer in brief",
  then the solution (one or more sections), then "The draft answer, checked",
  "Beyond the problem" and, last, "Gain sliders".

Every page's height and count of visible code lines is reported: in the
"measured" section of pytest's summary (tests/browser/conftest.py).
"""

from __future__ import annotations

import pytest

from booksite import VIEWPORT, chapter_notebooks, placeholder_links, toc_pages

ANSWER_WITHIN_PX = 1800
MAX_VISIBLE_CODE_LINES = 150
MAX_PAGE_HEIGHT_PX = 15000
SKELETON = ["Answer in brief", "The draft answer, checked", "Beyond the problem", "Gain sliders"]

CHAPTERS = [p.relative_to(p.parents[1]).with_suffix("").as_posix() for p in chapter_notebooks()]
OTHER_PAGES = [d for d in toc_pages() if not d.startswith("notebooks/")]

READING_JS = """() => {
  const article = document.querySelector('article.bd-article') || document.body;
  const shown = e => e.checkVisibility ? e.checkVisibility() : !!e.offsetParent;
  let codeLines = 0, blocks = 0;
  const wide = [];
  for (const pre of article.querySelectorAll('pre')) {
    if (!shown(pre)) continue;                     // inside a closed <details>
    const text = pre.textContent.replace(/\\n$/, '');
    const isInput = !pre.closest('.cell_output');  // a cell's source, or a literal block
    if (isInput) { codeLines += text.split('\\n').length; blocks += 1; }
    const box = pre.closest('div.highlight') || pre.parentElement;
    const over = Math.max(pre.scrollWidth - pre.clientWidth, box.scrollWidth - box.clientWidth);
    if (over > 1) {
      const longest = text.split('\\n').reduce((a, b) => (b.length > a.length ? b : a), '');
      wide.push({kind: isInput ? 'input' : 'output', over, longest: longest.slice(0, 90)});
    }
  }
  const h = [...article.querySelectorAll('h2, h3')].find(e => /^answer in brief/i.test(e.textContent.trim()));
  return {
    height: document.documentElement.scrollHeight,
    codeLines, blocks, wide,
    answerTop: h ? h.getBoundingClientRect().top + window.scrollY : null,
    links: [...document.querySelectorAll('a[href]')].map(a => a.href),
    sections: [...article.querySelectorAll('section > h2')].map(
        e => e.textContent.replace(/#$/, '').trim()),
  };
}"""


def _measure(opened, docs):
    """docname -> the measurements of READING_JS, on the shared pages (conftest ``opened``, 1280 x 900)."""
    return {doc: opened(doc)[0].evaluate(READING_JS) for doc in docs}


@pytest.fixture(scope="module")
def reading(opened, report):
    """docname -> the measurements of READING_JS for every chapter, reported."""
    out = _measure(opened, CHAPTERS)
    for doc, r in out.items():
        report(f"{doc}: {r['height']} px tall at {VIEWPORT['width']} px, {r['codeLines']} visible code lines "
               f"in {r['blocks']} blocks, 'Answer in brief' at {r['answerTop']} px")
    return out


@pytest.mark.parametrize("doc", CHAPTERS)
def test_chapter_reads_answer_first(reading, doc):
    r = reading[doc]
    problems = []
    if r["answerTop"] is None:
        problems.append("no 'Answer in brief' heading")
    elif r["answerTop"] > ANSWER_WITHIN_PX:
        problems.append(f"'Answer in brief' starts at {r['answerTop']:.0f} px (limit {ANSWER_WITHIN_PX})")
    if r["codeLines"] > MAX_VISIBLE_CODE_LINES:
        problems.append(f"{r['codeLines']} visible code lines (limit {MAX_VISIBLE_CODE_LINES})")
    if r["height"] >= MAX_PAGE_HEIGHT_PX:
        problems.append(f"page is {r['height']} px tall (limit {MAX_PAGE_HEIGHT_PX})")
    problems += [f"{w['kind']} code block {w['over']} px wider than its box: {w['longest']!r}"
                 for w in r["wide"]]
    problems += [f"link to a placeholder: {u}" for u in placeholder_links(r["links"])]
    problems += skeleton_problems(r["sections"])
    assert not problems, f"{doc}:\n  " + "\n  ".join(problems)


@pytest.mark.parametrize("doc", OTHER_PAGES)
def test_other_pages_have_no_wide_code(opened, doc):
    """The front page, notation, lemmas and references: no code block scrolls sideways either."""
    r = _measure(opened, [doc])[doc]
    wide = [f"{w['kind']} code block {w['over']} px wider than its box: {w['longest']!r}" for w in r["wide"]]
    assert not wide, f"{doc}:\n  " + "\n  ".join(wide)


def skeleton_problems(sections: list[str]) -> list[str]:
    """What is wrong with the order of a chapter's top-level sections (README's skeleton)."""
    missing = [h for h in SKELETON if h not in sections]
    if missing:
        return [f"missing sections {missing}; the sections are {sections}"]
    at = [sections.index(h) for h in SKELETON]
    out = []
    if at != sorted(at):
        out.append(f"sections out of order: {sections}")
    if at[0] != 0:
        out.append(f"'Answer in brief' is not the first section: {sections}")
    if at[1] - at[0] < 2:
        out.append(f"no solution section between 'Answer in brief' and the draft check: {sections}")
    if at[3] != len(sections) - 1:
        out.append(f"'Gain sliders' is not the last section: {sections}")
    return out


def test_skeleton_check_can_fail():
    good = ["Answer in brief", "Solution", "The draft answer, checked", "Beyond the problem",
            "Gain sliders"]
    assert skeleton_problems(good) == []
    assert skeleton_problems(good[::-1])
    assert skeleton_problems([good[0]] + good[2:])          # no solution section
    assert skeleton_problems(good + ["Appendix"])           # sliders not last
    assert skeleton_problems(good[1:])                      # answer missing
