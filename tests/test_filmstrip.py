"""Filmstrip marks land where the renderer draws the world: the camera's pinhole model
(used to draw the step-height mark and the scale bar over each frame) agrees with
PyBullet's rendering of a small box, for several three-quarter views."""

from __future__ import annotations

import numpy as np
import pytest

from cricket_batch.report.filmstrip import LEG_COLOR, Camera, _colour_legs, camera_for


@pytest.mark.parametrize(
    ("body_x", "body_z", "point"),
    [
        (0.0, 0.2, (0.3, 0.0, 0.1)),
        (0.5, 0.25, (0.9, -0.4, 0.12)),
        (1.0, 0.35, (1.1, 0.2, 0.3)),
        (-0.3, 0.2, (0.0, -0.4, 0.0)),
    ],
)
def test_projection_matches_the_rendered_image(make_sim, body_x, body_z, point):
    sim = make_sim()
    sim.add_box((0.02, 0.02, 0.02), point, 0.5, rgba=(1.0, 0.0, 0.0, 1.0))
    cam = camera_for(body_x, body_z, 320, 200)
    img = sim.render_rgb(cam.eye, cam.target, width=320, height=200, fov_deg=cam.fov_deg)
    im = img.astype(int)
    red = (im[:, :, 0] > 60) & (im[:, :, 1] < 0.3 * im[:, :, 0]) & (im[:, :, 2] < 0.3 * im[:, :, 0])
    assert red.sum() > 8
    rows, cols = np.nonzero(red)
    (c, r) = cam.project([point])[0]
    assert abs(c - cols.mean()) < 2.5 and abs(r - rows.mean()) < 2.5, (
        c,
        r,
        cols.mean(),
        rows.mean(),
    )


def test_project_is_a_pinhole_on_the_axis():
    cam = Camera(eye=(0, -2, 0), target=(0, 0, 0), fov_deg=40, width=400, height=300)
    assert np.allclose(cam.project([(0, 0, 0)]), [[200, 150]])
    (c, r) = cam.project([(0.1, 0, 0.1)])[0]  # right and up of the centre
    assert c > 200 and r < 150


def test_legs_are_coloured_apart(make_sim, cfg):
    sim = make_sim()
    sim.load_robot(str(cfg.urdf_path), (0.0, 0.0, 0.4))
    _colour_legs(sim)
    cam = camera_for(0.0, 0.4, 400, 260)
    img = sim.render_rgb(cam.eye, cam.target, width=400, height=260, fov_deg=cam.fov_deg)
    seen = 0
    for c in LEG_COLOR.values():
        rgb = np.array([int(c[i : i + 2], 16) for i in (1, 3, 5)])
        seen += int((np.abs(img.astype(int) - rgb).sum(axis=2) < 40).sum() > 20)
    assert seen >= 3  # the far front leg may hide behind the body
