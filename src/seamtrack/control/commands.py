"""What a controller tells the mission to do with the base.

The types live in :mod:`seamtrack.messages.commands`; they are re-exported
here, where they were defined before.
"""

from seamtrack.messages.commands import Action, Decision, Drive, Move, Twist

__all__ = ["Move", "Drive", "Twist", "Action", "Decision"]
