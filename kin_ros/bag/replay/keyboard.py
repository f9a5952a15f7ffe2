"""The replay's keyboard control: the space key calls a function (pause/resume), on a terminal."""

from __future__ import annotations

import os
import sys
import threading
from typing import Callable

__all__ = ['SpaceKey']


class SpaceKey(threading.Thread):
    """Call ``on_space()`` for each space key read from stdin (cbreak mode while it runs).

    Only when stdin is a terminal (``available``); ``restore`` gives the terminal back its
    settings.
    """

    def __init__(self, on_space: Callable[[], object]):
        """Prepare the thread (``start`` begins reading keys)."""
        super().__init__(daemon=True, name='replay_keys')
        self.on_space = on_space
        self.saved = None

    @staticmethod
    def available() -> bool:
        """Whether stdin is a terminal."""
        return sys.stdin is not None and sys.stdin.isatty()

    def run(self) -> None:
        """Read keys until stdin closes."""
        import termios
        import tty
        fd = sys.stdin.fileno()
        self.saved = termios.tcgetattr(fd)
        tty.setcbreak(fd)
        try:
            while True:
                key = os.read(fd, 1)
                if not key:
                    return
                if key == b' ':
                    self.on_space()
        except OSError:
            return

    def restore(self) -> None:
        """Give the terminal back the settings it had before ``run``."""
        if self.saved is not None:
            import termios
            termios.tcsetattr(sys.stdin.fileno(), termios.TCSADRAIN, self.saved)
