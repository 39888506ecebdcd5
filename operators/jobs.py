"""Long operator work (binds, bakes) that shows progress and stops cleanly on Esc.

A job's work is a generator that reads and writes Blender data on the main thread and yields
between its steps:

- a float in [0, 1]: how far it got (a point where it may be cancelled);
- ``Offload(fn, start, end)``: "call ``fn(progress)`` and send me its result", for the core's
  numpy work, which reads no Blender data. ``progress(fraction)`` may be called by ``fn`` as
  it goes (from any thread); it raises ``Cancelled`` once a cancel was requested, so the
  core's chunked loops stop early.

``Job.run()`` runs the work at once on the calling thread (an operator's ``execute``, and
background runs). ``Job.step(seconds)`` advances it for about that long and returns, with
offloaded functions on a worker thread, so a modal operator keeps handling events (Esc)
between timer ticks.

``Job.cancel()`` (what the modal operator's Esc calls) makes the generator get ``Cancelled``
at its next yield, or its running ``Offload`` stop at its next progress call; the
generator's ``with bridge.all_or_nothing(...)`` and ``try/finally`` blocks then take back what
it changed. Work writes the user's data after its last yield (a bind) or inside
``all_or_nothing`` (a bake), so a cancelled job leaves the file as it was.

``Job.on_progress`` (the operator's display: status bar, or printed lines in background runs)
and every callable in ``listeners`` are called with the job at each progress step on the
main thread: the yields, and in ``run()`` the progress calls of an Offload too (they come from
the calling thread there). Tests cancel through a listener (an Esc without a window).
"""

import threading
import time

listeners = []
_running = []  # the jobs running now, innermost last


class Cancelled(Exception):
    """The user pressed Esc: the job stopped and took back what it had changed."""

    def __init__(self, text=""):
        super().__init__(f"{text} cancelled: nothing was changed" if text
                         else "Cancelled: nothing was changed")


class Offload:
    """Ask the job to call ``fn(progress)`` (numpy work only: no Blender data) and send its
    result back; ``progress(f)`` with ``f`` in [0, 1] maps onto ``start``..``end`` of the
    job's progress."""

    def __init__(self, fn, start=0.0, end=1.0):
        self.fn, self.start, self.end = fn, float(start), float(end)


def run(steps):
    """Run a work generator at once, with no progress shown: its result. Inside a running
    job (a plan rebuilt during a bake) it stops when that job is cancelled."""
    job = Job(steps)
    job.quiet = True
    outer = running()
    if outer is not None:
        job._cancel = outer._cancel
    return job.run()


def running():
    """The innermost job running now, or None."""
    return _running[-1] if _running else None


def cancel_running():
    """Request the cancel of the job running now (as Esc does); False when none runs."""
    job = running()
    if job is None:
        return False
    job.cancel()
    return True


class Job:
    """One run of a work generator; ``text`` says what it does (e.g. 'binding morph of
    "Bar"')."""

    def __init__(self, steps, text=""):
        self.text = text
        self.fraction = 0.0
        self.done = False
        self.result = None
        self._steps = steps
        self._cancel = threading.Event()
        self._reply = (None, None)  # (value, exception) to send into the generator next
        self._worker = None  # (thread, box) of an Offload running on a worker thread
        self._inline = False  # run(): an Offload's progress calls come on this thread
        self.on_progress = None
        self.quiet = False  # True: ``listeners`` are not called (see ``run``)

    # ------------------------------------------------------------------ requests

    def cancel(self):
        """Stop at the next step (thread-safe)."""
        self._cancel.set()

    @property
    def cancel_requested(self):
        return self._cancel.is_set()

    def close(self):
        """Abandon the job (the operator was stopped, e.g. by a file load): the generator
        unwinds, taking back its changes; a worker still running stops at its next progress
        call and its result is dropped."""
        self._cancel.set()
        self._steps.close()
        self.done = True

    # ------------------------------------------------------------------ running

    def _progress_for(self, offload):
        span = offload.end - offload.start

        def progress(fraction):
            if self._cancel.is_set():
                raise Cancelled(self.text)
            self.fraction = offload.start + span * min(max(float(fraction), 0.0), 1.0)
            if self._inline:
                self._notify()
                if self._cancel.is_set():
                    raise Cancelled(self.text)

        return progress

    def _advance(self):
        """Send the pending reply into the generator; returns what it yields next, or
        raises StopIteration (its result in ``.value``) or what it raised."""
        value, error = self._reply
        self._reply = (None, None)
        if error is None and self._cancel.is_set():
            error = Cancelled(self.text)
        if error is not None:
            return self._steps.throw(error)
        return self._steps.send(value)

    def _yielded(self, item):
        """Handle a yielded progress value (True) or Offload (False: the caller runs it)."""
        if isinstance(item, Offload):
            self.fraction = item.start
            return False
        self.fraction = float(item) if item is not None else self.fraction
        self._notify()
        return True

    def _notify(self):
        if self.on_progress is not None:
            self.on_progress(self)
        if not self.quiet:
            for listener in list(listeners):
                listener(self)

    def _finish(self, stop):
        self.done = True
        self.result = stop.value
        return self.result

    def run(self):
        """Run to the end on this thread: the result, or the exception the work raised
        (``Cancelled`` when cancelled)."""
        _running.append(self)
        self._inline = True
        try:
            while True:
                try:
                    item = self._advance()
                except StopIteration as stop:
                    return self._finish(stop)
                if not self._yielded(item):
                    try:
                        self._reply = (item.fn(self._progress_for(item)), None)
                    except Exception as err:  # noqa: BLE001 - sent into the work
                        self._reply = (None, err)
        except BaseException:
            self.done = True
            raise
        finally:
            self._inline = False
            _running.remove(self)

    def step(self, seconds=0.05):
        """Advance for about ``seconds`` (at least one step), an Offload on a worker thread;
        returns True once done (``result`` set). Raises what the work raised."""
        _running.append(self)
        try:
            return self._step(seconds)
        except BaseException:
            self.done = True
            raise
        finally:
            _running.remove(self)

    def _step(self, seconds):
        until = time.perf_counter() + seconds
        while True:
            if self._worker is not None:
                thread, box = self._worker
                if thread.is_alive() and not self._cancel.is_set():
                    return False
                self._worker = None
                # Cancelled while the worker runs: its result is dropped (it stops at its
                # next progress call, or finishes on its own without touching Blender).
                self._reply = (None, Cancelled(self.text)) if self._cancel.is_set() \
                    else (box.get("value"), box.get("error"))
            try:
                item = self._advance()
            except StopIteration as stop:
                self._finish(stop)
                return True
            if not self._yielded(item):
                self._worker = self._start(item)
            elif time.perf_counter() >= until:
                return False

    def _start(self, offload):
        box = {}
        progress = self._progress_for(offload)

        def work():
            try:
                box["value"] = offload.fn(progress)
            except Exception as err:  # noqa: BLE001 - sent into the work on the main thread
                box["error"] = err

        thread = threading.Thread(target=work, name="logexp-job", daemon=True)
        thread.start()
        return thread, box
