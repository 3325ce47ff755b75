"""Classical registration baselines behind the same interface as the learned models."""

from usflow.baselines.base import IdentityRegistrar, PairwiseRegistrar, Registrar
from usflow.baselines.opencv import DISRegistrar, FarnebackRegistrar, VariationalRefinementRegistrar

__all__ = ["Registrar", "PairwiseRegistrar", "IdentityRegistrar", "FarnebackRegistrar", "DISRegistrar",
           "VariationalRefinementRegistrar"]
