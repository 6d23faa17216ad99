"""The cell for reinforcement-learning libraries: a Gymnasium environment and a dm_env adapter.

Needs the ``env`` extra (``pip install -e ".[env]"``). Importing this package registers
``grasp_cell/GraspCell-v0`` (Gymnasium 1.x has no plugin entry points)::

    import gymnasium, grasp_cell.env
    gymnasium.register_envs(grasp_cell.env)
    env = gymnasium.make("grasp_cell/GraspCell-v0", objects="experiment2")

or, with no import first, ``gymnasium.make("grasp_cell.env:grasp_cell/GraspCell-v0")``. Vector
workers must be spawned (a renderer is never forked)::

    gymnasium.make_vec("grasp_cell/GraspCell-v0", num_envs=2, vectorization_mode="async",
                       vector_kwargs={"context": "spawn"})

:mod:`.gym` is the environment (on a run's description), :mod:`.wrappers` its presentation for
learners and ``gymnasium.make``'s entry point, :mod:`.dm` the ``dm_env.Environment`` adapter,
:mod:`.observation_policy` a function of the env's observation as a grasp policy (so an agent
trained through the env is benchmarked like any other, :mod:`grasp_cell.report.benchmark`). A generic
contextual-bandit learner trained through the environment, and its comparison with the paper's
learner and s5, are experiments that use the env: :mod:`grasp_cell.benchmarks.bandit`.
"""

from grasp_cell.errors import MissingExtraError

try:
    import gymnasium
except ImportError:  # the one line a user sees: what to install
    raise MissingExtraError('grasp_cell.env needs gymnasium: pip install -e ".[env]"') from None

from grasp_cell.env.gym import ACTION_FIELDS, VECTOR_FIELDS, EnvRunSpec, GraspCellEnv, env_spec
from grasp_cell.env.wrappers import make_env

__all__ = ["ACTION_FIELDS", "ENV_ID", "VECTOR_FIELDS", "EnvRunSpec", "GraspCellEnv", "env_spec", "make_env"]

#: the registered id
ENV_ID = "grasp_cell/GraspCell-v0"

if ENV_ID not in gymnasium.registry:
    # a function: gymnasium.make then hands render_mode to the env, which refuses an undeclared one
    gymnasium.register(id=ENV_ID, entry_point="grasp_cell.env.wrappers:make_env",
                       disable_env_checker=False)
