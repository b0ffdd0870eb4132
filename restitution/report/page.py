"""The HTML report of a results folder (``report.html``), at any number of drops.

The report gathers what ``process``, ``stats`` and ``compare`` wrote into a results folder:
the failed recordings first, the per-condition table (measured next to simulated), the
statistics and comparison figures, every drop's figures, the run's settings, the software
versions and the inputs. The few per-condition figures are embedded as base64 data URIs; the
per-drop figures are *linked* (relative links to their files in ``figures/``), shown as
clickable thumbnails: on the page itself for up to :data:`GALLERY_PAGE_DROPS` drops, else on
gallery pages of that many drops each (``report_drops/page-0001.html``, ...), so
``report.html`` stays a few hundred kB at 10,000 drops. Keep the page with its results folder
(copy the folder, not the file alone).

Which file is what (all optional except that at least one table or figure must exist; the
tables are read with the dtypes :mod:`restitution.tables` declares, and their columns' roles
and units are taken from there):

=================================  ======================================================
``compare.csv``                    per-condition measured vs simulated table
``stats.csv``                      per-condition statistics of ``wetimpact stats``
``stats_drops.csv``                which drop is in which condition, and its outlier flag
``drops.csv``                      one row per drop of ``wetimpact process``
``run.json``                       settings, versions and inputs of ``process`` / ``stats``
                                   (its ``condition_columns``: the drops' conditions)
``compare.json``                   settings of ``compare`` (model parameters, rupture
                                   rule, fit)
``figures/compare_*.png``          comparison figures (Fig 11-13 style)
drops.csv's ``figure_vx_file``,    a drop's v(x) curve and key-frame strip (the files its
``figure_overlay_file``            row names)
``figures/compare_drops/``         a drop's measured-vs-simulated figure of ``compare``,
                                   ``<video>_sim.png`` (its video name made a file name by
                                   :func:`restitution.outputs.safe_name`)
other ``figures/**/*.png``         statistics figures (Fig 8-10 style, distributions),
                                   except under the per-drop folders ``figures/drops/`` and
                                   ``figures/compare_drops/``
=================================  ======================================================
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import os
import platform
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import quote

import pandas as pd

from restitution import tables
from restitution.condition.stats_plots import SPEED_SPREAD, speeds_differ
from restitution.errors import ReportError
from restitution.outputs import distribution_version, read_csv_table, recorded_conditions, safe_name, write_text
from restitution.report.headline import conditions_table, failed_block, failure_reason, is_true, run_summary
from restitution.report.html_table import natural_key, table_html
from restitution.report.template import FIGURE, LINKED_FIGURE, PAGE, SECTION

#: drops per gallery page; up to this many the gallery is on report.html itself
GALLERY_PAGE_DROPS = 100

#: the results tables the report reads (keys of :attr:`ReportInputs.tables`)
REPORT_TABLES = {"compare": tables.COMPARE, "stats": tables.STATS, "stats_drops": tables.STATS_DROPS,
                 "drops": tables.DROPS}

#: folders of ``figures/`` that hold per-drop figures (of process, of compare): never statistics figures
DROP_FIGURE_FOLDERS = ("drops", "compare_drops")

#: distributions whose versions the report lists
REPORTED_PACKAGES = (
    "wetimpact", "numpy", "scipy", "pandas", "matplotlib", "opencv-python-headless",
    "tifffile", "click",
)

#: drops.csv columns the per-drop table opens with and ends with; between them come the result
#: columns :data:`restitution.tables.DROPS` declares and the drops' conditions (:func:`drop_columns`)
DROP_LEADING_COLUMNS, DROP_TRAILING_COLUMNS = ("video", "status"), ("error",)


@dataclass(frozen=True)
class ReportInputs:
    """What one results folder offers to the report.

    Attributes
    ----------
    run_dir : Path
        The results folder.
    tables : dict[str, pandas.DataFrame]
        ``"compare"``, ``"stats"``, ``"stats_drops"``, ``"drops"`` when the CSV files exist
        (:data:`REPORT_TABLES`), read with their declared dtypes.
    settings : dict[str, dict]
        ``"run"`` (run.json) and ``"compare"`` (compare.json) when they exist.
    compare_figures, stats_figures : list[Path]
        PNG figures, sorted by name.
    drop_figures : dict[str, list[tuple[str, Path]]]
        Per-drop figures keyed by the drop's ``video`` value: (caption, file) in the order
        shown.
    conditions : list of str
        The drops' condition columns (:func:`restitution.tables.drop_conditions` of run.json's
        ``condition_columns``).
    outliers : set of str
        The drops stats_drops.csv flags as outliers of their condition.
    notes : list of str
        Why a table is shown as it stands rather than in its declared dtypes (a cell edited by
        hand that is not of its column's type).
    """

    run_dir: Path
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    settings: dict[str, dict] = field(default_factory=dict)
    compare_figures: list[Path] = field(default_factory=list)
    stats_figures: list[Path] = field(default_factory=list)
    drop_figures: dict[str, list[tuple[str, Path]]] = field(default_factory=dict)
    conditions: list[str] = field(default_factory=list)
    outliers: set[str] = field(default_factory=set)
    notes: list[str] = field(default_factory=list)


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
        If the folder does not exist or holds neither a table nor a figure, or a table or
        settings file is not readable.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ReportError(f"{run_dir}: results folder does not exist")
    found, notes = {}, []
    for name, schema in REPORT_TABLES.items():
        path = run_dir / schema.file
        if path.is_file():
            found[name], note = _read_table(path, schema)
            notes += [note] if note else []
    settings = {}
    for name in ("run", "compare"):
        path = run_dir / f"{name}.json"
        if path.is_file():
            try:
                settings[name] = json.loads(path.read_text(encoding="utf-8"))
            except (json.JSONDecodeError, UnicodeDecodeError) as exc:
                raise ReportError(f"{path}: not valid JSON ({exc})") from exc

    compare_figures, stats_figures = [], []
    figures_dir = run_dir / "figures"
    for path in sorted(_condition_figure_files(figures_dir)):
        top_level = path.parent == figures_dir
        (compare_figures if top_level and path.name.startswith("compare_") else stats_figures).append(path)
    drops = found.get("drops")
    rows = [] if drops is None or "video" not in drops else drops.to_dict("records")
    compared = figures_dir / "compare_drops"
    simulated = {n: compared / n for n in os.listdir(compared) if n.endswith("_sim.png")} if compared.is_dir() else {}
    drop_figures = {str(row["video"]): files for row in rows if (files := _drop_figure_files(run_dir, row, simulated))}
    recorded = recorded_conditions(run_dir, ReportError)
    conditions = [] if drops is None else tables.drop_conditions(drops.columns, recorded)
    if not found and not compare_figures and not stats_figures and not drop_figures:
        raise ReportError(
            f"{run_dir}: no drops.csv, stats.csv, compare.csv or figures/*.png found; "
            "run `wetimpact process`, `stats` and `compare` into this folder first"
        )
    return ReportInputs(run_dir, found, settings, compare_figures, stats_figures, drop_figures, conditions,
                        _outliers(found.get("stats_drops")), notes)


def _read_table(path: Path, schema: tables.Table) -> tuple[pd.DataFrame, str]:
    """A results table in the dtypes ``schema`` declares; one with a cell edited by hand that is
    not of its column's type as it stands, with a note saying so (the report shows what the
    file holds; stats and compare refuse such a cell).

    Raises
    ------
    ReportError
        The file is not a readable CSV table.
    """
    try:
        return schema.read_csv(path), ""
    except ValueError as exc:
        table = read_csv_table(path, ReportError)
        return table, (f"{schema.file} is shown as it stands: a cell is not of its column's type "
                       f"({exc.__cause__ or exc}; edited by hand?).")


def _condition_figure_files(figures_dir: Path) -> list[Path]:
    """Every PNG figure below ``figures_dir`` outside its per-drop folders
    (:data:`DROP_FIGURE_FOLDERS`, not walked: they hold two files a drop)."""
    found = []
    for folder, subfolders, names in os.walk(figures_dir):
        if Path(folder) == figures_dir:
            subfolders[:] = [d for d in subfolders if d not in DROP_FIGURE_FOLDERS]
        found += [Path(folder) / n for n in names if n.lower().endswith(".png") and not n.startswith(".")]
    return found


def _drop_figure_files(run_dir: Path, row: dict, simulated: dict[str, Path]) -> list[tuple[str, Path]]:
    """A drop's figures that exist, with their captions, in the order shown: its v(x) curve
    (paper Fig 7) and key-frame strip as its drops.csv row names them, and between the two
    compare's measured-vs-simulated figure, ``<safe_name(video)>_sim.png`` of ``simulated``
    (the files of ``figures/compare_drops/`` by name)."""
    files = [("v(x), Fig 7", _named_file(run_dir, row.get("figure_vx_file"))),
             ("measured vs simulated", simulated.get(f"{safe_name(str(row['video']))}_sim.png")),
             ("frames with fits", _named_file(run_dir, row.get("figure_overlay_file")))]
    return [(caption, path) for caption, path in files if path is not None]


def _named_file(run_dir: Path, cell: object) -> Path | None:
    """The file a drops.csv cell names relative to ``run_dir``, if it is there; None for an
    empty cell, a missing file or one that would lead out of the folder (an absolute path or
    ``..``: the page refers to nothing outside its results folder)."""
    if not isinstance(cell, str) or not cell.strip():
        return None
    relative = os.path.normpath(cell)
    if os.path.isabs(relative) or relative.split(os.sep)[0] == os.pardir:
        return None
    path = run_dir / relative
    return path if path.is_file() else None


def _outliers(members: pd.DataFrame | None) -> set[str]:
    """The drops stats_drops.csv (``members``) flags as outliers of their condition."""
    if members is None or not {"video", "outlier"} <= set(members.columns):
        return set()
    return {str(video) for video, flag in zip(members["video"], members["outlier"]) if is_true(flag)}


def render_report(inputs: ReportInputs, *, title: str | None = None, output: Path | None = None) -> str:
    """Render the main report page as one HTML string.

    Parameters
    ----------
    inputs : ReportInputs
        From :func:`collect_report_inputs`.
    title : str, optional
        Page title; default names the results folder.
    output : Path, optional
        Where the page will be written (its links to the per-drop figures and the gallery
        pages are relative to it); default ``<run_dir>/report.html``.

    Returns
    -------
    str
        A complete HTML document; with more than :data:`GALLERY_PAGE_DROPS` drops it links to
        the gallery pages of :func:`render_gallery_pages`.
    """
    output = output or inputs.run_dir / "report.html"
    title = title or f"wetimpact report: {inputs.run_dir.name}"
    entries = _drop_entries(inputs)
    if len(entries) <= GALLERY_PAGE_DROPS:
        drops_body = _gallery_body(inputs, entries, output.parent)
    else:
        drops_body = _gallery_index(entries, gallery_dir(output).name)
    drops, compare, stats = (inputs.tables.get(k) for k in ("drops", "compare", "stats"))
    n_failed = 0 if drops is None or "status" not in drops else int((drops["status"].astype(str) != "ok").sum())
    sections = [
        _section("failed", "Failed recordings" if n_failed else "Failed recordings: none",
                 failed_block(drops), css_class="alert" if n_failed else ""),
        _section("conditions", "Per condition: measured and simulated", _conditions_body(inputs)),
        _section("compare-figures", "Measured vs simulated (paper Fig 11-13)",
                 _figures_body(inputs.compare_figures)),
        _section("stats-figures", "Statistics over the drops (paper Fig 8-10)",
                 _figures_body(inputs.stats_figures) + _not_drawn_note(stats)),
        _section("drops", f"Every drop (paper Fig 7): {len(entries)}", drops_body),
        _section("settings", "Run settings, versions and inputs", _settings_body(inputs)),
    ]
    nav = _nav([("failed", f"failed ({n_failed})"), ("conditions", "conditions"),
                ("compare-figures", "measured vs simulated"), ("stats-figures", "statistics"),
                ("drops", f"drops ({len(entries)})"), ("settings", "settings")])
    notes = "".join(f"<p class=\"note\">{html.escape(note)}</p>" for note in inputs.notes)
    return _page(inputs, title, sections, summary=run_summary(drops, compare, stats), notes=notes, nav=nav)


def render_gallery_pages(inputs: ReportInputs, *, title: str | None = None,
                         output: Path | None = None) -> list[str]:
    """The gallery pages of a report with more than :data:`GALLERY_PAGE_DROPS` drops.

    Parameters
    ----------
    inputs : ReportInputs
    title : str, optional
        Title of the main page; each gallery page adds its drop range.
    output : Path, optional
        Where the main page goes (default ``<run_dir>/report.html``); the gallery pages go to
        :func:`gallery_dir` of it.

    Returns
    -------
    list of str
        HTML of ``page-0001.html``, ``page-0002.html``, ... (empty when the gallery fits on
        the main page).
    """
    output = output or inputs.run_dir / "report.html"
    title = title or f"wetimpact report: {inputs.run_dir.name}"
    entries = _drop_entries(inputs)
    if len(entries) <= GALLERY_PAGE_DROPS:
        return []
    chunks = [entries[k:k + GALLERY_PAGE_DROPS] for k in range(0, len(entries), GALLERY_PAGE_DROPS)]
    pages = []
    for number, chunk in enumerate(chunks, start=1):
        nav = _gallery_nav(number, len(chunks), output.name)
        first = (number - 1) * GALLERY_PAGE_DROPS + 1
        heading = f"Drops {first}-{first + len(chunk) - 1} of {len(entries)}"
        body = nav + _gallery_body(inputs, chunk, gallery_dir(output)) + nav
        pages.append(_page(inputs, f"{title}: {heading.lower()}", [_section("drops", heading, body)]))
    return pages


def gallery_dir(output: Path) -> Path:
    """Folder of the gallery pages of the main page ``output``: ``<its stem>_drops/`` beside it."""
    return output.with_name(f"{output.stem}_drops")


def gallery_page_name(number: int) -> str:
    """File name of gallery page ``number`` (from 1)."""
    return f"page-{number:04d}.html"


def write_report(run_dir: str | Path, output: str | Path | None = None, *,
                 title: str | None = None) -> Path:
    """Collect, render and atomically write ``report.html`` (and its gallery pages).

    Parameters
    ----------
    run_dir : str or Path
        The results folder.
    output : str or Path, optional
        Where to write; default ``<run_dir>/report.html``. Gallery pages, when there are
        more than :data:`GALLERY_PAGE_DROPS` drops, go to ``report_drops/`` beside it
        (:func:`gallery_dir`; pages of an earlier, longer report there are removed).
    title : str, optional
        Page title.

    Returns
    -------
    Path
        The main page.

    Raises
    ------
    ReportError
        Nothing to report in ``run_dir``, or ``output`` cannot be written.
    """
    inputs = collect_report_inputs(run_dir)
    output = Path(output) if output is not None else inputs.run_dir / "report.html"
    page = render_report(inputs, title=title, output=output)
    gallery = render_gallery_pages(inputs, title=title, output=output)
    try:
        for number, text in enumerate(gallery, start=1):
            write_text(gallery_dir(output) / gallery_page_name(number), text)
        _remove_stale_pages(gallery_dir(output), len(gallery))
        return write_text(output, page)
    except OSError as exc:
        raise ReportError(f"cannot write the report {output}: {exc.strerror or exc}") from exc


def _remove_stale_pages(gallery_dir: Path, n_pages: int) -> None:
    """Delete gallery pages numbered above ``n_pages`` (left by an earlier report of more drops)."""
    if not gallery_dir.is_dir():
        return
    current = {gallery_page_name(k) for k in range(1, n_pages + 1)}
    for page in gallery_dir.glob("page-*.html"):
        if page.name not in current:
            page.unlink()


def _page(inputs: ReportInputs, title: str, sections: list[str], *, summary: str = "", notes: str = "",
          nav: str = "") -> str:
    return PAGE.substitute(
        title=html.escape(title),
        version=html.escape(distribution_version("wetimpact", missing="not installed")),
        generated=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        run_dir=html.escape(str(inputs.run_dir)),
        summary=(f"<p class=\"summary\">{summary}</p>" if summary else "") + notes,
        nav=nav,
        sections="\n".join(sections),
    )


def _nav(links: list[tuple[str, str]]) -> str:
    """One line of links to the sections."""
    return "<nav>" + " &middot; ".join(f"<a href=\"#{a}\">{html.escape(t)}</a>" for a, t in links) + "</nav>"


def _section(anchor: str, heading: str, body: str, *, css_class: str = "") -> str:
    return SECTION.substitute(anchor=anchor, heading=html.escape(heading), body=body,
                              css_class=f' class="{css_class}"' if css_class else "")


def _conditions_body(inputs: ReportInputs) -> str:
    parts = []
    compare, stats = inputs.tables.get("compare"), inputs.tables.get("stats")
    fit = inputs.settings.get("compare", {}).get("fit")
    if fit:
        parts.append(f"<p>{_fit_summary(fit)}</p>")
    parts.append(conditions_table(compare, stats))
    if compare is not None:
        parts.append("<p class=\"note\">e_n: mean over the drops of a condition, stuck drops "
                     "counted as 0, with its 95 % confidence interval; simulated: the model at the "
                     "condition's mean impact speed. Rupture heights in mm above the film; "
                     "\"(sim ...)\" where the simulation's differs from the measured one.</p>")
        parts.append("<details><summary>Full comparison table (compare.csv)</summary>"
                     f"{table_html(compare, schemas=(tables.COMPARE, tables.DROPS))}</details>")
    else:
        parts.append("<p class=\"bad\">No compare.csv: run <code>wetimpact compare</code>.</p>")
    if stats is not None:
        parts.append("<details><summary>Full statistics table (stats.csv)</summary>"
                     f"{table_html(stats, schemas=(tables.STATS, tables.DROPS))}</details>")
    return "\n".join(parts)


def _not_drawn_note(stats: pd.DataFrame | None) -> str:
    """Why there is no e_n-vs-impact-velocity figure (Fig 10), when the speeds hardly differ."""
    if stats is None or "v_impact_mean_m_s" not in stats or speeds_differ(stats):
        return ""
    v = stats["v_impact_mean_m_s"].dropna()
    if v.empty:
        return ""
    return (f"<p class=\"note\">No figure of e_n against the impact velocity (Fig 10): every "
            f"film and liquid was dropped at one speed (condition means {v.min():.2f}-{v.max():.2f} "
            f"m/s; the figure is drawn when they span {SPEED_SPREAD:.0%} or more).</p>")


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


#: captions of the figures `stats` and `compare` write, by file-name prefix, in the order they
#: are shown: each names the question the figure answers
FIGURE_CAPTIONS = (
    ("compare_fig11", "Does the model reproduce the measured e_n? Measured means (95 % CI) over "
                      "the simulated e_n against the layer thickness, one colour per liquid (Fig 11)"),
    ("compare_fig12", "Where does the impact energy go? Simulated energy taken by each force "
                      "against the layer thickness (Fig 12)"),
    ("compare_fig13", "How does the bridge pull on the moving granule? Simulated bridge forces "
                      "against the granule's height above the film, static and dynamic, for the "
                      "thickest measured layer that rebounds (Fig 13)"),
    ("en_vs_layer_thickness", "How does e_n fall with the film thickness? Measured e_n per liquid (Fig 8)"),
    ("en_vs_viscosity", "How does e_n fall with the viscosity? Measured e_n per film (Fig 9)"),
    ("en_vs_impact_velocity", "Does e_n depend on the impact speed? Measured e_n per film and liquid (Fig 10)"),
    ("en_distribution", "How much do the drops of a condition scatter? e_n of every drop "
                        "(box: quartiles; stuck drops at 0)"),
)


def _caption_rank(stem: str) -> tuple[int, tuple]:
    """Where a figure goes: in :data:`FIGURE_CAPTIONS` order, unknown ones after, by name."""
    rank = next((i for i, (prefix, _) in enumerate(FIGURE_CAPTIONS) if stem.startswith(prefix)),
                len(FIGURE_CAPTIONS))
    return rank, natural_key(stem)


def _caption(stem: str) -> str:
    """What a figure shows, followed by its file name; unknown figures get their file name."""
    for prefix, text in FIGURE_CAPTIONS:
        if stem.startswith(prefix):
            return f"{text} ({stem}.png)"
    return stem


def _figures_body(paths: list[Path]) -> str:
    """The per-condition figures, embedded (they are few)."""
    if not paths:
        return "<p class=\"note\">No figures.</p>"
    return "\n".join(FIGURE.substitute(data=base64.b64encode(p.read_bytes()).decode("ascii"),
                                       alt=html.escape(p.stem), caption=html.escape(_caption(p.stem)))
                     for p in sorted(paths, key=lambda p: _caption_rank(p.stem)))


def drop_columns(columns: Iterable[str], conditions: Sequence[str]) -> list[str]:
    """The drops.csv columns of the per-drop table, of those ``columns`` holds.

    Parameters
    ----------
    columns : iterable of str
        drops.csv's columns.
    conditions : sequence of str
        Its condition columns (:attr:`ReportInputs.conditions`).

    Returns
    -------
    list of str
        :data:`DROP_LEADING_COLUMNS`, every result column :data:`restitution.tables.DROPS`
        declares, the conditions, :data:`DROP_TRAILING_COLUMNS`; a column neither declared nor
        a condition (added by hand) is not shown.
    """
    present = set(columns)
    wanted = (*DROP_LEADING_COLUMNS, *tables.DROPS.names(tables.RESULT), *conditions, *DROP_TRAILING_COLUMNS)
    return [c for c in dict.fromkeys(wanted) if c in present]


def _drop_entries(inputs: ReportInputs) -> list[tuple[str, dict]]:
    """The drops of drops.csv with their rows, in natural order of their names (``drop_2``
    before ``drop_10``)."""
    drops = inputs.tables.get("drops")
    rows = [] if drops is None or "video" not in drops else drops.to_dict("records")
    return sorted(((str(r["video"]), r) for r in rows), key=lambda entry: natural_key(entry[0]))


def _gallery_body(inputs: ReportInputs, entries: list[tuple[str, dict]], page_dir: Path) -> str:
    """The drops table and every drop's figures as linked thumbnails, for ``entries``."""
    parts = []
    drops = inputs.tables.get("drops")
    outliers = inputs.outliers
    if drops is not None:
        shown = pd.DataFrame([row for _, row in entries], columns=list(drops.columns))
        shown = shown[drop_columns(drops.columns, inputs.conditions)]
        if outliers:  # the column only when stats flagged a drop
            shown = shown.assign(outlier=["yes" if video in outliers else "" for video, _ in entries])
        table = table_html(shown, text_columns=(*tables.DROPS.names(dtypes=("str",)), "outlier"),
                           schemas=(tables.DROPS, tables.STATS_DROPS))
        parts.append(f"<details><summary>Per-drop table ({len(shown)} drops)</summary>{table}</details>")
    if not inputs.drop_figures:
        parts.append("<p class=\"note\">No per-drop figures.</p>")
    for video, row in entries:
        figures = "".join(LINKED_FIGURE.substitute(href=_link(path, page_dir), alt=html.escape(path.stem),
                                                   caption=html.escape(caption))
                          for caption, path in inputs.drop_figures.get(video, []))
        failed = str(row.get("status")) != "ok"
        parts.append(f"<div class=\"drop{' failed' if failed else ''}\"><h4>{html.escape(video)}"
                     f"<span class=\"note\">{_drop_line(row, video in outliers)}</span></h4>"
                     f"<div class=\"row\">{figures}</div></div>")
    return "\n".join(parts)


def _gallery_index(entries: list[tuple[str, dict]], folder: str) -> str:
    """Links to the gallery pages, each named by its drop range and first and last video."""
    items = []
    for k in range(0, len(entries), GALLERY_PAGE_DROPS):
        chunk = entries[k:k + GALLERY_PAGE_DROPS]
        href = quote(f"{folder}/{gallery_page_name(k // GALLERY_PAGE_DROPS + 1)}")
        items.append(f"<li><a href=\"{href}\">drops {k + 1}-{k + len(chunk)}</a> "
                     f"<span class=\"note\">{html.escape(chunk[0][0])} &hellip; "
                     f"{html.escape(chunk[-1][0])}</span></li>")
    return (f"<p>{len(entries)} drops, {GALLERY_PAGE_DROPS} a page; every drop's figures are "
            "on these pages, its numbers in drops.csv.</p><ol class=\"pages\">" + "".join(items) + "</ol>")


def _gallery_nav(number: int, n_pages: int, main_page: str) -> str:
    links = [f"<a href=\"../{quote(main_page)}#drops\">report</a>"]
    if number > 1:
        links.append(f"<a href=\"{gallery_page_name(number - 1)}\">&larr; page {number - 1}</a>")
    links.append(f"page {number} of {n_pages}")
    if number < n_pages:
        links.append(f"<a href=\"{gallery_page_name(number + 1)}\">page {number + 1} &rarr;</a>")
    return "<p class=\"nav\">" + " | ".join(links) + "</p>"


def _link(path: Path, page_dir: Path) -> str:
    """A relative link from a page in ``page_dir`` to ``path``, URL-quoted (path arithmetic on
    absolute paths, no file-system call per figure)."""
    try:
        relative = os.path.relpath(path, page_dir)
    except ValueError:  # another drive (Windows): an absolute link
        return Path(path).absolute().as_uri()
    return quote(Path(relative).as_posix())


def _drop_line(row: dict, outlier: bool) -> str:
    if str(row.get("status")) != "ok":
        return f" &mdash; failed: {html.escape(failure_reason(row))}"
    measured = (" &mdash; stuck (e_n = 0)" if is_true(row.get("stuck"))
                else f" &mdash; e_n = {_number(row.get('e_n'))} ± {_number(row.get('e_n_err'))}")
    return measured + (", an outlier of its condition (stats_drops.csv)" if outlier else "")


def _number(value: object) -> str:
    """A drops.csv cell as a 4-decimal number, or as it stands (edited by hand, missing)."""
    try:
        return f"{float(value):.4f}"  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return html.escape(str(value))


def _settings_body(inputs: ReportInputs) -> str:
    """The run's settings files, the software versions and the folder's files, each folded."""
    parts = []
    for name, content in inputs.settings.items():
        shown = _cut_lists(content, f"{name}.json")
        text = html.escape(json.dumps(shown, indent=2, sort_keys=True, default=str), quote=False)
        parts.append(f"<details><summary>{html.escape(name)}.json: {SETTINGS_FILES.get(name, 'settings')}"
                     f"</summary><pre>{text}</pre></details>")
    versions = {"python": platform.python_version(), "platform": platform.platform()}
    versions.update({name: distribution_version(name, missing="not installed")
                     for name in REPORTED_PACKAGES})
    rows = "".join(f"<tr><th class=\"text\">{html.escape(k)}</th>"
                   f"<td class=\"text\">{html.escape(v)}</td></tr>" for k, v in versions.items())
    parts.append(f"<details><summary>Software used for this report</summary><table>{rows}</table></details>")
    files = sorted(p.relative_to(inputs.run_dir).as_posix()
                   for p in inputs.run_dir.glob("*") if p.is_file())
    parts.append("<details><summary>Files in the results folder</summary><pre>"
                 + html.escape("\n".join(files)) + "</pre></details>")
    return "\n".join(parts)


#: items of a list in a settings file shown on the page (run.json lists every recording)
SETTINGS_LIST_SHOWN = 20


def _cut_lists(content: object, file_name: str) -> object:
    """``content`` (a settings file's JSON) with every list cut to its first
    :data:`SETTINGS_LIST_SHOWN` items and a last item saying how many more ``file_name`` holds,
    so the page does not grow with the number of recordings."""
    if isinstance(content, dict):
        return {key: _cut_lists(value, file_name) for key, value in content.items()}
    if isinstance(content, list):
        shown = [_cut_lists(item, file_name) for item in content[:SETTINGS_LIST_SHOWN]]
        more = len(content) - SETTINGS_LIST_SHOWN
        return shown + [f"... {more} more in {file_name}"] if more > 0 else shown
    return content


#: what each settings file holds, for its folded heading
SETTINGS_FILES = {"run": "settings, inputs and versions of process and stats",
                  "compare": "model parameters, rupture rule and fit of compare"}
