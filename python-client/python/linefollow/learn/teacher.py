"""``python -m linefollow.learn.teacher``: the race's privileged teacher
(:func:`linefollow.learn.commands.race_teacher`; PPO of :mod:`~linefollow.learn.ppo_torchrl` on
the exact state, :class:`~linefollow.learn.recipes.RaceTeacherRecipe`)."""

import sys

if __name__ == "__main__":
    from .commands import race_teacher

    sys.exit(race_teacher())
