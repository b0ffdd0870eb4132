"""``wetimpact report DIR``: the HTML report of a results folder (per-drop figures linked)."""

from __future__ import annotations

from pathlib import Path

import click


@click.command(short_help="One self-contained HTML page of a results folder.")
@click.argument("run_dir", metavar="DIR", type=click.Path(file_okay=False, path_type=Path))
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Where to write the page [default: DIR/report.html].")
@click.option("--title", default=None, help="Page title [default: 'wetimpact report: <DIR name>'].")
def report(run_dir: Path, output: Path | None, title: str | None) -> None:
    """Write DIR/report.html: failures, tables, figures, per-drop thumbnails, settings, versions.

    DIR is a results folder of `wetimpact process` / `stats` / `compare`. The per-condition
    figures are embedded, the per-drop figures linked (beyond 100 drops on gallery pages in
    report_drops/ beside the page): keep the page with its results folder.

    \b
    Examples:
      wetimpact report results/
      wetimpact report results/ -o h200um_series.html --title "h_s = 200 um series"
    """
    from restitution.errors import ReportError
    from restitution.report.page import write_report

    try:
        path = write_report(run_dir, output, title=title)
    except (ReportError, OSError) as exc:
        raise click.ClickException(str(exc)) from exc
    click.echo(f"report: {path}")
