"""The paper's N×N cross-validation study (VI): plans of every template in every task scene,
measured against the human paths (``tpi_logs.metrics``), reported as the paper's tables."""

from tpi_logs.evaluation.cases import StudyOptions, TaskCase
from tpi_logs.evaluation.command import Evaluation, evaluate
from tpi_logs.evaluation.study import StudyResult, run_study

__all__ = ["Evaluation", "StudyOptions", "StudyResult", "TaskCase", "evaluate", "run_study"]
