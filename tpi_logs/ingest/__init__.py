"""Logs of stereo demonstrations → templates; task logs → scenes (paper, V-C)."""
