"""Learning the feasible impedance region (section III-B): parameter space, campaign store, data import,
success classifier g_theta(Z), feasible-box search. ROS-free and simulator-free."""

from eda_ros.learn.data import Dataset, MalformedData, load_dataset, read_tsv
from eda_ros.learn.model import SuccessModel, TrainOptions, train
from eda_ros.learn.region import Region, find_region
from eda_ros.learn.space import (
    KNOWN_PARAMETERS,
    ActiveSettings,
    CampaignConfig,
    HoleDistribution,
    Parameter,
    overrides_for,
)
from eda_ros.learn.store import CampaignStore, StoreMismatch, read_store

__all__ = [
    "KNOWN_PARAMETERS",
    "ActiveSettings",
    "CampaignConfig",
    "CampaignStore",
    "Dataset",
    "HoleDistribution",
    "MalformedData",
    "Parameter",
    "Region",
    "StoreMismatch",
    "SuccessModel",
    "TrainOptions",
    "find_region",
    "load_dataset",
    "overrides_for",
    "read_store",
    "read_tsv",
    "train",
]
