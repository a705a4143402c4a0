from olaf.policies.transformer_gmm.configuration import TransformerGMMConfig
from olaf.policies.transformer_gmm.modeling import TransformerGMMPolicy

__all__ = ["TransformerGMMConfig", "TransformerGMMPolicy"]
