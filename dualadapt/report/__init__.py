"""The report layer: figures and tables from results; nothing here simulates.

Imports matplotlib, so ``import dualadapt`` loads it only when a plot
function is first used.
"""

from .plots import (
    plot_controls,
    plot_cost_distribution,
    plot_figure2,
    plot_suite,
    plot_uncertainty,
)
from .tables import (
    pairs_markdown,
    report_files,
    short_number,
    study_files,
    study_md,
    table1_csv,
    table1_md,
)

__all__ = [
    "plot_controls",
    "plot_cost_distribution",
    "plot_figure2",
    "plot_suite",
    "plot_uncertainty",
    "pairs_markdown",
    "report_files",
    "short_number",
    "study_files",
    "study_md",
    "table1_csv",
    "table1_md",
]
