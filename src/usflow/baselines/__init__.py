"""Classical registration baselines behind the same interface as the learned models, and the image-blind prior."""

from usflow.baselines.base import IdentityRegistrar, PairwiseRegistrar, Registrar
from usflow.baselines.mean_field import MeanFieldPrior
from usflow.baselines.opencv import DISRegistrar, FarnebackRegistrar, VariationalRefinementRegistrar
from usflow.baselines.smoothing import FlowSmoothing

__all__ = ["Registrar", "PairwiseRegistrar", "IdentityRegistrar", "FarnebackRegistrar", "DISRegistrar",
           "VariationalRefinementRegistrar", "FlowSmoothing", "MeanFieldPrior"]
