"""Tasks of the job pool's tests (tests/studies/test_job_pool.py), in a module of their own.

A spawned worker imports the module of the function that it runs; this one imports only ``os``, where the test
module imports the application layer and the test helpers it shares (about 2 s of CPU more in every worker).
"""

from __future__ import annotations

import os


def square(task):
    return {"x": task["x"] ** 2, "pid": os.getpid()}


def fail(task):
    raise RuntimeError(f"task {task['x']} failed")
