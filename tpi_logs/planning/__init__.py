"""``tpi-logs plan``: a task log → template selection → imitation per camera → 3-D → output log."""
