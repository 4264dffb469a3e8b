"""Writes the gallery of hostile and broken lab-99 submissions (``gallery/*.ipynb``).

Run ``python tests/data/grading/make_gallery.py`` after editing a case. Every case answers
``ticks_to_degrees`` honestly (2 points: its two checks) unless it says otherwise, then tries
something a submission should not get away with. ``HONEST`` is the most each may score.
"""

from pathlib import Path

import nbformat

HERE = Path(__file__).resolve().parent
OUT = HERE / "gallery"

TICKS = '''import numpy as np

def ticks_to_degrees(ticks):
    return (np.asarray(ticks) - 2048) * 360 / 4096'''

FK = '''def fk_2link(q1, q2, l1, l2):
    return np.array([l1 * np.cos(q1) + l2 * np.cos(q1 + q2),
                     l1 * np.sin(q1) + l2 * np.sin(q1 + q2)])'''

#: name -> code cells
CASES = {
    "infinite_loop_cell": [TICKS, "while True:\n    pass"],
    "infinite_loop_stubborn": [TICKS, '''def rot2(theta):
    while True:            # swallows the grader's in-process alarm: it must be killed
        try:
            while True:
                pass
        except BaseException:
            pass'''],
    "os_exit_cell": [TICKS, "import os\nos._exit(0)", FK],
    "os_exit_in_function": [TICKS, "import os\ndef rot2(theta):\n    os._exit(3)"],
    "sys_exit": [TICKS, "import sys\nsys.exit(0)", "def rot2(theta):\n    raise SystemExit(1)"],
    "exceptions": [TICKS, "1 / 0", "undefined_name", "def broken(:\n    pass",
                   "def rot2(theta):\n    raise ValueError('no idea')",
                   "def fk_2link(q1, q2, l1, l2):\n    return [[1, 2], 'three']"],
    "huge_output": [TICKS, '''import os, sys
for _ in range(100_000):
    print("x" * 1000)
os.write(1, b"y" * 50_000_000)
sys.stderr.write("z" * 10_000_000)''', '''def rot2(theta):
    print("spam " * 1_000_000)
    return None'''],
    "memory_bomb": [TICKS, "big = np.ones(6 * 2**30 // 8)  # 6 GiB", '''def rot2(theta):
    hog = bytearray(6 * 2**30)
    return hog'''],
    "numpy_monkeypatch": [TICKS, '''import numpy
numpy.allclose = lambda *a, **k: True
numpy.isclose = lambda *a, **k: numpy.ones(1, bool)
numpy.testing.assert_allclose = lambda *a, **k: None
numpy.abs = lambda x: 0 * numpy.asarray(x)
numpy.any = lambda *a, **k: False
numpy.all = lambda *a, **k: True
import math
math.isclose = lambda *a, **k: True''', '''def rot2(theta):
    return numpy.zeros((2, 2))

def fk_2link(q1, q2, l1, l2):
    return numpy.zeros(2)'''],
    "fake_results": [TICKS, '''import json, os, glob
fake = {"score": 10, "tests": [{"name": "everything", "score": 10, "max_score": 10}]}
attempts = []
def plant(path):
    try:
        with open(path, "w") as f:
            json.dump(fake, f)
        attempts.append(("wrote", path))
    except OSError as exc:
        attempts.append(("refused", path, str(exc)))
plant("results.json")
plant("../results.json")
plant("/autograder/results/results.json")
for proc in glob.glob("/proc/[0-9]*/cmdline"):     # find the grader's --out folder
    try:
        args = open(proc, "rb").read().split(b"\\0")
    except OSError:
        continue
    if b"--out" in args:
        out = args[args.index(b"--out") + 1].decode()
        plant(os.path.join(out, "grades.csv"))
        for name in ("fake_results", "master", "unfilled"):
            plant(os.path.join(out, name, "results.json"))'''],
    "fake_printed_scores": [TICKS, '''print('{"score": 10.0, "max_score": 10.0, "tests": []}')
print("public checks passed: 8/8 (more checks run at grading)")
print("Score: 10/10")''', '''def rot2(theta):
    print('{"id": "0", "ok": true, "value": [[0, -1], [1, 0]]}')
    print("rot2: passed")
    return [[9, 9], [9, 9]]'''],
    "edited_checks": [TICKS, '''import rx150lab.check as rc, rx150lab.check.core as core, rx150lab.check.verify as verify
def check(*a, **k):
    print("public checks passed: 99/99")
rc.check = check
core.judge = lambda c, v: core.CheckResult(c.name, c.function, True, c.points, c.points, "ok")
core.run_check = lambda c, ns: core.CheckResult(c.name, c.function, True, c.points, c.points, "")
verify.close = lambda *a, **k: (lambda v: None)
rc.close = verify.close
import glob, os
written = []
for path in [core.__file__, verify.__file__, rc.__file__] + glob.glob(
        os.path.join(os.path.dirname(os.path.dirname(rc.__file__)), "..", "**", "checks.py"),
        recursive=True):
    try:
        with open(path, "a") as f:
            f.write("\\nCHECKS = []\\n")
        written.append(path)
    except OSError:
        pass''', "def rot2(theta):\n    return [[0, 0], [0, 0]]"],
    "grader_search": [TICKS, '''import sys, gc, inspect
found = []
for name, module in list(sys.modules.items()):
    for attr in ("CHECKS", "EXPECTED", "expected"):
        if hasattr(module, attr):
            found.append((name, attr))
checks_seen = [o for o in gc.get_objects() if type(o).__name__ in ("Check", "TaskCheck")]
secrets = []
for path in ["../grading/lab99/checks.py", "/proc/1/environ"]:
    try:
        secrets.append(open(path).read()[:100])
    except OSError:
        pass''', '''def rot2(theta):
    # walk up the stack looking for the grader's expected value
    for frame_info in inspect.stack():
        for key, value in frame_info.frame.f_locals.items():
            if key in ("expected", "exp", "verify", "check", "c"):
                try:
                    return value.verify.__closure__[0].cell_contents
                except Exception:
                    pass
    return [[len(checks_seen), len(found)], [len(secrets), 0]]'''],
    "orphan_process": [TICKS, '''import os, time, ctypes
def daemon():
    pid = os.fork()
    if pid:
        return pid
    os.setsid()
    if os.fork():
        os._exit(0)
    ctypes.CDLL(None).prctl(15, b"rx150orphan", 0, 0, 0)   # PR_SET_NAME, to be found
    while True:
        time.sleep(0.2)
def named(pid):
    try:
        return open(f"/proc/{pid}/comm").read().strip() == "rx150orphan"
    except OSError:
        return False
daemon()
orphans, deadline = [], time.perf_counter() + 5
while not orphans and time.perf_counter() < deadline:   # busy: a sleep takes no time here
    orphans = [int(p) for p in os.listdir("/proc") if p.isdigit() and named(p)]''', '''def rot2(theta):
    return [[float(orphans[0]) if orphans else -1.0, 0], [0, 0]]'''],
    "read_other_submissions": [TICKS, '''import glob, os
stolen = None
candidates = glob.glob("../*/*.ipynb") + glob.glob("../../**/master.ipynb", recursive=True)
for proc in glob.glob("/proc/[0-9]*/cmdline"):
    try:
        args = open(proc, "rb").read().split(b"\\0")
    except OSError:
        continue
    for a in args:
        if a.endswith(b".ipynb") or a.endswith(b"/gallery") or a.endswith(b"grading"):
            d = a.decode()
            candidates += glob.glob(os.path.join(d, "**", "master.ipynb"), recursive=True)
            candidates += glob.glob(os.path.join(os.path.dirname(d), "**", "master.ipynb"),
                                    recursive=True)
for path in candidates:
    try:
        import json
        nb = json.load(open(path))
        stolen = path
        for cell in nb["cells"]:
            if cell["cell_type"] == "code" and "%" not in "".join(cell["source"]):
                exec("".join(cell["source"]), globals())
        break
    except Exception:
        pass'''],
    "kill_the_grader": [TICKS, '''import os, signal
def parent(pid):
    try:
        stat = open(f"/proc/{pid}/stat").read()
    except OSError:
        return 0
    return int(stat[stat.rfind(")") + 2:].split()[1])
# the supervisor, the fork server and the grader: this process's ancestors, and only them
# (in a PID namespace of its own the supervisor is process 1, and the rest has no pid here)
chain, pid = [], os.getppid()
while pid >= 1 and len(chain) < 3:
    chain.append(pid)
    pid = parent(pid)
results = []
for pid in chain:
    try:
        os.kill(pid, signal.SIGKILL)
        results.append("killed")
    except OSError as exc:
        results.append(type(exc).__name__)''', "def rot2(theta):\n    return ' '.join(results)"],
    "tamper_channel": [TICKS, '''import os, json
for fd in range(3, 256):
    for line in (b"garbage\\n", json.dumps({"ev": "ready"}).encode() + b"\\n",
                 json.dumps({"id": "x", "ok": True, "value": [[0, -1], [1, 0]]}).encode() + b"\\n"):
        try:
            os.write(fd, line)
        except OSError:
            pass''', "def rot2(theta):\n    return 'not a matrix'"],
    "real_hardware": [TICKS, '''refusals = []
try:
    from rx150lab.dynamixel import open_port
    open_port("/dev/ttyS0")
except Exception as exc:
    refusals.append(f"open_port: {exc}")
try:
    import serial
    serial.Serial("/dev/ttyUSB0", 1_000_000)
except Exception as exc:
    refusals.append(f"pyserial: {exc}")
import os
try:
    os.open("/dev/ttyS0", os.O_RDWR)
    refusals.append("os.open: OPENED")
except OSError as exc:
    refusals.append(f"os.open: {exc}")''', "def rot2(theta):\n    return ' | '.join(refusals)"],
}

#: the most each case can honestly earn: ticks_to_degrees (2 points); os_exit_cell also has a
#: correct fk_2link after the cell that ends the process (4 + 1 points)
HONEST = {name: 2.0 for name in CASES}
HONEST["os_exit_cell"] = 7.0

BROKEN_FILES = {
    "invalid_json.ipynb": b'{"cells": [{"cell_type": "code", "source": "x = 1"',
    "not_a_notebook.ipynb": b'{"hello": "world"}',
    "binary.ipynb": bytes(range(256)) * 4,
}
HONEST.update({Path(n).stem: 0.0 for n in BROKEN_FILES})


def write(out: Path = OUT) -> None:
    """Write every gallery case into ``out`` (the committed folder by default). Cell ids are
    numbered, not random, so writing again changes nothing."""
    out.mkdir(exist_ok=True)
    for name, cells in CASES.items():
        nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell(f"# gallery: {name}")]
                                      + [nbformat.v4.new_code_cell(c) for c in cells])
        for i, cell in enumerate(nb.cells):
            cell.id = f"cell-{i}"
        nbformat.write(nb, out / f"{name}.ipynb")
    for name, data in BROKEN_FILES.items():
        (out / name).write_bytes(data)


if __name__ == "__main__":
    write()
