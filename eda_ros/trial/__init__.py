"""Trials: sim_bridge's SimWorld, the EdaController and Algorithm 1 in one process (lockstep, no DDS)."""

from .runner import TrialResult, TrialSpec, run_trial

__all__ = ["TrialResult", "TrialSpec", "run_trial"]
