"""BC policies with GMM heads, registered by name: each a folder with its config and model."""

from __future__ import annotations

from olaf.registry import Registry

POLICIES = Registry(
    "policy",
    {
        "mlp-gmm": "olaf.policies.mlp_gmm:MLPGMMPolicy",
        "transformer-gmm": "olaf.policies.transformer_gmm:TransformerGMMPolicy",
    },
)
POLICY_CONFIGS = Registry(
    "policy",
    {
        "mlp-gmm": "olaf.policies.mlp_gmm:MLPGMMConfig",
        "transformer-gmm": "olaf.policies.transformer_gmm:TransformerGMMConfig",
    },
)
