"""The learners and what they share. Each learner is its algorithm plus calls into
:mod:`~linefollow.learn.runs` (validation, the best model, the curve, the summary, the command
line) and :mod:`~linefollow.learn.tracks` (the track sets and their disjointness check); no
learner imports another.

Learners:

- :mod:`~linefollow.learn.cem`: a linear policy on pooled pixels (:mod:`~linefollow.learn.linear`)
  by the cross-entropy method (numpy only);
- :mod:`~linefollow.learn.ppo_torchrl`: PPO from TorchRL's loss and advantage on one server of
  many tracks (the ``train`` extra; command ``python -m linefollow.learn.train``);
- :mod:`~linefollow.learn.dagger`: the pixel agent, distilled from a privileged teacher by DAgger
  (the ``train`` extra; command ``python -m linefollow.learn.pixel``);
- :mod:`~linefollow.learn.ppo_sb3`: PPO by stable-baselines3 (the ``sb3`` extra).

Shared: :mod:`~linefollow.learn.agent` (the observation, the rate limiter, the controller),
:mod:`~linefollow.learn.reward` (the peaked training reward), :mod:`~linefollow.learn.nets` (the
torch networks and their ``.pt`` files) and :mod:`~linefollow.learn.skill` (time to skill of
finished runs). They validate on :mod:`linefollow.evaluation` and never import
:mod:`linefollow.benchmark`, which sits above them (its loaders read their saved policies).
"""
