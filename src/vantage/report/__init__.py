"""The run report: HTML page, figures and markdown tables from a ``vantage run`` results file."""

from vantage.report.html import load_results, tables_markdown, write_report

__all__ = ["load_results", "tables_markdown", "write_report"]
