"""Tracker accuracy against the synthetic camera's ground truth (docs/tracking.md, issue 4)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from trk_scenes import centre_error, rendered, tracked

from tracking.io import Recording
from tracking.track import TrackSettings, track_recording

FRAME_S = 1.0 / 4000.0
WET = [("wet", 0), ("wet", 1), ("wet_late", 0), ("wet_late", 1), ("snap", 0), ("filament", 0)]
IN_FILM_PHASES = ("penetration", "wall_contact", "emergence", "bridge")


def _frames(kinds, phases):
    """Analysed frames of these phases, without those whose exposure spans a contact or the
    rupture (trk_scenes.exposure_spans_event: the truth is an instant, the image a mean)."""
    parts = [tracked(k, s)[1] for k, s in kinds]
    t = pd.concat(parts, ignore_index=True)
    return t[t["true_phase"].isin(phases) & (t["quality"] != "lost") & ~t["event_in_exposure"]]


def test_free_flight_centre_rms_and_honest_uncertainty():
    free = _frames([("wet", 0), ("wet", 1), ("dry", 0), ("dry", 1)], ("approach",))
    assert len(free) >= 40
    err = centre_error(free)
    # Target: 0.1 px RMS at the camera's default noise. Measured ~0.02 px.
    assert np.sqrt(np.mean(err**2)) <= 0.1
    # The reported one-sigma must not underestimate the real error: per axis the RMS error may
    # exceed the mean reported sigma by at most 30 % (the sampling spread of an RMS over ~50
    # frames is ~10 %).
    for axis in ("row", "col"):
        rms = np.sqrt(np.mean((free[f"{axis}_px"] - free[f"true_{axis}_px"]) ** 2))
        assert rms <= 1.3 * free[f"{axis}_err_px"].mean()


def test_centre_rms_in_film_and_with_bridge():
    film = _frames(WET, IN_FILM_PHASES)
    assert len(film) >= 40
    # Target: 0.3 px RMS while the granule is in the film or carries the bridge.
    assert np.sqrt(np.mean(centre_error(film) ** 2)) <= 0.3


def test_no_subpixel_bias():
    # Drops of different seeds (same-seed kinds share their approach frames).
    kinds = [("wet", 0), ("wet", 1), ("dry", 2), ("dry", 3), ("dry", 4)]
    moving = _frames(kinds, ("approach",))
    frac_true = moving["true_row_px"] % 1.0
    err = (moving["row_px"] - moving["true_row_px"]).to_numpy()
    bins = np.floor(frac_true * 5).astype(int)
    # Pixel locking would make the error depend on where in the pixel the granule sits: the
    # mean row error in each fifth of a pixel must stay within 0.02 px of the overall mean
    # (the per-frame error is ~0.01-0.02 px, ~12 frames per bin: a bin mean scatters by ~0.005 px).
    assert np.bincount(bins, minlength=5).min() >= 5
    for k in range(5):
        assert abs(err[bins == k].mean() - err.mean()) <= 0.02


@pytest.mark.parametrize("kind,seed", WET)
def test_rupture_time_within_half_a_frame(kind, seed):
    drop, _, meta = tracked(kind, seed)
    t_true = drop.summary["t_rupture_s"]
    assert meta.rupture_frame is not None
    # Target: +-0.5 frame; the reported sigma must cover the error at 3 sigma.
    assert abs(meta.rupture_t_s - t_true) <= 0.5 * FRAME_S
    assert abs(meta.rupture_t_s - t_true) <= 3.0 * meta.rupture_t_err_s
    assert meta.rupture_t_err_s <= 0.5 * FRAME_S


def test_neck_width_within_one_px_while_wider_than_three():
    t = pd.concat([tracked(k, s)[1] for k, s in WET], ignore_index=True)
    wide = t[t["true_neck_px"] > 3.0]
    measured = wide[wide["neck_px"].notna()]
    # Every frame but the first of each bridge (the granule is still within 2 rows of the
    # surface, no gap to measure) carries a neck width.
    assert len(measured) >= len(wide) - len(WET)
    assert np.abs(measured["neck_px"] - measured["true_neck_px"]).max() <= 1.0
    # Honest uncertainty: the RMS error within 2x the mean reported sigma.
    rms = np.sqrt(np.mean((measured["neck_px"] - measured["true_neck_px"]) ** 2))
    assert rms <= 2.0 * measured["neck_err_px"].mean()


@pytest.mark.parametrize("seed", [0, 1])
def test_faint_sub_pixel_filament_is_not_a_rupture(seed):
    drop, t, meta = tracked("filament", seed)
    thin = t[(t["true_neck_px"] > 0) & (t["true_neck_px"] < 1.0)]
    assert len(thin) >= 2  # the filament (0.63 px) lingers for a few frames
    # It stays connected, and its width comes from the deficit area within 0.3 px.
    assert thin["bridge"].all()
    assert np.abs(thin["neck_px"] - thin["true_neck_px"]).max() <= 0.3
    assert abs(meta.rupture_t_s - drop.summary["t_rupture_s"]) <= 0.5 * FRAME_S


@pytest.mark.parametrize("seed", [0, 1])
def test_calibration_radius_within_0p3_percent(seed):
    drop, _, meta = tracked("wet", seed)
    true_radius = drop.summary["radius_px"]
    # Target 0.3 % of the diameter (restitution scales with granule diameter / 2 R).
    assert abs(meta.radius_free_px / true_radius - 1.0) <= 0.003
    assert abs(meta.radius_free_px - true_radius) <= 3.0 * meta.radius_free_err_px


@pytest.mark.parametrize("kind", ["wet", "dry", "stuck"])
def test_wall_and_surface_lines(kind):
    drop, _, meta = tracked(kind, 0)
    s = drop.summary
    # Sub-pixel lines: 0.1 px from the camera's rows (the wall texture and the film's grey band
    # shift the half-level crossings by a few hundredths).
    assert meta.wall_row_px == pytest.approx(s["wall_row_px"], abs=0.1)
    assert meta.surface_row_px == pytest.approx(s["surface_row_px"], abs=0.1)
    assert abs(meta.tilt_rad) < 1e-3
    assert meta.dry == (kind == "dry")


def test_dry_wall_no_bridge_search():
    _, t, meta = tracked("dry", 0)
    assert meta.dry and meta.surface_row_px == meta.wall_row_px
    assert not t["bridge"].any() and t["neck_px"].isna().all() and t["neck_row_px"].isna().all()
    assert meta.rupture_frame is None and np.isnan(meta.rupture_t_s)


def test_granule_that_sticks():
    drop, t, meta = tracked("stuck", 0)
    resting = t[t["true_phase"] == "rest"]
    assert len(resting) >= 10
    # The background model keeps the scene behind the granule (it came from above): the resting
    # granule is tracked as well as one in the film.
    assert (resting["quality"] == "ok").all()
    assert np.sqrt(np.mean(centre_error(resting) ** 2)) <= 0.3
    # The loop stops once the granule has rested for rest_frames: most frames are never read.
    assert meta.n_decoded < 0.5 * meta.n_frames
    assert t["frame"].max() < meta.n_frames - 1



def test_granule_at_rest_in_every_first_frame_reads_the_last_ones():
    # A recording that starts with the granule already resting on the wall (frames 40-149 of the
    # stuck drop) and ends with two frames of it still falling (frames 0 and 1): the first frames
    # never show the wall under the granule, so the background model asks for the last two.
    drop, _ = rendered("stuck", 0)
    order = np.r_[40:150, 0:2]
    track, meta = track_recording(Recording.from_array(drop.frames[order], fps=4000.0))
    head = 4 * TrackSettings().background_frames
    assert meta.n_decoded == head + 2
    truth = drop.truth.set_index("frame").loc[order[track["frame"].to_numpy()]]
    assert (truth["phase"] == "rest").all() and len(track) >= 10
    assert (track["quality"] == "ok").all()
    err = np.hypot(track["row_px"].to_numpy() - truth["row_px"].to_numpy(),
                   track["col_px"].to_numpy() - truth["col_px"].to_numpy())
    # The same target as for a granule in the film (0.3 px): the background behind it is known.
    assert np.sqrt(np.mean(err**2)) <= 0.3

def test_track_columns_and_flags():
    _, t, _ = tracked("wet", 0)
    from tracking.track import TRACK_COLUMNS

    assert list(t.columns[: len(TRACK_COLUMNS)]) == list(TRACK_COLUMNS)
    assert t["frame"].is_monotonic_increasing
    np.testing.assert_allclose(t["t_s"], t["frame"] * FRAME_S)
    assert set(t["quality"]) <= {"ok", "partial", "lost"}
    # in_film exactly where the truth's phase puts the lowest point below the surface.
    in_film_truth = t["true_phase"].isin(["penetration", "wall_contact"])
    assert (t["in_film"] == in_film_truth).mean() >= 0.95
    lost = t[t["quality"] == "lost"]
    assert lost["row_px"].isna().all()


def test_twelve_bit_camera():
    from trk_scenes import CAMERA, recording

    from tracking.track import track_recording

    drop, _ = rendered("wet", 2, CAMERA.replace(bit_depth=12))
    t, meta = track_recording(recording(drop))
    truth = drop.truth.set_index("frame").loc[t["frame"]]
    free = (truth["phase"] == "approach").to_numpy()
    err = np.hypot(t["row_px"].to_numpy() - truth["row_px"].to_numpy(), t["col_px"].to_numpy() - truth["col_px"].to_numpy())
    assert np.sqrt(np.nanmean(err[free] ** 2)) <= 0.1
    assert abs(meta.rupture_t_s - drop.summary["t_rupture_s"]) <= 0.5 * FRAME_S


@pytest.mark.parametrize(
    "changes",
    [
        {"flicker_amplitude": 0.05, "dust_specks": 25},      # strong lamp flicker, dirty optics
        {"full_well_e": 2000.0, "read_noise_e": 40.0},       # ~3x the shot noise
        {"blur_sigma_px": 2.0},                              # defocus
    ],
    ids=["flicker+dust", "noise", "blur"],
)
def test_robust_to_a_worse_camera(changes):
    from trk_scenes import CAMERA, exposure_spans_event, recording

    from tracking.track import track_recording

    drop, _ = rendered("wet", 3, CAMERA.replace(**changes))
    t, meta = track_recording(recording(drop))
    truth = drop.truth.set_index("frame").loc[t["frame"]]
    free = ((truth["phase"] == "approach").to_numpy()
            & ~exposure_spans_event(drop, t["frame"].to_numpy()))
    err = np.hypot(t["row_px"].to_numpy() - truth["row_px"].to_numpy(), t["col_px"].to_numpy() - truth["col_px"].to_numpy())
    # The targets hold on a worse camera too, except the 0.3 % calibration under a
    # 2 px defocus: the rim level is then read inside the edge's blur and the radius reads
    # ~0.8 % large (docs/tracking.md); it must stay within 1 %.
    assert np.sqrt(np.nanmean(err[free] ** 2)) <= 0.1
    radius_tol = 0.01 if "blur_sigma_px" in changes else 0.003
    assert abs(meta.radius_free_px / drop.summary["radius_px"] - 1.0) <= radius_tol
    assert abs(meta.rupture_t_s - drop.summary["t_rupture_s"]) <= 0.5 * FRAME_S
