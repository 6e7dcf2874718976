"""minirotor's own MAVLink dialect (``minirotor.xml``, generated into ``minirotor.py`` by ``generate.py``).

The generated module is large (1.8 MB of source, like pymavlink's own
dialects); compiling it costs seconds per process.  Python reads a cached
``.pyc`` even under ``PYTHONDONTWRITEBYTECODE`` (it only stops the writing),
so the first import writes the bytecode once, atomically (``py_compile``), and
every later process loads it as fast as pymavlink's precompiled dialects.
"""
from __future__ import annotations

import importlib.util
import os
import py_compile


def _ensure_bytecode() -> None:
    src = os.path.join(os.path.dirname(os.path.abspath(__file__)), "minirotor.py")
    try:
        cached = importlib.util.cache_from_source(src)
        if os.path.exists(cached) and os.stat(cached).st_mtime >= os.stat(src).st_mtime:
            return
        py_compile.compile(src, cfile=cached, doraise=True)
    except (OSError, py_compile.PyCompileError, NotImplementedError):
        pass    # a read-only install: the import compiles in memory, as without this


_ensure_bytecode()
