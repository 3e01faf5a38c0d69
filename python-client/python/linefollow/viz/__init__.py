"""Watching episodes: videos and viewers (the ``viz`` extra: ``pip install 'linefollow[viz]'``)."""

from .video import RecordVideo, require_viz, write_video  # noqa: F401
