"""Every seed olaf derives, in one place, so that no two kinds of episode ever share a seed.

A pipeline seed ``s`` (an experiment's seed, ``--seed``) gives demos ``s * 1000 + i``, interaction
episodes ``200000 + s * 10000 + i`` (the page's ``+ 5000``), and multi-round OLAF's round ``r``
collects with pipeline seed ``s * 100 + r``. Evaluation rollouts use ``100000 + i`` for every
policy, so that methods are compared on the same episodes; checkpoints are chosen on validation
rollouts ``150000 + i``, which no score is reported on. A cell's training runs seed the learner's
random numbers (weights, batches), not episodes: run ``j`` trains with ``s + 1000 * j``.
"""

from __future__ import annotations

from olaf.errors import ConfigError

EVAL_SEED_BASE = 100_000  # evaluation (test) episodes never reuse the seeds demos are collected with
VALIDATION_SEED_BASE = 150_000  # checkpoint selection's rollouts: apart from the test rollouts
INTERACT_SEED_BASE = 200_000  # apart from demo (0..) and evaluation (100000..) seeds
DEMO_SEED_STRIDE = 1_000  # demos of pipeline seed s: s * 1000 + i
INTERACT_SEED_STRIDE = 10_000  # interaction episodes of pipeline seed s: 200000 + s * 10000 + i
PAGE_SEED_OFFSET = 5_000  # episodes taught from the page, apart from the simulated user's
ROUND_SEED_STRIDE = 100  # multi-round OLAF: round r of pipeline seed s collects with s * 100 + r
TRAIN_SEED_STRIDE = 1_000  # a cell's training run j of pipeline seed s trains with s + 1000 * j


MAX_PIPELINE_SEED = EVAL_SEED_BASE // DEMO_SEED_STRIDE - 1  # 99: demos of seed 100 would be evaluation seeds


def check_pipeline_seed(seed: int) -> int:
    """``seed`` if its demos stay below the evaluation seeds, else a clear error."""
    if not 0 <= seed <= MAX_PIPELINE_SEED:
        raise ConfigError(f"pipeline seeds must be 0-{MAX_PIPELINE_SEED} (seed {seed}'s demos would reuse "
                         f"evaluation or interaction seeds), got {seed}")
    return seed


def demo_seed(seed: int) -> int:
    """The first demo seed of pipeline seed ``seed`` (pretrained policies of different seeds see
    different demonstrations, as separately collected human demos would be)."""
    return check_pipeline_seed(seed) * DEMO_SEED_STRIDE


def interaction_seed(seed: int, episode: int, page: bool = False) -> int:
    """The seed of interaction episode ``episode`` of pipeline seed ``seed``."""
    return INTERACT_SEED_BASE + seed * INTERACT_SEED_STRIDE + (PAGE_SEED_OFFSET if page else 0) + episode


def round_seed(seed: int, round_index: int) -> int:
    """The pipeline seed round ``round_index`` (1, 2, ...) of multi-round OLAF collects with."""
    return seed * ROUND_SEED_STRIDE + round_index


def train_seed(seed: int, run: int) -> int:
    """The training seed (initial weights, batch order) of a cell's training run ``run`` (0, 1, ...)
    on pipeline seed ``seed``. Run 0 trains with ``seed`` itself, as every cell did before a cell
    could have several runs, so a one-run cell is the first run of a several-run one."""
    if run < 0:
        raise ConfigError(f"training runs count from 0, got {run}")
    return check_pipeline_seed(seed) + TRAIN_SEED_STRIDE * run
