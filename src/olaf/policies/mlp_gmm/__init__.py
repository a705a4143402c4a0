from olaf.policies.mlp_gmm.configuration import MLPGMMConfig
from olaf.policies.mlp_gmm.modeling import MLPGMMPolicy

__all__ = ["MLPGMMConfig", "MLPGMMPolicy"]
