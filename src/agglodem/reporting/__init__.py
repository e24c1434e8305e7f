"""Reports of results: `write_report(study_dir)`, the self-contained HTML page of a study folder
(`agglodem report`); the regime map as text (regime_table), the HTML building blocks (html), the
versions and provenance (provenance)."""

from .study_report import Report, write_report

__all__ = ["Report", "write_report"]
