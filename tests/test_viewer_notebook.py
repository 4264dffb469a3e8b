"""The viewer in notebooks run by nbclient (a real kernel, no browser): the widget, sliders and
animation cells run, and with RX150LAB_VIEWER=off (as the grader runs) nothing is drawn."""

import os

import nbformat
import pytest
from browser import this_python_kernelspec
from nbclient import NotebookClient

WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"

pytestmark = pytest.mark.slow

CELLS = [
    "from rx150lab import Arm\nfrom rx150lab.viewer import Viewer, joint_sliders\n"
    "from rx150lab.trajectory import joint_trajectory\n"
    "arm = Arm(speed='max')\narm.world.add_block('red', (0.22, 0.08))\nv = Viewer(arm)\nv.show()",
    "sliders = joint_sliders(arm, v, moving_time=0.5, accel_time=0.1)\nsliders",
    # at speed max the slider's move waits for the arm (time passes only while the Arm waits)
    "sliders.sliders['waist'].value = 20.0\nround(float(arm.get_joint_positions()[0]), 3)",
    "v.animate(joint_trajectory(arm.get_joint_positions(), [0, 0, 0, 0, 0], 1.0))\n"
    "print(v.mode, v.following, v.error)\nv.close()\narm.close()",
]


@pytest.fixture(autouse=True)
def _this_python_kernel(tmp_path, monkeypatch):
    # "python3" must be this environment's Python, not a global kernelspec's `python`
    monkeypatch.setenv("JUPYTER_DATA_DIR", str(this_python_kernelspec(tmp_path / "jupyter")))


def run(tmp_path, env_mode=None):
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(c) for c in CELLS]
    old = os.environ.get("RX150LAB_VIEWER")
    if env_mode is None:
        os.environ.pop("RX150LAB_VIEWER", None)
    else:
        os.environ["RX150LAB_VIEWER"] = env_mode
    try:
        NotebookClient(nb, timeout=120, kernel_name="python3",
                       resources={"metadata": {"path": str(tmp_path)}}).execute()
    finally:
        if old is None:
            os.environ.pop("RX150LAB_VIEWER", None)
        else:
            os.environ["RX150LAB_VIEWER"] = old
    return nb


def outputs(cell, kind):
    return [o for o in cell.outputs if kind in o.get("data", {}) or o.get("name") == kind]


def test_a_notebook_shows_the_widget_and_the_sliders_move_the_arm(tmp_path):
    nb = run(tmp_path)
    assert outputs(nb.cells[0], WIDGET_VIEW), nb.cells[0].outputs
    assert outputs(nb.cells[1], WIDGET_VIEW)
    assert float(nb.cells[2].outputs[0]["data"]["text/plain"]) == pytest.approx(0.349, abs=3e-3)
    assert nb.cells[3].outputs[0]["text"].strip() == "widget True None"


def test_with_the_viewer_off_a_notebook_runs_and_draws_nothing(tmp_path):
    nb = run(tmp_path, env_mode="off")
    assert not outputs(nb.cells[0], WIDGET_VIEW)
    assert "3D viewer off" in nb.cells[0].outputs[0]["text"]
    # the sliders still move the arm (20° in rad, to a servo tick)
    assert float(nb.cells[2].outputs[0]["data"]["text/plain"]) == pytest.approx(0.349, abs=3e-3)
    assert nb.cells[3].outputs[0]["text"].strip() == "off False None"
