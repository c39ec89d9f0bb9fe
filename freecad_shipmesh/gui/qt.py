"""Qt through FreeCAD's PySide shim, the same names on FreeCAD 0.20 (PySide2) and 1.x (PySide6).

0.20's shim has no QtWidgets module: its QtGui re-exports the widgets, as FEM relies on. 1.x has
both. QAction lives in QtGui on PySide6 and in the 0.20 shim's QtGui, so use QtGui.QAction.
"""

from PySide import QtCore  # noqa: F401
from PySide import QtGui  # noqa: F401

try:
    from PySide import QtWidgets  # noqa: F401
except ImportError:
    QtWidgets = QtGui


def enum_int(value):
    """int() of a Qt enum or flag, also for PySide6's Python enums."""
    try:
        return int(value)
    except TypeError:
        return int(value.value)
