"""Make FreeCAD's modules importable from a plain /usr/bin/python3 (headless runs, tests)."""

import os
import sys

CANDIDATES = ("/usr/lib/freecad/lib", "/usr/lib/freecad-python3/lib", "/usr/lib/freecad-daily/lib")


def ensure_freecad():
    """Import FreeCAD, adding Debian's library folders to sys.path when needed."""
    try:
        import FreeCAD  # noqa: F401
        return
    except ImportError:
        pass
    for path in CANDIDATES:
        if os.path.isdir(path) and path not in sys.path:
            sys.path.append(path)
    import FreeCAD  # noqa: F401,F811
