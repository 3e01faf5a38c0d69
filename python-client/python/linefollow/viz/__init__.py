"""Watching episodes: recorders and writers of what an env does (the ``viz`` extra)."""

from .rerun_recorder import RerunRecorder, RerunVectorRecorder
