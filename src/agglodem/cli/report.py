"""`agglodem report STUDY_DIR [--output FILE]`: the study as one self-contained HTML page."""

from pathlib import Path

import click

from ._common import report_errors


@click.command("report")
@click.argument("study_dir", type=click.Path(path_type=Path))
@click.option("--output", "-o", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="The HTML file to write (default: STUDY_DIR/report.html).")
@report_errors
def command(study_dir, output):
    """Write one HTML page of a study folder: the regime map (figure and table), the figures, the
    results table, the settings, the versions and provenance (docs/study.md, "The report").

    The page loads nothing (figures embedded), so it opens offline and can be mailed as one file.
    A study still running gets a report of its finished points that says how many there are.
    """
    from ..reporting import write_report

    report = write_report(study_dir, output)
    click.echo(f"{report.path} ({report.status})")
