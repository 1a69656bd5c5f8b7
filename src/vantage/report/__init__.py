"""The run report: HTML page, figures and markdown tables from a ``vantage run`` results file.

``page`` writes the HTML page and its figures, ``figures`` draws, ``tables`` formats numbers,
``notes`` says what the results do not hold yet, ``markdown`` prints the tables.
"""

from vantage.pipeline.run_results import load_results
from vantage.report.markdown import tables_markdown
from vantage.report.page import write_report

__all__ = ["load_results", "tables_markdown", "write_report"]
