"""Interbotix-style scripts run on the simulated RX150 with only their import line changed.

The demos in tests/data/interbotix_demos are written as Interbotix's own Python demos are (ROS 1
and ROS 2 spellings: ``open``/``close`` and ``grasp``/``release``, ``robot_startup`` /
``robot_shutdown``), with poses for the RX150's reach. Each runs as a subprocess after its import
lines are rewritten, on the simulator at full speed; none of its moves may be refused."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rx150lab.interbotix import InterbotixManipulatorXS, robot_shutdown, robot_startup
from rx150lab.model import RX150
from rx150lab.units import RAD_PER_TICK

DEMOS = Path(__file__).parent / "data" / "interbotix_demos"
IMPORTS = {
    r"from interbotix_xs_modules(\.xs_robot)?\.arm import InterbotixManipulatorXS":
        "from rx150lab.interbotix import InterbotixManipulatorXS",
    r"from interbotix_common_modules\.common_robot\.robot import robot_shutdown, robot_startup":
        "from rx150lab.interbotix import robot_shutdown, robot_startup",
}


def ported(path: Path) -> str:
    """The demo with its Interbotix import lines replaced by rx150lab's, and nothing else."""
    text = path.read_text()
    out = text
    for pattern, replacement in IMPORTS.items():
        out = re.sub(pattern, replacement, out)
    changed = [a for a, b in zip(text.splitlines(), out.splitlines()) if a != b]
    assert changed and all(line.startswith("from interbotix_") for line in changed)
    assert not re.search(r"^\s*(from|import) interbotix_", out, re.M)
    return out


@pytest.mark.parametrize("demo", sorted(p.name for p in DEMOS.glob("*.py")))
def test_an_interbotix_demo_runs_with_its_import_line_changed(demo, tmp_path):
    script = tmp_path / demo
    script.write_text(ported(DEMOS / demo))
    env = {**os.environ, "RX150LAB_SPEED": "max"}
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=300, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "Arm:" not in out.stderr, out.stderr     # no move refused, no IK failure


def test_the_demos_need_their_import_line_changed():
    text = (DEMOS / "joint_position_control.py").read_text()
    out = subprocess.run([sys.executable, "-c", text], capture_output=True, text=True,
                         timeout=60)
    assert "No module named 'interbotix_xs_modules'" in out.stderr


@pytest.fixture
def bot(monkeypatch):
    monkeypatch.setenv("RX150LAB_SPEED", "max")
    b = InterbotixManipulatorXS("rx150", "arm", "gripper")
    robot_startup()
    yield b
    robot_shutdown()


def test_the_facade_has_interbotixs_objects_and_names(bot):
    assert bot.arm.group_info.num_joints == 5
    assert bot.arm.group_info.joint_names == RX150.joint_names
    assert bot.gripper is bot.arm.gripper and bot.core is bot.dxl
    assert bot.gripper.open == bot.gripper.release and bot.gripper.close == bot.gripper.grasp
    q, ok = bot.arm.set_ee_pose_components(x=0.25, z=0.2)
    assert ok and np.allclose(bot.arm.get_ee_pose()[:3, 3], [0.25, 0, 0.2], atol=1.5e-3)
    assert np.allclose(bot.arm.T_sb, bot.arm.get_ee_pose_command())
    assert bot.arm.set_single_joint_position("waist", 0.5)
    assert bot.arm.get_single_joint_command("waist") == pytest.approx(0.5, abs=RAD_PER_TICK)


def test_core_torque_and_reboot_by_group_and_joint(bot):
    bot.core.robot_torque_enable("group", "arm", False)
    assert not bot.arm.drive.torque_enabled
    bot.core.robot_torque_enable("group", "all", True)
    assert bot.arm.go_to_home_pose()
    bot.core.robot_torque_enable("single", "gripper", False)
    bot.core.robot_reboot_motors("single", "gripper", True)
    bot.gripper.release()
    with pytest.raises(ValueError, match="'arm' and 'all'"):
        bot.core.robot_torque_enable("group", "legs", True)
    with pytest.raises(ValueError, match="not an RX150 joint"):
        bot.core.robot_torque_enable("single", "elbowz", True)


def test_robot_shutdown_leaves_every_arm_asleep_and_limp(monkeypatch):
    monkeypatch.setenv("RX150LAB_SPEED", "max")
    bot = InterbotixManipulatorXS("rx150", "arm", "gripper")
    assert bot.arm.go_to_home_pose()
    sim = bot.arm.bus.port.bus.arms[0]
    robot_shutdown()
    assert np.allclose(sim.joint_positions(), RX150.sleep, atol=2 * RAD_PER_TICK)
    assert not any(s.torque_enabled for s in sim.servos)


@pytest.mark.parametrize("kwargs, message", [
    ({"robot_model": "wx250"}, "ReactorX 150 only"),
    ({"robot_model": "rx150", "group_name": "legs"}, "joint group is 'arm'"),
    ({"robot_model": "rx150", "gripper_name": "claw"}, "gripper is 'gripper'"),
])
def test_other_robots_are_refused_with_the_reason(kwargs, message):
    with pytest.raises(ValueError, match=message):
        InterbotixManipulatorXS(**kwargs)


def test_no_gripper_and_a_bad_speed_variable(monkeypatch):
    monkeypatch.setenv("RX150LAB_SPEED", "max")
    bot = InterbotixManipulatorXS("rx150", "arm", gripper_name=None)
    assert not hasattr(bot, "gripper")
    bot.shutdown()
    monkeypatch.setenv("RX150LAB_SPEED", "fast")
    with pytest.raises(ValueError, match="RX150LAB_SPEED='fast'"):
        InterbotixManipulatorXS("rx150")
