"""The Hydra config tree (found as ``pkg://vbi.conf``; see :mod:`vbi.sweep.compose`)."""
