"""``python -m linefollow.learn.driver``: the pixel driver
(:func:`linefollow.learn.commands.driver`; DAgger of :mod:`~linefollow.learn.dagger` from the race
teacher, :class:`~linefollow.learn.recipes.DriverRecipe`)."""

import sys

if __name__ == "__main__":
    from .commands import driver

    sys.exit(driver())
