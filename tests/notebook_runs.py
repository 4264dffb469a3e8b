"""Run a lab notebook once and keep what every cell cost: the executed notebook and each code
cell's CPU seconds in the kernel.

A test helper (not part of the package): the notebook tests' shared runs (tests/conftest.py's
``master_run`` and ``lab_run``) and ``benchmarks/notebook_cells.py`` (the per-cell table in
docs/benchmarks.md) both use it, so the table and the test that names slow cells measure alike.

The kernel is told to time its own cells: one cell put first registers IPython's
``pre_run_cell`` / ``post_run_cell`` callbacks, which take the kernel's CPU (all its threads:
the simulator's too) and that of the children it waited for, and one cell put last prints the
list. Both are removed from the notebook returned, so its cells and outputs are the notebook's
own.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

__all__ = ["CellCost", "NotebookRun", "run_notebook", "notebook_paths", "ROOT", "MASTER_ENV",
           "LAB_ENV", "SLOW_CELL_S", "SLOW_CELL_FAIL_S", "SLOW_CELLS", "KNOWN_SLOW_CELLS"]

ROOT = Path(__file__).resolve().parent.parent
#: as in grading, the 3-D viewer draws nothing (the notebooks that use it say so and go on)
LAB_ENV = {"RX150LAB_VIEWER": "off"}
#: a master's run: a failing public check raises
MASTER_ENV = {"RX150LAB_CHECK_STRICT": "1", **LAB_ENV}

#: a code cell over this many CPU seconds is named by tests/test_notebooks.py (a warning in the
#: run's summary), unless it is in ``SLOW_CELLS``; one over ``SLOW_CELL_FAIL_S`` fails it. CPU
#: time of one run on a shared machine varies by tens of per cent, so only a cell far over the
#: budget fails (no test asserts a timing near its noise); docs/benchmarks.md's table is the
#: measurement
SLOW_CELL_S = 2.0
SLOW_CELL_FAIL_S = 3 * SLOW_CELL_S
#: cell id -> why its cost is the lesson (the student watches something happen in real time,
#: or the cost is what the cell measures). A cell whose wait teaches nothing does not belong
#: here: make it cheaper (speed="max", a ManualClock, fewer samples, a smaller sweep).
SLOW_CELLS: dict[str, str] = {
    "lab02-34": "it times seven IK methods on 100 targets and prints their median times: the "
                "cost is what the cell measures (fewer targets would make it cheaper)",
    "6acd26d8": "lab 04's 'Watch it': the student watches a pick and place off a stack in the "
                "3-D view, at three times real time (5-6 s of wall time); the CPU is the "
                "simulator moving the arm by its dynamics while they watch",
    "7c4600f5": "lab 05's 'Watch it': the student watches two arms hand a block over in the 3-D "
                "view, at five times real time (5 s of wall time); the CPU is the simulator "
                "moving both arms by their dynamics while they watch",
}
#: cell id -> what would make it cheap: cells over SLOW_CELL_S whose wait teaches nothing, left
#: as they are by this suite (the notebooks' owner makes them fast), so that the test names only
#: a *new* slow cell
KNOWN_SLOW_CELLS: dict[str, str] = {}
_MARK = "RX150LAB-CELL-CPU:"

_START = """\
import resource as _rx150lab_resource, time as _rx150lab_time
_rx150lab_cpu, _rx150lab_open = [], []
def _rx150lab_now():
    c = _rx150lab_resource.getrusage(_rx150lab_resource.RUSAGE_CHILDREN)
    return _rx150lab_time.process_time() + c.ru_utime + c.ru_stime, _rx150lab_time.perf_counter()
def _rx150lab_pre(info):
    _rx150lab_open.append(_rx150lab_now())
def _rx150lab_post(result):
    if _rx150lab_open:
        (cpu, wall), (cpu1, wall1) = _rx150lab_open.pop(), _rx150lab_now()
        _rx150lab_cpu.append((cpu1 - cpu, wall1 - wall))
get_ipython().events.register("pre_run_cell", _rx150lab_pre)
get_ipython().events.register("post_run_cell", _rx150lab_post)
"""
_END = f"""\
import json as _rx150lab_json
_rx150lab_self = _rx150lab_resource.getrusage(_rx150lab_resource.RUSAGE_SELF)
_rx150lab_total = _rx150lab_now()[0] - _rx150lab_time.process_time() + _rx150lab_self.ru_utime \\
    + _rx150lab_self.ru_stime
print({_MARK!r}, _rx150lab_json.dumps([_rx150lab_total, _rx150lab_cpu]))"""


@dataclass(frozen=True)
class CellCost:
    """One code cell of a run: its index among all cells (0-based), its id, its first line,
    and the kernel's CPU and wall seconds while it ran."""
    index: int
    cell_id: str
    first_line: str
    cpu_s: float
    wall_s: float


@dataclass
class NotebookRun:
    """A notebook executed once: the notebook with its outputs, every code cell's cost and the
    kernel's."""
    path: Path
    nb: object
    cells: list[CellCost]
    #: the kernel's whole CPU, its start included (its parent may never wait for it, so the
    #: test process's RUSAGE_CHILDREN would not count it)
    kernel_cpu_s: float = 0.0

    def text(self) -> str:
        """Every stream output and error of the run, in order."""
        out = []
        for cell in self.nb.cells:
            for o in cell.get("outputs", []):
                if o.get("output_type") == "stream":
                    out.append(o["text"])
                elif o.get("output_type") == "error":
                    out.append(f"{o['ename']}: {o['evalue']}")
        return "".join(out)

    @property
    def cpu_s(self) -> float:
        return sum(c.cpu_s for c in self.cells)


def notebook_paths(folder: str) -> list[Path]:
    """The lab notebooks in ``solutions`` or ``labs`` (``NN_name.ipynb``), in order."""
    return sorted((ROOT / folder).glob("[0-9][0-9]_*.ipynb"))


def run_notebook(path: Path, env: dict | None = None) -> NotebookRun:
    """Execute ``path`` top to bottom in a fresh kernel (``release.execute_notebook``: any error
    raises) and time every code cell."""
    import nbformat  # here, not at the top: conftest imports this module in every test run

    from rx150lab.grading.release import execute_notebook

    nb = nbformat.read(path, as_version=4)
    own = list(nb.cells)
    nb.cells = [nbformat.v4.new_code_cell(_START), *own, nbformat.v4.new_code_cell(_END)]
    execute_notebook(nb, env=env)
    printed = "".join(o.get("text", "") for o in nb.cells[-1].outputs
                      if o.get("output_type") == "stream")
    kernel_cpu_s, costs = json.loads(printed.split(_MARK, 1)[1])
    nb.cells = own
    # nbclient sends no empty cell to the kernel
    code = [(i, c) for i, c in enumerate(own) if c.cell_type == "code" and c.source.strip()]
    # the first cell's post_run_cell has no pre (it registered them); the last one's is printed
    # before its own post runs: so one entry per cell of the notebook's own
    if len(costs) != len(code):
        raise RuntimeError(f"{path.name}: timed {len(costs)} cells of {len(code)}")
    cells = [CellCost(i, c.get("id", ""), (c.source.strip().splitlines() or [""])[0][:70],
                      cpu, wall) for (i, c), (cpu, wall) in zip(code, costs)]
    return NotebookRun(path, nb, cells, kernel_cpu_s)
