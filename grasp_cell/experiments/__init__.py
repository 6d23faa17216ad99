"""Experiments (paper, section 4) as data, run on a world with grasp policies.

- :mod:`.registry`: the named experiments (``EXPERIMENTS``) and :func:`experiment_config`;
- :mod:`.runner`: units, seeds, workers, resume (:func:`run_experiment`);
- :mod:`.results`: the trial log ``trials.csv``;
- :mod:`.summary`: curves, targets, Table 2 and the figures;
- :mod:`.worlds`: the worlds by name (``cell``, ``mechanical``);
- :mod:`.executors`: where units run (``local``, ``ray``); :mod:`.sweep`: grids of parameters.
"""

from grasp_cell.registry import Registry

#: the executors ``--executor`` accepts (here, so that the CLI lists them without importing any)
EXECUTORS: Registry[str] = Registry("--executor", {
    "local": "spawned processes on this machine (--workers N)",
    "ray": "one Ray task per unit, on a local Ray instance or the cluster at --address",
    "lockstep": "units side by side on one batch world, one thread each (the warp engine's; --worlds N)",
})

