"""The per-condition figures say what they should: one drawn per question the conditions pose,
one colour per liquid in the statistics and the comparison figures alike, stuck conditions
marked, no empty half of Fig 13's force axis, a drop's simulation continued over the frames
it does not cover."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from restitution.condition import compare_plots, stats_plots
from simulate import plot_style as style

#: (layer mm, viscosity mPa s, mean e_n, mean impact speed m/s) of the hand-made conditions
CONDITIONS = [(0.0, np.nan, 0.74, 2.36), (0.2, 4.5, 0.62, 2.37), (0.5, 4.5, 0.53, 2.35),
              (0.2, 20.0, 0.31, 2.33), (0.2, 50.0, 0.0, 2.37)]


def _stats(conditions=CONDITIONS) -> pd.DataFrame:
    """A stats.csv of three drops a condition (the 50 mPa s ones all stuck)."""
    rows = []
    for layer, viscosity, mean, v in conditions:
        stuck = mean == 0
        rows.append({"layer_thickness_mm": layer, "viscosity_mPas": viscosity,
                     "surface_tension_mN_m": np.nan if layer == 0 else 43.6,
                     "condition_label": f"h{layer}_eta{viscosity}", "n": 3, "n_ok": 3, "n_failed": 0,
                     "n_stuck": 3 if stuck else 0, "e_n_mean": mean,
                     "e_n_ci_low": mean if stuck else mean - 0.03, "e_n_ci_high": mean if stuck else mean + 0.03,
                     "stuck_fraction": 1.0 if stuck else 0.0, "v_impact_mean_m_s": v})
    return pd.DataFrame(rows)


def _drops(stats: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for _, cond in stats.iterrows():
        for k in range(3):
            rows.append({"video": f"{cond['condition_label']}_{k}", "status": "ok",
                         "e_n": cond["e_n_mean"] + 0.01 * (k - 1) * (cond["e_n_mean"] > 0),
                         "stuck": cond["e_n_mean"] == 0, "layer_thickness_mm": cond["layer_thickness_mm"],
                         "viscosity_mPas": cond["viscosity_mPas"], "surface_tension_mN_m": cond["surface_tension_mN_m"]})
    return pd.DataFrame(rows)


KEYS = ["layer_thickness_mm", "viscosity_mPas", "surface_tension_mN_m"]


def test_e_n_against_the_impact_velocity_is_drawn_only_when_the_speeds_differ(tmp_path: Path) -> None:
    stats = _stats()
    (tmp_path / stats_plots.FIGURE_NAMES["velocity"]).write_bytes(b"an earlier run's figure")
    written = {p.name for p in stats_plots.save_stats_figures(stats, _drops(stats), KEYS, tmp_path)}
    # 2.33-2.37 m/s: one speed, scattered; the figure would be a cloud of single points
    assert written == {"en_vs_layer_thickness.png", "en_vs_viscosity.png", "en_distribution.png"}
    assert not (tmp_path / stats_plots.FIGURE_NAMES["velocity"]).exists()  # the stale one is gone
    faster = _stats(CONDITIONS + [(0.2, 4.5, 0.55, 3.5)])  # one film and liquid at a second speed
    assert stats_plots.speeds_differ(faster)
    written = {p.name for p in stats_plots.save_stats_figures(faster, _drops(faster), KEYS, tmp_path / "b")}
    assert "en_vs_impact_velocity.png" in written
    # two speeds, but each of a different film: no line shows a speed dependence
    assert not stats_plots.speeds_differ(_stats([(0.2, 4.5, 0.6, 2.36), (0.5, 4.5, 0.5, 3.5)]))


def test_series_join_only_conditions_that_differ_in_the_x_quantity_and_are_labelled_in_lab_units() -> None:
    stats = _stats(CONDITIONS + [(0.2, 4.5, 0.55, 1.5)])
    fig10 = stats_plots.stats_series(stats, "v_impact_mean_m_s", ["layer_thickness_mm", "viscosity_mPas"])
    for _, line in fig10:  # a line holds one film and one liquid, only the velocity changes
        assert line["layer_thickness_mm"].nunique() == 1 and line["viscosity_mPas"].nunique(dropna=False) == 1
    labels = dict(fig10)
    assert len(labels["h_s = 200 µm, η = 4.5 mPa·s"]) == 2 and "dry wall" in labels
    fig8 = dict(stats_plots.stats_series(stats, "layer_thickness_mm", stats_plots.LIQUID_COLUMNS, start_at_dry=True))
    # γ is the same for every liquid: named once in the title, not in every entry
    assert sorted(fig8) == ["η = 20 mPa·s", "η = 4.5 mPa·s", "η = 50 mPa·s"]
    assert (fig8["η = 20 mPa·s"]["layer_thickness_mm"] == [0.0, 0.2]).all()  # starts at the dry impact
    title = stats_plots.title_with_constants("e_n ({}cf. Fig 8)", stats, stats_plots.LIQUID_COLUMNS)
    assert title == "e_n (γ = 43.6 mN/m; cf. Fig 8)"


def _pixels_of(path: Path, colour: str, tolerance: int = 30) -> int:
    """How many pixels of the PNG at ``path`` have the matplotlib colour ``colour``."""
    rgb = np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)])
    image = cv2.imread(str(path))[:, :, ::-1].astype(int)
    return int((np.abs(image - rgb).max(axis=2) <= tolerance).sum())


def test_a_liquid_has_the_same_colour_in_the_statistics_and_the_comparison_figures(tmp_path: Path) -> None:
    stats = _stats()
    compare = stats.rename(columns={"v_impact_mean_m_s": "v_impact_m_s"}).assign(
        e_n_sim=stats["e_n_mean"] - 0.01, inside_ci=True, stuck_sim=stats["e_n_mean"] == 0)
    sweeps = pd.concat([pd.DataFrame({"curve": k, "viscosity_mPas": eta, "surface_tension_mN_m": 43.6,
                                      "layer_thickness_mm": np.linspace(0, 0.6, 7),
                                      "e_n_sim": np.clip(0.74 - np.linspace(0, 0.6, 7) * eta / 20, 0, None)})
                        for k, eta in enumerate([4.5, 20.0, 50.0])])
    fig8 = stats_plots.save_stats_figures(stats, _drops(stats), KEYS, tmp_path)[0]
    fig11 = compare_plots.plot_e_n_vs_layer(compare, sweeps, tmp_path / "fig11.png")
    colours = stats_plots.liquid_colours(stats)
    assert colours == stats_plots.liquid_colours(compare)  # the dry wall (no liquid) takes no colour
    assert colours[(20.0, 43.6)] == style.PALETTE[1]  # in order of viscosity
    for colour in style.PALETTE[:3]:
        assert _pixels_of(fig8, colour) > 100 and _pixels_of(fig11, colour) > 100, colour
    assert _pixels_of(fig8, style.PALETTE[3]) == _pixels_of(fig11, style.PALETTE[3]) == 0  # no 4th liquid


def test_conditions_where_every_drop_stuck_get_their_own_marker_and_no_interval() -> None:
    stats = _stats()
    stuck = stats_plots._all_stuck(stats)
    assert stuck.tolist() == [False, False, False, False, True]
    labels = [entry.get_label() for entry in stats_plots.marker_legend(stats)]
    assert "every drop stuck (e_n = 0)" in labels and "dry wall (measured)" in labels
    assert not any("stuck" in label for label in
                   (e.get_label() for e in stats_plots.marker_legend(stats[~stuck])))


def test_the_distribution_finds_each_conditions_drops_by_its_grouping_columns(tmp_path: Path) -> None:
    stats = _stats()
    drops = _drops(stats)
    mask = stats_plots._of_condition(drops, stats.iloc[0], KEYS)  # the dry wall: NaN liquid matches NaN
    assert drops.loc[mask, "video"].tolist() == [f"{stats['condition_label'][0]}_{k}" for k in range(3)]
    path = stats_plots.save_stats_figures(stats, drops, KEYS, tmp_path)[-1]
    assert path.name == "en_distribution.png" and cv2.imread(str(path)) is not None


def test_the_force_axis_of_fig_13_has_no_empty_half() -> None:
    ax = Figure().subplots()
    compare_plots.set_force_axis(ax, np.array([[0.12, 0.15], [0.3, 20.0], [np.nan, 0.2]]))
    low, high = ax.get_ylim()
    assert ax.get_yscale() == "log" and 0 < low <= 0.12 and high >= 20.0
    ax = Figure().subplots()
    compare_plots.set_force_axis(ax, np.array([-0.5, 0.2, 10.0]))  # a pull away from the wall
    low, high = ax.get_ylim()
    assert ax.get_yscale() == "symlog" and -1.5 < low <= -0.5 and high >= 10.0


def test_the_simulation_of_a_drop_is_continued_by_free_flight() -> None:
    t = np.array([-1e-3, 0.0, 2e-3])
    x, v = compare_plots.free_flight(t, 0.0, 0.0, 2.36, 9.81)
    np.testing.assert_allclose(v, [2.36 - 9.81e-3, 2.36, 2.36 + 2 * 9.81e-3])
    np.testing.assert_allclose(x, [-2.36e-3 + 0.5 * 9.81e-6, 0.0, 4.72e-3 + 0.5 * 9.81 * 4e-6])
    # from a rebound (upward, negative v) the granule decelerates: at the top v = 0
    x, v = compare_plots.free_flight(np.array([1.5 / 9.81]), 0.0, 0.0, -1.5, 9.81)
    assert v[0] == pytest.approx(0.0, abs=1e-12) and x[0] == pytest.approx(-1.5**2 / (2 * 9.81))


def test_a_drops_simulation_is_continued_over_the_measured_frames(tmp_path: Path) -> None:
    """The dry simulation is ~5 us of contact; drawn alone it is a dot at x = 0 beside the V of
    measured points. Continued by free flight it runs through them; a stuck one stays put."""
    from simulate.integrate import simulate_impact
    from simulate.params import ImpactParams

    g = ImpactParams.paper_default().gravity_m_s2
    dry = simulate_impact(ImpactParams.paper_default().replace(layer_thickness_m=0.0))
    t = np.arange(-8, 9) / 4000.0  # 4000 fps, 2 ms either side of the contact
    x_in, _ = compare_plots.free_flight(t[t < 0], 0.0, 0.0, dry.v_impact_m_s, g)
    x_out, _ = compare_plots.free_flight(t[t >= 0], 0.0, 0.0, -dry.v_rebound_m_s, g)
    parts = compare_plots.continued_simulation(dry, float(t[0]), float(t[-1]))
    assert [name for name, _ in parts] == ["flight", "impact", "flight"]
    curve = pd.concat([c for _, c in parts]).sort_values("t_s")
    simulated = np.interp(t, curve["t_s"], curve["x_m"])
    # the dry contact lasts ~5 us, so the rebound starts ~5 us late: ~9 um at 1.7 m/s
    assert np.abs(simulated - np.r_[x_in, x_out]).max() < 20e-6
    stuck = simulate_impact(ImpactParams.paper_default().replace(layer_thickness_m=200e-6, viscosity_pa_s=0.05))
    assert stuck.stuck
    name, rest = compare_plots.continued_simulation(stuck, 0.0, 0.01)[-1]
    assert name == "rest" and (rest["v_m_s"] == 0).all() and rest["x_m"].nunique() == 1
    measured = pd.DataFrame({"t_s": t + 0.01, "x_m": np.r_[x_in, x_out], "v_m_s": 0.0})
    path = compare_plots.plot_drop_overlay(measured, dry, t_impact_s=0.01, title="dry", path=tmp_path / "d.png")
    assert cv2.imread(str(path)) is not None


def test_fig_12_leaves_out_the_forces_that_take_almost_nothing(tmp_path: Path) -> None:
    h = np.linspace(0, 0.5, 6)
    sweep = pd.DataFrame({"curve": 0, "viscosity_mPas": 4.5, "surface_tension_mN_m": 43.6,
                          "layer_thickness_mm": h, "e_kin_j": 8e-6, "sticking_thickness_mm": 0.4,
                          "energy_lubrication_j": 3e-6 * h, "energy_buoyancy_j": 1e-9,
                          "energy_contact_damping_j": 3.5e-6 - 1e-6 * h, "energy_gravity_j": 0.0})
    drawn, minor = compare_plots.energy_parts(sweep)
    assert drawn == ["energy_contact_damping_j", "energy_lubrication_j"]  # largest first
    assert minor == ["energy_buoyancy_j"]  # 1e-9 J of 8e-6: drawn, it would be a line on zero
    path = compare_plots.plot_energy_vs_layer(sweep, tmp_path / "f12.png")
    assert _pixels_of(path, style.FORCES["lubrication"][1]) > 100
    assert _pixels_of(path, style.FORCES["buoyancy"][1], tolerance=10) == 0


def test_labels_name_quantities_by_symbol_in_lab_units_whatever_the_column_unit() -> None:
    assert style.quantity_text("layer_thickness_m", 2e-4) == "h_s = 200 µm"
    assert style.quantity_text("layer_thickness_mm", 0.2) == "h_s = 200 µm"
    assert style.quantity_text("viscosity_pa_s", 0.0045) == "η = 4.5 mPa·s"
    assert style.quantity_text("viscosity_mPas", float("nan")) == "η not given"
    assert style.series_label({"layer_thickness_mm": 0.0, "viscosity_mPas": 4.5}) == "dry wall"
    assert style.axis_label("viscosity_pa_s") == "viscosity η (mPa·s)"
    assert style.quantity_text("lab_note", "b") == "lab_note = b"
    # the same keys get the same colours, whatever order they come in
    assert style.series_colours([(20.0, 43.6), (4.5, 43.6)]) == style.series_colours([(4.5, 43.6), (20.0, 43.6)])
