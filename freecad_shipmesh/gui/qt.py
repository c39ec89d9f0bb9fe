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


def forget_when_destroyed(form):
    """When Qt destroys a task panel's form, invalidate the Python wrappers of the form and its
    widgets and collect the garbage. FreeCAD deletes a closed panel's widgets in C++; a wrapper
    still referenced (a panel in a reference cycle waiting for the collector, a lambda a
    signal holds) stays registered at its widget's address, and PySide2 hands it to whatever
    new widget takes that address: a new panel's label came back as a 'QWidget' with no
    setText now and then in the GUI suite. The wrappers are listed now, without the panel."""
    import gc
    import importlib

    module = "shiboken6" if QtCore.qVersion().startswith("6") else "shiboken2"
    try:
        invalidate_wrapper = importlib.import_module(module).invalidate
    except ImportError:
        invalidate_wrapper = None
    wrappers = [form] + list(form.findChildren(QtCore.QObject)) if invalidate_wrapper else []

    def invalidate(*_):
        for wrapper in wrappers:
            invalidate_wrapper(wrapper)
        wrappers.clear()
        QtCore.QTimer.singleShot(0, gc.collect)

    form.destroyed.connect(invalidate)
