"""Log numba's compilations of every Python process started with this folder on ``PYTHONPATH`` (profiling only).

With ``TRIBODYN_COMPILE_LOG=FILE`` set, each process appends one JSON line per compilation that numba does in it:
the process id, the kernel (module.name), its argument types, the CPU time of the process during the compilation
exclusive of the compilations nested in it [s] (``time.process_time``) and whether it is a top-level compilation
(``numba.core.event``, kind ``numba:compile``; loads from the cache are not compilations). Worker processes inherit
the variable, so a job's workers are logged too (``benchmarks/profile_main_job.py --compile-log``). Without the
variable nothing is imported.
"""

import os

if os.environ.get("TRIBODYN_COMPILE_LOG"):
    import json
    import time

    from numba.core import event

    class _CompileLog(event.Listener):
        def __init__(self, path):
            self.path, self.stack = path, []

        def on_start(self, ev):
            self.stack.append([time.process_time(), 0.0, time.time()])

        def on_end(self, ev):
            start, nested, wall0 = self.stack.pop()
            total = time.process_time() - start
            if self.stack:
                self.stack[-1][1] += total
            disp = ev.data.get("dispatcher")
            name = f"{disp.py_func.__module__}.{disp.py_func.__qualname__}" if disp is not None else "?"
            line = {"pid": os.getpid(), "kernel": name, "args": str(ev.data.get("args")), "cpu_s": total - nested,
                    "t0": wall0, "t1": time.time(), "top_level": not self.stack}
            with open(self.path, "a") as fh:
                fh.write(json.dumps(line) + "\n")

    event.register("numba:compile", _CompileLog(os.environ["TRIBODYN_COMPILE_LOG"]))
