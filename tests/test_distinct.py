"""When two grasps are the same (cxopt.pipeline.distinct): the same payload poses, and the same
joints or the same contacts."""

from __future__ import annotations

import numpy as np

from cxopt.grasp import Contact, Grasp
from cxopt.pipeline import grasp_point, same_grasp


def _grasp(joints, position=(0.0, 0.0, 0.1), quaternion=(1.0, 0.0, 0.0, 0.0), contacts=None):
    contacts = contacts if contacts is not None else [("tip_a", (0.02, 0.0, 0.1)), ("tip_b", (-0.02, 0.0, 0.1))]
    return Grasp("toy", "hand", "hand.urdf", dict(joints),
                 [{"name": "ball", "shape": "sphere", "size": [0.02], "position": list(position),
                   "quaternion": list(quaternion), "mass": 0.1}], 0.5,
                 [Contact(lk, "ball", list(p), [1.0, 0.0, 0.0], 0.0) for lk, p in contacts])


BASE = {"j1": 0.3, "j2": -0.2, "j3": 0.5}


def test_identical_and_near_joints_are_the_same():
    a = grasp_point(_grasp(BASE))
    assert same_grasp(a, a)
    near = {k: v + np.radians(0.9) for k, v in BASE.items()}
    assert same_grasp(a, grasp_point(_grasp(near, contacts=[("tip_a", (0.0, 0.02, 0.1)), ("tip_b", (0.0, -0.02, 0.1))])))


def test_same_contacts_other_free_joint_is_the_same():
    other = {**BASE, "j3": BASE["j3"] + np.radians(4.0)}      # a joint that moves no contact
    moved = [("tip_a", (0.0205, 0.0, 0.1)), ("tip_b", (-0.02, 0.0005, 0.1))]   # within 1 mm
    assert same_grasp(grasp_point(_grasp(BASE)), grasp_point(_grasp(other, contacts=moved)))


def test_other_contacts_and_joints_differ():
    other = {**BASE, "j3": BASE["j3"] + np.radians(4.0)}
    a = grasp_point(_grasp(BASE))
    assert not same_grasp(a, grasp_point(_grasp(other, contacts=[("tip_a", (0.022, 0.0, 0.1)),
                                                                  ("tip_b", (-0.02, 0.0, 0.1))])))
    assert not same_grasp(a, grasp_point(_grasp(other, contacts=[("tip_a", (0.02, 0.0, 0.1)),
                                                                  ("tip_c", (-0.02, 0.0, 0.1))])))
    assert not same_grasp(a, grasp_point(_grasp(other, contacts=[("tip_a", (0.02, 0.0, 0.1))])))


def _boxed(g):
    g.objects[0].update(shape="box", size=[0.02, 0.03, 0.04])       # no symmetry near the identity
    return grasp_point(g)


def test_payload_pose_must_agree():
    a = _boxed(_grasp(BASE))
    assert not same_grasp(a, _boxed(_grasp(BASE, position=(0.0, 0.002, 0.1))))
    turn = np.radians(2.0)
    assert not same_grasp(a, _boxed(_grasp(BASE, quaternion=(np.cos(turn / 2), 0.0, 0.0, np.sin(turn / 2)))))
    small = np.radians(0.5)
    assert same_grasp(a, _boxed(_grasp(BASE, quaternion=(np.cos(small / 2), 0.0, 0.0, np.sin(small / 2)))))
    assert same_grasp(a, _boxed(_grasp(BASE, quaternion=(-1.0, 0.0, 0.0, 0.0))))   # q and −q: one rotation


def test_record_and_grasp_give_the_same_point():
    g = _grasp(BASE)
    d = g.to_dict()
    p = grasp_point(joints=d["joints"], objects=d["objects"], contacts=d["contacts"])
    q = grasp_point(g)
    assert np.array_equal(p.q, q.q) and p.contacts.keys() == q.contacts.keys()
    assert same_grasp(p, q)


def test_the_better_of_two_copies_stands_for_both():
    from cxopt.pipeline import representatives

    a = grasp_point(_grasp(BASE))
    other = grasp_point(_grasp({k: v + 0.3 for k, v in BASE.items()}, contacts=[("tip_c", (0.0, 0.02, 0.1)),
                                                                                ("tip_d", (0.0, -0.02, 0.1))]))
    assert representatives([a, other, a], [0.2, 0.5, 0.3]) == [2, 1, 2]      # the later copy is better
    assert representatives([a, other, a], [0.3, 0.5, 0.3]) == [0, 1, 0]      # a tie: the earlier one
    assert representatives([a, a, a], [0.1, 0.3, 0.2]) == [1, 1, 1]
    assert representatives([], []) == []


def _turned(shape, size, axis, degrees):
    """A one-payload grasp of ``shape`` turned by ``degrees`` about ``axis`` (payload frame)."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    h = np.radians(degrees) / 2
    g = _grasp(BASE, quaternion=(np.cos(h), *(np.sin(h) * axis)))
    g.objects[0].update(shape=shape, size=list(size))
    return grasp_point(g)


def test_a_turn_that_maps_the_payload_onto_itself_is_the_same_pose():
    """The same joints, and the payload in the same place: a cylinder turned about its axis
    (178.5°, as two allegro_cylinder grasps found by an outside check were) or flipped, a box
    turned half about an axis, a cube a quarter, a sphere any way are the same grasp; a
    non-square box a quarter turn, or a mesh any turn, is not."""
    cases = [("cylinder", (0.03, 0.05), (0, 0, 1), 178.5, True), ("cylinder", (0.03, 0.05), (1, 0, 0), 180.0, True),
             ("cylinder", (0.03, 0.05), (1, 0, 0), 90.0, False), ("capsule", (0.02, 0.04), (0, 0, 1), 33.0, True),
             ("box", (0.02, 0.03, 0.04), (0, 1, 0), 180.0, True), ("box", (0.02, 0.03, 0.04), (0, 0, 1), 90.0, False),
             ("box", (0.03, 0.03, 0.04), (0, 0, 1), 90.0, True), ("box", (0.03, 0.03, 0.03), (1, 1, 1), 120.0, True),
             ("ellipsoid", (0.02, 0.03, 0.04), (1, 0, 0), 180.0, True), ("sphere", (0.02,), (1, 2, 3), 77.0, True),
             ("mesh", (0.02, 0.03, 0.04), (0, 0, 1), 180.0, False), ("box", (0.02, 0.03, 0.04), (0, 1, 0), 178.0, False)]
    for shape, size, axis, degrees, same in cases:
        a, b = _turned(shape, size, axis, 0.0), _turned(shape, size, axis, degrees)
        assert same_grasp(a, b) == same, (shape, axis, degrees)
        assert same_grasp(b, a) == same, (shape, axis, degrees)
    a = _turned("box", (0.02, 0.03, 0.04), (0, 1, 0), 0.0)
    assert same_grasp(a, _turned("box", (0.02, 0.03, 0.04), (0, 1, 0), 180.5))     # within 1° of a symmetry
