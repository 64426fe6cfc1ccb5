"""A model file that names BCWeightTable at its old place (sb3_prmorl.adaptation) still loads, safely."""

import pickle

import numpy as np

from sb3_prmorl.bc_weights import BCWeightTable
from sb3_prmorl.safe_pickle import loads_pickle, model_global


def test_old_module_of_bc_weight_table_resolves():
    table = BCWeightTable([[0.0, 1.0], [1.0, 0.0]], [0.3, 0.9], {"method": "test"})
    # The two module names have the same length, so the pickle's length prefixes stay valid.
    blob = pickle.dumps(table, protocol=4).replace(b"sb3_prmorl.bc_weights", b"sb3_prmorl.adaptation")
    assert b"sb3_prmorl.adaptation" in blob
    loaded = loads_pickle(blob, source="old model", allowed=model_global)
    assert isinstance(loaded, BCWeightTable)
    np.testing.assert_array_equal(loaded.weights, table.weights)
    np.testing.assert_allclose(loaded.lookup([0.5, 0.5]), [0.6])
