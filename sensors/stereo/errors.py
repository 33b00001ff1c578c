"""The stereo package's own error."""

from __future__ import annotations

from beliefplan import BeliefPlanError

__all__ = ["ImageError"]


class ImageError(BeliefPlanError, ValueError):
    """An image given to the matcher is unreadable, damaged, empty, too large, or of the wrong shape.

    The message names the file (or the image) and what was expected; the CLI
    prints it as its one line.
    """
