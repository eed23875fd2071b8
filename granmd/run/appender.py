"""The background thread that appends a chunk's rows and frames while the next chunk steps."""

from __future__ import annotations

import queue
import threading


class Appender:
    """Appends the drained buffers to the file in a background thread while the kernel steps.

    The kernel releases the GIL (``nogil``), so HDF5 writes of one chunk's rows and frames run on
    the second core during the next chunk. Only appends go through the thread, in the order they
    were posted; everything else that touches the file (state, flush, checkpoint, close) first
    calls :meth:`sync`, which waits until every posted append is written (and raises the error
    of one that failed). At most ``DEPTH`` chunks wait, so a slow disk slows the run instead of
    filling the memory. After a failed append every later one is skipped (``failed`` stays
    set), so nothing more reaches a file whose write failed; :meth:`stop` ends the thread
    without writing what still waits."""

    DEPTH = 2

    def __init__(self):
        self.jobs: queue.Queue = queue.Queue(maxsize=self.DEPTH)
        self.error: BaseException | None = None
        self.failed = False
        self.thread = threading.Thread(target=self._work, name="granmd-appender", daemon=True)
        self.thread.start()

    def _work(self) -> None:
        while True:
            job = self.jobs.get()
            try:
                if job is None:
                    return
                if not self.failed:
                    job()
            except BaseException as err:  # kept and raised in the main thread by sync()
                self.failed = True
                self.error = err
            finally:
                self.jobs.task_done()

    def post(self, job) -> None:
        self._raise()
        self.jobs.put(job)

    def sync(self) -> None:
        self.jobs.join()
        self._raise()

    def close(self) -> None:
        if self.thread.is_alive():
            self.jobs.put(None)
            self.thread.join()

    def stop(self) -> None:
        """End the thread after a failed write: the append in progress finishes, those still
        waiting are dropped, and the file is the main thread's alone from here on."""
        self.failed = True
        self.close()
        self.error = None

    def _raise(self) -> None:
        if self.error is not None:
            err, self.error = self.error, None
            raise err
