"""Every figure of the report, by subject (:mod:`.style`, :mod:`.environment`, :mod:`.paper`, :mod:`.studies`),
as one namespace: ``figures.plot_fig7``, ``figures.save_figure``."""

from replication.publish.figures.environment import arm_points, plot_arm, plot_outcome_cases, plot_reward_decomposition
from replication.publish.figures.paper import plot_fig7, plot_fig8, plot_fig10, plot_fig11, plot_improvement_bars
from replication.publish.figures.studies import (
    plot_confirmatory_curves,
    plot_confirmatory_differences,
    plot_forest,
    plot_held_out_curves,
    plot_pilot_curves,
    plot_search_views,
    plot_sensitivity,
    plot_study_curves,
    plot_tuning_history,
)
from replication.publish.figures.style import (
    ALGORITHM_COLORS,
    ALGORITHM_LABELS,
    CASE_COLORS,
    CASE_NAMES,
    COLUMN_WIDTH,
    FORMATS,
    FULL_WIDTH,
    paper_style,
    save_figure,
    show,
)

__all__ = [
    "ALGORITHM_COLORS",
    "ALGORITHM_LABELS",
    "CASE_COLORS",
    "CASE_NAMES",
    "COLUMN_WIDTH",
    "FORMATS",
    "FULL_WIDTH",
    "arm_points",
    "paper_style",
    "plot_arm",
    "plot_confirmatory_curves",
    "plot_confirmatory_differences",
    "plot_fig7",
    "plot_fig8",
    "plot_fig10",
    "plot_fig11",
    "plot_forest",
    "plot_held_out_curves",
    "plot_improvement_bars",
    "plot_outcome_cases",
    "plot_pilot_curves",
    "plot_reward_decomposition",
    "plot_search_views",
    "plot_sensitivity",
    "plot_study_curves",
    "plot_tuning_history",
    "save_figure",
    "show",
]
