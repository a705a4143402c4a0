from __future__ import annotations

import pytest

from olaf.envs import TASKS, pretrain_defaults


@pytest.mark.parametrize("task", TASKS.names())
def test_every_task_has_calibrated_pretraining_defaults(task: str) -> None:
    settings = pretrain_defaults(task)
    assert settings.demos >= 5 and 0 <= settings.noise <= 1 and settings.failures
    assert pretrain_defaults(task, demos=3).demos == 3


def test_unknown_override_is_refused() -> None:
    with pytest.raises(TypeError):
        pretrain_defaults("can", demo_count=3)
