"""The shared camera: its JSON form, and parity between Mitsuba's sensor and the WebGL projection."""

import json
import math

import numpy as np
import pytest
from pydantic import ValidationError

from srssis import conventions
from srssis.camera import Camera, horizontal_fov, project, sensor_dict, update_sensor, view_depth, window_to_image
from srssis.render.variant import mitsuba

POSES = [
    # (eye, target, fov, roll, width, height)
    ((0.3, 1.2, 6.0), (0.0, 1.0, 0.0), 30.0, 0.0, 320, 200),
    ((-4.0, 2.5, 3.0), (0.5, 0.8, -0.5), 60.0, 25.0, 240, 240),
    ((2.0, 6.0, 1.0), (0.0, 0.0, 0.0), 90.0, -40.0, 200, 300),
    ((1.0, 0.5, -5.0), (-0.5, 1.5, 0.0), 75.0, 170.0, 280, 160),
]


def _unproject(cam: Camera, ndc_xy, depth):
    """World points at view depth `depth` whose projection has these NDC coordinates."""
    t = math.tan(math.radians(cam.fov) / 2)
    local = np.stack([ndc_xy[:, 0] * t * cam.aspect * depth, ndc_xy[:, 1] * t * depth, -depth, np.ones_like(depth)], axis=1)
    return (local @ cam.matrix.T)[:, :3]


def _spheres_scene(mi, centres, radii):
    desc = {"type": "scene"}
    for i, (c, r) in enumerate(zip(centres, radii)):
        desc[f"s{i}"] = {"type": "sphere", "center": c.tolist(), "radius": float(r),
                         "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 1.0}}}
    return mi.load_dict(desc)


def _centroids(image, predicted, window=9):
    lum = image.mean(-1)
    out = []
    for x, y in predicted:
        x0, y0 = int(x) - window, int(y) - window
        patch = lum[max(y0, 0) : y0 + 2 * window + 1, max(x0, 0) : x0 + 2 * window + 1]
        ys, xs = np.mgrid[max(y0, 0) : max(y0, 0) + patch.shape[0], max(x0, 0) : max(x0, 0) + patch.shape[1]]
        out.append(((patch * (xs + 0.5)).sum() / patch.sum(), (patch * (ys + 0.5)).sum() / patch.sum()))
    return np.array(out)


def _targets(cam, width, height):
    g = np.linspace(-0.7, 0.7, 3)
    ndc = np.array([(x, y) for y in g for x in g])
    depth = np.linspace(2.5, 7.0, len(ndc))
    centres = _unproject(cam, ndc, depth)
    # about 3 pixels of radius on screen, whatever the depth
    radii = 3.0 * depth * 2 * math.tan(math.radians(cam.fov) / 2) / height
    return centres, radii


@pytest.mark.parametrize("eye,target,fov,roll,width,height", POSES)
def test_mitsuba_points_land_where_webgl_projects_them(eye, target, fov, roll, width, height):
    mi = mitsuba()
    cam = Camera.look_at(eye, target, fov=fov, aspect=width / height, near=0.1, far=50.0, roll_deg=roll)
    centres, radii = _targets(cam, width, height)
    scene = _spheres_scene(mi, centres, radii)
    sensor = mi.load_dict(sensor_dict(cam, width, height))
    image = np.array(mi.render(scene, sensor=sensor, integrator=mi.load_dict({"type": "path", "max_depth": 1}), spp=64, seed=3))
    predicted = window_to_image(project(cam, centres, width, height)[:, :2], height)
    measured = _centroids(image, predicted)
    err = np.linalg.norm(measured - predicted, axis=1)
    print(f"parity max error {err.max():.3f} px")
    assert err.max() < 0.25, f"max {err.max():.3f} px: {np.round(err, 3)}"
    np.testing.assert_allclose(view_depth(cam, centres), np.linspace(2.5, 7.0, 9), rtol=1e-9)


def test_moving_a_sensor_matches_building_it_fresh():
    mi = mitsuba()
    (eye_a, tgt_a, fov_a, roll_a, w, h), (eye_b, tgt_b, fov_b, roll_b, _, _) = POSES[0], POSES[3]
    cam_a = Camera.look_at(eye_a, tgt_a, fov=fov_a, aspect=w / h, roll_deg=roll_a)
    cam_b = Camera.look_at(eye_b, tgt_b, fov=fov_b, aspect=w / h, near=0.2, far=40, roll_deg=roll_b)
    centres, radii = _targets(cam_b, w, h)
    scene = _spheres_scene(mi, centres, radii)
    integrator = mi.load_dict({"type": "path", "max_depth": 1})
    fresh = mi.load_dict(sensor_dict(cam_b, w, h))
    moved = mi.load_dict(sensor_dict(cam_a, w, h))
    update_sensor(mi.traverse(moved), cam_b, w, h, prefix="")
    a = np.array(mi.render(scene, sensor=fresh, integrator=integrator, spp=4, seed=1))
    b = np.array(mi.render(scene, sensor=moved, integrator=integrator, spp=4, seed=1))
    assert a.sum() > 0
    np.testing.assert_allclose(a, b, atol=1e-4)


def test_horizontal_fov_conversion():
    cam = Camera.look_at((0, 0, 1), (0, 0, 0), fov=60.0)
    assert horizontal_fov(cam, 100, 100) == pytest.approx(60.0)
    assert math.tan(math.radians(horizontal_fov(cam, 200, 100)) / 2) == pytest.approx(2 * math.tan(math.radians(30)))


def _state(**overrides):
    state = Camera.look_at((0, 1, 3), (0, 1, 0)).model_dump()
    state.update(overrides)
    return state


@pytest.mark.parametrize(
    "overrides",
    [
        {"fov": float("nan")},
        {"near": float("inf")},
        {"fov": 0.5},
        {"fov": 179.0},
        {"near": 5.0, "far": 1.0},
        {"near": 0.0},
        {"aspect": -1.0},
        {"matrixWorld": [1.0] * 15},
        {"matrixWorld": [2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1]},  # scaled
        {"matrixWorld": [-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]},  # mirrored
        {"matrixWorld": [1, 0, 0, 0.5, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]},  # projective row
        {"zoom": 2.0},
    ],
)
def test_invalid_cameras_are_rejected(overrides):
    with pytest.raises(ValidationError):
        Camera.model_validate(_state(**overrides))


def test_json_round_trip_and_schema_agree():
    cam = Camera.look_at((1, 2, 3), (0, 0, 0), fov=45, aspect=1.5, roll_deg=10)
    assert Camera.model_validate_json(cam.model_dump_json()) == cam
    schema = conventions.camera_schema()
    ours = Camera.model_json_schema()
    assert set(schema["required"]) == set(ours["required"]) == set(schema["properties"]) - {"jitter"}
    assert ours["properties"]["jitter"]["default"] == schema["properties"]["jitter"]["default"]
    for name in ("fov", "aspect", "near", "far"):
        for key in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
            assert schema["properties"][name].get(key) == ours["properties"][name].get(key), (name, key)
    json.dumps(cam.model_dump())  # plain JSON, as the client sends it
