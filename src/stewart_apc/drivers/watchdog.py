"""Command watchdog: commands the safe value when the command stream stops."""

import threading
import time
from collections.abc import Callable


class CommandWatchdog:
    """Calls ``on_expire`` once if :meth:`kick` is not called within ``timeout`` seconds.

    It latches: after expiry it stays expired until :meth:`stop`, so a control loop that
    missed its deadline cannot silently resume motion. An exception raised by
    ``on_expire`` (the safe command itself failed) is kept in :attr:`error`.
    """

    def __init__(self, timeout: float, on_expire: Callable[[], None]):
        self._timeout = timeout
        self._on_expire = on_expire
        self._wake = threading.Condition()
        self._deadline = 0.0
        self._running = False
        self._thread: threading.Thread | None = None
        self.expired = threading.Event()
        self.error: BaseException | None = None

    def start(self) -> None:
        with self._wake:
            self._deadline = time.monotonic() + self._timeout
            self._running = True
            self.expired.clear()
            self.error = None
        self._thread = threading.Thread(target=self._watch, name="command-watchdog", daemon=True)
        self._thread.start()

    def kick(self) -> None:
        with self._wake:
            self._deadline = time.monotonic() + self._timeout

    def stop(self) -> None:
        with self._wake:
            self._running = False
            self._wake.notify_all()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()
        self._thread = None
        self.expired.clear()

    def _watch(self) -> None:
        with self._wake:
            while self._running:
                remaining = self._deadline - time.monotonic()
                if remaining <= 0.0:
                    break
                self._wake.wait(remaining)
            if not self._running:
                return
        # Latch before commanding, so a write racing with expiry is refused, not obeyed.
        self.expired.set()
        try:
            self._on_expire()
        except Exception as error:  # kept for the next write(), which reports it
            self.error = error
