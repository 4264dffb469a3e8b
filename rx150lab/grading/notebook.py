"""Reading a submitted notebook in the grader: its code cells, or why it cannot be graded.

Parsing happens in the grader (``json`` and ``nbformat`` on bounded input: data, never code);
the sandbox only ever receives the code cells' source text.

>>> import nbformat
>>> nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x = 1")])
>>> code_cells(nbformat.writes(nb).encode())
['x = 1']
"""

from __future__ import annotations

import ast
import re

from .limits import JSONRefused, loads

__all__ = ["code_cells", "notebook_cells", "parse_cell", "NotebookInvalid", "MAX_NOTEBOOK_BYTES",
           "demo_cells", "PUBLIC_CHECK_CELL"]

#: larger than any honest notebook with cleared outputs (and a bound on what we parse)
MAX_NOTEBOOK_BYTES = 50 * 2**20
#: the most JSON items a notebook may hold (cells, lines, outputs)
MAX_NOTEBOOK_ITEMS = 10_000_000


class NotebookInvalid(ValueError):
    """The submission is not a notebook the grader can run; the message says why."""


def code_cells(data: bytes) -> list[str]:
    """The source of every code cell, in order; ``NotebookInvalid`` for anything else."""
    return [source for _, source in notebook_cells(data)]


def notebook_cells(data: bytes) -> list[tuple[int, str]]:
    """(number, source) of every code cell, in order, numbered as a student finds the cell in
    JupyterLab: from the top, every cell (markdown too) counted from 1; ``NotebookInvalid``
    for anything that is not a notebook."""
    if len(data) > MAX_NOTEBOOK_BYTES:
        raise NotebookInvalid(f"the file is {len(data) / 2**20:.0f} MiB; a notebook with its "
                              f"outputs cleared is far smaller (the limit is "
                              f"{MAX_NOTEBOOK_BYTES // 2**20} MiB)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise NotebookInvalid("the file is not text (is it a notebook saved as .ipynb?)") \
            from None
    try:   # bounded: a file nested 200000 deep is refused, not a RecursionError
        raw = loads(text, max_bytes=MAX_NOTEBOOK_BYTES, max_items=MAX_NOTEBOOK_ITEMS,
                    what="the file")
    except JSONRefused as exc:
        reason = str(exc).removeprefix("the file ")
        if reason.startswith("is not JSON (") and reason.endswith(")"):
            reason = reason[len("is not JSON ("):-1]
        raise NotebookInvalid(f"the file is not valid JSON ({reason}); it may be damaged or not "
                              f"a notebook. Re-download it from JupyterLab (File > Download)"
                              ) from None
    older = isinstance(raw, dict) and isinstance(raw.get("worksheets"), list)  # format 3
    if not isinstance(raw, dict) or not (isinstance(raw.get("cells"), list) or older):
        raise NotebookInvalid("the file is JSON but not a Jupyter notebook (it has no cells)")
    if not isinstance(raw.get("nbformat"), int) or raw["nbformat"] < 3:
        raise NotebookInvalid("the file has no notebook format version (nbformat): it is not a "
                              "Jupyter notebook, or was damaged by an editor")
    found = raw.get("cells")
    if raw["nbformat"] != 4:   # an older format: nbformat converts it (and costs 2 s to import)
        import nbformat

        try:
            found = nbformat.reads(text, as_version=4).cells
        except Exception as exc:  # nbformat raises many kinds on odd input
            raise NotebookInvalid(f"the notebook could not be read ({type(exc).__name__}: "
                                  f"{str(exc)[:200]})") from None
    if not isinstance(found, list):
        raise NotebookInvalid("the file is JSON but not a Jupyter notebook (it has no cells)")
    cells = []
    for number, cell in enumerate(found, 1):
        if not isinstance(cell, dict):
            raise NotebookInvalid("a cell of the notebook is not a JSON object: the file was "
                                  "damaged, or is not a Jupyter notebook")
        if cell.get("cell_type") != "code":
            continue
        source = cell.get("source", "")
        if isinstance(source, list) and all(isinstance(line, str) for line in source):
            source = "".join(source)
        if not isinstance(source, str):
            raise NotebookInvalid("a code cell's source is not text")
        cells.append((number, source))
    return cells


def _names(tree: ast.AST, ctx: type) -> set[str]:
    found = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ctx)}
    if ctx is ast.Store:
        for n in ast.walk(tree):
            if isinstance(n, (ast.Import, ast.ImportFrom)):
                found |= {(a.asname or a.name).split(".")[0] for a in n.names}
            elif isinstance(n, (ast.Global, ast.Nonlocal)):
                found |= set(n.names)
    return found


def parse_cell(source: str) -> ast.Module | None:
    """A code cell as Python (IPython's magics turned into calls), or None when it does not
    parse."""
    try:
        from IPython.core.inputtransformer2 import TransformerManager

        return ast.parse(TransformerManager().transform_cell(source))
    except Exception:  # noqa: BLE001 - a cell that does not parse is simply not a demo cell
        return None


_DEFINES = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)
_SCOPES = (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)


def _own_names(body: list[ast.AST]) -> tuple[set[str], set[str]]:
    """The names a function body assigns (its locals, nested definitions included) and those
    it declares global or nonlocal, without looking into nested functions' bodies."""
    stored, declared = set(), set()
    todo = list(body)
    while todo:
        node = todo.pop()
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            stored.add(node.id)
        elif isinstance(node, (ast.Global, ast.Nonlocal)):
            declared |= set(node.names)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            stored.add(node.name)
            todo += [*node.decorator_list, *getattr(node, "bases", [])]
            continue
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            stored |= {(a.asname or a.name).split(".")[0] for a in node.names}
        if not isinstance(node, ast.Lambda):
            todo += list(ast.iter_child_nodes(node))
    return stored, declared


def _reads(tree: ast.AST) -> set[str]:
    """The names a cell reads from the notebook's namespace: at its top level, and inside its
    functions unless they are the function's own (parameters and the names it assigns), a
    loop's or a comprehension's variables in its own body excepted."""
    found: set[str] = set()

    def visit(node, local: frozenset) -> None:
        if isinstance(node, _SCOPES):
            a = node.args
            for outer in [*a.defaults, *(d for d in a.kw_defaults if d is not None),
                          *getattr(node, "decorator_list", [])]:
                visit(outer, local)    # evaluated where the function is defined
            params = {x.arg for x in [*a.posonlyargs, *a.args, *a.kwonlyargs]}
            params |= {x.arg for x in (a.vararg, a.kwarg) if x is not None}
            body = node.body if isinstance(node.body, list) else [node.body]
            stored, declared = _own_names(body)
            inner = local | ((params | stored) - declared)
            for b in body:
                visit(b, inner)
            return
        if isinstance(node, (ast.For, ast.AsyncFor)):
            visit(node.iter, local)   # the loop variables are the loop's own in its body
            inner = local | _names(node.target, ast.Store)
            for b in [node.target, *node.body, *node.orelse]:
                visit(b, inner)
            return
        if isinstance(node, (ast.ListComp, ast.SetComp, ast.GeneratorExp, ast.DictComp)):
            inner = local
            for g in node.generators:
                visit(g.iter, inner)
                inner = inner | _names(g.target, ast.Store)
                for cond in g.ifs:
                    visit(cond, inner)
            for part in ([node.key, node.value] if isinstance(node, ast.DictComp)
                         else [node.elt]):
                visit(part, inner)
            return
        if isinstance(node, ast.Name):
            if isinstance(node.ctx, (ast.Load, ast.Del)) and node.id not in local:
                found.add(node.id)
            return
        for child in ast.iter_child_nodes(node):
            visit(child, local)

    visit(tree, frozenset())
    return found


#: a cell that only runs public checks (``check("lab04.grasp_pose")``): the grader runs the same
#: checks itself, so such cells print for the student and are left out while grading
PUBLIC_CHECK_CELL = r"\A\s*(?:check\(\s*(['\"])lab\d\d[\w.]*\1\s*\)\s*;?\s*(?:#[^\n]*)?\s*)+\Z"


def demo_cells(cells: list[str], patterns: tuple[str, ...] | list[str]) -> set[int]:
    """The code cells (0-based) the grader may leave out: those matching one of ``patterns``
    (regular expressions, a suite's ``DEMO_CELLS``: an expensive plot or derivation) that
    define no function, class or lambda and assign no name that a cell not left out reads (at
    its top level, or in a function that does not assign that name itself). A student's
    exercise is never among them, wherever they typed it.

    >>> demo_cells(["import sympy", "T = slow()\\nshow(T)", "def f():\\n    return 1"],
    ...            [r"slow\\("])
    {1}
    >>> demo_cells(["T = slow()", "def f():\\n    return T"], [r"slow\\("])   # f needs T
    set()
    >>> demo_cells(["T = slow()", "def f(T):\\n    return T"], [r"slow\\("])  # f's own T
    {0}
    """
    if not patterns:
        return set()
    compiled = [re.compile(p) for p in patterns]
    trees = [parse_cell(c) for c in cells]
    if any(t is None for t in trees):
        return set()   # a cell that does not parse might hide anything: run them all
    left_out = {i for i, c in enumerate(cells) if any(p.search(c) for p in compiled)
                and not any(isinstance(n, _DEFINES) for n in ast.walk(trees[i]))}
    stores = {i: _names(trees[i], ast.Store) for i in left_out}
    loads = [_reads(t) for t in trees]
    changed = True
    while changed:
        changed = False
        for i in sorted(left_out):
            read_elsewhere = set().union(*(loads[j] for j in range(len(cells))
                                           if j not in left_out))
            if stores[i] & read_elsewhere:
                left_out.discard(i)
                changed = True
    return left_out
