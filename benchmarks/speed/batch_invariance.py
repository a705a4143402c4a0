"""Is float32 policy inference batch-invariant here? (Why batched evaluation is not built.)

    .venv/bin/python benchmarks/speed/batch_invariance.py

On one torch thread, with freshly initialised cpu-preset policies (23 low-dim inputs, as Can's):
the mlp-gmm's features and head outputs for one row vs the same row inside batches of 2-16; the
transformer-gmm's backbone for one 10-step history vs the same history in a batch of 8, and a
re-implementation with per-sample ``baddbmm`` GEMMs; ``scaled_dot_product_attention`` per sample
vs batched; and ms per forward pass. Prints max |difference| (0.0 = bit-identical).
"""

from __future__ import annotations

import time

import torch
import torch.nn.functional as F

from olaf.policies.transformer_gmm.configuration import TransformerGMMConfig
from olaf.policies.transformer_gmm.modeling import CausalTransformer


def _linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """(B, M, K) -> (B, M, N) with one GEMM per sample, as F.linear on one sample computes it."""
    b, m, k = x.shape
    return torch.baddbmm(bias.expand(b, m, weight.shape[0]), x, weight.t().expand(b, k, weight.shape[0]))


def per_sample_forward(model: CausalTransformer, x: torch.Tensor) -> torch.Tensor:
    """The encoder's norm-first layers written out, every GEMM per sample."""
    b, t, _ = x.shape
    h = _linear(x, model.embed.weight, model.embed.bias) + model.position[:, -t:]
    for layer in model.blocks.layers:
        attn = layer.self_attn
        e, heads = attn.embed_dim, attn.num_heads
        q, k, v = _linear(layer.norm1(h), attn.in_proj_weight, attn.in_proj_bias).unflatten(-1, (3, e)).unbind(-2)
        q, k, v = (z.reshape(b, t, heads, e // heads).transpose(1, 2) for z in (q, k, v))
        o = F.scaled_dot_product_attention(q, k, v, is_causal=True).transpose(1, 2).reshape(b, t, e)
        h = h + _linear(o, attn.out_proj.weight, attn.out_proj.bias)
        ff = layer.activation(_linear(layer.norm2(h), layer.linear1.weight, layer.linear1.bias))
        h = h + _linear(ff, layer.linear2.weight, layer.linear2.bias)
    return model.norm(h)[:, -1]


def _ms(fn, reps: int = 50) -> float:
    start = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - start) / reps * 1000


def main() -> None:
    from olaf.policies.base import Normalization
    from olaf.policies.mlp_gmm import MLPGMMConfig, MLPGMMPolicy

    torch.set_num_threads(1)
    torch.manual_seed(0)
    shapes = {"object": (23,)}
    norm = Normalization({"object": ([0.0] * 23, [1.0] * 23)})
    mlp = MLPGMMPolicy(MLPGMMConfig.preset("cpu", obs_keys=("object",)), shapes, norm).eval()
    x = {"object": torch.randn(16, 1, 23)}
    with torch.no_grad():
        def outputs(batch):
            f = mlp.features(batch)
            return torch.cat([f, mlp.head.mean(f), mlp.head.logits(f)], -1)

        full = outputs(x)
        one = max((outputs({"object": x["object"][i:i + 1]}) - full[i:i + 1]).abs().max().item() for i in range(16))
        widths = max((outputs({"object": x["object"][:w]}) - full[:w]).abs().max().item() for w in (2, 3, 4, 8, 13))
        print(f"mlp-gmm: one row vs batch of 16: {one:.2g}; widths 2-13 vs 16: {widths:.2g}")

        model = CausalTransformer(23, TransformerGMMConfig.preset("cpu")).eval()
        h = torch.randn(8, 10, 23)
        single = torch.cat([model(h[i:i + 1]) for i in range(8)])
        both = torch.cat([h, h])
        widths = max((model(both[:w])[:min(w, 8)] - model(h)[:min(w, 8)]).abs().max().item() for w in (2, 4, 16))
        print(f"transformer: one history vs batch of 8: {(single - model(h)).abs().max().item():.2g}; "
              f"batch of 8 vs batches of 2/4/16: {widths:.2g}")
        print(f"transformer: per-sample baddbmm re-implementation vs one history at a time: "
              f"{(per_sample_forward(model, h) - single).abs().max().item():.2g}")
        q = torch.randn(8, 4, 10, 64)
        sdpa = torch.cat([F.scaled_dot_product_attention(q[i:i + 1], q[i:i + 1], q[i:i + 1], is_causal=True)
                          for i in range(8)])
        print(f"scaled_dot_product_attention per sample vs batched: "
              f"{(sdpa - F.scaled_dot_product_attention(q, q, q, is_causal=True)).abs().max().item():.2g}")
        module = (_ms(lambda: model(h[:1])), _ms(lambda: model(h)))
        written = (_ms(lambda: per_sample_forward(model, h[:1])), _ms(lambda: per_sample_forward(model, h)))
        print(f"ms per forward (one history / batch of 8): module {module[0]:.2f} / {module[1]:.2f}; "
              f"per-sample re-implementation {written[0]:.2f} / {written[1]:.2f}")


if __name__ == "__main__":
    main()
