"""The study report: the paper's Tables 1-6 and Fig. 7 rebuilt from the MLflow store.

``build_report(ReportSettings(...))`` queries the store (``query``), fills the tables (``tables``, cells
named in ``schema``: the one place that knows the other tasks' tag and metric keys), draws the
figures (``figures``) and writes Markdown, self-contained HTML and LaTeX (``markdown``, ``html_page``,
``latex``; the cell text they share and the CSV: ``cells``) under ``reports/<study>/``. ``task=report``
(``make report``) runs it and logs the result to MLflow.
"""

from sensemap_bench.report.build import ReportSettings, build_report
from sensemap_bench.report.cells import Report

__all__ = ["Report", "ReportSettings", "build_report"]
