"""Offline multi-objective datasets: the schema, file formats, validation and collection."""

from sb3_prmorl.data.dataset import DatasetError, MODataset

__all__ = ["DatasetError", "MODataset"]
