"""Path metrics (APD, MSD, R²) and the cross-validation study of the paper."""
