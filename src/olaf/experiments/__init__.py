"""Experiments: a grid of task x method x seed, run the way the paper runs it, resumable.

Layers, each importing only those before it: ``config`` (the grid and its specs, presets) ->
``plan`` (typed stages, keys, dependencies) -> ``layout`` (every path of a results folder) ->
``stages`` (one function per stage kind, :data:`~olaf.experiments.stages.STAGES`) and
``report`` (tables and plots) -> ``executors`` (local processes or Ray) -> ``runner``
(:func:`~olaf.experiments.runner.run_experiment`).
"""
