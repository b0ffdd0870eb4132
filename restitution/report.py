"""One self-contained HTML report of a results folder (``report.html``).

The report gathers what ``process``, ``stats`` and ``compare`` wrote into a results folder
and puts it on one page: the per-condition table (measured next to simulated), the
statistics and comparison figures, a thumbnail of every drop's Fig-7 curve, the run's
settings, the software versions and the inputs. Every image is embedded as a base64 data URI,
so the file can be mailed or archived alone.

Which file is what (all optional except that at least one table or figure must exist):

=============================  ==========================================================
``compare.csv``                per-condition measured vs simulated table (first section)
``stats.csv``                  per-condition statistics of ``wetimpact stats``
``drops.csv``                  one row per drop of ``wetimpact process``
``run.json``                   settings, versions and inputs of ``process`` / ``stats``
``compare.json``               settings of ``compare`` (model parameters, rupture rule, fit)
``figures/compare_*.png``      comparison figures (Fig 11-13 style, per-drop overlays)
``figures/**/<video>*.png``    per-drop figures (Fig 7 style); a file counts as per-drop
                               when its name starts with a ``video`` value of drops.csv
other ``figures/**/*.png``     statistics figures (Fig 8-10 style, distributions)
=============================  ==========================================================
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import platform
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from restitution.errors import ReportError
from restitution.outputs import distribution_version, parse_flag, read_csv_table, write_text
from restitution.report_template import FIGURE, PAGE, SECTION

#: width in px of the per-drop thumbnails embedded in the report
THUMBNAIL_WIDTH_PX = 360

#: distributions whose versions the report lists
REPORTED_PACKAGES = (
    "wetimpact", "numpy", "scipy", "pandas", "matplotlib", "opencv-python-headless",
    "tifffile", "click",
)

#: compare.csv columns of the main table (those present); the full table is folded below it
COMPARE_SUMMARY_COLUMNS = (
    "condition", "layer_thickness_mm", "viscosity_mPas", "surface_tension_mN_m", "n_ok",
    "v_impact_m_s", "e_n_mean", "e_n_ci_low", "e_n_ci_high", "e_n_sim", "e_n_residual",
    "inside_ci", "rupture_height_mm", "rupture_height_mm_sim", "stuck_fraction", "stuck_sim",
)

#: drops.csv columns shown in the per-drop table (those present)
DROP_COLUMNS = (
    "video", "status", "e_n", "e_n_err", "v_impact_m_s", "v_rebound_m_s", "stuck",
    "t_rupture_ms", "rupture_height_mm", "layer_thickness_mm", "viscosity_mPas", "error",
)


@dataclass(frozen=True)
class ReportInputs:
    """What one results folder offers to the report.

    Attributes
    ----------
    run_dir : Path
        The results folder.
    tables : dict[str, pandas.DataFrame]
        ``"compare"``, ``"stats"``, ``"drops"`` when the CSV files exist.
    settings : dict[str, dict]
        ``"run"`` (run.json) and ``"compare"`` (compare.json) when they exist.
    compare_figures, stats_figures : list[Path]
        PNG figures, sorted by name.
    drop_figures : dict[str, list[Path]]
        Per-drop PNG figures keyed by the drop's ``video`` value.
    """

    run_dir: Path
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    settings: dict[str, dict] = field(default_factory=dict)
    compare_figures: list[Path] = field(default_factory=list)
    stats_figures: list[Path] = field(default_factory=list)
    drop_figures: dict[str, list[Path]] = field(default_factory=dict)


def collect_report_inputs(run_dir: str | Path) -> ReportInputs:
    """Find the tables, settings and figures of a results folder.

    Parameters
    ----------
    run_dir : str or Path
        Folder written by ``wetimpact process`` / ``stats`` / ``compare``.

    Returns
    -------
    ReportInputs

    Raises
    ------
    ReportError
        If the folder does not exist or holds neither a table nor a figure.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ReportError(f"{run_dir}: results folder does not exist")
    tables = {}
    for name in ("compare", "stats", "drops"):
        path = run_dir / f"{name}.csv"
        if path.is_file():
            tables[name] = read_csv_table(path, ReportError)
    settings = {}
    for name in ("run", "compare"):
        path = run_dir / f"{name}.json"
        if path.is_file():
            try:
                settings[name] = json.loads(path.read_text(encoding="utf-8"))
            except (json.JSONDecodeError, UnicodeDecodeError) as exc:
                raise ReportError(f"{path}: not valid JSON ({exc})") from exc

    videos = sorted(_drop_videos(tables.get("drops")), key=len, reverse=True)
    compare_figures, stats_figures = [], []
    drop_figures: dict[str, list[Path]] = {}
    figures_dir = run_dir / "figures"
    for path in sorted(figures_dir.rglob("*.png")) if figures_dir.is_dir() else []:
        if path.name.startswith("compare_"):
            compare_figures.append(path)
            continue
        parts = path.relative_to(figures_dir).parts
        video = next((v for v in videos if any(_names_drop(part, v) for part in parts)), None)
        if video is not None:
            drop_figures.setdefault(video, []).append(path)
        elif parts[0] != "drops":  # figures/drops/ of a recording no longer in drops.csv: stale
            stats_figures.append(path)
    if not tables and not compare_figures and not stats_figures and not drop_figures:
        raise ReportError(
            f"{run_dir}: no drops.csv, stats.csv, compare.csv or figures/*.png found; "
            "run `wetimpact process`, `stats` and `compare` into this folder first"
        )
    return ReportInputs(run_dir, tables, settings, compare_figures, stats_figures, drop_figures)


def _drop_videos(drops: pd.DataFrame | None) -> set[str]:
    """Every way a drop's figure file may be named: the ``video`` value and its stem."""
    if drops is None or "video" not in drops:
        return set()
    values = [str(v) for v in drops["video"].dropna().unique()]
    return set(values) | {Path(v).stem for v in values} | {Path(v).name for v in values}


def _names_drop(name: str, video: str) -> bool:
    """True if a file or folder name starts with ``video`` followed by a non-alphanumeric."""
    return name.startswith(video) and (len(name) == len(video) or not name[len(video)].isalnum())


def render_report(inputs: ReportInputs, *, title: str | None = None) -> str:
    """Render the report page as one HTML string.

    Parameters
    ----------
    inputs : ReportInputs
        From :func:`collect_report_inputs`.
    title : str, optional
        Page title; default names the results folder.

    Returns
    -------
    str
        A complete HTML document with every figure embedded.
    """
    title = title or f"wetimpact report: {inputs.run_dir.name}"
    sections = [
        _section("conditions", "Measured and simulated, per condition", _conditions_body(inputs)),
        _section("compare-figures", "Measured vs simulated (paper Fig 11-13)",
                 _figures_body(inputs.compare_figures, thumbnail=False)),
        _section("stats-figures", "Statistics over the drops (paper Fig 8-10)",
                 _figures_body(inputs.stats_figures, thumbnail=False)),
        _section("drops", "Every drop (paper Fig 7)", _drops_body(inputs)),
        _section("settings", "Run settings, versions and inputs", _settings_body(inputs)),
    ]
    return PAGE.substitute(
        title=html.escape(title),
        version=html.escape(distribution_version("wetimpact", missing="not installed")),
        generated=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        run_dir=html.escape(str(inputs.run_dir)),
        sections="\n".join(sections),
    )


def write_report(run_dir: str | Path, output: str | Path | None = None, *,
                 title: str | None = None) -> Path:
    """Collect, render and atomically write ``report.html``.

    Parameters
    ----------
    run_dir : str or Path
        The results folder.
    output : str or Path, optional
        Where to write; default ``<run_dir>/report.html``.
    title : str, optional
        Page title.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    ReportError
        Nothing to report in ``run_dir``, or ``output`` cannot be written.
    """
    inputs = collect_report_inputs(run_dir)
    output = Path(output) if output is not None else inputs.run_dir / "report.html"
    page = render_report(inputs, title=title)
    try:
        return write_text(output, page)
    except OSError as exc:
        raise ReportError(f"cannot write the report {output}: {exc.strerror or exc}") from exc


def _section(anchor: str, heading: str, body: str) -> str:
    return SECTION.substitute(anchor=anchor, heading=html.escape(heading), body=body)


def _conditions_body(inputs: ReportInputs) -> str:
    parts = []
    table = inputs.tables.get("compare")
    if table is not None:
        parts.append(f"<p>{_compare_summary(table)}</p>")
        fit = inputs.settings.get("compare", {}).get("fit")
        if fit:
            parts.append(f"<p>{_fit_summary(fit)}</p>")
        parts.append("<p class=\"note\">e_n_residual = measured mean - simulated; inside_ci: "
                     "the simulated e_n lies inside the 95 % confidence interval of the "
                     "measured mean. Rupture heights in mm above the film.</p>")
        shown = [c for c in COMPARE_SUMMARY_COLUMNS if c in table]
        parts.append(_table_html(table[shown]))
        parts.append("<details><summary>Full comparison table (compare.csv)</summary>"
                     f"{_table_html(table)}</details>")
    else:
        parts.append("<p class=\"bad\">No compare.csv: run <code>wetimpact compare</code>.</p>")
    if "stats" in inputs.tables:
        parts.append("<details><summary>Full statistics table (stats.csv)</summary>"
                     f"{_table_html(inputs.tables['stats'])}</details>")
    return "\n".join(parts)


def _compare_summary(table: pd.DataFrame) -> str:
    from restitution.compare import ci_summary

    needed = {"inside_ci", "e_n_residual", "e_n_ci_low", "e_n_ci_high"}
    if not needed <= set(table.columns):
        return f"{len(table)} conditions compared."
    rms = float(np.sqrt(np.nanmean(np.square(table["e_n_residual"].astype(float)))))
    return (f"The simulated e_n lies inside the measured 95 % confidence interval for "
            f"<b>{html.escape(ci_summary(table))}</b>; rms of measured minus "
            f"simulated e_n: <b>{rms:.4f}</b>.")


def _fit_summary(fit: dict) -> str:
    def number(value: object, fmt: str) -> str:
        return format(value, fmt) if isinstance(value, (int, float)) else "n/a"

    values = ", ".join(
        f"{html.escape(name)} = {number(entry.get('value'), '.4g')} ± "
        f"{number(entry.get('stderr'), '.2g')} {html.escape(str(entry.get('unit', '')))}"
        for name, entry in fit.get("fitted", {}).items())
    return (f"Model fitted by least squares: {values}; rms e_n residual "
            f"{number(fit.get('rms_e_n_before'), '.4f')} &rarr; "
            f"{number(fit.get('rms_e_n_after'), '.4f')} (chi2 {number(fit.get('chi2_before'), '.3g')}"
            f" &rarr; {number(fit.get('chi2_after'), '.3g')}). {html.escape(str(fit.get('message', '')))}"
            " The table shows the fitted model.")


#: captions of the figures `stats` and `compare` write, by file-name prefix
FIGURE_CAPTIONS = (
    ("compare_fig11", "Fig 11: e_n against the layer thickness; measured means with their 95 % CI "
                      "over the simulated curves"),
    ("compare_fig12", "Fig 12: simulated energy taken by each force against the layer thickness"),
    ("compare_fig13", "Fig 13: simulated bridge forces against the granule's height above the "
                      "film, for the thickest measured layer that rebounds"),
    ("en_vs_layer_thickness", "Fig 8: measured e_n against the layer thickness, one line per viscosity"),
    ("en_vs_viscosity", "Fig 9: measured e_n against the viscosity, one line per layer thickness"),
    ("en_vs_impact_velocity", "Fig 10: measured e_n against the impact velocity, one line per film "
                              "and liquid"),
    ("en_distribution", "e_n of every drop, per condition (box: quartiles; stuck drops at 0)"),
)


def _caption(stem: str) -> str:
    """What a figure shows, followed by its file name; unknown figures get their file name."""
    for prefix, text in FIGURE_CAPTIONS:
        if stem.startswith(prefix):
            return f"{text} ({stem}.png)"
    return stem


def _figures_body(paths: list[Path], *, thumbnail: bool) -> str:
    if not paths:
        return "<p class=\"note\">No figures.</p>"
    return "\n".join(_figure_html(p, caption=_caption(p.stem), thumbnail=thumbnail) for p in paths)


def _drops_body(inputs: ReportInputs) -> str:
    parts = []
    drops = inputs.tables.get("drops")
    if drops is not None:
        columns = [c for c in DROP_COLUMNS if c in drops]
        parts.append(f"<details><summary>Per-drop table (drops.csv, {len(drops)} drops)"
                     f"</summary>{_table_html(drops[columns])}</details>")
    if not inputs.drop_figures:
        parts.append("<p class=\"note\">No per-drop figures.</p>")
    rows = {} if drops is None or "video" not in drops else {
        str(r["video"]): r for r in drops.to_dict("records")}
    for video, paths in inputs.drop_figures.items():
        ordered = sorted(paths, key=lambda p: _figure_rank(p.stem))
        figures = "".join(
            _figure_html(p, caption=_figure_kind(p.stem, video), thumbnail=True) for p in ordered)
        parts.append(f"<div class=\"drop\"><h4>{html.escape(video)}"
                     f"<span class=\"note\">{_drop_line(rows.get(video))}</span></h4>"
                     f"<div class=\"row\">{figures}</div></div>")
    return "\n".join(parts)


#: order of a drop's figures: the Fig 7 v(x) curve, the comparison with the model, the rest
FIGURE_ORDER = ("_vx", "_sim", "_overlay")


def _figure_rank(stem: str) -> int:
    return next((i for i, tag in enumerate(FIGURE_ORDER) if stem.endswith(tag)), len(FIGURE_ORDER))


def _figure_kind(stem: str, video: str) -> str:
    kind = stem[len(video):].strip("_-. ") if stem.startswith(video) else stem
    return {"vx": "v(x), Fig 7", "sim": "measured vs simulated", "overlay": "frames with fits"
            }.get(kind, kind or stem)


def _drop_line(row: dict | None) -> str:
    if row is None:
        return ""
    if str(row.get("status")) != "ok":
        return f" &mdash; {html.escape(str(row.get('status')))}: {html.escape(str(row.get('error', '')))}"
    if parse_flag(row.get("stuck")):
        return " &mdash; stuck (e_n = 0)"
    return f" &mdash; e_n = {_number(row.get('e_n'))} ± {_number(row.get('e_n_err'))}"


def _number(value: object) -> str:
    """A drops.csv cell as a 4-decimal number, or as it stands (edited by hand, missing)."""
    try:
        return f"{float(value):.4f}"  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return html.escape(str(value))


def _settings_body(inputs: ReportInputs) -> str:
    parts = []
    for name, content in inputs.settings.items():
        text = html.escape(json.dumps(content, indent=2, sort_keys=True, default=str), quote=False)
        parts.append(f"<h3>{name}.json</h3><pre>{text}</pre>")
    versions = {"python": platform.python_version(), "platform": platform.platform()}
    versions.update({name: distribution_version(name, missing="not installed")
                     for name in REPORTED_PACKAGES})
    rows = "".join(f"<tr><th class=\"text\">{html.escape(k)}</th>"
                   f"<td class=\"text\">{html.escape(v)}</td></tr>" for k, v in versions.items())
    parts.append(f"<h3>Software used for this report</h3><table>{rows}</table>")
    files = sorted(p.relative_to(inputs.run_dir).as_posix()
                   for p in inputs.run_dir.glob("*") if p.is_file())
    parts.append("<h3>Files in the results folder</h3><pre>"
                 + html.escape("\n".join(files)) + "</pre>")
    return "\n".join(parts)


def _table_html(table: pd.DataFrame) -> str:
    shown = table.copy()
    for column in shown.columns:
        if pd.api.types.is_float_dtype(shown[column]):
            shown[column] = shown[column].map(_format_number)
    return ('<div class="scroll">'
            + shown.to_html(index=False, escape=True, na_rep="", border=0) + "</div>")


def _format_number(value: float) -> str:
    if not np.isfinite(value):
        return "" if np.isnan(value) else str(value)
    return f"{value:.4g}"


def _figure_html(path: Path, *, caption: str, thumbnail: bool) -> str:
    data = path.read_bytes()
    if thumbnail:
        data = _thumbnail_png(data, path)
    return FIGURE.substitute(
        css_class="thumb" if thumbnail else "full",
        data=base64.b64encode(data).decode("ascii"),
        alt=html.escape(path.stem),
        caption=html.escape(caption),
    )


def _thumbnail_png(data: bytes, path: Path) -> bytes:
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ReportError(f"{path}: not a readable PNG image")
    rows, cols = image.shape[:2]
    if cols > THUMBNAIL_WIDTH_PX:
        new_rows = max(1, round(rows * THUMBNAIL_WIDTH_PX / cols))
        image = cv2.resize(image, (THUMBNAIL_WIDTH_PX, new_rows), interpolation=cv2.INTER_AREA)
    ok, encoded = cv2.imencode(".png", image)
    if not ok:
        raise ReportError(f"{path}: could not re-encode the thumbnail")
    return encoded.tobytes()
