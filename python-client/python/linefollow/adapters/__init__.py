"""The env handed to RL libraries, one module per library; each imports its library (and torch)
when it is imported, and ``import linefollow`` imports none of them.

- :mod:`~linefollow.adapters.torchrl`: a native TorchRL ``EnvBase`` of ``batch_size=[N]``
  (the ``torchrl`` extra);
- :mod:`~linefollow.adapters.pufferlib`: a native ``PufferEnv`` of N agents (the ``pufferlib``
  extra);
- :mod:`~linefollow.adapters.sb3`: a stable-baselines3 ``VecEnv`` (the ``sb3`` extra);
- :mod:`~linefollow.adapters.rllib`: Ray RLlib's env creator and PPO config (the ``rllib`` extra).

Their torch-free halves are private modules here, tested without the libraries: ``_batch``
(the shared-memory batch under TorchRL and PufferLib), ``_sb3_steps`` (SB3's step semantics) and
``_rllib_env`` (RLlib's creator, seeds and model config).
"""
