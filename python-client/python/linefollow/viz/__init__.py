"""Watching episodes: videos, viewers and recorders (the ``viz`` extra:
``pip install 'linefollow[viz]'``)."""

from .rerun_recorder import RerunRecorder, RerunVectorRecorder  # noqa: F401 - the public API
from .video import RecordVideo, require_viz, write_video  # noqa: F401
