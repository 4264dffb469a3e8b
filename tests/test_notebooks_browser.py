"""Lab 01 as a student meets it: the master opened in a real JupyterLab (a throwaway, token-less
server running this environment's kernel), run from the Run menu in the system's Chromium, and
the waist slider of its joint-slider cell dragged with the mouse. The simulated arm must turn
and the 3-D view with it (the shoulder link's node in the page's scene), and the gripper readout
under the sliders must change. Nothing the test started may outlive it. Skipped only where no
Chromium is installed."""

import math
import os
import re
import shutil
from pathlib import Path

import pytest
from browser import (
    SCENE_JS,
    chromium_path,
    jupyterlab,
    open_notebook,
)

ROOT = Path(__file__).resolve().parent.parent
LAB01 = ROOT / "solutions" / "01_forward_kinematics.ipynb"
SHOULDER = "meshcat/arm0/base_link/shoulder_link"
#: the whole of lab 01 run in the browser; its heaviest cell is sympy's symbolic FK
RUN_TIMEOUT_MS = 240_000

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(chromium_path() is None,
                       reason="no Chromium installed (/usr/bin/chromium; apt-get install "
                              "chromium): the browser tests need a real browser"),
]


def _chromium_pid(pids: set[int]) -> int | None:
    """The shared Chromium's main process among ``pids`` (its command line names no type)."""
    for pid in sorted(pids):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if cmd and b"chrom" in Path(cmd[0].decode(errors="replace")).name.encode() and \
                not any(part.startswith(b"--type=") for part in cmd):
            return pid
    return None


def _descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (from /proc, so nothing else is needed)."""
    parents = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if fields[0] != "Z":   # a zombie is dead; its parent reaps it
            parents[int(stat.parent.name)] = int(fields[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def _drag(page, handle, dx: float) -> None:
    """Drag a slider's handle sideways with the mouse, as a person does."""
    handle.scroll_into_view_if_needed()
    box = handle.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + dx, y, steps=8)
    page.mouse.up()


@pytest.fixture
def student_env(monkeypatch):
    """The environment a student's JupyterLab has: the viewer on, the simulator, no grading."""
    for name in ("RX150LAB_VIEWER", "RX150LAB_PORT", "RX150LAB_GRADING", "RX150LAB_CHECK_STRICT",
                 "RX150LAB_SPEED"):
        monkeypatch.delenv(name, raising=False)


def test_lab01_in_jupyterlab_a_dragged_slider_moves_the_arm_in_the_view(tmp_path, student_env,
                                                                        chromium):
    # the test process's one Chromium (conftest.py): a second Playwright in the same thread
    # would refuse to start inside the first one's event loop
    browser = chromium
    shutil.copy(LAB01, tmp_path / LAB01.name)   # JupyterLab autosaves: never into the repository
    before = _descendants(os.getpid())
    with jupyterlab(tmp_path) as url:
        context = browser.new_context(viewport={"width": 1280, "height": 960})
        context.set_default_timeout(60_000)
        page = context.new_page()
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        try:
            open_notebook(page, url, LAB01.name, timeout_s=120)
            # Run All has reached the last cell, check("lab01"), and it passed everything
            page.wait_for_function(
                "() => [...document.querySelectorAll('.jp-OutputArea-output')].some(o =>"
                " /public checks passed: (\\d+)\\/\\1 /.test(o.textContent)"
                " && o.closest('.jp-Cell') === [...document.querySelectorAll("
                "'.jp-CodeCell')].at(-1))", timeout=RUN_TIMEOUT_MS, polling=500)
            assert "Traceback" not in page.inner_text(".jp-Notebook")

            # the view of the slider cell, drawn in the page, with the arm in it
            frame = page.wait_for_selector("iframe[data-rx150lab-view]", state="attached")
            frame.scroll_into_view_if_needed()
            page.evaluate(SCENE_JS)
            view = "document.querySelector('iframe[data-rx150lab-view]').contentWindow.viewer"
            page.wait_for_function(f"() => {{ const v = {view}; return v &&"
                                   f" rx150labNode(v, {SHOULDER!r}) !== null; }}")
            waist = (f"() => {{ const m = rx150labMatrix({view}, {SHOULDER!r});"
                     f" return Math.atan2(m[1], m[0]) * 180 / Math.PI; }}")
            start_deg = page.evaluate(waist)

            # the waist's slider and the gripper readout under the sliders
            slider = page.wait_for_selector(".widget-slider:has(.widget-label:has-text('waist'))")
            # JupyterLab renders only the cells in view (content-visibility), and Run All may
            # still scroll to the last cell after the view was brought into sight: bring the
            # sliders there and wait for the readout to be drawn before reading it
            slider.scroll_into_view_if_needed()
            readout = slider.query_selector(".widget-readout")
            page.wait_for_function("(r) => r.textContent.trim() !== ''", arg=readout)
            start = float(readout.text_content())
            assert start == pytest.approx(start_deg, abs=0.5)    # the view shows the arm as is
            label = page.wait_for_selector(".widget-label:has-text('gripper centre at')")
            where_before = label.inner_text()

            _drag(page, slider.query_selector(".noUi-handle"), 60)
            page.wait_for_function(f"(s) => Math.abs(parseFloat(s.textContent) - {start}) > 2",
                                   arg=readout, timeout=20_000)
            target = float(readout.text_content())
            # the arm turns (a 0.5 s move in real time) and the view follows it there
            page.wait_for_function(
                f"(deg) => {{ const m = rx150labMatrix({view}, {SHOULDER!r});"
                f" return Math.abs(Math.atan2(m[1], m[0]) * 180 / Math.PI - deg) < 0.3; }}",
                arg=target, polling=50, timeout=30_000)
            assert abs(target - start) > 2
            assert label.inner_text() != where_before
            x, y, _ = (float(v) for v in re.findall(r"-?\d+\.\d+", label.inner_text()))
            assert math.degrees(math.atan2(y, x)) == pytest.approx(target, abs=0.3)
            status = page.query_selector(".rx150lab-viewer-status")
            assert status is None or status.inner_text() == "", status.inner_text()
            ours = [e for e in errors if any(w in e for w in ("rx150lab", "anywidget", "meshcat",
                                                               "MeshCat", "viewer"))]
            assert ours == []
        except BaseException:
            page.screenshot(path=str(tmp_path / "lab01.png"), full_page=True)
            print(f"screenshot: {tmp_path / 'lab01.png'}; page errors: {errors}")
            raise
        finally:
            context.close()
    # the shared Chromium (conftest.py) keeps its own helper processes until the session ends:
    # what must not outlive the test is what it started, the JupyterLab server and its kernels
    shared = _descendants(browser_pid) if (browser_pid := _chromium_pid(before)) else set()
    left = {p for p in _descendants(os.getpid()) - before - shared
            if Path(f"/proc/{p}").exists()}
    assert left == set(), f"processes left running: {left}"
