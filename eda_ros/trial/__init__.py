"""Trials: sim_bridge's SimWorld, the EdaController and Algorithm 1 in one process (lockstep, no DDS;
:func:`run_trial`), or the nodes over DDS (:mod:`eda_ros.trial.ros_runner`); both return a
:class:`TrialResult`."""

from .runner import TrialResult, TrialSpec, run_trial

__all__ = ["TrialResult", "TrialSpec", "run_trial"]
