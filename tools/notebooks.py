"""Keep the chapters clean and their JupyterLab view in step with the book's tags.

Rule: a code cell tagged hide-input, remove-input or remove-cell (collapsed or
removed in the book) has ``metadata.jupyter.source_hidden: true``, so JupyterLab
opens it collapsed; no other cell has it (a Markdown cell tagged remove-cell is a
JupyterLab-only note and stays open), and no cell hides its outputs. A committed
chapter has no outputs or execution counts.
``python tools/notebooks.py --check`` lists every disagreement (exit 1 if any);
``--fix`` rewrites the notebooks so that there is none (running it again changes
nothing). Without paths, both act on notebooks/*.ipynb.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
HIDDEN_TAGS = {"hide-input", "remove-input", "remove-cell"}


def source_hidden_wanted(cell: dict) -> bool:
    """Whether JupyterLab should open ``cell`` with its source collapsed."""
    tags = set(cell.get("metadata", {}).get("tags", []))
    return cell["cell_type"] == "code" and bool(tags & HIDDEN_TAGS)


def sliders_alone(nb: dict) -> list[int]:
    """The cells a student runs for the panel alone: the first code cell (the
    set-up) and the code cells of the "Gain sliders" section, by index."""
    cells = nb["cells"]
    code = [i for i, c in enumerate(cells) if c["cell_type"] == "code"]
    heads = [i for i, c in enumerate(cells) if c["cell_type"] == "markdown"
             and "".join(c["source"]).startswith("## Gain sliders")]
    if not code or len(heads) != 1:
        raise ValueError(f"{len(code)} code cells, {len(heads)} '## Gain sliders' sections")
    end = next((i for i in range(heads[0] + 1, len(cells)) if cells[i]["cell_type"] == "markdown"
                and "".join(cells[i]["source"]).startswith(("# ", "## "))), len(cells))
    return [code[0]] + [i for i in code if heads[0] < i < end]


def problems(nb: dict) -> list[str]:
    """What disagrees with the rule in notebook ``nb``, one line per cell."""
    out = []
    for i, cell in enumerate(nb["cells"]):
        where = f"cell {i} ({cell.get('id', '?')})"
        jup = cell.get("metadata", {}).get("jupyter", {})
        want = source_hidden_wanted(cell)
        if jup.get("source_hidden", False) != want:
            tags = cell.get("metadata", {}).get("tags", [])
            out.append(f"{where}: {cell['cell_type']} tagged {tags or 'nothing'} should "
                       f"{'' if want else 'not '}have jupyter.source_hidden")
        if jup.get("outputs_hidden"):
            out.append(f"{where}: jupyter.outputs_hidden hides its outputs")
        if cell["cell_type"] == "code" and (cell.get("outputs") or cell.get("execution_count")):
            out.append(f"{where}: carries outputs or an execution count")
    return out


def fixed(nb: dict) -> dict:
    """``nb`` made to follow the rule, in place; everything else is kept."""
    for cell in nb["cells"]:
        meta = cell.setdefault("metadata", {})
        jup = meta.get("jupyter", {})
        jup.pop("outputs_hidden", None)
        if source_hidden_wanted(cell):
            jup["source_hidden"] = True
        else:
            jup.pop("source_hidden", None)
        if jup:
            meta["jupyter"] = jup
        else:
            meta.pop("jupyter", None)
        if cell["cell_type"] == "code":
            cell["outputs"], cell["execution_count"] = [], None
    return nb


def dumps(nb: dict) -> str:
    """The notebook as the repository formats it."""
    return json.dumps(nb, indent=1, ensure_ascii=False) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="list disagreements, exit 1 if any")
    mode.add_argument("--fix", action="store_true", help="rewrite the notebooks to agree")
    ap.add_argument("paths", nargs="*", type=pathlib.Path)
    args = ap.parse_args(argv)
    paths = args.paths or sorted((ROOT / "notebooks").glob("*.ipynb"))
    bad = 0
    for path in paths:
        text = path.read_text(encoding="utf-8")
        nb = json.loads(text)
        found = problems(nb)
        if args.fix:
            new = dumps(fixed(nb))
            if new != text:
                path.write_text(new, encoding="utf-8")
                print(f"{path.name}: fixed {len(found)}")
        else:
            bad += len(found)
            for line in found:
                print(f"{path.name}: {line}")
    if bad:
        print(f"{bad} disagreement(s): run python tools/notebooks.py --fix", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
