"""Log every numba compile of 0.3 s or more, in every Python process that starts with this
folder on ``PYTHONPATH`` (a ``sitecustomize``: the test workers and the CLI processes they
start too): one line each to ``$COMPILE_LOG``, tab-separated: seconds (inclusive of what it
compiled inside), process id, ``module.function``, the pytest test running, the xdist worker.
How docs/development.md's account of the suite's compile time was made:

    PYTHONPATH=benchmarks/compile_events COMPILE_LOG=/tmp/compile.log python -m pytest -q --slow
"""
import os, time, atexit
_log = os.environ.get("COMPILE_LOG")
if _log:
    try:
        from numba.core import event as _ev
        class _L(_ev.Listener):
            def __init__(self): self.stack=[]
            def on_start(self, event): self.stack.append(time.perf_counter())
            def on_end(self, event):
                st=self.stack.pop()
                if self.stack: return
                d=time.perf_counter()-st
                if d < 0.3: return
                disp=(event.data or {}).get('dispatcher')
                py=getattr(disp,'py_func',None)
                name=f"{getattr(py,'__module__','?')}.{getattr(py,'__qualname__','?')}"
                with open(_log,"a") as f:
                    f.write(f"{d:.2f}\t{os.getpid()}\t{name}\t{os.environ.get('PYTEST_CURRENT_TEST','-')}\t{os.environ.get('PYTEST_XDIST_WORKER','main')}\n")
        _ev.register("numba:compile", _L())
    except Exception as e:
        pass
