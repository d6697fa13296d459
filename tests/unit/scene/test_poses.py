"""Poses files and named poses: one loader for `srssis render --camera` and `srssis bench --poses`."""

import json

import numpy as np
import pytest

from srssis import SrssisError
from srssis.camera import Camera
from srssis.scene import registry
from srssis.scene.gltf import load_gltf
from srssis.scene.poses import load_poses, look_at_pose, pick_pose

STATE = Camera.look_at((0, 1, 3), (0, 1, 0), fov=50).model_dump()


def test_one_camera_state_is_one_pose_named_after_its_file(tmp_path):
    path = tmp_path / "front.json"
    path.write_text(json.dumps(STATE))
    assert load_poses(path) == {"front": Camera.model_validate(STATE)}


def test_named_states_and_look_ats_in_either_form(tmp_path):
    path = tmp_path / "poses.json"
    look = {"eye": [1, 2, 3], "target": [0, 0, 0], "fov": 40, "roll": 10}
    for data in ({"poses": {"a": STATE, "b": look}}, {"a": STATE, "b": look}):
        path.write_text(json.dumps(data))
        poses = load_poses(path)
        assert list(poses) == ["a", "b"] and poses["b"] == look_at_pose(look)
        assert np.allclose(poses["b"].position, [1, 2, 3]) and poses["b"].fov == 40


@pytest.mark.parametrize("text,needle", [
    ("{not json", "not valid JSON"),
    ("[]", "expected a camera state or an object of named cameras"),
    (json.dumps({**STATE, "fov": 0}), "invalid camera"),
    (json.dumps({"a": {"eye": [1, 2, 3], "fov": 40}}), "pose 'a' is not a camera (missing 'target')"),
])
def test_bad_files_name_the_file_and_the_fault(tmp_path, text, needle):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(SrssisError, match="bad.json") as caught:
        load_poses(path)
    assert needle in str(caught.value)
    with pytest.raises(SrssisError, match="no such file"):
        load_poses(tmp_path / "none.json")


def test_a_pose_is_picked_by_name_or_the_error_lists_those_there_are():
    scene = load_gltf(registry.resolve("cornell"))
    assert scene.pose("default") is scene.poses["default"]
    with pytest.raises(SrssisError, match=r"scene cornell-\w+\.glb has no pose 'nope' \(has: .*default"):
        scene.pose("nope")
    with pytest.raises(SrssisError, match=r"f\.json has no pose 'x' \(has: none\)"):
        pick_pose({}, "x", "f.json")
