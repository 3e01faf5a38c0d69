"""Watching episodes: recorders and writers of what an env does (the ``viz`` extra)."""

from .rerun_recorder import RerunRecorder, RerunVectorRecorder  # noqa: F401 - the public API
