"""``biotac-calib report``: the whole calibration in one run, its verdicts and its report.

``report_job`` (``run``) computes every step the inputs allow; ``verdicts`` holds each part to
its target; ``figures`` draws the thesis figures; ``document`` says it once, ``html`` and
``pdf`` render it; ``writer`` writes the run folder and ``render_report`` redraws it.
"""

from biotac_calib.options import ReportOptions
from biotac_calib.report.run import ReportInputs, ReportRun, report_job
from biotac_calib.report.writer import render_report, results_text, write_report_outputs

__all__ = ["ReportInputs", "ReportOptions", "ReportRun", "render_report", "report_job",
           "results_text", "write_report_outputs"]
