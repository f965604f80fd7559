"""Path metrics (APD, MSD, R²) and the cross-validation study of the paper."""

from tpi_logs.evaluation.metrics import (
    PathMetrics,
    compare,
    equal_length_metrics,
    path_metrics,
    resample,
)

__all__ = ["PathMetrics", "compare", "equal_length_metrics", "path_metrics", "resample"]
