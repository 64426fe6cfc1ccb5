"""Offline multi-objective datasets: the schema, file formats, validation and collection."""

from sb3_prmorl.data.collect import collect_d4morl
from sb3_prmorl.data.d4morl import load_d4morl, save_d4morl
from sb3_prmorl.data.d4rl import load_d4rl, save_d4rl
from sb3_prmorl.data.dataset import DatasetError, MODataset
from sb3_prmorl.data.hdf5 import load_hdf5, save_dataset
from sb3_prmorl.data.loading import EMBEDDED_DATASET_NAME, detect_format, embedded_dataset_path, load_dataset
from sb3_prmorl.data.minari import load_minari, save_minari
from sb3_prmorl.data.mosb import SACRecipe, collect_mosb, collect_mosb_datasets
from sb3_prmorl.data.pgmorl import PGMORLPolicySet, load_pgmorl_policies
from sb3_prmorl.data.preference_gaps import (
    PREFERENCE_GAP_VARIANTS,
    filter_preference_bands,
    in_preference_gaps,
    preference_gap_variant,
)
from sb3_prmorl.safe_pickle import UnsafePickleError, load_pickle

__all__ = [
    "EMBEDDED_DATASET_NAME",
    "PREFERENCE_GAP_VARIANTS",
    "DatasetError",
    "MODataset",
    "PGMORLPolicySet",
    "SACRecipe",
    "UnsafePickleError",
    "collect_d4morl",
    "collect_mosb",
    "collect_mosb_datasets",
    "detect_format",
    "embedded_dataset_path",
    "filter_preference_bands",
    "in_preference_gaps",
    "load_d4morl",
    "load_d4rl",
    "load_dataset",
    "load_hdf5",
    "load_minari",
    "load_pgmorl_policies",
    "preference_gap_variant",
    "load_pickle",
    "save_d4morl",
    "save_d4rl",
    "save_dataset",
    "save_minari",
]
