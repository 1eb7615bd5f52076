"""Cross-check of msp-ur3's forward kinematics against pinocchio on the UR3 URDF of
example-robot-data (ROS-Industrial's ur_description), an independent kinematic model.

The URDF's `base_link` is the controller's base frame turned by Rz(pi); `tool0` is the
flange. Prints, for a fixed list of joint vectors, the flange position in the controller's
base frame, the values the Rust test `the_flange_agrees_with_pinocchio_on_the_urdf` holds.

    pip install pin example-robot-data
    python3 tools/ur3_fk_check.py
"""
import glob
import os
import sys

import numpy as np
import pinocchio as pin


def urdf_path():
    try:
        import example_robot_data  # noqa: F401
        base = os.path.dirname(example_robot_data.__file__)
    except ImportError:
        base = sys.argv[1] if len(sys.argv) > 1 else "."
    hits = glob.glob(os.path.join(base, "**", "ur3_robot.urdf"), recursive=True)
    if not hits:
        hits = glob.glob("/tmp/erd/**/ur3_robot.urdf", recursive=True)
    return hits[0]


QS = [
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.3, -1.1, 1.4, -0.9, 1.2, 0.4],
    [-2.0, -0.5, 2.1, 0.7, -1.3, 2.9],
    [1.57, -1.57, 1.57, -1.57, -1.57, 0.0],
]

model = pin.buildModelFromUrdf(urdf_path())
data = model.createData()
frame = model.getFrameId("tool0")
rz_pi = np.diag([-1.0, -1.0, 1.0])
for q in QS:
    pin.framesForwardKinematics(model, data, np.array(q))
    p = rz_pi @ data.oMf[frame].translation
    print(q, "->", [round(float(x), 9) for x in p])
