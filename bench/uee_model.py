"""The UEE controller's model as pymdp Agent arguments, for the bench scripts: A and B_E from
tests/golden/model.json, the settings factor, C and D of the paper, one-step policies over the
admissible settings 3..8."""
import json
import os

import numpy as np
from pymdp.legacy import utils

GOLDEN = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "golden")


def uee_model():
    model = json.load(open(os.path.join(GOLDEN, "model.json")))
    A = utils.obj_array(5)
    for m, a in enumerate(model["A_controller"]):
        A[m] = np.array(a)
    B = utils.obj_array(3)
    B[0] = np.array(model["B_embodiment"])  # [E', E, W, u]
    B[1] = np.eye(5).reshape(5, 5, 1)
    B[2] = np.zeros((9, 9, 9))
    for u in range(9):
        B[2][u, :, u] = 1.0
    C = utils.obj_array_from_list([np.zeros(3), np.array([1.0, 0.0, -1.0]), np.zeros(3), np.array([-1.0, 0.0, 1.0]),
                                   np.array([2.0, -2.0])])
    D = utils.obj_array_from_list([np.array([0.5, 0.35, 0.15]), np.ones(5) / 5, np.eye(9)[7]])
    return dict(A=A, B=B, C=C, D=D, policies=[np.array([[u, 0, u]]) for u in range(3, 9)],
                A_factor_list=[[0, 1, 2]] * 5, B_factor_list=[[0, 1], [1], [2]], control_fac_idx=[0, 2])
