"""The recorded trajectory: free fall before the film, the simulated span, flight or rest after."""

from __future__ import annotations

import numpy as np
import pytest

from simulate.camera.compose import DropSpec, render_motion
from simulate.camera.settings import CameraSettings
from simulate.camera.timeline import DropTimeline

from camera_motions import KinkedMotion

G = 9.80665


def test_free_fall_joins_the_simulation_continuously() -> None:
    motion = KinkedMotion()
    timeline = DropTimeline(motion, v_impact_m_s=motion.v, gravity_m_s2=G)
    x, v = timeline.state(np.array([-1e-3, -1e-12, 0.0]))
    assert x[0] == pytest.approx(-motion.v * 1e-3 + 0.5 * G * 1e-6, rel=1e-12)
    assert v[0] == pytest.approx(motion.v - G * 1e-3, rel=1e-12)
    assert x[1] == pytest.approx(x[2], abs=1e-9) and v[1] == pytest.approx(v[2], rel=1e-9)


def test_flight_after_rupture_is_ballistic_and_continuous() -> None:
    motion = KinkedMotion()
    timeline = DropTimeline(motion, v_impact_m_s=motion.v, gravity_m_s2=G)
    t_end = motion.t_end_s
    x_end, v_end = motion.sol(np.array([t_end]))[:, 0]
    x, v = timeline.state(np.array([t_end, t_end + 2e-3]))
    assert x[0] == pytest.approx(x_end, abs=1e-12)
    assert x[1] == pytest.approx(x_end + v_end * 2e-3 + 0.5 * G * 4e-6, rel=1e-12)
    assert v[1] == pytest.approx(v_end + G * 2e-3, rel=1e-12)


def test_a_stuck_granule_stays_where_the_simulation_left_it() -> None:
    motion = KinkedMotion(stuck=True)
    timeline = DropTimeline(motion, v_impact_m_s=motion.v, gravity_m_s2=G)
    x_end = motion.sol(np.array([motion.t_end_s]))[0, 0]
    x, v = timeline.state(motion.t_end_s + np.array([1e-3, 30e-3]))
    np.testing.assert_allclose(x, x_end, atol=0)
    np.testing.assert_allclose(v, 0.0, atol=0)
    assert set(timeline.phase(motion.t_end_s + np.array([1e-3]))) == {"rest"}


def test_phases_follow_the_events() -> None:
    motion = KinkedMotion()
    timeline = DropTimeline(motion, v_impact_m_s=motion.v, gravity_m_s2=G)
    times = np.array([-1e-4, 0.5 * motion.t_wall_contact_s, motion.t_wall_contact_s,
                      0.5 * (motion.t_wall_contact_s + motion.t_emerge_s),
                      0.5 * (motion.t_emerge_s + motion.t_rupture_s), motion.t_rupture_s + 1e-4])
    assert list(timeline.phase(times)) == ["approach", "penetration", "wall_contact", "emergence",
                                           "bridge", "flight"]
    neck = timeline.neck_radius_m(times)
    assert np.isnan(neck[[0, 1, 5]]).all() and np.isfinite(neck[4])


def test_truth_table_places_the_granule_where_the_timeline_says() -> None:
    camera = CameraSettings(noise=False, max_frames=150)
    motion = KinkedMotion()
    spec = DropSpec(radius_m=0.875e-3, layer_thickness_m=200e-6, v_impact_m_s=motion.v,
                    col_offset_m=0.1e-3, horizontal_velocity_m_s=0.02, gravity_m_s2=G)
    drop = render_motion(motion, spec, camera, seed=11)
    truth, summary = drop.truth, drop.summary
    assert summary["surface_row_px"] == pytest.approx(camera.wall_row_px - 8.0)  # 200 um = 8 px
    # the granule's lowest point reaches the surface row exactly at t_surface
    t_sim = truth.t_s - summary["t_surface_s"]
    x, _ = DropTimeline(motion, motion.v, G).state(t_sim.to_numpy())
    np.testing.assert_allclose(truth.x_m, x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(truth.row_px, summary["surface_row_px"] - 35.0 + x / 25e-6,
                               atol=1e-9)
    np.testing.assert_allclose(truth.col_px, camera.col_centre_px + (0.1e-3 + 0.02 * t_sim) / 25e-6,
                               atol=1e-9)
    assert (truth.phase == "approach").sum() == camera.approach_frames
    assert camera.approach_frames - 1 < summary["t_surface_s"] * camera.fps < camera.approach_frames
    # the record ends with the last frame in which part of the granule is still in view
    assert truth.row_px.iloc[-1] + 35.0 >= -0.5
    assert len(truth) < camera.max_frames
    assert len(drop.frames) == len(truth)
    assert truth.bridge.sum() >= 3 and truth.neck_px[truth.bridge].gt(0).all()


def test_pinch_off_thins_the_drawn_neck_to_zero_at_rupture() -> None:
    motion = KinkedMotion()
    spec = DropSpec(radius_m=0.875e-3, layer_thickness_m=200e-6, v_impact_m_s=motion.v,
                    gravity_m_s2=G)
    plain = render_motion(motion, spec, CameraSettings(noise=False), seed=1).truth
    drop = render_motion(motion, spec, CameraSettings(noise=False, pinch_off=True), seed=1)
    bridge = drop.truth[drop.truth.bridge]
    np.testing.assert_allclose(bridge.neck_model_px, plain[plain.bridge].neck_px, rtol=1e-12)
    assert (bridge.neck_px <= bridge.neck_model_px + 1e-9).all()
    tau = drop.summary["t_rupture_s"] - bridge.t_s.to_numpy()  # time left to pinch-off
    law = np.minimum(0.7 * (43.6e-3 / 1000.0) ** (1 / 3) * tau ** (2 / 3),
                     0.0709 * 43.6e-3 * tau / 4.5e-3)
    expected = np.minimum(bridge.neck_model_px, 2 * law / 25e-6)
    np.testing.assert_allclose(bridge.neck_px, expected, rtol=1e-9)
    # the last bridge frame is < 1 frame (250 us) before rupture: at most 0.7 (γ/ρ)^(1/3)
    # (250 us)^(2/3) = 98 um = 3.9 px of radius
    assert bridge.neck_px.iloc[-1] <= 2 * 3.95


def test_a_granule_stuck_in_its_bridge_keeps_hanging_in_it() -> None:
    motion = KinkedMotion(ruptures=False, decel=600.0)  # apex 1.67 mm up, below h_br = 2 mm
    spec = DropSpec(radius_m=0.875e-3, layer_thickness_m=200e-6, v_impact_m_s=motion.v,
                    gravity_m_s2=G)
    drop = render_motion(motion, spec, CameraSettings(noise=False, max_frames=80), seed=1)
    truth = drop.truth
    resting = truth[truth.phase == "rest"]
    assert len(drop.frames) == 80 and len(resting) > 20
    assert resting.bridge.all() and resting.neck_px.nunique() == 1
    neck_end = 2 * motion.neck_radius_m(np.array([motion.t_end_s]))[0] / 25e-6
    assert resting.neck_px.iloc[0] == pytest.approx(neck_end, rel=1e-12)
    assert resting.row_px.nunique() == 1
    # the bridge is drawn: the column below the hanging granule is dark in the last frame
    last = drop.frames[-1].astype(float)
    neck_row = int(round(resting.neck_row_px.iloc[-1]))
    col = int(round(resting.col_px.iloc[-1]))
    assert last[neck_row, col] < 0.5 * last[neck_row, 10]
