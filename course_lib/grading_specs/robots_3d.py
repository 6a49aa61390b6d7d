"""Assignment 03_robots_3d's tests as data (the visible tests and the hidden ones): the roll-pitch-yaw
rotation, the Stewart platform's IK leg lengths and the PD law, each compared with the reference's value;
the rotation's orthogonality and the axes it turns are checked in the grader on the returned matrices."""

from __future__ import annotations

import numpy as np

from course_lib.grading_specs import Check, Spec, Test, array

# The notebook's small platform (its setup cell): passed as inputs, so an answer cell that rebinds
# BASE or TOP changes nothing of the test.
BASE = [[2.0, 0.0, 0.0], [1.0, 1.732, 0.0], [-1.0, 1.732, 0.0], [-2.0, 0.0, 0.0], [-1.0, -1.732, 0.0]]
BASE += [[1.0, -1.732, 0.0]]
TOP = [[0.94, 0.342, 0.0], [0.174, 0.985, 0.0], [-0.766, 0.643, 0.0], [-0.94, -0.342, 0.0], [-0.174, -0.985, 0.0]]
TOP += [[0.766, -0.643, 0.0]]


def _task(id_: str, about: str, call: str, *args) -> dict:
    return {"id": id_, "about": about, "call": call, "args": list(args)}


ROTATION_TASKS: list[dict] = [
    _task("rot_zero", "rotation([0, 0, 0])", "rotation", [0.0, 0.0, 0.0]),
    _task("rot_yaw", "rotation by a yaw of pi / 2", "rotation", [0.0, 0.0, np.pi / 2]),
    _task("rot_mixed", "rotation([0.1, -0.2, 0.3])", "rotation", [0.1, -0.2, 0.3]),
    _task("rot_roll", "rotation by a roll of pi / 2", "rotation", [np.pi / 2, 0.0, 0.0]),
    _task("rot_array", "rotation of a numpy array", "rotation", array([-0.4, 0.25, 1.2])),
]


def _rotation(c: Check) -> None:
    for task in [t["id"] for t in ROTATION_TASKS]:
        c.numbers(task, shape=(3, 3))
    c.require(bool(np.allclose(c.numbers("rot_zero"), np.eye(3))), "rotation([0, 0, 0]) must be the identity")
    c.require(bool(np.allclose(c.numbers("rot_yaw") @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])), "yaw turns x towards y")
    c.require(bool(np.allclose(c.numbers("rot_roll") @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0])), "roll turns y towards z")
    R = c.numbers("rot_mixed")
    c.require(bool(np.allclose(R @ R.T, np.eye(3))), "rotation([0.1, -0.2, 0.3]) is not orthogonal")
    for task in [t["id"] for t in ROTATION_TASKS]:
        c.close(task, atol=1e-6)


def _legs_task(id_: str, about: str, position, rpy, base=BASE, top=TOP) -> dict:
    return _task(id_, about, "leg_lengths", position, rpy, array(base), array(top))


LEG_TASKS: list[dict] = [
    _legs_task("legs_up", "leg_lengths at 1.5 m up, level", [0.0, 0.0, 1.5], [0.0, 0.0, 0.0]),
    _legs_task("legs_pose", "leg_lengths at a hidden pose", [0.1, -0.2, 1.4], [0.1, -0.2, 0.3]),
    _legs_task("legs_coincident", "leg_lengths over joints that coincide", [0.0, 0.0, 0.7], [0.0] * 3, TOP, TOP),
    _legs_task("legs_arrays", "leg_lengths of numpy arrays", array([-0.05, 0.1, 1.6]), array([0.0, 0.15, -0.1])),
]


def _six_values(tasks: list[dict]):
    def verify(c: Check) -> None:
        for task in [t["id"] for t in tasks]:
            c.numbers(task, shape=(6,))
            c.close(task, atol=1e-6)

    return verify


ZERO = [0.0] * 6
PD_TASKS: list[dict] = [
    _task(
        "pd_short",
        "pd_force 1 cm short",
        "pd_force",
        *map(array, ([1.0] * 6, [0.99] * 6, ZERO, ZERO)),
        6000.0,
        50.0,
        array(ZERO),
    ),
    _task(
        "pd_damped",
        "pd_force moving out, with gravity compensation",
        "pd_force",
        array([1.0] * 6),
        array([1.0] * 6),
        array(ZERO),
        array([0.2] * 6),
        6000.0,
        50.0,
        array([30.0] * 6),
    ),
    _task(
        "pd_ramp",
        "pd_force on a hidden ramp of targets",
        "pd_force",
        array(np.arange(6.0)),
        array(ZERO),
        array([1.0] * 6),
        array(ZERO),
        10.0,
        2.0,
        array(ZERO),
    ),
]


SPEC = Spec(
    "03_robots_3d",
    hide=["envs/stewart.py", "controllers/ik_pd.py"],
    tests=[
        Test("test_rotation", ROTATION_TASKS, _rotation),
        Test("test_leg_lengths", LEG_TASKS, _six_values(LEG_TASKS)),
        Test("test_pd_force", PD_TASKS, _six_values(PD_TASKS)),
    ],
)
