"""The results tables' columns as data: name, unit, dtype and role of every column.

One :class:`Table` per file a run writes: ``drops.csv`` (:data:`DROPS`), ``tracks/<video>.csv``
(:data:`TRACK`; ``wetimpact track`` writes :data:`PIXEL_TRACK` or :data:`NECK_TRACK`),
``track_summary.csv`` (:data:`TRACK_SUMMARY`), ``stats.csv`` (:data:`STATS`),
``stats_drops.csv`` (:data:`STATS_DROPS`), ``compare.csv`` (:data:`COMPARE`),
``compare_curves.csv`` (:data:`COMPARE_CURVES`), and with ``compare --models``
``compare_models.csv`` (:data:`COMPARE_MODELS`) and ``compare_models_predictions.csv``
(:data:`COMPARE_MODEL_PREDICTIONS`). Writers lay their tables out from these
definitions and readers take the roles from them; nothing guesses a column's role from its
absence from a list.

Roles:

``identity``
    which drop, frame or condition a row is (``video``, ``frame``, ``condition_label``);
``condition``
    an experimental condition the drops are grouped by (``layer_thickness_mm``, ...);
``result``
    a measured or computed quantity (``e_n``, ``v_impact_m_s``, ``e_n_mean``, ...);
``diagnostic``
    how a result came about (``status``, ``error``, ``fps_source``, ``elapsed_s``, ...).

Condition columns are named positively. drops.csv declares the condition fields this project
knows; a lab's own fields (extra keys of a sidecar, ``conditions.csv`` or ``experiment.json``)
are conditions because the metadata said so when the recording was read: ``wetimpact process``
records every condition column of a run in ``run.json`` (``condition_columns``), and
:func:`drop_conditions` takes them from there. The per-condition tables (stats, compare) put
the columns they were grouped by first; those are the columns the table does not declare
(:attr:`Table.undeclared_role`).

Dtypes are ``float``, ``int``, ``bool`` and ``str``; :meth:`Table.dtypes` gives the pandas
dtypes (``float64``, nullable ``Int64`` and ``boolean``, ``str``) with which the tables of two
runs concatenate without a column changing type (:meth:`Table.read_csv`).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

IDENTITY, CONDITION, RESULT, DIAGNOSTIC = "identity", "condition", "result", "diagnostic"
#: every role a column may have
ROLES = (IDENTITY, CONDITION, RESULT, DIAGNOSTIC)
#: a column's dtype -> the pandas dtype its values are read as (missing values allowed)
PANDAS_DTYPES = {"float": "float64", "int": "Int64", "bool": "boolean", "str": "str"}


@dataclass(frozen=True)
class Column:
    """One column of a results table.

    Attributes
    ----------
    name : str
        Column name; a part in angle brackets is a placeholder for any name part
        (``energy_<force>_j`` stands for ``energy_drag_j``, ``energy_contact_j``, ...).
    unit : str
        Unit of the values (``"m/s"``, ``"mm"``, ``"px"``; ``"1"`` for a dimensionless number or
        a count; ``""`` for text and flags).
    dtype : str
        ``"float"``, ``"int"``, ``"bool"`` or ``"str"``.
    role : str
        One of :data:`ROLES`.
    doc : str
        What the values mean.
    """

    name: str
    unit: str
    dtype: str
    role: str
    doc: str

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise ValueError(f"column {self.name}: role {self.role!r} is not one of {', '.join(ROLES)}")
        if self.dtype not in PANDAS_DTYPES:
            raise ValueError(f"column {self.name}: dtype {self.dtype!r} is not one of {', '.join(PANDAS_DTYPES)}")

    def matches(self, name: str) -> bool:
        """Whether the column ``name`` of a table is this column (or one its placeholder stands for)."""
        if "<" not in self.name:
            return name == self.name
        pattern = "".join(".+" if part.startswith("<") else re.escape(part)
                          for part in re.split(r"(<[^>]*>)", self.name))
        return re.fullmatch(pattern, name) is not None


@dataclass(frozen=True)
class Table:
    """The columns of one results file.

    Attributes
    ----------
    file : str
        Its name in a results folder.
    columns : tuple of Column
        The declared columns, in the order they are written.
    undeclared_role : str or None
        Role of the columns a file of this table holds besides the declared ones: ``condition``
        for the per-condition tables (the columns they were grouped by), None for a table whose
        other columns have no role (drops.csv: a column added by hand; a lab's condition fields
        are named in run.json, see :func:`drop_conditions`).
    """

    file: str
    columns: tuple[Column, ...]
    undeclared_role: str | None = None

    def column(self, name: str) -> Column | None:
        """The declared column ``name`` (or the placeholder column that stands for it); None if none."""
        return next((c for c in self.columns if c.matches(name)), None)

    def names(self, *roles: str, dtypes: Iterable[str] = ()) -> tuple[str, ...]:
        """Names of the declared columns, in order, of the given roles (all roles when none is
        given) and, when ``dtypes`` names any, of those dtypes."""
        wanted = set(dtypes)
        return tuple(c.name for c in self.columns
                     if (not roles or c.role in roles) and (not wanted or c.dtype in wanted))

    def role(self, name: str) -> str | None:
        """Role of the column ``name`` in a file of this table (:attr:`undeclared_role` for one it
        does not declare)."""
        column = self.column(name)
        return column.role if column is not None else self.undeclared_role

    def undeclared(self, names: Iterable[str]) -> list[str]:
        """The names, in their order, that this table does not declare."""
        return [name for name in names if self.column(name) is None]

    def layout(self, conditions: Sequence[str]) -> list[str]:
        """Column order of a file: the declared columns that are not conditions, with
        ``conditions`` (in the order given) where the first declared condition column stands
        (first of all when the table declares none)."""
        roles = [c.role for c in self.columns]
        slot = roles.index(CONDITION) if CONDITION in roles else 0
        others = [c.name for c in self.columns if c.role != CONDITION]
        return others[:slot] + list(conditions) + others[slot:]

    def dtypes(self, names: Iterable[str]) -> dict[str, str]:
        """pandas dtypes of the declared columns among ``names`` (others are left to pandas)."""
        found = {name: self.column(name) for name in names}
        return {name: PANDAS_DTYPES[c.dtype] for name, c in found.items() if c is not None}

    def read_csv(self, path: Path | str) -> pd.DataFrame:
        """Read a file of this table with every declared column in its dtype.

        Parameters
        ----------
        path : Path or str
            The CSV file.

        Returns
        -------
        pandas.DataFrame
            Tables read this way from two runs concatenate (``pandas.concat``) without a
            declared column changing dtype (an empty text column of one run is ``str`` too).

        Raises
        ------
        ValueError
            A cell of a declared column is not of its dtype (the message names ``path``).
        """
        try:
            header = pd.read_csv(path, nrows=0).columns
            return pd.read_csv(path, dtype=self.dtypes(header))
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{path}: not a {self.file} table ({exc})") from exc


_ID, _CON, _RES, _DIA = IDENTITY, CONDITION, RESULT, DIAGNOSTIC

#: the condition fields of the metadata this project knows (tracking.io.metadata): drops.csv
#: columns wherever a recording's metadata gives them
KNOWN_CONDITIONS = (
    Column("condition", "", "str", _CON, "free label of the condition"),
    Column("granule_density_kg_m3", "kg/m^3", "float", _CON, "granule density"),
    Column("granule_diameter_mm", "mm", "float", _CON, "stated granule diameter"),
    Column("layer_thickness_mm", "mm", "float", _CON, "liquid film thickness (0: dry wall)"),
    Column("liquid_density_kg_m3", "kg/m^3", "float", _CON, "liquid density"),
    Column("surface_tension_mN_m", "mN/m", "float", _CON, "liquid surface tension"),
    Column("viscosity_mPas", "mPa s", "float", _CON, "liquid dynamic viscosity"),
)

#: columns of both per-recording tables (drops.csv, track_summary.csv)
_STATUS = Column("status", "", "str", _DIA, "ok or error")
_ERROR = Column("error", "", "str", _DIA, "why the recording failed (empty when ok)")
_WARNING = Column("warning", "", "str", _DIA, "what looks wrong although the recording was measured")
_FPS = Column("fps", "Hz", "float", _DIA, "frame rate")
_FPS_SOURCE = Column("fps_source", "", "str", _DIA, "where the frame rate came from (cli, sidecar, experiment, "
                                                     "header, timestamps)")
_N_FRAMES = Column("n_frames", "1", "int", _DIA, "frames in the recording")
_PATH = Column("path", "", "str", _ID, "the recording's path")
_ELAPSED = Column("elapsed_s", "s", "float", _DIA, "time spent on the recording")

DROPS = Table("drops.csv", (
    Column("video", "", "str", _ID, "unique name of the recording (file stem; prefixed by its folder when "
                                    "stems repeat)"),
    _STATUS, _ERROR, _WARNING,
    Column("e_n", "1", "float", _RES, "normal restitution coefficient |v_R| / v (0 for a stuck drop)"),
    Column("e_n_err", "1", "float", _RES, "one-sigma uncertainty of e_n"),
    Column("v_impact_m_s", "m/s", "float", _RES, "speed at surface contact"),
    Column("v_rebound_m_s", "m/s", "float", _RES, "speed at rupture (0 if stuck)"),
    Column("stuck", "", "bool", _RES, "the granule stayed in the film"),
    Column("t_impact_ms", "ms", "float", _RES, "surface contact, from frame 0"),
    Column("t_rupture_ms", "ms", "float", _RES, "bridge rupture (dry: loss of contact), from frame 0"),
    Column("rupture_height_mm", "mm", "float", _RES, "granule bottom above the film surface at rupture"),
    Column("mm_per_px", "mm/px", "float", _DIA, "image scale used"),
    Column("scale_source", "", "str", _DIA, "given or diameter (calibrated)"),
    _FPS, _FPS_SOURCE,
    *KNOWN_CONDITIONS,
    Column("e_n_err_fit", "1", "float", _RES, "part of e_n_err from the fits"),
    Column("e_n_err_window", "1", "float", _RES, "part of e_n_err from the fit windows"),
    Column("v_impact_err_m_s", "m/s", "float", _RES, "one-sigma error of v_impact_m_s"),
    Column("v_rebound_err_m_s", "m/s", "float", _RES, "one-sigma error of v_rebound_m_s"),
    Column("rupture_source", "", "str", _DIA, "tracker, bridge_flags, kinematics, wall_release (dry) or empty (stuck)"),
    Column("dry", "", "bool", _RES, "the tracker saw a dry wall"),
    Column("layer_thickness_image_mm", "mm", "float", _RES, "film thickness seen in the image"),
    Column("granule_diameter_image_mm", "mm", "float", _RES, "granule diameter in the image at the scale used"),
    Column("n_approach", "1", "int", _DIA, "frames in the approach fit"),
    Column("n_rebound", "1", "int", _DIA, "frames in the rebound fit"),
    Column("a_approach_m_s2", "m/s^2", "float", _DIA, "approach acceleration without the gravity prior (downward)"),
    Column("a_approach_err_m_s2", "m/s^2", "float", _DIA, "its one-sigma error"),
    Column("a_rebound_m_s2", "m/s^2", "float", _DIA, "rebound acceleration without the gravity prior (downward)"),
    Column("a_rebound_err_m_s2", "m/s^2", "float", _DIA, "its one-sigma error"),
    _N_FRAMES,
    Column("track_file", "", "str", _ID, "the drop's tracks/<video>.csv, relative to the results folder"),
    Column("figure_vx_file", "", "str", _ID, "the drop's v(x) figure, relative to the results folder"),
    Column("figure_overlay_file", "", "str", _ID, "the drop's key-frame strip, relative to the results folder"),
    _ELAPSED, _PATH,
))

#: the Track table of tracking.track.track_recording, pixels and seconds (after ``video``)
_TRACK_PX = (
    Column("video", "", "str", _ID, "the recording (as in drops.csv / track_summary.csv)"),
    Column("frame", "1", "int", _ID, "frame index in the recording"),
    Column("t_s", "s", "float", _RES, "time from frame 0"),
    Column("row_px", "px", "float", _RES, "granule centre row (grows downward)"),
    Column("col_px", "px", "float", _RES, "granule centre column"),
    Column("radius_px", "px", "float", _RES, "granule radius"),
    Column("row_err_px", "px", "float", _RES, "one-sigma error of row_px"),
    Column("col_err_px", "px", "float", _RES, "one-sigma error of col_px"),
    Column("radius_err_px", "px", "float", _RES, "one-sigma error of radius_px"),
    Column("n_edge_points", "1", "int", _DIA, "edge points of the circle fit"),
    Column("neck_px", "px", "float", _RES, "full liquid-bridge neck width (NaN without a bridge)"),
    Column("neck_err_px", "px", "float", _RES, "one-sigma error of neck_px"),
    Column("neck_row_px", "px", "float", _RES, "row of the neck"),
    Column("bridge", "", "bool", _RES, "a liquid bridge joins granule and film"),
    Column("in_film", "", "bool", _RES, "the granule is in the film"),
    Column("touching_wall", "", "bool", _RES, "the granule touches the wall"),
    Column("quality", "", "str", _DIA, "ok, partial or lost"),
)
#: ``wetimpact track``'s tracks/<video>.csv of a granule recording
PIXEL_TRACK = Table("tracks/<video>.csv", _TRACK_PX)
#: ``wetimpact process``'s tracks/<video>.csv: the Track and the drop's displacement and speed
TRACK = Table("tracks/<video>.csv", (
    *_TRACK_PX,
    Column("x_m", "m", "float", _RES, "paper's displacement: granule centre downward, 0 when its lowest point "
                                  "reaches the film surface (NaN for a frame the fit does not use)"),
    Column("v_m_s", "m/s", "float", _RES, "smoothed dx/dt, positive downward"),
))
#: ``wetimpact track --neck``'s tracks/<video>.csv (tracking.neck_series)
NECK_TRACK = Table("tracks/<video>.csv", (
    *_TRACK_PX[:3],
    Column("neck_px", "px", "float", _RES, "neck width of the liquid column"),
    Column("neck_err_px", "px", "float", _RES, "one-sigma error of neck_px"),
    Column("neck_row_px", "px", "float", _RES, "row of the neck"),
    Column("connected", "", "bool", _RES, "a dark column joins the top of the view to its bottom"),
    Column("min_area_px", "px", "float", _RES, "width from the row's dark area"),
    Column("neck_method", "", "str", _DIA, "edges, area or empty"),
    Column("axis_col_px", "px", "float", _RES, "column of the column's axis"),
))

TRACK_SUMMARY = Table("track_summary.csv", (
    Column("video", "", "str", _ID, "the recording"),
    _STATUS, _ERROR, _WARNING,
    Column("mode", "", "str", _DIA, "granule or neck"),
    Column("wall_row_px", "px", "float", _RES, "wall's top edge at col_ref_px"),
    Column("surface_row_px", "px", "float", _RES, "film surface at col_ref_px (the wall row if dry)"),
    Column("tilt_rad", "rad", "float", _RES, "tilt of wall and surface lines (positive: descending to the right)"),
    Column("col_ref_px", "px", "float", _RES, "column at which the line rows are given (the view's middle)"),
    Column("dry", "", "bool", _RES, "no film band found"),
    Column("rupture_frame", "1", "int", _RES, "first frame without a connected bridge"),
    Column("rupture_t_s", "s", "float", _RES, "sub-frame rupture time from frame 0"),
    Column("rupture_t_err_s", "s", "float", _RES, "its one-sigma error"),
    Column("radius_free_px", "px", "float", _RES, "granule radius in free fall"),
    Column("radius_free_err_px", "px", "float", _RES, "its one-sigma error"),
    Column("moved_px", "px", "float", _DIA, "how far the tracked centre moved"),
    Column("static", "", "bool", _DIA, "it hardly moved: no falling granule"),
    Column("n_tracked", "1", "int", _DIA, "frames with a granule (neck mode: a connected column)"),
    _N_FRAMES,
    Column("n_decoded", "1", "int", _DIA, "frames read"),
    _FPS, _FPS_SOURCE,
    Column("track_file", "", "str", _ID, "tracks/<video>.csv, relative to the output folder"),
    _PATH, _ELAPSED,
))

STATS = Table("stats.csv", (
    Column("condition_label", "", "str", _ID, "the condition field, or the grouping fields that differ between "
                                              "conditions"),
    Column("n", "1", "int", _RES, "drops of the condition"),
    Column("n_ok", "1", "int", _RES, "drops with status ok"),
    Column("n_failed", "1", "int", _RES, "drops that failed"),
    Column("n_stuck", "1", "int", _RES, "drops that stuck"),
    Column("e_n_mean", "1", "float", _RES, "mean e_n (stuck drops count 0)"),
    Column("e_n_std", "1", "float", _RES, "standard deviation of e_n"),
    Column("e_n_median", "1", "float", _RES, "median e_n"),
    Column("e_n_q25", "1", "float", _RES, "first quartile of e_n"),
    Column("e_n_q75", "1", "float", _RES, "third quartile of e_n"),
    Column("e_n_ci_low", "1", "float", _RES, "95 % CI of the mean, lower bound"),
    Column("e_n_ci_high", "1", "float", _RES, "95 % CI of the mean, upper bound"),
    Column("e_n_err_median", "1", "float", _RES, "median per-drop e_n_err of the bouncing drops"),
    Column("stuck_fraction", "1", "float", _RES, "fraction of good drops that stuck"),
    Column("stuck_ci_low", "1", "float", _RES, "Wilson 95 % interval, lower bound"),
    Column("stuck_ci_high", "1", "float", _RES, "Wilson 95 % interval, upper bound"),
    Column("v_impact_mean_m_s", "m/s", "float", _RES, "mean impact speed"),
    Column("v_impact_std_m_s", "m/s", "float", _RES, "standard deviation of the impact speed"),
    Column("rupture_height_mean_mm", "mm", "float", _RES, "mean rupture height of the bouncing drops"),
    Column("n_outliers", "1", "int", _RES, "drops outside the Tukey fences (listed in stats_drops.csv)"),
), undeclared_role=CONDITION)

#: which drop belongs to which condition of stats.csv (one row a drop of drops.csv)
STATS_DROPS = Table("stats_drops.csv", (
    Column("condition_label", "", "str", _ID, "the drop's condition (as in stats.csv)"),
    Column("video", "", "str", _ID, "the drop (as in drops.csv)"),
    Column("outlier", "", "bool", _RES, "its e_n is outside the condition's Tukey fences (1.5 IQR)"),
), undeclared_role=CONDITION)

#: the simulation's columns of compare.csv and compare_curves.csv (compare's _simulated_columns)
_E_N_SIM = Column("e_n_sim", "1", "float", _RES, "simulated e_n")
_HEIGHT_SIM = Column("rupture_height_mm_sim", "mm", "float", _RES, "simulated rupture height")
_STUCK_SIM = Column("stuck_sim", "", "bool", _RES, "the simulated granule sticks")
_SIM_STATUS = Column("sim_status", "1", "int", _DIA, "status of the simulation (-1: not simulated)")
_SIM_MESSAGE = Column("sim_message", "", "str", _DIA, "message of the simulation")

COMPARE = Table("compare.csv", (
    Column("n_ok", "1", "int", _RES, "good drops of the condition"),
    Column("v_impact_m_s", "m/s", "float", _RES, "measured mean impact speed (the simulation's input)"),
    Column("e_n_mean", "1", "float", _RES, "measured mean e_n (from stats.csv)"),
    Column("e_n_ci_low", "1", "float", _RES, "its 95 % CI, lower bound"),
    Column("e_n_ci_high", "1", "float", _RES, "its 95 % CI, upper bound"),
    _E_N_SIM,
    Column("e_n_residual", "1", "float", _RES, "measured mean minus simulated"),
    Column("inside_ci", "", "bool", _RES, "simulated e_n inside the measured CI"),
    Column("rupture_height_mm", "mm", "float", _RES, "measured mean rupture height of the drops that rebounded"),
    _HEIGHT_SIM,
    Column("stuck_fraction", "1", "float", _RES, "measured sticking fraction"),
    _STUCK_SIM,
    _SIM_STATUS,
    _SIM_MESSAGE,
), undeclared_role=CONDITION)

COMPARE_CURVES = Table("compare_curves.csv", (
    Column("curve", "1", "int", _ID, "curve id (one per liquid)"),
    Column("layer_thickness_mm", "mm", "float", _CON, "film thickness of the point"),
    _E_N_SIM, _HEIGHT_SIM, _STUCK_SIM, _SIM_STATUS, _SIM_MESSAGE,
    Column("sticking_thickness_mm", "mm", "float", _RES, "thinnest film the granule sticks in (NaN if none found)"),
    Column("e_kin_j", "J", "float", _RES, "kinetic energy at the film surface"),
    Column("energy_<force>_j", "J", "float", _RES, "energy the force took from the granule over the impact"),
), undeclared_role=CONDITION)

#: ``compare --models``: one row a model of simulate.models, fitted to the measured conditions
#: (restitution.condition.model_fit.rank_models)
COMPARE_MODELS = Table("compare_models.csv", (
    Column("rank", "1", "int", _RES, "place by the leave-one-condition-out weighted rms (ties: AIC), from 1"),
    Column("model", "", "str", _ID, "name of the model in simulate.models"),
    Column("title", "", "str", _ID, "what the model is"),
    Column("n_conditions", "1", "int", _RES, "measured conditions fitted"),
    Column("n_fitted", "1", "int", _RES, "open parameters fitted"),
    Column("fitted", "", "str", _RES, "the fitted values in lab units (name = value unit; ...)"),
    Column("chi2", "1", "float", _RES, "sum of the squared weighted e_n residuals (e_n model - mean) / sigma"),
    Column("weighted_rms", "1", "float", _RES, "sqrt(chi2 / n_conditions)"),
    Column("rms_e_n", "1", "float", _RES, "rms of the e_n residuals"),
    Column("aic", "1", "float", _RES, "Akaike's criterion chi2 + 2 n_fitted"),
    Column("loco_rms_e_n", "1", "float", _RES, "rms e_n error of each condition predicted by the model fitted to "
                                                "the others"),
    Column("loco_weighted_rms", "1", "float", _RES, "the same, weighted by sigma"),
    Column("success", "", "bool", _DIA, "the optimizer converged"),
    Column("message", "", "str", _DIA, "the optimizer's message"),
))

#: ``compare --models``: one row a model and measured condition (the conditions first)
COMPARE_MODEL_PREDICTIONS = Table("compare_models_predictions.csv", (
    Column("model", "", "str", _ID, "name of the model (as in compare_models.csv)"),
    Column("v_impact_m_s", "m/s", "float", _RES, "measured mean impact speed (the model's input)"),
    Column("e_n_mean", "1", "float", _RES, "measured mean e_n"),
    Column("sigma", "1", "float", _RES, "standard error of e_n_mean (from its 95 % CI, floored)"),
    Column("e_n_fit", "1", "float", _RES, "the model's e_n, fitted to every condition"),
    Column("e_n_loco", "1", "float", _RES, "the model's e_n, fitted to the other conditions"),
), undeclared_role=CONDITION)


def drop_conditions(columns: Iterable[str], recorded: Iterable[str] | None = None) -> list[str]:
    """The condition columns of a drops table, in its column order.

    Parameters
    ----------
    columns : iterable of str
        The drops table's columns.
    recorded : iterable of str, optional
        The condition columns the run recorded (run.json's ``condition_columns``: every
        condition field its recordings' metadata gave, a lab's own fields included).

    Returns
    -------
    list of str
        The columns :data:`DROPS` declares as conditions and those ``recorded``; a column
        neither names (one added by hand, or a result) is no condition.
    """
    named = set(recorded or ())
    return [c for c in columns if c in named or DROPS.role(c) == CONDITION]


def group_columns(columns: Iterable[str], *schemas: Table) -> list[str]:
    """The columns a per-condition table (stats.csv, compare.csv, ...) was grouped by.

    Parameters
    ----------
    columns : iterable of str
        The table's columns.
    *schemas : Table
        What the table may be: tables whose undeclared columns are conditions
        (:attr:`Table.undeclared_role`), e.g. :data:`STATS` and :data:`COMPARE` for a table that
        is either.

    Returns
    -------
    list of str
        The columns none of ``schemas`` declares, in their order.
    """
    for schema in schemas:
        if schema.undeclared_role != CONDITION:
            raise ValueError(f"{schema.file} is not grouped by conditions")
    return [c for c in columns if all(schema.column(c) is None for schema in schemas)]
