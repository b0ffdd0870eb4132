"""The scene-variation matrix: every nuisance is really in the recorded frames.

The matrix is rendered once per module through its command line (one drop per case, every
case but the large-scale one, ~10 s on one core) and read back with the project's readers.
Each nuisance has a check on its own case that could fail (a frame-0 partial granule, 16-bit
values above 4095, text pixels that never change, ...); the same check runs on every
combination holding it. Checks measure against the case's own median background (the
granule moves, so the per-pixel median over frames is the empty scene), never against
hard-coded pixel values.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

pytest.importorskip("simulate.integrate")

from simulate.camera import render_drop  # noqa: E402
from simulate.camera.matrix import (COMBINATIONS, NUISANCES, MatrixCase, Nuisance,  # noqa: E402
                                    ViewPlan, case_names, combine, fit_view, main,
                                    matrix_cases)
from simulate.camera.settings import CameraSettings  # noqa: E402

tracking_io = pytest.importorskip("tracking.io")

#: rendered in its own slow test: radius 150 px at 20000 fps costs 4 s a drop
LARGE = "scale_5um"


@dataclass
class Case:
    """One rendered case read back: frames (float), truth, summary, sidecar, its definition."""

    name: str
    definition: MatrixCase
    frames: np.ndarray
    dtype: np.dtype
    truth: pd.DataFrame
    summary: dict
    sidecar: dict
    path: Path

    @property
    def camera(self) -> CameraSettings:
        return self.definition.camera

    @property
    def background(self) -> np.ndarray:
        """Per-pixel median over the frames: the empty scene for a moving granule."""
        return np.median(self.frames, axis=0)

    def dark(self, i: int) -> np.ndarray:
        """Pixels of frame i above the film darker than half the granule's contrast."""
        threshold = 0.5 * (1.0 - self.camera.granule_transmission)
        dark = self.frames[i] < (1.0 - threshold) * self.background
        dark[int(self.summary["surface_row_px"] - 2):] = False
        return dark


def _read(folder: Path, definition: MatrixCase) -> Case:
    path = next(p for p in sorted(folder.glob("drop_000.*"))
                if p.suffix in (".avi", ".tif", ".mraw"))
    recording = tracking_io.open_recording(path)
    raw = np.stack([np.asarray(frame) for frame in recording.frames])
    return Case(name=folder.name, definition=definition, frames=raw.astype(np.float64),
                dtype=raw.dtype, truth=pd.read_csv(folder / "drop_000.truth.csv"),
                summary=json.loads((folder / "drop_000.truth.json").read_text()),
                sidecar=json.loads((folder / "drop_000.json").read_text()), path=path)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Case]:
    out = tmp_path_factory.mktemp("matrix")
    names = [name for name in case_names() if name != LARGE]
    assert main([str(out), "--drops", "1", "--only", *names]) == 0
    definitions = {case.name: case for case in matrix_cases(names)}
    return {name: _read(out / name, definitions[name]) for name in names}


# ----------------------------------------------------------------------------- checks
def _whole_in_frame_0(case: Case) -> None:
    truth, R = case.truth, case.summary["radius_px"]
    assert truth.row_px.iloc[0] - R > 0
    approach = case.truth[(case.truth.phase == "approach") & (case.truth.row_px - R >= 0)]
    # the rows hold all the free-fall frames the view was planned for (8 in most cases)
    assert len(approach) >= case.camera.approach_frames >= 6
    flight = case.truth[(case.truth.phase == "flight") & (case.truth.row_px - R >= 0)]
    assert len(flight) >= 5  # and flight after the rupture


def _last_whole_approach(case: Case) -> int:
    R = case.summary["radius_px"]
    frames = case.truth.index[(case.truth.phase == "approach") & (case.truth.row_px - R >= 2)]
    return int(frames[-2])


def _partial_in_frame_0(case: Case) -> None:
    R = case.summary["radius_px"]
    assert -R < case.truth.row_px.iloc[0] < R
    whole = case.dark(_last_whole_approach(case)).sum()
    assert 0.05 * whole < case.dark(0).sum() < 0.8 * whole


def _empty_frame_0(case: Case) -> None:
    assert case.truth.row_px.iloc[0] + case.summary["radius_px"] < 0
    assert case.dark(0).sum() < 5
    assert case.dark(3).sum() > 50  # it comes in within a few frames


def _late_entry(case: Case) -> None:
    counts = [case.dark(i).sum() for i in range(len(case.frames))]
    first = next(i for i, n in enumerate(counts) if n > 50)
    assert first >= 25 and max(counts[:first - 1]) < 5


def _rate(fps: float) -> Callable[[Case], None]:
    def check(case: Case) -> None:
        assert case.sidecar["fps"] == fps and case.summary["fps"] == fps
        np.testing.assert_allclose(np.diff(case.truth.t_s), 1.0 / fps)
        # the rules in time hold at this rate: 8 free-fall frames, flight or rest after
        _ends_with_flight_or_rest(case)
    return check


def _ends_with_flight_or_rest(case: Case) -> None:
    truth = case.truth
    after = truth[truth.phase.isin(["flight", "rest"])]
    duration = len(after) / case.summary["fps"]
    assert len(after) >= 5 and duration >= (2e-3 if case.summary["stuck"] else 0.0)


def _speed(v: float) -> Callable[[Case], None]:
    def check(case: Case) -> None:
        assert case.summary["v_impact_m_s"] == pytest.approx(v, abs=0.12)  # 4 sd of scatter
        assert case.summary["stuck"] == (v < 1.0)  # 0.3 m/s sticks in a 200 um film
        approach = case.truth[case.truth.phase == "approach"]
        blur = case.summary["v_impact_m_s"] * case.camera.exposure_s / case.camera.m_per_px
        assert approach.blur_px.iloc[-1] == pytest.approx(blur, rel=0.02)
        _ends_with_flight_or_rest(case)
    return check


def _scale(mm_per_px: float, radius_px: float) -> Callable[[Case], None]:
    def check(case: Case) -> None:
        assert case.sidecar["mm_per_px"] == mm_per_px
        # the granule diameter scatters by 0.03 mm: 4 sd
        assert case.summary["radius_px"] == pytest.approx(radius_px, abs=0.06 / mm_per_px)
        _whole_in_frame_0(case)
    return check


def _contrast(contrast: float) -> Callable[[Case], None]:
    def check(case: Case) -> None:
        i = _last_whole_approach(case) - 2
        row, col = case.truth.row_px.iloc[i], case.truth.col_px.iloc[i]
        rows, cols = np.indices(case.frames[i].shape)
        distance = np.hypot(rows - row, cols - col)
        ratio = case.frames[i] / case.background
        ring = (distance > 0.35 * case.summary["radius_px"]) & (distance < 0.8 * case.summary["radius_px"])
        # the darkest part (ring between core and limb) is `contrast` below the backlight;
        # 0.03: noise, 8-bit MJPEG and the blur of the limb glow
        assert 1.0 - np.median(ratio[ring]) == pytest.approx(contrast, abs=0.03)
        assert ratio[distance < case.summary["radius_px"] - 2].mean() < 1.0  # a dark disc
    return check


def _empty_patch(case: Case) -> tuple[slice, slice]:
    """Rows and columns the granule never crosses: the upper corner farthest from its path."""
    c, R = case.camera, case.summary["radius_px"]
    far_left = c.col_centre_px > c.cols / 2
    width = max(int(c.col_centre_px - 1.4 * R) if far_left else int(c.cols - c.col_centre_px - 1.4 * R), 4)
    cols = slice(2, 2 + min(width, 20)) if far_left else slice(c.cols - 2 - min(width, 20), c.cols - 2)
    return slice(30, 80), cols


def _noise_high(case: Case) -> None:
    rows, cols = _empty_patch(case)
    patch = case.frames[:, rows, cols]
    noise = np.diff(patch, axis=0).std() / math.sqrt(2)
    level = np.median(patch) / case.camera.full_scale * case.camera.full_well_e
    expected = math.sqrt(level + case.camera.read_noise_e**2) / case.camera.full_well_e * case.camera.full_scale
    # MJPEG smooths a little of it; the base camera's expected noise is 1.9 DN
    assert expected > 4.0 and noise == pytest.approx(expected, rel=0.25)


def _gradient(case: Case) -> None:
    c, background = case.camera, case.background
    centre_row = (c.rows - 1) / 2
    below = int(case.summary["surface_row_px"]) - 20  # above the film, and its mirror row
    above = int(round(2 * centre_row - below))
    centre_col = int(round((c.cols - 1) / 2))
    # rows symmetric about the frame centre see the same vignetting: their ratio is the
    # gradient's, 1.24 for 35 % over these rows of the base frame (the base's 8 %: 1.05)
    assert background[above, centre_col] / background[below, centre_col] > 1.15
    # along a row the gradient is constant: the fall to the edge is vignetting (base: 2 %)
    assert background[above, 2] / background[above, centre_col] < 0.95


def _flicker(case: Case) -> None:
    rows, cols = _empty_patch(case)
    means = case.frames[:, rows, cols].mean(axis=(1, 2))
    assert np.ptp(means) / means.mean() > 0.08  # 10 % at 100 Hz over >= 0.7 periods


def _dark_specks(case: Case) -> np.ndarray:
    background = case.background.astype(np.float32)
    smooth = cv2.GaussianBlur(background, (0, 0), 8.0)
    specks = (background < 0.94 * smooth)[: int(case.summary["surface_row_px"]) - 10]
    return specks


def _dust(case: Case) -> None:
    count, _ = cv2.connectedComponents(_dark_specks(case).astype(np.uint8))
    assert count - 1 >= 15  # of 40 specks some are faint or overlap; the base has 6


def _burned_in(case: Case) -> None:
    c = case.camera
    text = case.frames[:, 2:12, 2:30]  # top left
    assert np.all(text.max(axis=(1, 2)) > 0.9 * c.full_scale)  # white text in every frame
    bar = case.frames[:, 2:20, -45:-2]
    assert np.all(bar.max(axis=(1, 2)) > 0.9 * c.full_scale)
    drop = render_drop(case.definition.params, c.replace(max_frames=6), seed=1)
    assert (drop.frames[0] != drop.frames[1]).mean() > 0.5  # the noise changes most pixels
    static = (drop.frames == drop.frames[0]).all(axis=0)
    assert static[2:12, 2:30].all()  # but never the text box's


def _ruler(case: Case) -> None:
    c = case.camera
    assert c.ruler_col_px is not None
    centre = int(round(c.ruler_col_px))
    strip = case.background[40:120, centre - 3: centre + 4].mean()
    beside = case.background[40:120, centre - 14: centre - 10].mean()
    assert strip / beside == pytest.approx(c.ruler_transmission, abs=0.08)


def _edge_radii(frame: np.ndarray, row: float, col: float, radius: float) -> np.ndarray:
    """Half-level edge radius along 72 rays of a noise-free frame."""
    inside, outside = frame[int(row), int(col - 0.5 * radius)], frame[int(row), 2]
    half = 0.5 * (inside + outside)
    radii = []
    for angle in np.linspace(0, 2 * math.pi, 72, endpoint=False):
        r = np.arange(0.6 * radius, 1.3 * radius, 0.05)
        values = cv2.remap(frame.astype(np.float32), (col + r * np.cos(angle)).astype(np.float32)[None],
                           (row + r * np.sin(angle)).astype(np.float32)[None], cv2.INTER_LINEAR)[0]
        radii.append(r[np.argmax(values > half)])
    return np.array(radii)


def _lobed(case: Case) -> None:
    quiet = case.camera.replace(noise=False, dust_specks=0, specular_core=0.0, limb_glow=0.0,
                                surface_texture=0.0, max_frames=4)
    drop = render_drop(case.definition.params, quiet, seed=2)
    truth = drop.truth.iloc[1]
    radii = _edge_radii(drop.frames[1].astype(np.float64), truth.row_px, truth.col_px,
                        truth.radius_px)
    # 2 % two lobes + 1 % three lobes: peak to peak >= 2 x 0.02 R in any orientation
    assert np.ptp(radii) > 0.03 * truth.radius_px
    assert np.ptp(radii) < 0.1 * truth.radius_px


def _spin(case: Case) -> None:
    def aligned_crops(camera: CameraSettings) -> tuple[np.ndarray, np.ndarray]:
        drop = render_drop(case.definition.params, camera.replace(noise=False, specular_core=0.0,
                                                                  max_frames=4), seed=2)
        half = int(0.6 * drop.truth.radius_px.iloc[0])
        crops = []
        for i in (1, 2):
            t = drop.truth.iloc[i]
            r, c = int(round(t.row_px)), int(round(t.col_px))
            crops.append(drop.frames[i, r - half: r + half, c - half: c + half].astype(float))
        return crops[0], crops[1]

    def correlation(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.corrcoef(a.ravel(), b.ravel())[0, 1])

    spinning = correlation(*aligned_crops(case.camera))
    still = correlation(*aligned_crops(case.camera.replace(spin_hz=0.0)))
    assert still > 0.8 and spinning < still - 0.2  # the texture turned between the frames


def _after_rupture(case: Case, delay_s: float) -> int:
    return int(math.ceil((case.summary["t_rupture_s"] + delay_s) * case.summary["fps"]))


def _cap(case: Case) -> None:
    i = _after_rupture(case, 1.2e-3)  # the upper remnant has retracted (0.4 ms time constant)
    t, R = case.truth.iloc[i], case.summary["radius_px"]
    cap = case.camera.liquid_cap * R
    assert t.row_px - R - cap > 1  # still wholly in view
    below = case.frames[i, int(round(t.row_px + R + 0.5 * cap)), int(round(t.col_px))]
    above = case.frames[i, int(round(t.row_px - R - 0.5 * cap)), int(round(t.col_px))]
    assert below < 0.5 * above  # the lens hangs under the granule, nothing on top


def _satellite(fraction: float) -> Callable[[Case], None]:
    def check(case: Case) -> None:
        i = _after_rupture(case, 1e-3)  # the lower remnant has retracted, the droplet falls
        t, R = case.truth.iloc[i], case.summary["radius_px"]
        top = int(t.row_px + R * (1 + case.camera.liquid_cap) + 3)  # below the granule
        region = case.dark(i)[top:]
        count, _, stats, _ = cv2.connectedComponentsWithStats(region.astype(np.uint8))
        largest = stats[1:, cv2.CC_STAT_AREA].max() if count > 1 else 0
        # the droplet's dark area is about its disc (measured 139 px of 160); the base's
        # 0.08 R droplet covers a sixth of a 0.2 R one (measured 22 px)
        assert largest == pytest.approx(math.pi * (fraction * R) ** 2, rel=0.5)
    return check


def _mirror(case: Case) -> None:
    R, surface = case.summary["radius_px"], case.summary["surface_row_px"]
    gap = surface - (case.truth.row_px + R)
    i = int(gap[gap > 3].idxmin())  # the last approach frame: bottom a few px above the film
    t = case.truth.iloc[i]
    top = int(math.ceil(surface + gap[i])) + 2  # the mirror's bottom point mirrored below
    rows, cols = slice(top, top + 5), slice(int(t.col_px) - 3, int(t.col_px) + 4)
    under, beside = case.frames[i, rows, cols].mean(), case.background[rows, cols].mean()
    assert under < 0.6 * beside  # 70 % mirror contrast (the base's 30 %: 0.7 at most)


def _avi(case: Case) -> None:
    capture = cv2.VideoCapture(str(case.path))
    n = 0
    while capture.read()[0]:
        n += 1
    capture.release()
    assert case.path.suffix == ".avi" and n == len(case.truth) == len(case.frames)


def _bits(bits: int) -> Callable[[Case], None]:
    def check(case: Case) -> None:
        assert case.dtype == np.uint16 and case.frames.max() <= 2**bits - 1
        assert case.frames.max() > (4095 if bits == 16 else 255)
        assert case.sidecar["fps"] == case.summary["fps"]
    return check


def _odd_size(case: Case) -> None:
    assert case.frames.shape[1:] == (509, 251) and case.path.suffix == ".tif"


def _wall_3px(case: Case) -> None:
    column = case.background[:, 10]
    assert column[-1] < 0.4 * column[-10] and column[-5] > 0.8 * column[-10]


def _holder(case: Case) -> None:
    c = case.camera
    row = int(case.summary["wall_row_px"] + c.wall_thickness_px + 8)
    line = case.background[row]
    centre = int(c.col_centre_px)
    assert line[centre] < 0.2 * line[5] and line[-5] > 0.8 * line[5]
    assert case.background[int(case.summary["wall_row_px"]) + 4, 5] < 0.4 * line[5]  # the plate


def _chroma_subsampling(path: Path) -> tuple[int, int]:
    """Horizontal and vertical chroma subsampling of the file's first JPEG frame (from SOF0).

    SOF0: marker 2 bytes, length 2, precision 1, height 2, width 2, components 1, then per
    component its id, its sampling factors (H << 4 | V) and its table.
    """
    data = path.read_bytes()
    sof = data.find(b"\xff\xc0")
    assert sof > 0, "no baseline JPEG frame in the file"
    luma, chroma = data[sof + 11], data[sof + 14]
    return (luma >> 4) // (chroma >> 4), (luma & 0xF) // (chroma & 0xF)


def _mjpeg_ffmpeg(case: Case) -> None:
    _avi(case)
    fourcc = int(cv2.VideoCapture(str(case.path)).get(cv2.CAP_PROP_FOURCC))
    assert fourcc.to_bytes(4, "little") == b"MJPG"
    assert _chroma_subsampling(case.path) == (2, 1)  # 4:2:2, FFmpeg's; OpenCV's is 4:2:0


CHECKS: dict[str, Callable[[Case], None]] = {
    "baseline": _whole_in_frame_0,
    "entry_border": _partial_in_frame_0,
    "entry_above": _empty_frame_0,
    "entry_late": _late_entry,
    "fps_1000": _rate(1000.0),
    "fps_20000": _rate(20000.0),
    "speed_0p3": _speed(0.3),
    "speed_5": _speed(5.0),
    "scale_50um": _scale(0.05, 17.5),
    "radius_10px": _scale(0.025, 10.0),
    "contrast_10pct": _contrast(0.10),
    "contrast_20pct": _contrast(0.20),
    "noise_high": _noise_high,
    "gradient_strong": _gradient,
    "flicker_strong": _flicker,
    "dust_heavy": _dust,
    "text_scale_bar": _burned_in,
    "ruler": _ruler,
    "lobed_2pct": _lobed,
    "spin_texture": _spin,
    "liquid_cap": _cap,
    "satellite_large": _satellite(0.2),
    "mirror_strong": _mirror,
    "mjpeg_ffmpeg": _mjpeg_ffmpeg,
    "bit12_mraw": _bits(12),
    "bit16_tiff": _bits(16),
    "odd_size": _odd_size,
    "wall_3px": _wall_3px,
    "holder": _holder,
}


def test_every_nuisance_has_a_check() -> None:
    assert set(CHECKS) | {LARGE} == set(NUISANCES)


@pytest.mark.parametrize("name", [n for n in NUISANCES if n != LARGE])
def test_the_nuisance_is_in_its_frames(rendered: dict[str, Case], name: str) -> None:
    CHECKS[name](rendered[name])


@pytest.mark.parametrize("name", list(COMBINATIONS))
def test_a_combination_shows_each_of_its_nuisances(rendered: dict[str, Case], name: str) -> None:
    # entry and speed cases have their own geometry; a whole-frame-0 check is the baseline's
    for part in COMBINATIONS[name]:
        CHECKS[part](rendered[name])


def test_photometric_and_view_nuisances_leave_the_truth_physics_unchanged(
        rendered: dict[str, Case]) -> None:
    base = rendered["baseline"].summary
    unchanged = [n for n, nuisance in NUISANCES.items() if not nuisance.drop and n != LARGE]
    assert len(unchanged) >= 20
    for name in unchanged:
        s = rendered[name].summary
        assert s["e_n"] == base["e_n"] and s["v_impact_m_s"] == base["v_impact_m_s"], name
        assert s["t_rupture_s"] - s["t_surface_s"] == pytest.approx(
            base["t_rupture_s"] - base["t_surface_s"], abs=1e-12), name


def test_case_folders_hold_what_wetimpact_render_writes(rendered: dict[str, Case]) -> None:
    folder = rendered["baseline"].path.parent
    names = {p.name for p in folder.iterdir()}
    assert {"drop_000.avi", "drop_000.json", "drop_000.truth.json", "drop_000.truth.csv",
            "experiment.json", "batch.truth.csv"} <= names
    table = pd.read_csv(folder.parent / "matrix.csv")
    assert list(table.case) == [n for n in case_names() if n != LARGE]
    assert table.set_index("case").loc["odd_size", "rows"] == 509


@pytest.mark.slow
def test_large_scale_case_renders_radius_150px(tmp_path: Path) -> None:
    assert main([str(tmp_path), "--drops", "1", "--only", LARGE]) == 0
    case = _read(tmp_path / LARGE, next(matrix_cases([LARGE])))
    _scale(0.005, 150.0)(case)
    _rate(20000.0)(case)


def test_large_scale_case_frame_holds_its_granule() -> None:
    case = next(matrix_cases([LARGE]))
    radius = case.params.granule.radius_m / case.camera.m_per_px
    assert radius == pytest.approx(150.0)
    assert case.camera.cols > 3 * radius and case.camera.rows > 4 * radius + 200


def test_combine_joins_overrides_and_refuses_conflicts() -> None:
    joined = combine("x", [NUISANCES["noise_high"], NUISANCES["bit16_tiff"]])
    assert joined.camera == {"full_well_e": 4000.0, "read_noise_e": 60.0, "bit_depth": 16}
    assert joined.fmt == "tiff"
    with pytest.raises(ValueError, match="formats"):
        combine("y", [NUISANCES["mjpeg_ffmpeg"], NUISANCES["odd_size"]])
    with pytest.raises(ValueError, match="fps"):
        combine("z", [NUISANCES["fps_1000"], NUISANCES["fps_20000"]])


def test_fit_view_follows_the_granule_and_the_rate() -> None:
    base = next(matrix_cases(["baseline"]))
    small = fit_view(base.params.replace(granule_diameter_m=0.5e-3), base.camera, ViewPlan())
    assert small.cols < base.camera.cols and small.rows < base.camera.rows
    fast = fit_view(base.params, base.camera.replace(fps=20000.0), ViewPlan())
    assert fast.approach_frames == 40  # 2 ms of free fall at 20000 fps
    late = fit_view(base.params, base.camera, ViewPlan(entry="late", late_frames=10))
    assert late.start_row_px < -base.params.granule.radius_m / base.camera.m_per_px
    assert late.max_frames > base.camera.max_frames + 8
    with pytest.raises(ValueError, match="entry"):
        ViewPlan(entry="side")


def test_command_line_lists_refuses_and_reports(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["--list"]) == 0
    assert len(capsys.readouterr().out.strip().splitlines()) == len(case_names())
    assert main([str(tmp_path), "--only", "nonesuch"]) == 1
    assert "unknown matrix case" in capsys.readouterr().err
    assert main([str(tmp_path), "--drops", "1", "--only", "speed_0p3"]) == 0
    assert main([str(tmp_path), "--drops", "1", "--only", "speed_0p3"]) == 1  # not over old drops
    assert "already holds rendered drops" in capsys.readouterr().err
    assert Nuisance("n", "w").fmt is None
