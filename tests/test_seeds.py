import pytest

from olaf import seeds


def test_demo_interaction_page_evaluation_and_round_seeds_never_collide() -> None:
    pipeline = range(0, seeds.MAX_PIPELINE_SEED + 1)  # test and development pipeline seeds alike
    demos = {seeds.demo_seed(s) + i for s in pipeline for i in range(300)}  # <= 3 attempts per demo, 100 demos
    interactions = {seeds.interaction_seed(s, i) for s in pipeline for i in range(1000)}
    page = {seeds.interaction_seed(s, i, page=True) for s in pipeline for i in range(1000)}
    evaluation = set(range(seeds.EVAL_SEED_BASE, seeds.EVAL_SEED_BASE + 1000))
    sets = [demos, interactions, page, evaluation]
    for i, a in enumerate(sets):
        for b in sets[i + 1:]:
            assert not a & b
    for s in range(3):  # each round of a seed collects on new episodes, never its first round's
        rounds = [seeds.round_seed(s, r) for r in range(1, 4)]
        assert len(set(rounds)) == 3 and s not in rounds


def test_a_pipeline_seed_whose_demos_would_be_evaluation_seeds_is_refused() -> None:
    assert seeds.demo_seed(seeds.MAX_PIPELINE_SEED) + 999 < seeds.EVAL_SEED_BASE
    with pytest.raises(ValueError, match="pipeline seeds must be 0-99"):
        seeds.demo_seed(100)
