"""The RX150's URDF for the dynamics cross-checks, written out here from Interbotix's
``rx150.urdf.xacro`` (xacro arguments resolved: gripper bar and fingers shown, no AR tag, no
meshes), independently of ``rx150lab.model`` and ``rx150lab.inertia``: the joint origins, axes and
the ``<inertial>`` tags are the file's text. The three frame-only links keep their tags out
(``placeholders=False``, massless: what rx150lab.dynamics assumes) or in, as the file has them.

The gripper's servo joint is continuous and the fingers prismatic, as in the file; a test locks
them (``pinocchio.buildReducedModel``) to compare with the 5-joint model.
"""

from __future__ import annotations

_PI = 3.141592653589793
_PLACEHOLDER = ('<inertial><mass value="0.001"/><inertia ixx="0.001" iyy="0.001" izz="0.001" '
                'ixy="0" ixz="0" iyz="0"/></inertial>')


def _link(name: str, inertial: str = "") -> str:
    return f'<link name="{name}">{inertial}</link>'


def _inertial(rpy: str, xyz: str, mass: str, ixx, iyy, izz, ixy, ixz, iyz) -> str:
    return (f'<inertial><origin rpy="{rpy}" xyz="{xyz}"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="{ixy}" ixz="{ixz}" iyz="{iyz}"/>'
            f'</inertial>')


def _joint(name, kind, parent, child, xyz, axis="1 0 0", limit="", mimic="") -> str:
    return (f'<joint name="{name}" type="{kind}"><origin rpy="0 0 0" xyz="{xyz}"/>'
            f'<axis xyz="{axis}"/><parent link="{parent}"/><child link="{child}"/>{limit}{mimic}'
            f'</joint>')


def rx150_urdf(placeholders: bool = False) -> str:
    """The URDF text (robot name rx150, no namespace prefixes)."""
    q = f"0 0 {_PI / 2}"
    ph = _PLACEHOLDER if placeholders else ""
    lim = '<limit effort="{e}" lower="{lo}" upper="{hi}" velocity="{v}"/>'
    parts = [
        _link("base_link", _inertial(q, "-0.0354501000 -0.0033581300 0.0253418000", "0.766135",
                                     "0.0033540000", "0.0013570000", "0.0041110000",
                                     "-0.0001247000", "0.0000110500", "0.0002102000")),
        _joint("waist", "revolute", "base_link", "shoulder_link", "0 0 0.06566", "0 0 1",
               lim.format(e=8, lo=-_PI, hi=_PI, v=_PI)),
        _link("shoulder_link", _inertial(q, "-0.0001275490 -0.0001847470 0.0079473000",
                                         "0.257774", "0.0002195000", "0.0002226000",
                                         "0.0002898000", "-0.0000000045", "0.0000010964",
                                         "0.0000001746")),
        _joint("shoulder", "revolute", "shoulder_link", "upper_arm_link", "0 0 0.03891", "0 1 0",
               lim.format(e=18, lo=-1.85, hi=1.75, v=_PI)),
        _link("upper_arm_link", _inertial(q, "0.0125618000 -0.0001240170 0.1067620000",
                                          "0.283759", "0.0008609000", "0.0007957000",
                                          "0.0001568000", "-0.0000009758", "0.0000015061",
                                          "0.0001518000")),
        _joint("elbow", "revolute", "upper_arm_link", "forearm_link", "0.05 0 0.15", "0 1 0",
               lim.format(e=13, lo=-1.78, hi=1.66, v=_PI)),
        _link("forearm_link", _inertial(q, "0.0850900000 0.0004048240 0.0000000000", "0.23568",
                                        "0.0004693000", "0.0000624200", "0.0004895000",
                                        "-0.0000013550", "0.0000000000", "0.0000000000")),
        _joint("wrist_angle", "revolute", "forearm_link", "wrist_link", "0.15 0 0", "0 1 0",
               lim.format(e=5, lo=-1.75, hi=2.15, v=_PI)),
        _link("wrist_link", _inertial(q, "0.0423600000 -0.0000104110 0.0105770000", "0.084957",
                                      "0.0000308200", "0.0000282200", "0.0000315200",
                                      "0.0000000191", "0.0000000023", "0.0000025481")),
        _joint("wrist_rotate", "revolute", "wrist_link", "gripper_link", "0.065 0 0", "1 0 0",
               lim.format(e=1, lo=-_PI, hi=_PI, v=_PI)),
        _link("gripper_link", _inertial(q, "0.0216300000 0.0000000000 0.0114100000", "0.072885",
                                        "0.0000253700", "0.0000183600", "0.0000167400",
                                        "0.0000000000", "0.0000000000", "0.0000004340")),
        _joint("ee_arm", "fixed", "gripper_link", "ee_arm_link", "0.043 0 0"),
        _link("ee_arm_link", ph),
        _joint("gripper", "continuous", "ee_arm_link", "gripper_prop_link", "0.0055 0 0",
               "1 0 0", '<limit effort="1" velocity="3.14"/>'),
        _link("gripper_prop_link", _inertial(q, "0.0008460000 -0.0000019330 0.0000420000",
                                             "0.00434", "0.0000005923", "0.0000011156",
                                             "0.0000005743", "0.0000000000", "0.0000003195",
                                             "-0.0000000004")),
        _joint("gripper_bar", "fixed", "ee_arm_link", "gripper_bar_link", "0 0 0"),
        _link("gripper_bar_link", _inertial(q, "0.0096870000 0.0000005660 0.0049620000",
                                            "0.034199", "0.0000074125", "0.0000284300",
                                            "0.0000286000", "-0.0000000008", "-0.0000000006",
                                            "-0.0000013889")),
        _joint("ee_bar", "fixed", "gripper_bar_link", "fingers_link", "0.023 0 0"),
        _link("fingers_link", ph),
        _joint("left_finger", "prismatic", "fingers_link", "left_finger_link", "0 0 0", "0 1 0",
               lim.format(e=5, lo=0.015, hi=0.037, v=1)),
        _link("left_finger_link", _inertial(f"{_PI} {_PI} {_PI / 2}",
                                            "0.0138160000 0.0000000000 0.0000000000", "0.016246",
                                            "0.0000047310", "0.0000015506", "0.0000037467",
                                            "-0.0000004560", "0.0000000000", "0.0000000000")),
        _joint("right_finger", "prismatic", "fingers_link", "right_finger_link", "0 0 0",
               "0 1 0", lim.format(e=5, lo=-0.037, hi=-0.015, v=1)),
        _link("right_finger_link", _inertial(f"0 {_PI} {_PI / 2}",
                                             "0.0138160000 0.0000000000  0.0000000000",
                                             "0.016246", "0.0000047310", "0.0000015506",
                                             "0.0000037467", "0.0000004560", "0.0000000000",
                                             "0.0000000000")),
        _joint("ee_gripper", "fixed", "fingers_link", "ee_gripper_link", "0.027575 0 0"),
        _link("ee_gripper_link", ph),
    ]
    return '<?xml version="1.0"?>\n<robot name="rx150">\n' + "\n".join(parts) + "\n</robot>\n"
