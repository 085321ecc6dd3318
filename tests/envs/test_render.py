"""rgb_array rendering (headless EGL): image shape, not blank, track and train visible."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from .common import make

FRAME_DIR = Path(os.environ.get("IRW_RENDER_DIR", "/tmp/irw_render"))


@pytest.fixture(scope="module")
def frame():
    env = make(scenario="paper_curve", render_mode="rgb_array", render_width=480, render_height=360)
    env.reset(seed=0)
    for _ in range(150):
        env.step(np.zeros(2, np.float32))
    img = env.render()
    env.close()
    return img


def test_rgb_array_shape_and_not_blank(frame):
    assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8
    assert frame.std() > 10.0
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 50
    FRAME_DIR.mkdir(parents=True, exist_ok=True)
    from PIL import Image

    Image.fromarray(frame).save(FRAME_DIR / "test_frame.png")


def test_track_geoms_in_scene():
    """Rails, sleepers and ground are added as user geoms; the train's own geoms are there too."""
    import mujoco

    from irw_gym.envs import rendering

    env = make(scenario="paper_curve", render_mode="rgb_array", render_width=160, render_height=120)
    env.reset(seed=0)
    env.render()
    r = env.unwrapped._renderer
    scene = r._renderer.scene
    colours = {tuple(np.round(scene.geoms[i].rgba, 2)) for i in range(scene.ngeom)}
    for rgba in (rendering.RAIL_RGBA, rendering.SLEEPER_RGBA, rendering.GROUND_RGBA):
        assert tuple(np.round(rgba, 2)) in colours
    geom_type = int(mujoco.mjtObj.mjOBJ_GEOM)
    n_model = sum(1 for i in range(scene.ngeom) if scene.geoms[i].objtype == geom_type)
    assert n_model > 20
    env.close()


def test_five_car_renders_with_its_layout():
    """The renderer takes the camera target and the translucent car bodies from the layout."""
    import mujoco

    env = make(vehicle="five_car", render_mode="rgb_array", render_width=160, render_height=120)
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (120, 160, 3) and img.std() > 10.0
    r = env.unwrapped._renderer
    u = env.unwrapped
    assert len(r._frame_ids) == 2 and r._centre_ws == [u.layout.couplings[0].front_wheelset,
                                                          u.layout.couplings[0].rear_wheelset]
    m = u.sim.model
    shells = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{c}_shell") for c in u.layout.car_bodies}
    assert r._car_geoms == shells and len(shells) == 5  # one shell per car
    env.close()


def test_render_without_mode_warns_and_returns_none():
    env = make()
    env.reset(seed=0)
    with pytest.warns(UserWarning):
        assert env.unwrapped.render() is None


def test_record_video(tmp_path):
    """RecordVideo writes an mp4 (moviepy is part of the dev extra)."""
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    d = tmp_path / "videos"  # a new folder: RecordVideo warns about an existing one
    env = RecordVideo(make(render_mode="rgb_array", max_episode_time_s=0.4), str(d), episode_trigger=lambda e: True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(np.zeros(2, np.float32))
        done = term or trunc
    env.close()
    assert list(d.glob("*.mp4"))
